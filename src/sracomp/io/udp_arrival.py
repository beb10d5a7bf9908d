"""UDP sockets that tell when each datagram arrived (the kernel's receive time stamp).

Kernel receive time stamps: SO_TIMESTAMPNS (= its SCM_TIMESTAMPNS control message) is 35 in
Linux's <asm-generic/socket.h>; the payload is a struct timespec of two native longs. Python's
socket module does not export it. Elsewhere the arrival is when the datagram is read. The
kernel's drop count of a socket (SO_RXQ_OVFL) comes the same way.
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

_LINUX = sys.platform.startswith("linux")
_SO_TIMESTAMPNS = 35 if _LINUX else 0
#: SO_RXQ_OVFL (<asm-generic/socket.h>: 40): each datagram then carries, as a u32 control
#: message, how many datagrams the kernel dropped on this socket (a full buffer) so far.
_SO_RXQ_OVFL = 40 if _LINUX else 0
#: SO_RCVBUFFORCE (32): root may set a receive buffer above net.core.rmem_max.
_SO_RCVBUFFORCE = 33 if _LINUX else 0
_TIMESPEC = struct.Struct("@ll")
_U32 = struct.Struct("@I")
_ANC_SIZE = (
    socket.CMSG_SPACE(_TIMESPEC.size) + socket.CMSG_SPACE(_U32.size)
    if hasattr(socket, "CMSG_SPACE")
    else 0
)
#: The receive buffer asked for (bytes): about 4 s of a full MVN stream (23 segments, types 02,
#: 21, 22 at 240 Hz); the default 212 KB overflowed on a loaded machine (issue 25).
RECEIVE_BUFFER = 4 << 20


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
    for option in (_SO_TIMESTAMPNS, _SO_RXQ_OVFL):
        if option:
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, option, 1)
    for option in (_SO_RCVBUFFORCE, socket.SO_RCVBUF):  # root first; else up to rmem_max
        if option:
            try:
                sock.setsockopt(socket.SOL_SOCKET, option, RECEIVE_BUFFER)
                break
            except OSError:
                continue
    return sock


def receive_buffer(sock: socket.socket) -> int:
    """The socket's receive buffer (bytes, as the kernel reports it: Linux doubles the size
    asked for, for its bookkeeping)."""
    return sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)


def kernel_arrival(ancillary: list, clock: Callable[[], float]) -> float:
    """When the kernel received a datagram, in ``clock``'s time (s): ``clock()`` minus the
    datagram's age on the wall clock; ``clock()`` without a time stamp."""
    now = clock()
    for level, kind, data in ancillary:
        if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(data) >= _TIMESPEC.size:
            sec, nsec = _TIMESPEC.unpack_from(data)
            return now - max(0.0, time.time() - (sec + 1e-9 * nsec))
    return now


def kernel_drops(ancillary: list) -> int | None:
    """The kernel's count of datagrams dropped on the socket so far (SO_RXQ_OVFL), or None
    when the datagram carried none (no drop yet, or not Linux)."""
    for level, kind, data in ancillary:
        if level == socket.SOL_SOCKET and kind == _SO_RXQ_OVFL and len(data) >= _U32.size:
            return int(_U32.unpack_from(data)[0])
    return None


def receive_counted(
    sock: socket.socket, wait: float, clock: Callable[[], float]
) -> tuple[bytes, float, int | None, tuple[str, int]] | None:
    """The next datagram on ``sock``, its arrival (s, ``clock``'s time), the kernel's drop
    count so far (:func:`kernel_drops`) and its sender ``(host, port)``, waiting up to
    ``wait`` s; None if none came."""
    ready, _, _ = select.select([sock], [], [], wait)
    if not ready:
        return None
    try:
        data, anc, _, sender = sock.recvmsg(65535, _ANC_SIZE)
    except OSError:  # BlockingIOError included: nothing there after all
        return None
    return data, kernel_arrival(anc, clock), kernel_drops(anc), (sender[0], int(sender[1]))


def receive(
    sock: socket.socket, wait: float, clock: Callable[[], float]
) -> tuple[bytes, float] | None:
    """The next datagram on ``sock`` and its arrival (s, ``clock``'s time), waiting up to
    ``wait`` s; None if none came."""
    got = receive_counted(sock, wait, clock)
    return None if got is None else got[:2]
