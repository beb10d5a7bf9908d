"""The Xsens MVN real-time network streaming protocol: encoding and decoding of datagrams.

Layout from Xsens' "MVN real-time network streaming protocol specification" (document MV0305P,
revisions I (Nov 2014, MVN Studio 4.0) to N (Sept 2018, MVN Analyze/Animate 2018); implemented
here from the published facts). UDP, default port 9763, every number big-endian. Each datagram
has a 24-byte header:

======  =====  ===========================================================================
bytes   type   meaning
======  =====  ===========================================================================
0–5     ASCII  ``MXTP`` and two hex digits of the message type (``MXTP02``)
6–9     u32    sample counter
10      u8     datagram counter: bit 7 set on the last piece of a split message (0x80 = whole)
11      u8     number of items in this datagram
12–15   u32    time code, ms since the start of the recording
16      u8     character id (one stream per suit; several characters share the port)
17      u8     number of body segments          } MVN 2018+ (rev. N); older MVN versions and
18      u8     number of props                  } the C++ SDK examples built on them treat
19      u8     number of finger segments        } bytes 17–23 as 7 reserved bytes, so the
20–21          reserved                          } payload size below arrives as 0: the
22–23   u16    payload size (bytes after header) } decoder then derives it (items × item size)
======  =====  ===========================================================================

Message types used by sracomp (per item):

* ``02`` quaternion pose: i32 segment id, f32 x, y, z (m, Z up), f32 q1..q4 = w, x, y, z;
* ``20`` joint angles: i32 parent connection point id, i32 child point id (each
  256 × segment id + point id), f32 rotation x, y, z (degrees) — sent by sracomp's simulator
  because the xsens_mvn_ros bridge starts publishing only once it has seen one;
* ``21`` linear segment kinematics: i32 id, f32 position(3), velocity(3), acceleration(3);
* ``22`` angular segment kinematics: i32 id, f32 quaternion(4), angular velocity(3),
  angular acceleration(3);
* ``25`` time code and ``12`` meta data: a text whose payload is an i32 byte count followed by
  that many bytes of UTF-8 (the time code ``"HH:MM:SS.mmm"`` in ASCII; meta data as
  ``key:value`` lines such as ``name:…``, ``xmid:…``). sracomp 0.1 wrote the text without the
  count; such payloads are still read.

Other MVN types (01 Euler pose, 03 point positions, 13 scale information, 23 tracker
kinematics, 24 centre of mass, …) are well formed but unused: they are *ignored* (counted
apart from drops), not dropped.

Segment ids: 1 Pelvis, 2 L5, 3 L3, 4 T12, 5 T8, 6 Neck, 7 Head, 8–11 right arm (Shoulder,
UpperArm, ForeArm, Hand), 12–15 left arm, 16–19 right leg (UpperLeg, LowerLeg, Foot, Toe),
20–23 left leg; props 24–27; fingers after.

Decoding never raises on bad input: :func:`decode_datagram` returns ``(None, reason)`` with one
of the :data:`DROP_REASONS` (or ``"ignored"``), so a receiver can count what it drops.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from sracomp.io.mvnx import MVN_SEGMENTS

DEFAULT_PORT = 9763
MAGIC = b"MXTP"
HEADER = struct.Struct(">6sIBBIBBBBxxH")
assert HEADER.size == 24
POSE_ITEM = struct.Struct(">i3f4f")  # type 02
LINEAR_ITEM = struct.Struct(">i9f")  # type 21
ANGULAR_ITEM = struct.Struct(">i10f")  # type 22
JOINT_ITEM = struct.Struct(">ii3f")  # type 20
ITEM_STRUCT = {2: POSE_ITEM, 0x20: JOINT_ITEM, 0x21: LINEAR_ITEM, 0x22: ANGULAR_ITEM}
ITEM_SIZE = {t: st.size for t, st in ITEM_STRUCT.items()}
TEXT_TYPES = (0x25, 0x12)
KNOWN_TYPES = (*ITEM_SIZE, *TEXT_TYPES)
#: Well-formed MVN message types that sracomp does not use (spec rev. N): counted as ignored.
IGNORED_TYPES = (0x01, 0x03, 0x04, 0x05, 0x13, 0x23, 0x24)
TEXT_LENGTH = struct.Struct(">i")
LAST_PIECE = 0x80
#: Reasons a datagram is dropped (the receiver's statistics keys).
DROP_REASONS = ("truncated", "magic", "size", "nan", "unknown_type")
#: Segment id of each MVN body segment label (1-based, the protocol's numbering).
SEGMENT_IDS = {label: i + 1 for i, label in enumerate(MVN_SEGMENTS)}
#: Largest payload the sender puts in one datagram before splitting (fits a 1500-byte MTU).
MAX_PAYLOAD = 1400


@dataclass(frozen=True)
class Header:
    """A decoded datagram header."""

    msg_type: int  # the two hex digits as a number: 0x02, 0x21, ...
    sample_counter: int
    datagram_counter: int
    items: int
    time_code: int  # ms
    character_id: int = 0
    body_segments: int = 0
    props: int = 0
    finger_segments: int = 0
    payload_size: int = 0

    @property
    def is_last(self) -> bool:
        """True on the last (or only) piece of a message."""
        return bool(self.datagram_counter & LAST_PIECE)

    @property
    def piece(self) -> int:
        """Index of this piece within a split message."""
        return self.datagram_counter & 0x7F


@dataclass
class Message:
    """A decoded (possibly reassembled) message: header of its first piece and its items."""

    header: Header
    poses: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # id -> (p, q)
    linear: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)
    angular: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)
    joints: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)  # (parent, child) -> °
    text: str = ""


def encode_header(h: Header) -> bytes:
    """The 24 header bytes."""
    tag = MAGIC + f"{h.msg_type:02X}".encode("ascii")
    return HEADER.pack(
        tag,
        h.sample_counter & 0xFFFFFFFF,
        h.datagram_counter,
        h.items,
        h.time_code & 0xFFFFFFFF,
        h.character_id,
        h.body_segments,
        h.props,
        h.finger_segments,
        h.payload_size,
    )


def _items_payload(msg_type: int, items: Sequence[tuple[float, ...]]) -> list[bytes]:
    packer = ITEM_STRUCT[msg_type]
    ints = 2 if msg_type == 0x20 else 1  # type 20 starts with two point ids
    return [
        packer.pack(*(int(x) for x in it[:ints]), *(float(x) for x in it[ints:])) for it in items
    ]


def encode_message(
    msg_type: int,
    items: Sequence[tuple[float, ...]],
    *,
    sample_counter: int,
    time_code: int,
    character_id: int = 0,
    body_segments: int = 23,
    max_payload: int = MAX_PAYLOAD,
    legacy: bool = False,
) -> list[bytes]:
    """Datagrams of one message of type 02, 20, 21 or 22, split at item boundaries if needed.

    Each item is ``(segment_id, *floats)`` in the order of the type's layout (type 20:
    ``(parent_point, child_point, x, y, z)``). ``legacy`` writes the header of older MVN
    versions: bytes 17–23 reserved (zero), so no segment counts and a payload size of 0.
    """
    packed = _items_payload(msg_type, items)
    size = ITEM_SIZE[msg_type]
    per = max(1, max_payload // size)
    chunks = [packed[i : i + per] for i in range(0, len(packed), per)] or [[]]
    out = []
    for k, chunk in enumerate(chunks):
        payload = b"".join(chunk)
        counter = k | (LAST_PIECE if k == len(chunks) - 1 else 0)
        h = Header(
            msg_type,
            sample_counter,
            counter,
            len(chunk),
            time_code,
            character_id,
            0 if legacy else body_segments,
            0,
            0,
            0 if legacy else len(payload),
        )
        out.append(encode_header(h) + payload)
    return out


def encode_text(
    msg_type: int,
    text: str,
    *,
    sample_counter: int,
    time_code: int,
    character_id: int = 0,
    body_segments: int = 23,
) -> bytes:
    """One datagram of a text message (25 time code, 12 meta data): i32 length, then the
    text as UTF-8 (ASCII for time codes; a name in the meta data may be any text). The header
    keeps the body's segment count (23) as for every other message."""
    raw = text.encode("utf-8")
    payload = TEXT_LENGTH.pack(len(raw)) + raw
    h = Header(msg_type, sample_counter, LAST_PIECE, 1, time_code, character_id, body_segments,
               0, 0, len(payload))  # fmt: skip
    return encode_header(h) + payload


