"""Joint states over UDP, for recording calibration sessions without ROS.

One UTF-8 JSON object per datagram, the shape of sracomp's own command datagrams (so a driver
that parses those can echo its encoders the same way)::

    {"joints": ["joint_1", ...], "q": [0.68, ...]}       # names optional, q in rad (or m)

With ``joints`` the values are matched to the arm's joints by name (others ignored), without
it by position (exactly one value per controlled joint). A datagram that is not such an
object is dropped and counted, never raised on.
"""

from __future__ import annotations

import json
import math
import time
from collections import deque
from collections.abc import Callable, Sequence

import numpy as np

from sracomp.io.udp_arrival import listen_udp, receive
from sracomp.spatial import FloatArray

#: A torso sample is paired with the newest joint state that arrived at most this long before
#: it (s); with none that recent the sample gets no joints.
MAX_AGE = 0.05


class JointStateReceiver:
    """Receives joint-state datagrams (module docstring) and keeps the last second of them."""

    def __init__(
        self,
        host: str,
        port: int,
        joint_names: Sequence[str],
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.names = tuple(joint_names)
        self.clock = clock
        self.received = 0
        self.dropped = 0
        self._states: deque[tuple[float, FloatArray]] = deque()
        self._sock = listen_udp(host, port)

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()

    def decode(self, data: bytes) -> FloatArray | None:
        """The joint positions of one datagram in the arm's joint order, or None."""
        try:
            msg = json.loads(data.decode("utf-8"))
            q = [float(x) for x in msg["q"]]
            names = msg.get("joints")
            if names is not None:
                if not isinstance(names, list) or len(names) != len(q):
                    return None
                by_name = dict(zip(names, q, strict=True))  # TypeError: a name not a string
                if not all(n in by_name for n in self.names):
                    return None
                q = [by_name[n] for n in self.names]
        # RecursionError: a deeply nested document (json gives up on nesting, not on size)
        except (ValueError, KeyError, TypeError, AttributeError, RecursionError):
            return None
        if len(q) != len(self.names) or not all(math.isfinite(x) for x in q):
            return None
        return np.array(q)

    def poll(self, budget: int = 512) -> None:
        """Read what is queued (at most ``budget`` datagrams), without waiting."""
        for _ in range(budget):
            got = receive(self._sock, 0.0, self.clock)
            if got is None:
                break
            q = self.decode(got[0])
            if q is None:
                self.dropped += 1
                continue
            self.received += 1
            self._states.append((got[1], q))
        while self._states and self._states[0][0] < self.clock() - 1.0:
            self._states.popleft()

    def at(self, arrival: float) -> FloatArray | None:
        """The newest joint state that arrived at most :data:`MAX_AGE` before ``arrival`` (s,
        this receiver's clock) and not after it, or None."""
        best = None
        for t, q in self._states:
            if t <= arrival + 1e-6 and arrival - t <= MAX_AGE:
                best = q
        return best
