"""MVN network stream over UDP: a receiver that yields torso samples, and a sender.

The receiver decodes types 02 (pose), 21 (linear kinematics), 22 (angular kinematics), 25 and 12
(see :mod:`sracomp.io.mvn_protocol`), reassembles split messages, keeps only the newest sample
(an older or repeated sample counter is dropped and counted), and never raises on a bad
datagram: truncated ones, a wrong magic, sizes that do not add up, NaN values and unknown types
are dropped and counted in :class:`ReceiverStats`.

The sender streams MVNX frames (a recording, or a preset turned into frames) as type 21 then 02
per frame, at the frame rate, so the whole live path runs without a suit. Sending 21 first lets
the receiver attach the velocity to the pose of the same sample the moment the pose arrives.
"""

from __future__ import annotations

import contextlib
import math
import select
import socket
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from sracomp.errors import SracompError
from sracomp.io.mvn_protocol import (
    DEFAULT_PORT,
    MAX_PAYLOAD,
    SEGMENT_IDS,
    Message,
    Reassembler,
    decode_datagram,
    encode_message,
    is_finite_pose,
)
from sracomp.io.mvnx import MvnxFrame
from sracomp.motion.trajectory import TorsoSample

#: A sample counter this far below the newest one means the sender restarted.
RESTART_GAP = 600


def parse_address(text: str, default_host: str = "0.0.0.0") -> tuple[str, int]:
    """``"host:port"``, ``":port"`` or ``"port"`` → ``(host, port)``; SracompError if malformed."""
    host, _, port = text.rpartition(":")
    if not _:
        host, port = "", text
    try:
        number = int(port)
    except ValueError:
        raise SracompError(f"bad address {text!r}: expected host:port") from None
    if not 0 < number < 65536:
        raise SracompError(f"bad address {text!r}: port must be 1..65535")
    return host or default_host, number


def segment_id(segment: str | int) -> int:
    """Protocol segment id of a label (``"T8"`` → 5) or an id given as a number."""
    if isinstance(segment, int) or str(segment).isdigit():
        return int(segment)
    if segment not in SEGMENT_IDS:
        raise SracompError(f"unknown segment {segment!r}; known: {', '.join(SEGMENT_IDS)}")
    return SEGMENT_IDS[segment]


@dataclass
class ReceiverStats:
    """Counts of what the receiver saw."""

    datagrams: int = 0
    messages: Counter[int] = field(default_factory=Counter)  # by message type
    samples: int = 0
    dropped: Counter[str] = field(default_factory=Counter)  # by reason (see DROP_REASONS)
    duplicates: int = 0
    reordered: int = 0
    restarts: int = 0
    missing_segment: int = 0
    incomplete: int = 0

    @property
    def dropped_total(self) -> int:
        """Datagrams and messages dropped for any reason."""
        return sum(self.dropped.values()) + self.duplicates + self.reordered + self.missing_segment


