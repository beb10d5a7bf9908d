"""MVN network stream over UDP: a receiver that queues torso samples, and a sender.

The receiver decodes types 02 (pose), 21 (linear kinematics), 22 (angular kinematics), 20 (joint
angles), 25 (time code) and 12 (meta data) (see :mod:`sracomp.io.mvn_protocol`), reassembles split
messages and never raises on a bad datagram: truncated ones, a wrong magic, sizes that do not add
up, NaN values and unknown types are dropped and counted in :class:`ReceiverStats`.

* **One sender.** The receiver follows one source — address and port — of datagrams: the one
  given (``source``, ``--from HOST[:PORT]``) or the first that sends; datagrams from any other
  are dropped before they are decoded, counted by source (``other_senders``) and named once in
  :attr:`MvnReceiver.notices`, so a second MVN sender on the network (another suit, a replay,
  an attacker) never moves the arm, nor is its sample counter taken for a restart. Only when
  the followed sender has been silent for :data:`RELOCK_AFTER` s does another one matching
  ``source`` take its place, said in a notice.
* **One character.** MVN streams one character (suit) per stream, all on the same port with the
  same sample counters. The receiver follows ``character`` (default: the first one it sees, named
  in :attr:`MvnReceiver.notices`) and counts the messages of the others apart.
* **Every sample, in order.** Each new pose (an older or repeated sample counter is dropped and
  counted) goes into a bounded queue; :meth:`MvnReceiver.poll` hands them out oldest first, so a
  recorder loses nothing and the live loop decides what to skip (and counts it).
* **Velocities paired by sample counter.** The type-21 velocity (and the type-22 angular
  velocity) is attached to the pose of the same sample counter whichever order 21 and 02 arrive
  in: while the stream carries 21/22 (seen within :data:`CHANNEL_MEMORY` s), a pose waits for
  them up to ``pair_window`` s (the datagrams of one sample arrive in one burst), then goes out
  without (counted in ``unpaired``).

The sender streams MVNX frames (a recording, or a preset turned into frames) as MVN does: per
frame type 02, then 20 (joint angles: the xsens_mvn_ros bridge publishes only once it has seen
one), then 21 when velocities are known, at the frame rate, so the whole live path runs without a
suit.
"""

from __future__ import annotations

import contextlib
import math
import socket
import time
from collections import Counter, deque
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
    encode_text,
    is_finite_pose,
    parse_time_code,
)
from sracomp.io.mvnx import MvnxFrame
from sracomp.io.udp_arrival import listen_udp, receive_buffer, receive_counted
from sracomp.motion.trajectory import BODY_SEGMENTS, MAX_POSITION, TorsoSample

