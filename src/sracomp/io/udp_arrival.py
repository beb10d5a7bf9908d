"""UDP sockets that tell when each datagram arrived (the kernel's receive time stamp).

Kernel receive time stamps: SO_TIMESTAMPNS (= its SCM_TIMESTAMPNS control message) is 35 in
Linux's <asm-generic/socket.h>; the payload is a struct timespec of two native longs. Python's
socket module does not export it. Elsewhere the arrival is when the datagram is read.
"""

from __future__ import annotations

import contextlib
import select
import socket
import struct
import sys
import time
from collections.abc import Callable

from sracomp.errors import SracompError

_SO_TIMESTAMPNS = 35 if sys.platform.startswith("linux") else 0
_TIMESPEC = struct.Struct("@ll")
_ANC_SIZE = socket.CMSG_SPACE(_TIMESPEC.size) if hasattr(socket, "CMSG_SPACE") else 0


def listen_udp(host: str, port: int) -> socket.socket:
    """A non-blocking UDP socket bound to ``host:port`` with kernel receive stamps on (one-line
    error if it cannot bind)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise SracompError(f"cannot listen on {host}:{port}: {exc.strerror}") from None
    sock.setblocking(False)
    if _SO_TIMESTAMPNS:
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
    return sock


def kernel_arrival(ancillary: list, clock: Callable[[], float]) -> float:
    """When the kernel received a datagram, in ``clock``'s time (s): ``clock()`` minus the
    datagram's age on the wall clock; ``clock()`` without a time stamp."""
    now = clock()
    for level, kind, data in ancillary:
        if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(data) >= _TIMESPEC.size:
            sec, nsec = _TIMESPEC.unpack_from(data)
            return now - max(0.0, time.time() - (sec + 1e-9 * nsec))
    return now


def receive(
    sock: socket.socket, wait: float, clock: Callable[[], float]
) -> tuple[bytes, float] | None:
    """The next datagram on ``sock`` and its arrival (s, ``clock``'s time), waiting up to
    ``wait`` s; None if none came."""
    ready, _, _ = select.select([sock], [], [], wait)
    if not ready:
        return None
    try:
        data, anc, _, _ = sock.recvmsg(65535, _ANC_SIZE)
    except OSError:  # BlockingIOError included: nothing there after all
        return None
    return data, kernel_arrival(anc, clock)
