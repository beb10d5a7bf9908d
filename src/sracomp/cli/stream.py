"""What the MVN stream commands (``run``, ``record``) share: the stream's options, the live
loop's, the duration check, the receiver's notices and the status line's rate."""

from __future__ import annotations

import argparse
import math
import time
from typing import TYPE_CHECKING

from sracomp.errors import SracompError

if TYPE_CHECKING:
    from rich.console import Console

    from sracomp.io.mvn_stream import MvnReceiver


def add_stream_options(p: argparse.ArgumentParser, segment_help: str) -> None:
    """--listen, --segment, --character: where the MVN stream comes from."""
    from sracomp.io.mvn_protocol import DEFAULT_PORT

    p.add_argument("--listen", default=f"0.0.0.0:{DEFAULT_PORT}", help="host:port to listen on")
    p.add_argument("--segment", default="T8", help=segment_help)
    p.add_argument(
        "--character",
        type=int,
        help="MVN character id to follow (default: the first one seen)",
    )
    p.add_argument(
        "--from",
        dest="source",
        metavar="HOST[:PORT]",
        help="follow only the MVN sender at this address (and port); datagrams from any other "
        "are dropped and counted (default: the first sender heard)",
    )


def add_live_loop_options(p: argparse.ArgumentParser) -> None:
    """--still-time, --timeout, --rehome-after: the live loop's times, from
    :class:`~sracomp.app.loop.LiveConfig`'s declarations (default and help)."""
    import dataclasses

    from sracomp.app.loop import LiveConfig

    for f in dataclasses.fields(LiveConfig):
        if f.name in ("still_time", "timeout", "rehome_after"):
            p.add_argument(f"--{f.name.replace('_', '-')}", type=float, default=f.default,
                           help=f"{f.metadata['help']} ({f.metadata['unit']})")  # fmt: skip


def check_duration_arg(duration: float | None) -> None:
    """``--duration``: a finite number of seconds > 0 (NaN would never end a loop)."""
    if duration is not None and not (math.isfinite(duration) and duration > 0.0):
        raise SracompError(f"--duration must be a finite number of seconds > 0, got {duration}")


def _notices(console: Console, receiver: MvnReceiver) -> None:
    """Print (once) what the receiver wants the user told, e.g. the character it follows."""
    while receiver.notices:
        console.print(f"» {receiver.notices.pop(0)}")


class RateMeter:
    """Samples per second between successive calls (for the status line)."""

    def __init__(self) -> None:
        self._t = time.monotonic()
        self._n = 0

    def __call__(self, samples: int) -> float:
        now = time.monotonic()
        rate = (samples - self._n) / (now - self._t) if now > self._t else 0.0
        self._t, self._n = now, samples
        return rate
