"""MVN network protocol and receiver: exact round trips, split messages, never crashing."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sracomp.io.mvn_protocol import (
    HEADER,
    Header,
    Message,
    Reassembler,
    decode_datagram,
    decode_header,
    encode_header,
    encode_message,
    encode_text,
)
from sracomp.io.mvn_stream import MvnReceiver, MvnSender, parse_address, segment_id
from sracomp.io.mvnx import MvnxFrame

f32 = st.floats(-1e3, 1e3, allow_nan=False, width=32)


def pose_items(n: int, rng: np.random.Generator) -> list[tuple[float, ...]]:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1
    p = rng.normal(size=(n, 3))
    return [(i + 1, *p[i].astype(np.float32), *q[i].astype(np.float32)) for i in range(n)]


def test_header_layout_is_the_spec():
    h = Header(0x02, 0x01020304, 0x80, 23, 0x0A0B0C0D, 7, 23, 4, 40, 736)
    data = encode_header(h)
    assert len(data) == 24 == HEADER.size
    assert data[:6] == b"MXTP02"
    assert data[6:10] == b"\x01\x02\x03\x04"  # big-endian sample counter
    assert data[10] == 0x80 and data[11] == 23
    assert data[12:16] == b"\x0a\x0b\x0c\x0d"
    assert tuple(data[16:20]) == (7, 23, 4, 40)
    assert data[20:22] == b"\x00\x00" and struct.unpack(">H", data[22:24]) == (736,)


@settings(max_examples=200)
@given(
    counter=st.integers(0, 2**32 - 1),
    tc=st.integers(0, 2**32 - 1),
    seg=st.integers(-(2**31), 2**31 - 1),
    vals=st.lists(f32, min_size=7, max_size=7),
)
def test_pose_round_trip_exact(counter, tc, seg, vals):
    (data,) = encode_message(2, [(seg, *vals)], sample_counter=counter, time_code=tc)
    msg, reason = decode_datagram(data)
    assert reason == "" and isinstance(msg, Message)
    assert msg.header.sample_counter == counter and msg.header.time_code == tc
    p, q = msg.poses[seg]
    assert list(p) + list(q) == vals  # float32 values survive exactly


@settings(max_examples=100)
@given(vals=st.lists(f32, min_size=10, max_size=10), kind=st.sampled_from([0x21, 0x22]))
def test_kinematics_round_trip_exact(vals, kind):
    (data,) = encode_message(
        kind, [(5, *vals[: 9 if kind == 0x21 else 10])], sample_counter=1, time_code=2
    )
    msg, reason = decode_datagram(data)
    assert reason == ""
    got = (msg.linear if kind == 0x21 else msg.angular)[5]
    assert [float(x) for part in got for x in part] == vals[: 9 if kind == 0x21 else 10]


def test_text_messages():
    msg, _ = decode_datagram(
        encode_text(0x12, "name:Alice\ncolor:#ff0000", sample_counter=0, time_code=0)
    )
    assert msg.text == "name:Alice\ncolor:#ff0000"
    msg, _ = decode_datagram(encode_text(0x25, "12:00:01.250", sample_counter=3, time_code=0))
    assert msg.header.msg_type == 0x25 and msg.text == "12:00:01.250"


def test_split_messages_reassemble_in_any_order(rng):
    items = pose_items(23, rng)
    pieces = encode_message(2, items, sample_counter=9, time_code=150, max_payload=100)
    assert len(pieces) == 8  # 3 items of 32 bytes per piece
    assert [p[10] for p in pieces] == [0, 1, 2, 3, 4, 5, 6, 0x87]
    for order in (list(range(8)), list(reversed(range(8))), [3, 0, 7, 1, 6, 2, 5, 4]):
        re = Reassembler()
        results = [decode_datagram(pieces[i], re) for i in order]
        whole = [m for m, _ in results if m is not None]
        assert len(whole) == 1 and all(r == "" for _, r in results)
        assert sorted(whole[0].poses) == list(range(1, 24))
        assert np.allclose(whole[0].poses[5][0], items[4][1:4])


def test_incomplete_split_is_counted_not_used(rng):
    re = Reassembler()
    old = encode_message(2, pose_items(23, rng), sample_counter=1, time_code=0, max_payload=100)
    new = encode_message(2, pose_items(23, rng), sample_counter=2, time_code=16, max_payload=100)
    for piece in old[:-1]:  # the last piece of sample 1 is lost
        assert decode_datagram(piece, re) == (None, "")
    done = [decode_datagram(p, re)[0] for p in new]
    assert done[-1] is not None and done[-1].header.sample_counter == 2
    assert re.incomplete == 1


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"", "truncated"),
        (b"MXTP02" + b"\0" * 10, "truncated"),
        (b"XXXX02" + b"\0" * 18, "magic"),
        (b"MXTPzz" + b"\0" * 18, "magic"),
    ],
)
def test_bad_headers(data, reason):
    assert decode_header(data)[1] == reason
    assert decode_datagram(data) == (None, reason)


def test_size_nan_and_unknown(rng):
    (good,) = encode_message(2, pose_items(2, rng), sample_counter=1, time_code=0)
    assert decode_datagram(good[:-4])[1] == "truncated"
    assert decode_datagram(good + b"\0")[1] == "size"
    bad_items = bytearray(good)
    bad_items[11] = 3  # claims 3 items for 2 items of payload
    assert decode_datagram(bytes(bad_items))[1] == "size"
    nan = bytearray(good)
    nan[24 + 4 : 24 + 8] = struct.pack(">f", float("nan"))
    assert decode_datagram(bytes(nan))[1] == "nan"
    unknown = bytearray(good)
    unknown[4:6] = b"03"
    assert decode_datagram(bytes(unknown))[1] == "unknown_type"


@settings(max_examples=400, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.binary(max_size=300))
def test_random_bytes_never_crash(data):
    receiver = MvnReceiver(port=None)
    assert receiver.feed(data, 0.0) is None or receiver.stats.samples == 1
    assert receiver.stats.datagrams == 1


@settings(max_examples=300, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    flips=st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255)), max_size=6),
    cut=st.integers(0, 2000),
)
def test_mutated_datagrams_never_crash(seed, flips, cut):
    rng = np.random.default_rng(seed)
    receiver = MvnReceiver(port=None)
    pieces = encode_message(
        2,
        pose_items(23, rng),
        sample_counter=5,
        time_code=0,
        max_payload=int(rng.integers(32, 1400)),
    )
    for piece in pieces:
        data = bytearray(piece)
        for pos, value in flips:
            if data:
                data[pos % len(data)] = value
        receiver.feed(bytes(data[: max(0, len(data) - cut % (len(data) + 1))]), 0.0)
    st_ = receiver.stats
    assert st_.datagrams == len(pieces)
    assert st_.samples <= 1


def frame(value: float, n: int = 23) -> MvnxFrame:
    pos = np.tile([value, 0.0, 1.3], (n, 1))
    return MvnxFrame(
        0, 0, 0, np.tile([1.0, 0, 0, 0], (n, 1)), pos, velocity=np.tile([0.5, 0.0, 0.0], (n, 1))
    )


def test_receiver_keeps_the_newest_and_counts():
    sender = MvnSender("127.0.0.1", 9)  # only used to build datagrams
    rx = MvnReceiver(port=None, segment="T8")
    out = [rx.feed(d, 0.0) for d in sender.datagrams(frame(0.1), 10, 166)]
    assert out[0] is None and out[1] is not None  # type 21 first, then the pose
    sample = out[1]
    assert sample.t == pytest.approx(0.166) and sample.p == pytest.approx([0.1, 0, 1.3])
    assert sample.v == pytest.approx([0.5, 0, 0])  # velocity of the same sample attached
    assert rx.feed(sender.datagrams(frame(0.2), 10, 166)[1], 0.0) is None
    assert rx.stats.duplicates == 1
    assert rx.feed(sender.datagrams(frame(0.2), 9, 150)[1], 0.0) is None
    assert rx.stats.reordered == 1
    assert rx.feed(sender.datagrams(frame(0.3), 1000, 200)[1], 0.0).p[0] == pytest.approx(0.3)
    # a counter far below the newest is a restarted sender, not reordering
    assert rx.feed(sender.datagrams(frame(0.4), 0, 0)[1], 0.0) is not None
    assert rx.stats.restarts == 1
    sender.close()


def test_receiver_ignores_other_segments_and_characters():
    rx = MvnReceiver(port=None, segment="Pelvis")
    (data,) = encode_message(2, [(5, 0, 0, 1, 1, 0, 0, 0)], sample_counter=1, time_code=0)
    assert rx.feed(data) is None and rx.stats.missing_segment == 1
    assert segment_id("T8") == 5 and segment_id("LeftHand") == 15 and segment_id(7) == 7


def test_receiver_on_loopback():
    with MvnReceiver("127.0.0.1", 0) as rx, MvnSender(*rx.address) as tx:
        assert rx.poll(0.0) is None
        tx.send_raw(b"garbage")
        tx.send_frame(frame(0.05), 1, 16)
        tx.send_frame(frame(0.06), 2, 33)
        got = None
        for _ in range(50):
            got = rx.poll(0.05) or got
            if got is not None and got.t == pytest.approx(0.033):
                break
        assert got is not None and got.p[0] == pytest.approx(0.06)
        assert rx.stats.dropped["magic"] + rx.stats.dropped["truncated"] == 1


def test_parse_address():
    assert parse_address("0.0.0.0:9763") == ("0.0.0.0", 9763)
    assert parse_address(":1234") == ("0.0.0.0", 1234)
    assert parse_address("9000", "127.0.0.1") == ("127.0.0.1", 9000)
    for bad in ("host:", "host:99999", "a:b"):
        with pytest.raises(Exception, match="bad address"):
            parse_address(bad)
