"""MVN network protocol and receiver: exact round trips, split messages, never crashing."""

from __future__ import annotations

import math
import struct
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sracomp.io.mvn_protocol import (
    HEADER,
    SEGMENT_IDS,
    Header,
    Message,
    Reassembler,
    decode_datagram,
    decode_header,
    encode_header,
    encode_message,
    encode_text,
    parse_time_code,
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
    assert msg.header.body_segments == 23  # the header keeps the body's count on text too
    raw = encode_text(0x12, "name:Zoë", sample_counter=0, time_code=0)
    assert raw.endswith(b"name:Zo\xc3\xab")  # UTF-8 on the wire, after its byte count
    assert struct.unpack(">i", raw[24:28])[0] == len("name:Zoë".encode())
    assert decode_datagram(raw)[0].text == "name:Zoë"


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
    message, reason = decode_datagram(bytes(nan))  # kept: the reader of a segment checks it
    assert reason == "" and len(message.poses) == 2
    bad = [seg for seg, (p, q) in message.poses.items() if not np.all(np.isfinite(p))]
    assert len(bad) == 1
    unknown = bytearray(good)
    unknown[4:6] = b"07"
    assert decode_datagram(bytes(unknown))[1] == "unknown_type"
    unused = bytearray(good)
    unused[4:6] = b"24"  # centre of mass: a real MVN type sracomp does not use
    assert decode_datagram(bytes(unused))[1] == "ignored"


@settings(max_examples=400, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.binary(max_size=300))
def test_random_bytes_never_crash(data):
    receiver = MvnReceiver(port=None)
    assert receiver.feed(data, 0.0) in (0, 1)
    receiver.flush()
    assert receiver.stats.datagrams == 1 and receiver.pending == receiver.stats.samples <= 1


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


def taken(rx: MvnReceiver) -> list:
    out = []
    while (s := rx.take()) is not None:
        out.append(s)
    return out


def test_receiver_queues_every_new_sample_and_counts():
    sender = MvnSender("127.0.0.1", 9, types=(0x21, 0x02))  # only used to build datagrams
    rx = MvnReceiver(port=None, segment="T8")
    completed = [rx.feed(d, 0.0) for d in sender.datagrams(frame(0.1), 10, 166)]
    assert completed == [0, 1]  # type 21 first, then the pose completes the sample
    (sample,) = taken(rx)
    assert sample.t == pytest.approx(0.166) and sample.p == pytest.approx([0.1, 0, 1.3])
    assert sample.v == pytest.approx([0.5, 0, 0])  # velocity of the same sample attached
    assert rx.feed(sender.datagrams(frame(0.2), 10, 166)[1], 0.0) == 0
    assert rx.stats.duplicates == 1
    assert rx.feed(sender.datagrams(frame(0.2), 9, 150)[1], 0.0) == 0
    assert rx.stats.reordered == 1
    for k in (11, 12, 13):  # three samples queued before anyone takes one: all kept, in order
        for d in sender.datagrams(frame(0.01 * k), k, 16 * k):
            rx.feed(d, 0.0)
    assert rx.pending == 3 and rx.stats.samples == 4
    assert [s.p[0] for s in taken(rx)] == pytest.approx([0.11, 0.12, 0.13])
    # a stray counter +300 is dropped, not followed: the stream goes on (no reorder storm)
    rx.feed(sender.datagrams(frame(0.3), 313, 200)[1], 0.0)
    for k in (14, 15):
        rx.feed(sender.datagrams(frame(0.01 * k), k, 16 * k)[1], 0.0)
    rx.flush()
    assert [s.p[0] for s in taken(rx)] == pytest.approx([0.14, 0.15])
    assert rx.stats.dropped["counter_jump"] == 1 and rx.stats.reordered == 1
    # a sender that restarts far away (here from 2000, then from 0) is adopted at its second
    # pose, counted as a restart each time
    for k, x in ((2000, 0.5), (2001, 0.6), (0, 0.7), (1, 0.8)):
        rx.feed(sender.datagrams(frame(x), k, 16 * k)[1], 0.0)
    rx.flush()
    assert [s.p[0] for s in taken(rx)] == pytest.approx([0.6, 0.8])
    assert rx.stats.restarts == 2
    # after an outage of more than COUNTER_JUMP samples the stream is adopted again, no restart
    for k, x in ((40, 0.9), (41, 1.0)):
        rx.feed(sender.datagrams(frame(x), k, 16 * k)[1], 0.0)
    rx.flush()
    assert [s.p[0] for s in taken(rx)] == pytest.approx([1.0]) and rx.stats.restarts == 2
    sender.close()


@pytest.mark.parametrize("order", ["21 02", "02 21", "22 02 21", "02 22 21"])
def test_velocity_pairs_with_its_sample_in_any_order(order):
    types = tuple(int(t, 16) for t in order.split())
    sender = MvnSender("127.0.0.1", 9, types=types)
    rx = MvnReceiver(port=None)
    for k in range(100):
        fr = frame(0.001 * k)
        fr.velocity = np.tile([0.01 * k, 0.0, 0.0], (23, 1))
        fr.angular_velocity = np.tile([0.0, 0.0, -0.02 * k], (23, 1))
        for d in sender.datagrams(fr, k, 16 * k):
            rx.feed(d, k / 60.0)  # the datagrams of one sample arrive in one burst
    rx.flush()
    samples = taken(rx)
    assert len(samples) == 100
    # every velocity is that of its own sample counter (the first sample's too: it is still
    # queued when its velocity arrives)
    assert all(
        s.v is not None and s.v[0] == pytest.approx(0.01 * k)
        for k, s in enumerate(samples)
        if k >= 1
    )
    if 0x22 in types:
        assert all(
            s.w is not None and s.w[2] == pytest.approx(-0.02 * k) for k, s in enumerate(samples)
        )
    assert rx.stats.unpaired == 0 and rx.stats.late_velocity == 0
    sender.close()


def test_pose_leaves_without_velocity_after_the_pair_window():
    sender = MvnSender("127.0.0.1", 9, types=(0x02, 0x21))
    rx = MvnReceiver(port=None, pair_window=0.01)
    for d in sender.datagrams(frame(0.1), 1, 0):
        rx.feed(d, 0.0)  # sample 1 with its 21: the stream carries 21
    rx.feed(sender.datagrams(frame(0.2), 2, 16)[0], 0.5)  # sample 2's pose, its 21 is lost
    assert rx.pending == 1  # sample 1 only: sample 2 waits for its velocity
    rx.flush(0.505)
    assert rx.pending == 1
    rx.flush(0.52)  # the window has closed: sample 2 goes out without
    (s1, s2) = taken(rx)
    assert s1.v is not None and s2.v is None and rx.stats.unpaired == 1
    rx.feed(sender.datagrams(frame(0.2), 2, 16)[1], 0.53)  # its 21, too late
    assert rx.stats.late_velocity == 1
    sender.close()


def test_receiver_ignores_other_segments():
    rx = MvnReceiver(port=None, segment="Pelvis")
    (data,) = encode_message(2, [(5, 0, 0, 1, 1, 0, 0, 0)], sample_counter=1, time_code=0)
    assert rx.feed(data) == 0 and rx.stats.missing_segment == 1
    assert segment_id("T8") == 5 and segment_id("LeftHand") == 15 and segment_id(7) == 7


def two_people(rx: MvnReceiver, frames: int = 30) -> None:
    alice = MvnSender("127.0.0.1", 9, character=0)
    bob = MvnSender("127.0.0.1", 9, character=1)
    for k in range(frames):  # same sample counters, 1 m apart, interleaved as MVN sends them
        for d in bob.datagrams(frame(1.0), k, 16 * k) + alice.datagrams(frame(0.0), k, 16 * k):
            rx.feed(d, k / 60.0)
    rx.flush()
    alice.close()
    bob.close()


@pytest.mark.parametrize("character", [None, 0, 1])
def test_one_character_is_followed(character):
    rx = MvnReceiver(port=None, character=character)
    two_people(rx)
    samples = taken(rx)
    assert len(samples) == 30
    want = 1.0 if character in (None, 1) else 0.0  # default: the first seen (bob sends first)
    assert all(s.p[0] == pytest.approx(want) for s in samples)
    other = 0 if want == 1.0 else 1
    assert rx.stats.other_characters[other] == 30 * 3  # its 02, 20 and 21 of every frame
    assert rx.character == (1 if character is None else character)
    if character is None:
        assert rx.notices == ["following MVN character 1"]
    assert f"other characters' messages ignored ({other}: 90)" in rx.stats.summary()


def test_legacy_header_with_zero_payload_size():
    sender = MvnSender("127.0.0.1", 9, legacy=True, types=(0x02, 0x20, 0x21))
    data = sender.datagrams(frame(0.25), 7, 116)
    for d in data:
        assert d[16:24] == b"\0" * 8  # character 0, then 7 reserved bytes: no payload size
    rx = MvnReceiver(port=None)
    for d in data:
        rx.feed(d, 0.0)
    rx.flush()
    (s,) = taken(rx)
    assert s.p[0] == pytest.approx(0.25) and s.v == pytest.approx([0.5, 0, 0])
    assert rx.stats.dropped_total == 0
    # the derived size is still checked against the item count
    bad = bytearray(data[0])
    bad[11] += 1
    assert decode_datagram(bytes(bad))[1] == "size"
    sender.close()


def test_text_messages_carry_their_length():
    tc = encode_text(0x25, "00:01:02.345", sample_counter=3, time_code=62345)
    assert struct.unpack(">i", tc[24:28]) == (12,) and tc[28:] == b"00:01:02.345"
    meta = encode_text(0x12, "name:Alice\nxmid:12345", sample_counter=0, time_code=0)
    assert struct.unpack(">i", meta[24:28]) == (len("name:Alice\nxmid:12345"),)
    assert parse_time_code("00:01:02.345") == pytest.approx(62.345)
    assert parse_time_code("25:61:00.000") is None and parse_time_code("name") is None
    rx = MvnReceiver(port=None)
    rx.feed(tc, 0.0)
    rx.feed(meta, 0.0)
    assert rx.time_code == "00:01:02.345" and rx.time_code_s == pytest.approx(62.345)
    assert rx.meta == "name:Alice\nxmid:12345"
    # sracomp 0.1 wrote the text without its length: still read
    old = encode_header(Header(0x25, 1, 0x80, 1, 0, 0, 0, 0, 0, 12)) + b"00:01:02.345"
    assert decode_datagram(old)[0].text == "00:01:02.345"


def test_joint_angles_round_trip():
    items = [(256 * 1 + 1, 256 * 2, 10.0, -20.5, 30.25), (256 * 5 + 1, 256 * 8, 0.0, 1.0, 2.0)]
    (data,) = encode_message(0x20, items, sample_counter=4, time_code=0)
    assert len(data) == 24 + 2 * 20
    msg, reason = decode_datagram(data)
    assert reason == "" and msg.joints[(257, 512)] == pytest.approx([10.0, -20.5, 30.25])
    sender = MvnSender("127.0.0.1", 9)
    kinds = [d[4:6] for d in sender.datagrams(frame(0.0), 0, 0)]
    assert kinds == [b"02", b"20", b"21"]  # what the xsens_mvn_ros bridge needs to start
    joints = decode_datagram(sender.datagrams(frame(0.0), 0, 0)[1])[0].joints
    assert len(joints) == 22 and (256 * 1 + 1, 256 * 2) in joints
    sender.close()


def test_receiver_on_loopback():
    with MvnReceiver("127.0.0.1", 0) as rx, MvnSender(*rx.address) as tx:
        assert rx.poll(0.0) is None
        tx.send_raw(b"garbage")
        tx.send_frame(frame(0.05), 1, 16)
        tx.send_frame(frame(0.06), 2, 33)
        got = []
        for _ in range(50):
            s = rx.poll(0.05)
            if s is not None:
                got.append(s)
            if len(got) == 2:
                break
        assert [s.p[0] for s in got] == pytest.approx([0.05, 0.06])
        assert rx.stats.dropped["magic"] + rx.stats.dropped["truncated"] == 1


def test_parse_address():
    assert parse_address("0.0.0.0:9763") == ("0.0.0.0", 9763)
    assert parse_address(":1234") == ("0.0.0.0", 1234)
    assert parse_address("9000", "127.0.0.1") == ("127.0.0.1", 9000)
    for bad in ("host:", "host:99999", "a:b"):
        with pytest.raises(Exception, match="bad address"):
            parse_address(bad)


def test_xsens_sim_sends_what_the_bridge_needs():
    """Joint angles (type 20) with every frame, and no exactly-identity orientation for a
    preset that has none of its own (ud) unless --heading 0 asks for it."""
    import threading

    from sracomp.cli.main import main

    for heading, identity_expected in (("20", False), ("0", True)):
        with MvnReceiver("127.0.0.1", 0) as rx:
            host, port = rx.address
            samples = []
            done = threading.Event()

            def receive(rx=rx, samples=samples, done=done):
                while not done.is_set() or rx.pending:
                    s = rx.poll(0.05)
                    if s is not None:
                        samples.append(s)

            thread = threading.Thread(target=receive)
            thread.start()
            args = ["xsens-sim", "--to", f"{host}:{port}", "--preset", "ud", "--duration", "0.4"]
            assert main([*args, "--heading", heading]) == 0
            time.sleep(0.1)
            done.set()
            thread.join()
            kinds = rx.stats.messages
        assert len(samples) >= 15
        assert kinds[0x20] == kinds[0x02] == len(samples)
        identity = [bool(np.all(s.q == [1.0, 0.0, 0.0, 0.0])) for s in samples]
        assert all(identity) if identity_expected else not any(identity)


def test_a_nan_in_another_segment_does_not_drop_the_torso():
    """MVN sends every segment in one message; a NaN in the pelvis (segment 1) leaves T8's
    pose usable, and a NaN in T8 itself is dropped and counted."""
    sender = MvnSender("127.0.0.1", 9, types=(0x02,))
    rx = MvnReceiver(port=None, segment="T8")
    f = frame(0.1)
    f.position[0] = np.nan  # the pelvis
    for d in sender.datagrams(f, 1, 16):
        rx.feed(d, 0.0)
    f = frame(0.2)
    f.position[4] = np.nan  # T8 (segment 5, row 4)
    for d in sender.datagrams(f, 2, 32):
        rx.feed(d, 0.0)
    rx.flush()
    assert [s.p[0] for s in taken(rx)] == pytest.approx([0.1])
    assert rx.stats.dropped["nan"] == 1


def test_a_stray_counter_ahead_does_not_drop_the_real_samples():
    """A stray datagram 25 counters ahead of the stream (and one at 1 km) is dropped; the
    real samples after it all arrive."""
    sender = MvnSender("127.0.0.1", 9, types=(0x02,))
    rx = MvnReceiver(port=None, segment="T8")
    for k in range(1, 6):
        rx.feed(sender.datagrams(frame(0.01 * k), k, 16 * k)[0], 0.0)
    rx.feed(sender.datagrams(frame(0.5), 30, 480)[0], 0.0)  # stray, 25 ahead
    rx.feed(sender.datagrams(frame(1.0e6), 6, 96)[0], 0.0)  # a torso 1000 km away
    for k in range(7, 12):
        rx.feed(sender.datagrams(frame(0.01 * k), k, 16 * k)[0], 0.0)
    rx.flush()
    got = [s.p[0] for s in taken(rx)]
    assert got == pytest.approx([0.01 * k for k in (1, 2, 3, 4, 5, 7, 8, 9, 10, 11)])
    assert rx.stats.dropped["counter_jump"] == 1 and rx.stats.dropped["far"] == 1
    assert rx.stats.reordered == 0


def test_lost_samples_are_counted_from_the_counter_gaps():
    """Counters 101-105, then 108-110 (106 and 107 never sent), 111 dropped as NaN, 112: two
    lost, the NaN one counted as dropped, not lost; a restart (counter back to 1, confirmed by
    the next) is no loss."""
    sender = MvnSender("127.0.0.1", 9, types=(0x02,))
    rx = MvnReceiver(port=None, segment="T8")
    for k in (101, 102, 103, 104, 105, 108, 109, 110, 111, 112):
        f = frame(0.001 * k)
        if k == 111:
            f.position[4] = np.nan
        rx.feed(sender.datagrams(f, k, 16 * k)[0], 0.0)
    rx.flush()
    assert len(taken(rx)) == 9
    assert rx.stats.lost == 2 and rx.stats.dropped["nan"] == 1
    for k in (1, 2, 3, 4):  # the sender restarted
        rx.feed(sender.datagrams(frame(0.0), k, 16 * k)[0], 0.0)
    rx.flush()
    assert rx.stats.restarts == 1 and rx.stats.lost == 2
    assert "2 samples never received" in rx.stats.summary()


def test_the_kernels_drops_are_read_from_the_socket():
    """A receiver that does not read while 20 000 datagrams of 1 KB arrive (more than its
    buffer holds): the kernel's own drop count (SO_RXQ_OVFL, which comes with the datagrams
    queued after a drop) reaches the stats and the summary, as /proc/net/udp counts it."""
    import socket

    rx = MvnReceiver("127.0.0.1", 0, segment="T8")
    try:
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for _ in range(20_000):
            tx.sendto(b"MXTP02" + bytes(1018), rx.address)
        port = f":{rx.address[1]:04X} "
        with open("/proc/net/udp") as f:
            drops = next(int(ln.split()[-1]) for ln in f if port in ln)
        for _ in range(200):  # what the buffer held
            rx.poll(0.0)
        tx.sendto(b"MXTP02" + bytes(1018), rx.address)  # the next one carries the count
        tx.close()
        for _ in range(5):
            rx.poll(0.01)
        assert drops > 0 and rx.stats.kernel_drops == drops
        assert f"{rx.stats.kernel_drops} datagrams dropped by the kernel" in rx.stats.summary()
    finally:
        rx.close()


def _wait_for(rx: MvnReceiver, n: int) -> list:
    got = []
    for _ in range(100):
        s = rx.poll(0.02)
        if s is not None:
            got.append(s)
        if len(got) >= n:
            break
    return got


def test_only_the_first_sender_is_followed_on_loopback():
    """Two MVN senders on the network (loopback here: two ports of 127.0.0.1, and 127.0.0.2):
    the receiver follows the first, drops and counts the others' datagrams before decoding
    them — their sample counters neither move the torso nor look like a restart — and names
    each once."""
    with MvnReceiver("127.0.0.1", 0) as rx:  # loopback only: 127.0.0.2's datagrams reach it
        port = rx.address[1]
        wearer, intruder = MvnSender("127.0.0.1", port), MvnSender("127.0.0.1", port)
        far = MvnSender("127.0.0.1", port, bind=("127.0.0.2", 0))
        wearer.send_frame(frame(0.01), 1, 16)
        assert [s.p[0] for s in _wait_for(rx, 1)] == pytest.approx([0.01])
        for k in range(2, 12):  # same counters, a 1 m offset, sent first: a hijack
            intruder.send_frame(frame(1.0), k, 16 * k)
            far.send_frame(frame(2.0), k + 500, 16 * k)
            wearer.send_frame(frame(0.01 + 0.001 * k), k, 16 * k)
        got = _wait_for(rx, 10)
        assert [round(float(s.p[0]), 6) for s in got] == pytest.approx(
            [0.01 + 0.001 * k for k in range(2, 12)])  # fmt: skip
        assert rx.stats.restarts == 0 and rx.stats.duplicates == 0
        assert rx.sender == ("127.0.0.1", wearer.address[1])
        others = rx.stats.other_senders
        assert others[f"127.0.0.1:{intruder.address[1]}"] == 10 * 3  # its 02, 20, 21
        assert others[f"127.0.0.2:{far.address[1]}"] == 10 * 3
        assert sum("warning: ignoring MVN datagrams from" in n for n in rx.notices) == 2
        assert "other senders' datagrams dropped" in rx.stats.summary()
        for tx in (wearer, intruder, far):
            tx.close()


def test_the_sender_asked_for_is_followed_and_a_silent_one_replaced():
    clock = [0.0]
    rx = MvnReceiver(port=None, clock=lambda: clock[0], source=("10.0.0.5", None))
    tx = MvnSender("127.0.0.1", 9)
    wearer, other, restarted = ("10.0.0.5", 5000), ("10.0.0.9", 5000), ("10.0.0.5", 6000)
    for d in tx.datagrams(frame(1.0), 1, 16):  # another host, first: not the one asked for
        rx.feed(d, 0.0, other)
    for d in tx.datagrams(frame(0.2), 1, 16):
        rx.feed(d, 0.01, wearer)
    rx.flush()
    assert [s.p[0] for s in taken(rx)] == pytest.approx([0.2]) and rx.sender == wearer
    # the wearer's PC restarts on another port: adopted only after 2 s of silence
    for d in tx.datagrams(frame(0.3), 900, 16):
        rx.feed(d, 1.0, restarted)
    rx.flush()
    assert not taken(rx) and rx.stats.other_senders["10.0.0.5:6000"] == 3
    for t, k in ((2.5, 901), (2.6, 902)):
        for d in tx.datagrams(frame(0.3), k, 16):
            rx.feed(d, t, restarted)
    rx.flush()
    assert rx.sender == restarted and rx.stats.relocks == 1 and rx.stats.restarts == 1
    assert any("silent for 2.5 s: now following 10.0.0.5:6000" in n for n in rx.notices)
    assert [s.p[0] for s in taken(rx)] == pytest.approx([0.3, 0.3])
    # another host is never adopted, however long the asked-for one is silent
    for d in tx.datagrams(frame(1.0), 903, 16):
        rx.feed(d, 100.0, other)
    rx.flush()
    assert not taken(rx) and rx.sender == restarted
    tx.close()


def test_from_parses_a_host_and_an_optional_port():
    from sracomp.errors import SracompError
    from sracomp.io.mvn_stream import parse_source

    assert parse_source("127.0.0.1") == ("127.0.0.1", None)
    assert parse_source("127.0.0.1:9763") == ("127.0.0.1", 9763)
    assert parse_source("localhost:1") == ("127.0.0.1", 1)
    assert parse_source(None) is None
    with pytest.raises(SracompError, match="--from"):
        parse_source("no-such-host.invalid")


def test_a_pose_datagram_with_the_wearers_segments_carries_them_into_the_sample():
    """A type-02 message with T8, the Head (turned 90° about z) and the right hand but no other
    segment: the sample carries the head's and hand's origins (the others NaN) and the head's
    orientation; a message with T8 alone carries no body."""
    from sracomp.motion.trajectory import BODY_SEGMENTS

    head_q = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))
    items = [(SEGMENT_IDS["T8"], 0.1, 0.0, 1.3, 1.0, 0.0, 0.0, 0.0),
             (SEGMENT_IDS["Head"], 0.12, 0.0, 1.55, *head_q),
             (SEGMENT_IDS["RightHand"], 0.5, -0.2, 1.1, 1.0, 0.0, 0.0, 0.0)]  # fmt: skip
    rx = MvnReceiver(port=None, segment="T8")
    for d in encode_message(2, items, sample_counter=1, time_code=16):
        rx.feed(d, 0.0)
    rx.flush()
    (sample,) = taken(rx)
    rows = {name: sample.segments[i] for i, name in enumerate(BODY_SEGMENTS)}
    assert rows["Head"] == pytest.approx([0.12, 0.0, 1.55], abs=1e-6)
    assert rows["RightHand"] == pytest.approx([0.5, -0.2, 1.1], abs=1e-6)
    assert np.isnan(rows["Neck"]).all() and np.isnan(rows["LeftHand"]).all()
    assert sample.head_q == pytest.approx(head_q, abs=1e-6)
    for d in encode_message(2, items[:1], sample_counter=2, time_code=32):
        rx.feed(d, 0.0)
    rx.flush()
    (alone,) = taken(rx)
    assert alone.segments is None and alone.head_q is None
