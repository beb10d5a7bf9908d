"""The one stop path's trigger: signals that end a live loop instead of killing the process.

A handler only sets a flag; the loop polls it at least every control period, ends, and sends
its zero ``STOPPED`` command to every output before closing them
(:meth:`sracomp.app.loop.LiveLoop.stop`). Killed by a signal without this (SIGHUP's default,
for one), the process would leave the arm's driver with its last non-zero command.
"""

from __future__ import annotations

import atexit
import contextlib
import signal
from collections.abc import Sequence

import numpy as np

from sracomp.app.sinks import CommandSink
from sracomp.compensation.command import JointCommand
from sracomp.compensation.supervision import LoopState

#: Every signal whose default would end (or suspend) the process and that can be caught:
#: Ctrl-C, kill, a closed terminal, a closed pipe, Ctrl-\ (SIGQUIT), the user signals, timers
#: (SIGALRM, SIGVTALRM, SIGPROF), the CPU-time limit (SIGXCPU) and Ctrl-Z (SIGTSTP: a
#: suspended process would leave the driver its last command). SIGKILL and SIGSTOP cannot be
#: caught: the drive's own stale-command stop is the only guard there (docs/xsens-and-live.md).
STOP_SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP", "SIGPIPE", "SIGQUIT", "SIGUSR1", "SIGUSR2",
                "SIGALRM", "SIGVTALRM", "SIGPROF", "SIGXCPU", "SIGTSTP")  # fmt: skip


def stop_on_signals() -> list[bool]:
    """Make every signal of :data:`STOP_SIGNALS` set the returned one-element flag."""
    flag = [False]

    def handler(signum: int, frame: object) -> None:
        flag[0] = True

    for name in STOP_SIGNALS:
        if hasattr(signal, name):  # SIGHUP and SIGPIPE are POSIX only
            signal.signal(getattr(signal, name), handler)
    return flag


class ZeroAtExit:
    """The last guard of a live process: registered with :mod:`atexit`, it sends a zero
    ``STOPPED`` command to every sink if the process ends before the loop's own stop did (an
    error or Ctrl-C during start-up, an exit from elsewhere). :meth:`disarm` once the loop has
    stopped (its own zero sent, the sinks closed). A sink that fails is skipped."""

    def __init__(self, sinks: Sequence[CommandSink], q: np.ndarray) -> None:
        self.sinks, self.q, self.armed = list(sinks), np.array(q, dtype=np.float64), True
        atexit.register(self.fire)

    def disarm(self) -> None:
        self.armed = False
        atexit.unregister(self.fire)

    def fire(self) -> None:
        if not self.armed:
            return
        self.armed = False
        cmd = JointCommand(0, 0.0, np.zeros_like(self.q), LoopState.STOPPED, "process exiting",
                           self.q)  # fmt: skip
        for sink in self.sinks:
            with contextlib.suppress(Exception):  # the others still get theirs
                sink.write(cmd)