#: A followed sender silent this long (s) may be replaced by another matching the ``source``
#: asked for (a suit's PC restarted with a new port, say); until then any other is dropped.
RELOCK_AFTER = 2.0
#: A sample counter more than this from the newest (either way) is not followed at once: it
#: is held as a candidate, and adopted only when the next pose continues from it (a new or
#: restarted sender, or the stream after an outage); a lone stray counter is dropped
#: (``counter_jump``) instead of making every later sample look reordered.
COUNTER_JUMP = 30
#: A pose more than this many counters ahead of the newest is held as a candidate too: a stray
#: datagram 25 ahead would otherwise make the next 24 real samples look reordered (a loss of
#: this many samples in a row costs one more sample, the candidate's, until the next confirms).
STRAY_GAP = 5
#: An adopted candidate this far ahead of the newest, or any behind it, is a restarted sender.
RESTART_GAP = 600
#: A velocity channel (type 21/22) seen within this long (s) is expected with every pose.
CHANNEL_MEMORY = 1.0
#: The 22 body joints of MVN as (parent segment id, child segment id), spec order.
MVN_JOINTS = (
    (1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (6, 7),  # jL5S1 … jC1Head
    (5, 8), (8, 9), (9, 10), (10, 11),  # jRightT4Shoulder … jRightWrist
    (5, 12), (12, 13), (13, 14), (14, 15),  # jLeftT4Shoulder … jLeftWrist
    (1, 16), (16, 17), (17, 18), (18, 19),  # jRightHip … jRightBallFoot
    (1, 20), (20, 21), (21, 22), (22, 23),  # jLeftHip … jLeftBallFoot
)  # fmt: skip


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


#: Segment ids a stream can carry: the 23 body segments, then MVN's props (up to four).
MAX_SEGMENT_ID = 27


def parse_source(text: str | None) -> tuple[str, int | None] | None:
    """``--from``'s ``"host"`` or ``"host:port"`` → ``(host, port or None)`` (the host as an
    IPv4 address: datagrams carry their sender's); None for None. SracompError if malformed."""
    if text is None:
        return None
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = text, ""
    try:
        host = socket.gethostbyname(host.strip())
    except (OSError, UnicodeError):
        raise SracompError(
            f"--from {text!r}: unknown host (give an address, e.g. 10.0.0.5)"
        ) from None
    if not port:
        return host, None
    number = parse_address(f"{host}:{port}")[1]
    return host, number


def check_character(character: int | None) -> int | None:
    """A character id as the header's one byte carries it (0–255), or None (any)."""
    if character is not None and not 0 <= int(character) <= 255:
        raise SracompError(f"character id must be 0-255 (one byte in the header), got {character}")
    return character


#: The protocol ids of the wearer's segments a sample carries besides the torso.
_BODY_IDS = tuple(SEGMENT_IDS[name] for name in BODY_SEGMENTS)


def body_of(message: Message) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The origins of :data:`~sracomp.motion.trajectory.BODY_SEGMENTS` ((8, 3), m; NaN rows
    for segments the pose datagram lacks or gives as non-finite) and the head's orientation
    (w, x, y, z, or None) of a type-02 message; (None, None) when it carries none of them."""
    if not any(i in message.poses for i in _BODY_IDS):
        return None, None
    out = np.full((len(_BODY_IDS), 3), np.nan)
    for row, i in enumerate(_BODY_IDS):
        if i in message.poses and is_finite_pose(*message.poses[i]):
            out[row] = message.poses[i][0]
    head = message.poses.get(SEGMENT_IDS["Head"])
    head_q = None
    if head is not None and is_finite_pose(*head):
        head_q = head[1] / np.linalg.norm(head[1])
    return out, head_q


def segment_id(segment: str | int) -> int:
    """Protocol segment id of a label (``"T8"`` → 5) or an id given as a number (1–27: the 23
    body segments and the props)."""
    if isinstance(segment, int) or str(segment).isdigit():
        if not 1 <= int(segment) <= MAX_SEGMENT_ID:
            raise SracompError(
                f"segment id {segment} is not one a stream carries (1-{MAX_SEGMENT_ID}); or give "
                f"a label: {', '.join(SEGMENT_IDS)}"
            )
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
    ignored: Counter[int] = field(default_factory=Counter)  # well-formed, unused MVN types
    other_characters: Counter[int] = field(default_factory=Counter)  # messages, by character id
    other_senders: Counter[str] = field(default_factory=Counter)  # datagrams, by "host:port"
    relocks: int = 0  # times another sender took the place of a silent one
    paired: int = 0  # samples that left with the velocity of their own sample counter
    unpaired: int = 0  # samples that left without a velocity the stream usually carries
    late_velocity: int = 0  # 21/22 that arrived after their sample had left
    overflow: int = 0  # samples pushed out of a full queue before anyone took them
    lost: int = 0  # sample counters that never came between accepted poses (network loss)
    kernel_drops: int = 0  # datagrams the kernel dropped on the socket, its buffer full
    receive_buffer: int = 0  # the socket's receive buffer (bytes, as the kernel reports it)

    @property
    def dropped_total(self) -> int:
        """Datagrams, messages and samples dropped for any reason (not the ignored types nor
        the other characters, which are counted apart)."""
        return (
            sum(self.dropped.values())
            + self.duplicates
            + self.reordered
            + self.missing_segment
            + self.overflow
        )

    def summary(self) -> str:
        """One line: samples and what was dropped, by reason."""
        parts = [f"{self.samples} samples"]
        reasons = dict(self.dropped)
        reasons.update(
            duplicate=self.duplicates,
            reordered=self.reordered,
            missing_segment=self.missing_segment,
            queue_overflow=self.overflow,
        )
        dropped = ", ".join(f"{k} {v}" for k, v in reasons.items() if v)
        parts.append(f"dropped {self.dropped_total}" + (f" ({dropped})" if dropped else ""))
        if self.other_characters:
            others = ", ".join(f"{c}: {n}" for c, n in sorted(self.other_characters.items()))
            parts.append(f"other characters' messages ignored ({others})")
        if self.other_senders:
            others = ", ".join(f"{c}: {n}" for c, n in sorted(self.other_senders.items()))
            parts.append(f"other senders' datagrams dropped ({others})")
        if self.unpaired or self.late_velocity:
            parts.append(f"{self.unpaired} without their velocity ({self.late_velocity} late)")
        if self.lost:
            parts.append(f"{self.lost} samples never received (sample-counter gaps)")
        if self.kernel_drops:
            parts.append(
                f"{self.kernel_drops} datagrams dropped by the kernel (receive buffer of "
                f"{self.receive_buffer // 1024} KB full: the reader fell behind)"
            )
        return "; ".join(parts)


class MvnReceiver:
    """Receives the MVN stream on a UDP port and queues the chosen segment's samples.

    Args:
        host, port: where to listen (``port=0`` picks a free port, see :attr:`address`;
            ``None`` opens no socket: feed datagrams with :meth:`feed`).
        segment: segment label or id carrying the torso (default ``"T8"``, id 5).
        character: character id to follow (None: the first one seen).
        clock: arrival time source (s).
        queue_size: samples kept for :meth:`poll` before the oldest is pushed out (counted).
        pair_window: longest a pose waits for its 21/22 velocity (s).
        budget: most datagrams one :meth:`poll` reads from the socket (bounds its work).
        read_time: most time one :meth:`poll` spends reading them (s).
        datagrams: where :meth:`poll` gets datagrams instead of the socket (a capture, a
            test): called with the longest wait (s), returns ``(data, arrival)`` (or
            ``(data, arrival, sender)``) or None.
        source: the sender to follow, ``(host, port)`` (port None: any port of that host);
            None: the first that sends (see the module docstring).
        relock_after: how long (s) the followed sender must be silent before another
            matching ``source`` may take its place.
    """

    def __init__(
        self,
        host: str = "0.0.0.0",
        port: int | None = DEFAULT_PORT,
        segment: str | int = "T8",
        clock: Callable[[], float] = time.monotonic,
        *,
        character: int | None = None,
        queue_size: int = 4096,
        pair_window: float = 0.01,
        budget: int = 512,
        read_time: float = 0.004,
        datagrams: Callable[[float], tuple | None] | None = None,
        source: tuple[str, int | None] | None = None,
        relock_after: float = RELOCK_AFTER,
    ) -> None:
        self.segment = segment_id(segment)
        self.character = check_character(character)
        self.clock = clock
        self.stats = ReceiverStats()
        self.pair_window = pair_window
        self.budget = budget
        self.read_time = read_time
        self._receive = self._from_socket if datagrams is None else datagrams
        self._reassembler = Reassembler()
        self._newest = -1
        self._candidate: int | None = None  # a far-off sample counter awaiting confirmation
        self._came: set[int] = set()  # counters of poses dropped since the newest accepted
        self._linear: dict[int, np.ndarray] = {}  # sample counter -> velocity of the segment
        self._angular: dict[int, np.ndarray] = {}
        self._seen: dict[int, float] = {}  # velocity message type -> last arrival
        self._held: tuple[int, float, TorsoSample] | None = None  # pose awaiting its velocity
        self._queue: deque[tuple[float, int, TorsoSample]] = deque()  # arrival, counter, sample
        self._queue_size = queue_size
        self.last_arrival = math.nan
        self.last_counter = -1
        self.meta = ""
        self.time_code = ""
        self.time_code_s: float | None = None
        self.notices: list[str] = []  # things a user should be told once (character chosen)
        self.source = source
        self.relock_after = relock_after
        self.sender: tuple[str, int] | None = None  # the sender followed
        self._sender_at = -math.inf  # arrival of its newest datagram
        self._sock: socket.socket | None = None
        if port is not None:
            self._sock = listen_udp(host, port)
            self.stats.receive_buffer = receive_buffer(self._sock)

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

    @property
    def pending(self) -> int:
        """Samples queued and not yet taken."""
        return len(self._queue)

    # ------------------------------------------------------------------ decoding
    def _from_followed(self, sender: tuple[str, int], now: float) -> bool:
        """True when ``sender`` is the one followed (locking onto it if none is yet, or if the
        followed one has been silent for :attr:`relock_after` s and it matches
        :attr:`source`); else the datagram is counted against its sender and dropped."""
        if sender == self.sender:
            self._sender_at = now
            return True
        wanted = self.source is None or (
            sender[0] == self.source[0] and self.source[1] in (None, sender[1])
        )
        name = f"{sender[0]}:{sender[1]}"
        if wanted and (self.sender is None or now - self._sender_at >= self.relock_after):
            if self.sender is None:
                self.notices.append(f"following the MVN sender {name}")
            else:
                old = f"{self.sender[0]}:{self.sender[1]}"
                self.stats.relocks += 1
                self.stats.restarts += 1  # a new sender: the live loop re-homes
                silent = now - self._sender_at
                self.notices.append(
                    f"the MVN sender {old} has been silent for {silent:.1f} s: now following {name}"
                )
                self._forget_sender()
            self.sender, self._sender_at = sender, now
            return True
        if name not in self.stats.other_senders:
            followed = "none yet" if self.sender is None else f"{self.sender[0]}:{self.sender[1]}"
            self.notices.append(f"warning: ignoring MVN datagrams from {name} (following "
                                f"{followed}; --from chooses the sender)")  # fmt: skip
        self.stats.other_senders[name] += 1
        return False

    def _forget_sender(self) -> None:
        """A new sender: its sample counters and half-reassembled messages owe nothing to the
        old one's."""
        self._reassembler = Reassembler()
        self._newest = -1
        self._candidate = None
        self._came.clear()
        self._linear.clear()
        self._angular.clear()
        self._held = None

    def feed(self, data: bytes, arrival: float | None = None,
             sender: tuple[str, int] | None = None) -> int:  # fmt: skip
        """Decode one datagram from ``sender`` (``(host, port)``; None: not known, as from a
        capture); returns how many samples it completed (now queued)."""
        now = self.clock() if arrival is None else arrival
        before = self.stats.samples
        self.stats.datagrams += 1
        if sender is not None and not self._from_followed(sender, now):
            return 0
        self._release_if_late(now)
        message, reason = decode_datagram(data, self._reassembler)
        self.stats.incomplete = self._reassembler.incomplete
        if message is None:
            if reason == "ignored":
                header_type = data[4:6].decode("ascii", errors="replace")
                self.stats.ignored[int(header_type, 16)] += 1
            elif reason:
                self.stats.dropped[reason] += 1
            return self.stats.samples - before
        h = message.header
        if self.character is None:
            self.character = h.character_id
            self.notices.append(f"following MVN character {h.character_id}")
        if h.character_id != self.character:
            self.stats.other_characters[h.character_id] += 1
            return self.stats.samples - before
        self.stats.messages[h.msg_type] += 1
        self._use(message, now)
        return self.stats.samples - before

    def _use(self, message: Message, arrival: float) -> None:
        h = message.header
        counter = h.sample_counter
        if h.msg_type == 0x12:
            self.meta = message.text
            return
        if h.msg_type == 0x25:
            self.time_code = message.text
            self.time_code_s = parse_time_code(message.text)
            return
        if h.msg_type in (0x21, 0x22):
            self._velocity(message, counter, arrival)
            return
        if h.msg_type != 2:
            return
        if self.segment not in message.poses:
            self.stats.missing_segment += 1
            self._came.add(counter)
            return
        p, q = message.poses[self.segment]
        if not is_finite_pose(p, q):
            self.stats.dropped["nan"] += 1
            self._came.add(counter)
            return
        if np.any(np.abs(p) > MAX_POSITION):  # a file's check too (check_samples)
            self.stats.dropped["far"] += 1
            self._came.add(counter)
            return
        jump = counter - self._newest
        restart = self._newest < 0
        if self._newest >= 0 and (jump > STRAY_GAP or jump < -COUNTER_JUMP):
            cand = self._candidate
            if cand is None or not 0 < counter - cand <= COUNTER_JUMP:
                self._candidate = counter
                self.stats.dropped["counter_jump"] += 1
                return
            if jump < 0 or jump > RESTART_GAP:
                restart = True
                self.stats.restarts += 1
                self._linear.clear()
                self._angular.clear()
        elif jump == 0:
            self.stats.duplicates += 1
            return
        elif jump < 0:
            self.stats.reordered += 1
            return
        self._candidate = None
        if not restart:  # the counters between that never came (not those dropped above)
            came = sum(self._newest < c < counter for c in self._came)
            self.stats.lost += jump - 1 - came
        self._came.clear()
        self._release()  # a newer pose: the held one waited long enough
        self._newest = counter
        q = q / np.linalg.norm(q)
        if q[0] < 0:
            q = -q
        segments, head_q = body_of(message)
        sample = TorsoSample(
            h.time_code / 1000.0,
            p.copy(),
            q,
            self._linear.pop(counter, None),
            self._angular.pop(counter, None),
            segments,
            head_q,
        )
        self._trim(counter)
        self._held = (counter, arrival, sample)
        if self._complete(sample, arrival):
            self._release()

    def _velocity(self, message: Message, counter: int, arrival: float) -> None:
        kind = message.header.msg_type
        self._seen[kind] = arrival
        store = message.linear if kind == 0x21 else message.angular
        if self.segment not in store:
            return
        value = store[self.segment][1]
        if not np.all(np.isfinite(value)):
            self.stats.dropped["nan"] += 1
            return
        if self._held is not None and self._held[0] == counter:
            _set_velocity(self._held[2], kind, value)
            if self._complete(self._held[2], arrival):
                self._release()
        elif self._queue and self._queue[-1][1] == counter:
            queued = self._queue[-1][2]  # left already (nothing was expected), not yet taken
            if queued.v is None and queued.w is None:
                self.stats.paired += 1
            _set_velocity(queued, kind, value)
        elif counter <= self._newest:
            self.stats.late_velocity += 1
        else:
            (self._linear if kind == 0x21 else self._angular)[counter] = value
            self._trim(counter)

    def _expected(self, arrival: float) -> tuple[bool, bool]:
        """Whether the stream currently carries type 21 and type 22."""
        return tuple(  # type: ignore[return-value]
            arrival - self._seen.get(kind, -math.inf) <= CHANNEL_MEMORY for kind in (0x21, 0x22)
        )

    def _complete(self, sample: TorsoSample, arrival: float) -> bool:
        want_v, want_w = self._expected(arrival)
        return (sample.v is not None or not want_v) and (sample.w is not None or not want_w)

    def _release(self) -> None:
        """Queue the held pose, with whatever velocity it has by now."""
        if self._held is None:
            return
        counter, arrival, sample = self._held
        self._held = None
        want_v, want_w = self._expected(arrival)
        if (want_v and sample.v is None) or (want_w and sample.w is None):
            self.stats.unpaired += 1
        elif sample.v is not None or sample.w is not None:
            self.stats.paired += 1
        if len(self._queue) >= self._queue_size:
            self._queue.popleft()
            self.stats.overflow += 1
        self._queue.append((arrival, counter, sample))
        self.last_counter = counter
        self.stats.samples += 1

    def _release_if_late(self, now: float) -> None:
        if self._held is not None and now - self._held[1] >= self.pair_window:
            self._release()

    def _trim(self, counter: int) -> None:
        for store in (self._linear, self._angular):
            if len(store) > 8:
                for k in [k for k in store if k < counter - 4 or k > counter + RESTART_GAP]:
                    del store[k]

    # ------------------------------------------------------------------ taking samples
    def take(self) -> TorsoSample | None:
        """The oldest queued sample (its arrival time becomes :attr:`last_arrival`), or None."""
        if not self._queue:
            return None
        self.last_arrival, _, sample = self._queue.popleft()
        return sample

    def flush(self, now: float | None = None) -> None:
        """Queue a pose still waiting for its velocity if it has waited ``pair_window``
        (``now=None``: queue it whatever its age, e.g. at the end of a stream)."""
        if now is None:
            self._release()
        else:
            self._release_if_late(now)

    # ------------------------------------------------------------------ socket
    def poll(self, timeout: float) -> TorsoSample | None:
        """The oldest queued sample; if none is queued, wait up to ``timeout`` s for datagrams
        and read those that are there (at most :attr:`budget`). Never raises on bad datagrams."""
        if not self._queue:
            self._read(0.0 if self._held is not None else timeout)
            if self._held is not None and not self._queue:
                # a pose waits for its velocity: wait for it at most until its window closes
                left = self.pair_window - (self.clock() - self._held[1])
                self._read(max(0.0, min(timeout, left)))
                self._release_if_late(self.clock())
        return self.take()

    def _read(self, timeout: float) -> None:
        """Read what is there (waiting up to ``timeout`` s for the first datagram), at most
        :attr:`budget` datagrams or :attr:`read_time` s of work, so a flood cannot hold the
        control loop: the rest waits for the next poll."""
        start = self.clock()
        wait = timeout
        for _ in range(self.budget):
            got = self._receive(max(0.0, wait))
            if got is None:
                break
            wait = 0.0
            self.feed(*got)
            if self.clock() - start > self.read_time:
                break

    def _from_socket(self, wait: float) -> tuple[bytes, float] | None:
        """The next datagram and its arrival, waiting up to ``wait`` s; None if none. The
        arrival is when the kernel received it (:mod:`sracomp.io.udp_arrival`), in
        :attr:`clock`'s time."""
        assert self._sock is not None, "receiver has no socket"
        got = receive_counted(self._sock, wait, self.clock)
        if got is None:
            return None
        if got[2] is not None:
            self.stats.kernel_drops = got[2]
        return got[0], got[1], got[3]


#: Message types the sender can stream, and its default selection.
SENDER_TYPES = (0x02, 0x20, 0x21, 0x22, 0x25)
DEFAULT_SENDER_TYPES = (0x02, 0x20, 0x21)


class MvnSender:
    """Sends MVN frames to ``host:port`` as MVN does.

    Per frame, in this order and as selected by ``types``: 02 (pose), 20 (joint angles: all
    zero, the stand-in body is rigid; point ids ``256 × segment + 1`` for the parent and
    ``256 × segment`` for the child), 21 (linear kinematics, if the frame has velocities), 22
    (angular kinematics, if it has angular velocities), 25 (time code ``HH:MM:SS.mmm``).
    ``character`` sets the header's character id; ``legacy`` writes older MVN versions' header
    (payload size 0, see :mod:`sracomp.io.mvn_protocol`); ``bind``: the address and port it
    sends from (default: any address, a free port; :attr:`address`).
    """

    def __init__(
        self,
        host: str,
        port: int = DEFAULT_PORT,
        max_payload: int = MAX_PAYLOAD,
        *,
        types: Iterable[int] = DEFAULT_SENDER_TYPES,
        character: int = 0,
        legacy: bool = False,
        bind: tuple[str, int] = ("0.0.0.0", 0),
    ) -> None:
        self.target = (host, port)
        self.max_payload = max_payload
        self.types = tuple(types)
        unknown = [t for t in self.types if t not in SENDER_TYPES]
        if unknown or 0x02 not in self.types:
            raise SracompError(
                "the sender streams types "
                + ", ".join(f"{t:02X}" for t in SENDER_TYPES)
                + " and needs 02 (the pose)"
            )
        self.character = check_character(character)
        self.legacy = legacy
        self.sent = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind(bind)
        except OSError as exc:
            self._sock.close()
            raise SracompError(f"cannot send from {bind[0]}:{bind[1]}: {exc.strerror}") from None

    @property
    def address(self) -> tuple[str, int]:
        """The ``(host, port)`` it sends from."""
        return self._sock.getsockname()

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
        """The datagrams of one frame, in the order of the class docstring."""
        n = frame.position.shape[0]
        zeros = np.zeros((n, 3))
        items_of: dict[int, list[tuple[float, ...]]] = {
            0x02: [(i + 1, *frame.position[i], *frame.orientation[i]) for i in range(n)]
        }
        if 0x20 in self.types:
            items_of[0x20] = [
                (256 * parent + 1, 256 * child, 0.0, 0.0, 0.0)
                for parent, child in MVN_JOINTS
                if child <= n
            ]
        if 0x21 in self.types and frame.velocity is not None:
            acc = frame.acceleration if frame.acceleration is not None else zeros
            items_of[0x21] = [
                (i + 1, *frame.position[i], *frame.velocity[i], *acc[i]) for i in range(n)
            ]
        if 0x22 in self.types and frame.angular_velocity is not None:
            items_of[0x22] = [
                (i + 1, *frame.orientation[i], *frame.angular_velocity[i], *zeros[i])
                for i in range(n)
            ]
        out: list[bytes] = []
        for kind in self.types:
            if kind in items_of:
                out += encode_message(
                    kind,
                    items_of[kind],
                    sample_counter=counter,
                    time_code=time_ms,
                    character_id=self.character,
                    body_segments=n,
                    max_payload=self.max_payload,
                    legacy=self.legacy,
                )
            elif kind == 0x25:
                out.append(
                    encode_text(
                        0x25,
                        format_time_code(time_ms),
                        sample_counter=counter,
                        time_code=time_ms,
                        character_id=self.character,
                    )
                )
        return out

    def send_frame(self, frame: MvnxFrame, counter: int, time_ms: int) -> None:
        """Send one frame's datagrams."""
        for data in self.datagrams(frame, counter, time_ms):
            self.send_raw(data)


def _set_velocity(sample: TorsoSample, kind: int, value: np.ndarray) -> None:
    if kind == 0x21:
        sample.v = value
    else:
        sample.w = value


def format_time_code(time_ms: int) -> str:
    """``HH:MM:SS.mmm`` of a time in ms (the type-25 text)."""
    seconds, ms = divmod(int(time_ms), 1000)
    minutes, seconds = divmod(seconds, 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours:02d}:{minutes:02d}:{seconds:02d}.{ms:03d}"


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