def decode_text(payload: bytes) -> str:
    """The text of a 25/12 payload: after its i32 byte count, or (sracomp 0.1, which wrote no
    count) the whole payload when the first four bytes cannot be a count."""
    if len(payload) >= TEXT_LENGTH.size:
        (count,) = TEXT_LENGTH.unpack_from(payload)
        if 0 <= count <= len(payload) - TEXT_LENGTH.size:
            payload = payload[TEXT_LENGTH.size : TEXT_LENGTH.size + count]
    return payload.decode("utf-8", errors="replace").rstrip("\x00")


def parse_time_code(text: str) -> float | None:
    """Seconds of a type-25 time code ``"HH:MM:SS.mmm"`` (None if it is not one)."""
    parts = text.strip().split(":")
    if len(parts) != 3:
        return None
    try:
        hours, minutes = int(parts[0]), int(parts[1])
        seconds = float(parts[2])
    except ValueError:
        return None
    if min(hours, minutes) < 0 or not (0 <= minutes < 60 and 0.0 <= seconds < 60.0):
        return None
    return 3600.0 * hours + 60.0 * minutes + seconds


def decode_header(data: bytes) -> tuple[Header | None, str]:
    """Header of a datagram, or ``(None, reason)``."""
    if len(data) < HEADER.size:
        return None, "truncated"
    tag, counter, dgram, items, tc, char, body, props, fingers, size = HEADER.unpack_from(data)
    if tag[:4] != MAGIC:
        return None, "magic"
    try:
        msg_type = int(tag[4:6].decode("ascii"), 16)
    except (UnicodeDecodeError, ValueError):
        return None, "magic"
    rest = len(data) - HEADER.size
    if size == 0 and rest > 0:
        # Older MVN versions (and SDK examples built on them) leave bytes 17–23 reserved, so
        # the payload size is 0: take the datagram's own length, checked against the items.
        size = rest
    h = Header(msg_type, counter, dgram, items, tc, char, body, props, fingers, size)
    if rest < size:
        return None, "truncated"
    if rest > size:
        return None, "size"
    if msg_type in IGNORED_TYPES:
        return None, "ignored"
    if msg_type not in KNOWN_TYPES:
        return None, "unknown_type"
    if msg_type in ITEM_SIZE and size != items * ITEM_SIZE[msg_type]:
        return None, "size"
    return h, ""


