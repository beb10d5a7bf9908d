"""Where live joint commands go: JSON lines, a CSV log, UDP datagrams, or a list (tests).

UDP command format (one UTF-8 JSON object per datagram, also the JSON-lines format)::

    {"seq": 42, "t": 12.345, "joints": ["joint_1", ...], "qdot": [0.01, ...],
     "q": [0.68, ...], "status": "OK", "reason": ""}

``qdot`` in rad/s (hold it until the next datagram), ``q`` the joint positions it was computed
at (rad, ``null`` if unknown), ``t`` the torso sample's time stamp (s). ``status`` is the
controller status (``OK``, ``VELOCITY_LIMITED``, ``AT_JOINT_LIMIT``, ...) or the loop's state
(``WAITING_STILL``, ``STALE_INPUT``, ``REHOMING``); whenever the loop zeroes the command for
safety ``reason`` says why. A driver should also stop the arm on its own if datagrams stop.
"""

from __future__ import annotations

import contextlib
import json
import socket
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Protocol

from sracomp.compensation.command import JointCommand
from sracomp.errors import SracompError


class CommandSink(Protocol):
    """Consumes joint commands."""

    def write(self, cmd: JointCommand) -> None:
        """Take one command."""
        ...

    def close(self) -> None:
        """Flush and release resources."""
        ...


def sink_error(sink: CommandSink, exc: BaseException) -> SracompError:
    """A one-line error for a sink that failed to take a command (names the sink)."""
    what = getattr(sink, "label", type(sink).__name__)
    if isinstance(exc, BrokenPipeError):
        return SracompError(f"{what} was closed by its reader (broken pipe): stopped")
    reason = getattr(exc, "strerror", None) or str(exc)
    return SracompError(f"cannot write commands to {what}: {reason}: stopped")


def command_json(cmd: JointCommand, joints: Sequence[str]) -> str:
    """The documented JSON form of a command (one line)."""
    return json.dumps(
        {
            "seq": cmd.seq,
            "t": round(cmd.t, 6),
            "joints": list(joints),
            "qdot": [round(float(x), 9) for x in cmd.qdot],
            "q": None if cmd.q is None else [round(float(x), 9) for x in cmd.q],
            "status": cmd.status,
            "reason": cmd.reason,
        },
        separators=(",", ":"),
    )


class JsonLinesSink:
    """One JSON object per line on a text stream (stdout by default)."""

    def __init__(self, stream: IO[str], joints: Sequence[str]) -> None:
        self.stream = stream
        self.joints = tuple(joints)
        self.label = "stdout" if stream is sys.stdout else getattr(stream, "name", "the stream")

    def write(self, cmd: JointCommand) -> None:
        """Write and flush one line."""
        self.stream.write(command_json(cmd, self.joints) + "\n")
        self.stream.flush()

    def close(self) -> None:
        """Flush the stream."""
        self.stream.flush()


class CsvSink:
    """A CSV log: seq, t, status, reason, qdot_<joint>..., q_<joint>..."""

    def __init__(self, path: str | Path, joints: Sequence[str]) -> None:
        try:
            self._fh = Path(path).open("w", encoding="utf-8")  # noqa: SIM115 - closed by close()
        except OSError as exc:
            raise SracompError(f"cannot write command log {path}: {exc.strerror}") from None
        names = ["seq", "t", "status", "reason"]
        names += [f"qdot_{j}" for j in joints] + [f"q_{j}" for j in joints]
        self._fh.write(",".join(names) + "\n")
        self._n = len(joints)
        self.label = f"command log {path}"

    def write(self, cmd: JointCommand) -> None:
        """Append one row."""
        q = cmd.q if cmd.q is not None else [float("nan")] * self._n
        cells = [str(cmd.seq), f"{cmd.t:.6f}", cmd.status, cmd.reason.replace(",", ";")]
        cells += [f"{x:.9g}" for x in cmd.qdot] + [f"{x:.9g}" for x in q]
        self._fh.write(",".join(cells) + "\n")

    def close(self) -> None:
        """Close the file."""
        self._fh.close()


class UdpSink:
    """Sends each command as one JSON datagram to ``host:port``."""

    def __init__(self, host: str, port: int, joints: Sequence[str]) -> None:
        # resolved once, here: a name that does not resolve is a one-line error at start, not
        # every command silently dropped (and no name lookup on the control path)
        try:
            info = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
        except (socket.gaierror, UnicodeError) as exc:
            raise SracompError(f"--send {host}:{port}: cannot resolve {host!r} ({exc})") from None
        self.target = info[0][4]
        self.joints = tuple(joints)
        self.label = f"udp {host}:{port}"
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def write(self, cmd: JointCommand) -> None:
        """Send one datagram (a refused destination is not an error)."""
        with contextlib.suppress(OSError):
            self._sock.sendto(command_json(cmd, self.joints).encode("utf-8"), self.target)

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()


class ListSink:
    """Keeps every command with the loop-clock time it was written at (tests, summaries)."""

    def __init__(self, clock: object | None = None) -> None:
        self.commands: list[JointCommand] = []
        self.times: list[float] = []
        self._clock = clock

    def write(self, cmd: JointCommand) -> None:
        """Keep the command (and the time, if a clock was given)."""
        self.commands.append(cmd)
        if self._clock is not None:
            self.times.append(self._clock())  # type: ignore[operator]

    def close(self) -> None:
        """Nothing to release."""