class MvnReceiver:
    """Receives the MVN stream on a UDP port and yields the chosen segment's newest samples.

    Args:
        host, port: where to listen (``port=0`` picks a free port, see :attr:`address`;
            ``None`` opens no socket: feed datagrams with :meth:`feed`).
        segment: segment label or id carrying the torso (default ``"T8"``, id 5).
        clock: arrival time source (s).
    """

    def __init__(
        self,
        host: str = "0.0.0.0",
        port: int | None = DEFAULT_PORT,
        segment: str | int = "T8",
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.segment = segment_id(segment)
        self.clock = clock
        self.stats = ReceiverStats()
        self._reassembler = Reassembler()
        self._newest = -1
        self._linear: dict[int, np.ndarray] = {}  # sample counter -> velocity of the segment
        self._angular: dict[int, np.ndarray] = {}
        self.last_arrival = math.nan
        self.last_counter = -1
        self.meta = ""
        self._sock: socket.socket | None = None
        if port is not None:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                sock.bind((host, port))
            except OSError as exc:
                sock.close()
                raise SracompError(f"cannot listen on {host}:{port}: {exc.strerror}") from None
            sock.setblocking(False)
            self._sock = sock

    @property
    def address(self) -> tuple[str, int]:
        """The bound ``(host, port)``."""
        assert self._sock is not None
        return self._sock.getsockname()

    def close(self) -> None:
        """Close the socket."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> MvnReceiver:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ decoding
    def feed(self, data: bytes, arrival: float | None = None) -> TorsoSample | None:
        """Decode one datagram; the new newest sample if it completes one, else None."""
        self.stats.datagrams += 1
        message, reason = decode_datagram(data, self._reassembler)
        self.stats.incomplete = self._reassembler.incomplete
        if message is None:
            if reason:
                self.stats.dropped[reason] += 1
            return None
        self.stats.messages[message.header.msg_type] += 1
        return self._use(message, self.clock() if arrival is None else arrival)

    def _use(self, message: Message, arrival: float) -> TorsoSample | None:
        h = message.header
        counter = h.sample_counter
        if h.msg_type == 0x12:
            self.meta = message.text
            return None
        if h.msg_type == 0x21 and self.segment in message.linear:
            self._linear[counter] = message.linear[self.segment][1]
        elif h.msg_type == 0x22 and self.segment in message.angular:
            self._angular[counter] = message.angular[self.segment][1]
        if h.msg_type != 2:
            self._trim(counter)
            return None
        if self.segment not in message.poses:
            self.stats.missing_segment += 1
            return None
        p, q = message.poses[self.segment]
        if not is_finite_pose(p, q):
            self.stats.dropped["nan"] += 1
            return None
        if counter <= self._newest:
            if self._newest - counter > RESTART_GAP:
                self.stats.restarts += 1
                self._linear.clear()
                self._angular.clear()
            elif counter == self._newest:
                self.stats.duplicates += 1
                return None
            else:
                self.stats.reordered += 1
                return None
        self._newest = counter
        self.last_counter = counter
        self.last_arrival = arrival
        self.stats.samples += 1
        q = q / np.linalg.norm(q)
        if q[0] < 0:
            q = -q
        sample = TorsoSample(
            h.time_code / 1000.0,
            p.copy(),
            q,
            self._linear.pop(counter, None),
            self._angular.pop(counter, None),
        )
        self._trim(counter)
        return sample

    def _trim(self, counter: int) -> None:
        for store in (self._linear, self._angular):
            if len(store) > 8:
                for k in [k for k in store if k < counter - 4]:
                    del store[k]

    # ------------------------------------------------------------------ socket
    def poll(self, timeout: float) -> TorsoSample | None:
        """Wait up to ``timeout`` s for datagrams, read all that are queued, return the newest
        new sample (or None). Never raises on bad datagrams."""
        assert self._sock is not None, "receiver has no socket"
        newest: TorsoSample | None = None
        ready, _, _ = select.select([self._sock], [], [], max(0.0, timeout))
        while ready:
            try:
                data = self._sock.recv(65535)
            except BlockingIOError:
                break
            except OSError:
                break
            sample = self.feed(data)
            if sample is not None:
                newest = sample
            ready, _, _ = select.select([self._sock], [], [], 0.0)
        return newest


class MvnSender:
    """Sends MVN frames (types 21 and 02) to ``host:port``."""

    def __init__(self, host: str, port: int = DEFAULT_PORT, max_payload: int = MAX_PAYLOAD) -> None:
        self.target = (host, port)
        self.max_payload = max_payload
        self.sent = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()

    def __enter__(self) -> MvnSender:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def send_raw(self, data: bytes) -> None:
        """Send one datagram as it is (tests use this to inject garbage)."""
        with contextlib.suppress(OSError):  # nobody listening (ICMP refused) is not an error
            self._sock.sendto(data, self.target)
        self.sent += 1

    def datagrams(self, frame: MvnxFrame, counter: int, time_ms: int) -> list[bytes]:
        """The datagrams of one frame: type 21 (if velocities are known) then type 02."""
        n = frame.position.shape[0]
        out: list[bytes] = []
        if frame.velocity is not None:
            acc = frame.acceleration if frame.acceleration is not None else np.zeros((n, 3))
            items = [(i + 1, *frame.position[i], *frame.velocity[i], *acc[i]) for i in range(n)]
            out += encode_message(
                0x21,
                items,
                sample_counter=counter,
                time_code=time_ms,
                body_segments=n,
                max_payload=self.max_payload,
            )
        items = [(i + 1, *frame.position[i], *frame.orientation[i]) for i in range(n)]
        out += encode_message(
            2,
            items,
            sample_counter=counter,
            time_code=time_ms,
            body_segments=n,
            max_payload=self.max_payload,
        )
        return out

    def send_frame(self, frame: MvnxFrame, counter: int, time_ms: int) -> None:
        """Send one frame's datagrams."""
        for data in self.datagrams(frame, counter, time_ms):
            self.send_raw(data)


def stream_frames(
    sender: MvnSender,
    frames: Iterable[MvnxFrame],
    rate: float,
    *,
    realtime: bool = True,
    should_stop: Callable[[], bool] = lambda: False,
    on_frame: Callable[[int], None] | None = None,
) -> int:
    """Send ``frames`` at ``rate`` Hz (paced by the monotonic clock when ``realtime``).

    Sample counters count from 0, time codes are ms since the first frame. Returns the number
    of frames sent.
    """
    period = 1.0 / rate
    start = time.monotonic()
    sent = 0
    for k, frame in enumerate(frames):
        if should_stop():
            break
        if realtime:
            delay = start + k * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        sender.send_frame(frame, k, round(1000.0 * k * period))
        sent += 1
        if on_frame is not None:
            on_frame(k)
    return sent