def decode_items(message: Message, msg_type: int, payload: bytes, items: int) -> str:
    """Fill ``message`` from a payload of ``items`` items; returns a drop reason or ``""``."""
    if msg_type in TEXT_TYPES:
        message.text = decode_text(payload)
        return ""
    size = ITEM_SIZE[msg_type]
    if len(payload) != items * size:
        return "size"
    ints = 2 if msg_type == 0x20 else 1
    values = np.frombuffer(payload, dtype=">f4").reshape(items, size // 4)
    ids = np.frombuffer(payload, dtype=">i4").reshape(items, size // 4)[:, :ints]
    with np.errstate(invalid="ignore", over="ignore"):  # garbage may hold signalling NaNs
        floats = values[:, ints:].astype(np.float64)
    # A non-finite value is kept with its segment: the reader of a segment checks it, so a NaN
    # in the pelvis does not take the T8 sample of the same message with it.
    if msg_type == 0x20:
        for (parent, child), row in zip(ids.tolist(), floats, strict=True):
            message.joints[(parent, child)] = row
        return ""
    for seg, row in zip(ids[:, 0].tolist(), floats, strict=True):
        if msg_type == 2:
            message.poses[seg] = (row[0:3], row[3:7])
        elif msg_type == 0x21:
            message.linear[seg] = (row[0:3], row[3:6], row[6:9])
        else:
            message.angular[seg] = (row[0:4], row[4:7], row[7:10])
    return ""


class Reassembler:
    """Collects the pieces of split messages and yields whole messages.

    A message is complete when its last piece and every piece before it have arrived. Pieces
    of an older sample left incomplete when a newer one completes are discarded and counted in
    :attr:`incomplete`.
    """

    def __init__(self, max_pending: int = 32) -> None:
        self._pending: dict[tuple[int, int, int], dict[int, tuple[Header, bytes]]] = {}
        self._max_pending = max_pending
        self.incomplete = 0

    def add(self, header: Header, payload: bytes) -> tuple[Header, bytes, int] | None:
        """Add a piece; returns ``(first header, payload, items)`` when the message is whole."""
        if header.datagram_counter == LAST_PIECE:
            return header, payload, header.items
        key = (header.msg_type, header.sample_counter, header.character_id)
        if key not in self._pending and len(self._pending) >= self._max_pending:
            del self._pending[next(iter(self._pending))]  # the oldest never completed
            self.incomplete += 1
        pieces = self._pending.setdefault(key, {})
        pieces[header.piece] = (header, payload)
        last = [h.piece for h, _ in pieces.values() if h.is_last]
        if not last or any(i not in pieces for i in range(last[0] + 1)):
            return None
        del self._pending[key]
        stale = [k for k in self._pending if k[0] == key[0] and k[2] == key[2] and k[1] < key[1]]
        for k in stale:
            del self._pending[k]
            self.incomplete += 1
        ordered = [pieces[i] for i in range(last[0] + 1)]
        return (
            ordered[0][0],
            b"".join(p for _, p in ordered),
            sum(h.items for h, _ in ordered),
        )


def decode_datagram(
    data: bytes, reassembler: Reassembler | None = None
) -> tuple[Message | None, str]:
    """A whole message from one datagram (or ``None`` while a split one is incomplete).

    Returns ``(message, "")``, ``(None, "")`` for a piece that completes nothing yet, or
    ``(None, reason)`` with ``reason`` in :data:`DROP_REASONS`.
    """
    header, reason = decode_header(data)
    if header is None:
        return None, reason
    payload = bytes(data[HEADER.size :])
    if reassembler is not None:
        whole = reassembler.add(header, payload)
        if whole is None:
            return None, ""
        header, payload, items = whole
    elif header.datagram_counter != LAST_PIECE:
        return None, "size"  # a piece of a split message without a reassembler
    else:
        items = header.items
    message = Message(header)
    reason = decode_items(message, header.msg_type, payload, items)
    return (message, "") if not reason else (None, reason)


def is_finite_pose(p: np.ndarray, q: np.ndarray) -> bool:
    """A usable pose: finite, quaternion norm within 2 % of one."""
    return (
        bool(np.all(np.isfinite(p)) and np.all(np.isfinite(q)))
        and abs(math.sqrt(float(q @ q)) - 1.0) < 0.02
    )
