"""tf2_msgs/msg/TFMessage read straight from its serialized CDR bytes.

Why by hand: Xsens' ROS 2 bridge sends 23 transforms per update, one message each, 2 300
messages a second at its 100 Hz; rclpy turns every one into Python objects before a callback
sees it, which took the node's whole core (70 % of a core with no arm attached, measured here)
and delayed the torso by tens of milliseconds. Five of the 23 are on T8's chain. Reading the
frame names from the bytes and unpacking only the transforms asked for costs a few
microseconds each. Tested against rclpy's own serializer (tests/test_ros2_live.py).

Layout (OMG CDR, XCDR1, as rmw_fastrtps writes it; ROS 2 interface definitions): a 4-byte
encapsulation header (0x00 0x01: little endian; 0x00 0x00: big endian), then, aligned relative
to the byte after it: ``uint32`` count of TransformStamped; each one ``int32 sec``,
``uint32 nanosec``, ``string frame_id``, ``string child_frame_id`` (a string: ``uint32`` length
including its NUL, the bytes, the NUL), then 7 ``float64`` aligned to 8: translation x, y, z,
rotation x, y, z, w.
"""

from __future__ import annotations

import struct
from collections.abc import Container

#: One transform: (parent frame, child frame, stamp s, (x, y, z) m, (w, x, y, z)).
Link = tuple[str, str, float, tuple[float, float, float], tuple[float, float, float, float]]


class CdrError(ValueError):
    """The bytes are not a TFMessage as CDR encodes it."""


def tf_links(data: bytes | memoryview, wanted: Container[str] | None = None) -> list[Link]:
    """The transforms of one serialized TFMessage, those whose child frame is in ``wanted``
    (every one when None). Frame names lose a leading ``/``. Raises CdrError on bytes that do
    not parse."""
    buf = memoryview(data)
    if len(buf) < 8 or buf[0] != 0 or buf[1] not in (0, 1):
        raise CdrError("not a CDR encapsulation header")
    e = "<" if buf[1] == 1 else ">"
    u32, i32u32, doubles = struct.Struct(e + "I"), struct.Struct(e + "iI"), struct.Struct(e + "7d")
    base = 4  # alignment counts from the byte after the encapsulation header
    end = len(buf)

    def align(pos: int, n: int) -> int:
        return pos + (-(pos - base) % n)

    def string(pos: int) -> tuple[str, int]:
        pos = align(pos, 4)
        if pos + 4 > end:
            raise CdrError("truncated string length")
        (n,) = u32.unpack_from(buf, pos)
        pos += 4
        if n == 0 or pos + n > end:
            raise CdrError("string length out of bounds")
        return bytes(buf[pos : pos + n - 1]).decode("utf-8", "replace"), pos + n

    try:
        (count,) = u32.unpack_from(buf, base)
        if count > (end - base) // 72:  # 72 bytes at least per transform
            raise CdrError(f"{count} transforms cannot fit in {end} bytes")
        pos = base + 4
        out: list[Link] = []
        for _ in range(count):
            pos = align(pos, 4)
            sec, nanosec = i32u32.unpack_from(buf, pos)
            parent, pos = string(pos + 8)
            child, pos = string(pos)
            pos = align(pos, 8)
            if pos + 56 > end:
                raise CdrError("truncated transform")
            child = child.lstrip("/")
            if wanted is None or child in wanted:
                x, y, z, qx, qy, qz, qw = doubles.unpack_from(buf, pos)
                out.append((parent.lstrip("/"), child, sec + 1e-9 * nanosec, (x, y, z),
                            (qw, qx, qy, qz)))  # fmt: skip
            pos += 56
    except struct.error as exc:
        raise CdrError(str(exc)) from None
    return out
