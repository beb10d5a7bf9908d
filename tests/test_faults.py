"""Fault injection: floods, stale samples, signals, broken pipes — the live path under attack.

Floods run deterministically: the receiver takes its datagrams from an injected source that
moves a fake clock (each datagram costs ``COST`` s of processing, as a real read and decode
does), so the loop's structure — how much it reads per cycle, when it commands, when it
zeroes — is checked without depending on this machine's speed. Signals and broken pipes run
the real ``sracomp run`` process.
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import json
import math
import signal
import socket
import time
from collections.abc import Iterator

import numpy as np
import pytest

from conftest import free_port, sracomp, wait_for_line
from sracomp.app.loop import LiveConfig, LiveLoop
from sracomp.app.sinks import ListSink
from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.io.mvn_stream import MvnReceiver, MvnSender
from sracomp.io.mvnx import MvnxFrame

COST = 30e-6  # s of work per datagram (the receiver decodes ~30 000 datagrams/s here)
PERIOD = 1 / 60


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def frame(x: float) -> MvnxFrame:
    n = 23
    pos = np.tile([x, 0.0, 1.3], (n, 1))
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return MvnxFrame(0, 0, 0, quat, pos, velocity=np.zeros((n, 3)))


class Schedule:
    """Datagrams at given arrival times, handed to the receiver as its socket would."""

    def __init__(self, clock: Clock, events: Iterator[tuple[float, int, bytes]]) -> None:
        self.clock = clock
        self.events = events
        self.next = next(events, None)
        self.arrival_of: dict[int, float] = {}  # time code (ms) -> arrival of its pose

    def __call__(self, wait: float) -> tuple[bytes, float] | None:
        ev = self.next
        if ev is None or ev[0] > self.clock.now + wait:
            self.clock.now += wait
            return None
        self.clock.now = max(self.clock.now, ev[0]) + COST
        self.next = next(self.events, None)
        return ev[2], ev[0]


def stream(t0: float, t1: float, rate: float, first: int, x=lambda t: 0.0, burst=False):
    """(arrival, order, datagram) of frames at ``rate`` Hz in [t0, t1), sample counters from
    ``first``; time codes (ms) of the arrival, or with ``burst`` 1 ms apart from t0 (a burst of
    buffered samples: stamped at their own rate, arriving faster)."""
    tx = MvnSender("127.0.0.1", 9)
    n = round((t1 - t0) * rate)
    for k in range(n):
        t = t0 + k / rate
        ms = round(1000 * t0) + k if burst else round(1000 * t)
        for j, d in enumerate(tx.datagrams(frame(x(t)), first + k, ms)):
            yield (t + j * 1e-7, j, d)
    tx.close()


def garbage(t0: float, t1: float, rate: float):
    n = round((t1 - t0) * rate)
    for k in range(n):
        yield (t0 + k / rate, 9, b"MXTP02" + bytes((k * 7 + i) % 256 for i in range(40)))


def flood_run(setup, method: str, events) -> tuple[LiveLoop, ListSink, Schedule, float]:
    clock = Clock()
    schedule = Schedule(clock, events)
    rx = MvnReceiver(port=None, clock=clock, datagrams=schedule)
    controller = CompensationController(
        setup.arm,
        setup.mount,
        ControllerConfig(solver=method, dt=PERIOD, acceleration_limits=False),
    )
    sink = ListSink(clock)
    cfg = LiveConfig(still_time=0.5)
    loop = LiveLoop(rx, controller, setup.q0, [sink], cfg, clock=clock, simulate=True)
    loop.run(duration=5.0)
    return loop, sink, schedule, cfg.timeout


@pytest.mark.parametrize("method", ["rjm", "bounded", "hqp"])
def test_floods_never_starve_the_command_tick(setup, method):
    """Normal 60 Hz stream (0–2 s, the wearer sways 2 cm), a burst of 40 000 valid datagrams
    (2–3 s, faster than they can be read: a backlog builds), then a garbage flood (3–4 s) and
    silence. Asserted: a command goes out at least every keepalive period plus one read
    budget; no command follows a sample that arrived more than the timeout before it; the zero
    comes within one period of the timeout after the last valid sample."""
    sway = lambda t: 0.02 * math.sin(2.0 * max(0.0, t - 0.8))  # noqa: E731
    events = heapq.merge(
        stream(0.0, 2.0, 60.0, 0, sway),
        stream(2.0, 3.0, 40_000 / 3, 120, sway, burst=True),  # 3 datagrams per frame
        garbage(3.0, 4.0, 40_000),
    )
    loop, sink, _schedule, timeout = flood_run(setup, method, events)
    times = np.array(sink.times)
    gaps = np.diff(times)
    assert gaps.max() <= loop.config.keepalive + 0.004 + 10 * COST, gaps.max()
    assert loop.summary.homings == 1
    # the sample behind each command: its time code (ms) is the frame's, its arrival known
    arrival = {round(1000 * k / 60): k / 60 for k in range(120)}
    arrival.update({2000 + k: 2.0 + k * 3 / 40_000 for k in range(13_333)})
    moving = [(c, t) for c, t in zip(sink.commands, times, strict=True) if not c.is_zero]
    assert moving, "the arm never compensated"
    for c, t in moving:
        assert t - arrival[round(1000 * c.t)] <= timeout + 1e-9
    assert loop.summary.stale_samples > 0  # the backlog's old samples were not followed
    # after the last command that followed a sample: a zero within timeout + one period
    last = max(t for c, t in moving)
    last_sample = arrival[round(1000 * moving[-1][0].t)]
    zero = next(t for c, t in zip(sink.commands, times, strict=True) if t > last and c.is_zero)
    assert zero - last_sample <= timeout + PERIOD + 1e-9
    assert sink.commands[-1].status == "STOPPED" and sink.commands[-1].is_zero


def test_a_backlog_of_old_samples_is_not_followed(setup):
    """A queue of samples that all arrived 1 s before the loop reads them (a process stalled,
    a socket buffer full of old data): none is followed."""
    sway = lambda t: 0.02 * math.sin(2.0 * max(0.0, t - 0.8))  # noqa: E731
    # homing first, then the stream stops; at 3 s a burst whose datagrams arrived at 2 s
    events = itertools.chain(stream(0.0, 1.5, 60.0, 0, sway), stream(2.0, 2.2, 60.0, 90, sway))
    clock = Clock()
    schedule = Schedule(clock, events)
    stalled = {"done": False}

    def source(wait: float):
        if not stalled["done"] and schedule.next is not None and schedule.next[0] >= 2.0:
            clock.now = max(clock.now, 3.0)  # nothing read between 1.5 s and 3 s
            stalled["done"] = True
        return schedule(wait)

    rx = MvnReceiver(port=None, clock=clock, datagrams=source)
    ctl = CompensationController(setup.arm, setup.mount, ControllerConfig(dt=PERIOD))
    sink = ListSink(clock)
    loop = LiveLoop(rx, ctl, setup.q0, [sink], LiveConfig(still_time=0.5), clock=clock)
    summary = loop.run(duration=4.0)
    late = [c for c, t in zip(sink.commands, sink.times, strict=True) if t >= 3.0]
    assert late and all(c.is_zero for c in late)
    assert summary.stale_samples >= 1 and summary.stale_samples + summary.skipped >= 12
    assert any("arrived" in m and "ago" in m for m in summary.messages)


# ---------------------------------------------------------------- signals and broken pipes
class CommandListener:
    """Collects the JSON command datagrams a ``sracomp run --send`` process sends."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.commands: list[dict] = []

    def read_until(self, done, timeout: float) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not done():
            with contextlib.suppress(TimeoutError):
                self.commands.append(json.loads(self.sock.recv(65535)))

    def moving(self) -> bool:
        return any(c["status"] == "OK" and any(c["qdot"]) for c in self.commands)


def live_run(*extra: str, **popen):
    """``sracomp run`` compensating a streamed sway, its commands sent to a listener: the
    process, the simulator and the listener, once a non-zero command has arrived."""
    port = free_port()
    listener = CommandListener()
    run = sracomp(
        "run", "--listen", f"127.0.0.1:{port}", "--send", f"127.0.0.1:{listener.port}",
        "--still-time", "0.3", "--simulate", *extra, **popen,
    )  # fmt: skip
    sim = sracomp("xsens-sim", "--to", f"127.0.0.1:{port}", "--preset", "sway", "--loop")
    listener.read_until(listener.moving, 90.0)
    if not listener.moving():  # no process outlives a failed test
        for proc in (run, sim):
            proc.kill()
        pytest.fail("the live loop never compensated")
    return run, sim, listener


def stop_live_run(stop, *extra: str) -> tuple[int, str, dict]:
    """Start a compensating live run, ``stop(run)`` it; (exit code, stderr, last command)."""
    run, sim, listener = live_run(*extra)
    try:
        stop(run)
        code = run.wait(timeout=30)
        listener.read_until(lambda: False, 0.5)
    finally:
        sim.kill()
        run.kill()
    return code, run.stderr.read(), listener.commands[-1]


@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM", "SIGHUP", "SIGPIPE", "SIGQUIT", "SIGUSR1",
                                  "SIGUSR2", "SIGALRM", "SIGXCPU", "SIGTSTP"])  # fmt: skip
def test_every_signal_ends_with_a_zero_command(name):
    """While the arm moves, each stop signal: the last datagram the driver gets is a zero with
    status STOPPED, the process exits on its own (no traceback)."""
    code, err, last = stop_live_run(lambda run: run.send_signal(getattr(signal, name)))
    assert last["status"] == "STOPPED" and not any(last["qdot"]), last
    assert code == 0 and "Traceback" not in err, err


def test_broken_pipe_stops_with_a_zero_and_one_line():
    """``sracomp run --stdout … | head -n 3``: the reader goes away; the driver still gets the
    final zero, the process says so in one line and exits 2."""

    def close_after_three_lines(run) -> None:
        for _ in range(3):
            run.stdout.readline()
        run.stdout.close()

    code, err, last = stop_live_run(close_after_three_lines, "--stdout")
    assert last["status"] == "STOPPED" and not any(last["qdot"]), last
    assert code == 2 and "Traceback" not in err, err
    assert "broken pipe" in err.splitlines()[-1]


# ---------------------------------------------------------------- recordings
def recording(out, *extra: str, **popen):
    """``sracomp record --out out`` receiving a looping sway; (recorder, simulator) once the
    recorder has started."""
    port = free_port()
    rec = sracomp("record", "--listen", f"127.0.0.1:{port}", "--out", str(out), *extra, **popen)
    wait_for_line(rec, "recording MVN segment")
    sim = sracomp("xsens-sim", "--to", f"127.0.0.1:{port}", "--preset", "sway", "--loop")
    return rec, sim


def rows_of(path) -> int:
    from sracomp.io.torso_csv import read_torso_csv

    return len(read_torso_csv(path).t)


def wait_for_rows(path, rows: int, timeout: float = 60.0) -> None:
    """Until the recorder's flushed ``path`` holds ``rows`` samples (it flushes every 0.5 s;
    before its first flush, or mid-row, it does not parse yet)."""
    from sracomp.errors import TrajectoryError

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with contextlib.suppress(TrajectoryError):
            if path.exists() and rows_of(path) >= rows:
                return
        time.sleep(0.05)
    raise AssertionError(f"{path} never held {rows} samples")


@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM", "SIGHUP", "SIGKILL"])
def test_a_stopped_recording_keeps_its_samples(tmp_path, name):
    """Stopped by each signal once it has flushed 1 s of streaming: the samples are on disk and
    replay reads them — in FILE.csv after a stop signal, in FILE.partial.csv (flushed every
    0.5 s, up to the last complete row) after SIGKILL. Awaited by the flushed rows, not by a
    sleep: the simulator's start-up time varies with the machine's load."""
    out = tmp_path / "rec.csv"
    rec, sim = recording(out)
    try:
        wait_for_rows(tmp_path / "rec.partial.csv", 60)
        rec.send_signal(getattr(signal, name))
        code = rec.wait(timeout=30)
    finally:
        sim.kill()
        rec.kill()
    err = rec.stderr.read()
    if name == "SIGKILL":
        assert not out.exists()
        kept = rows_of(tmp_path / "rec.partial.csv")
    else:
        assert code == 0 and "Traceback" not in err, err
        assert not (tmp_path / "rec.partial.csv").exists()
        kept = rows_of(out)
    assert kept >= 60  # ≥ 1 s streamed at 60 Hz, whatever the stop


def test_a_recording_is_never_overwritten(tmp_path):
    """``record --out keep.csv`` where a killed recording left keep.partial.csv (its rows are
    the rescue) or where keep.csv exists: one line, exit 2, both files untouched; --force
    replaces (checked before anything listens)."""
    from sracomp.cli.main import main

    partial = tmp_path / "keep.partial.csv"
    partial.write_text("arrival,t,px,py,pz,qw,qx,qy,qz,vx,vy,vz\n0,0,0,0,1.3,1,0,0,0,,,\n")
    before = partial.read_text()
    args = ["record", "--listen", "127.0.0.1:0", "--out", str(tmp_path / "keep.csv"),
            "--duration", "0.2"]  # fmt: skip
    assert main(args) == 2
    assert partial.read_text() == before
    partial.rename(tmp_path / "keep.csv")
    assert main(args) == 2
    assert (tmp_path / "keep.csv").read_text() == before
    # --force: allowed to replace (nothing arrives in 0.2 s: the recorder says so, writes none)
    assert main([*args, "--force"]) == 2
    assert (tmp_path / "keep.csv").read_text() == before  # a run with no samples writes nothing


def test_a_killed_recording_keeps_every_sample_once_the_stream_paused(tmp_path):
    """A 2 s stream ends; more than one flush period later the recorder is killed: every
    streamed frame is in FILE.partial.csv (flushed while the stream is silent too)."""
    out = tmp_path / "rec.csv"
    port = free_port()
    rec = sracomp("record", "--listen", f"127.0.0.1:{port}", "--out", str(out))
    wait_for_line(rec, "recording MVN segment")
    sim = sracomp("xsens-sim", "--to", f"127.0.0.1:{port}", "--preset", "sway", "--duration", "2")
    try:
        said = sim.communicate(timeout=60)[1]
        time.sleep(1.5)  # three flush periods of silence
        rec.send_signal(signal.SIGKILL)
        rec.wait(timeout=30)
    finally:
        rec.kill()
    sent = int(said.split("sent ")[-1].split(" frames")[0])
    assert sent >= 100 and rows_of(tmp_path / "rec.partial.csv") == sent


def test_a_full_disk_keeps_what_was_recorded(tmp_path):
    """A file-size limit (as ``ulimit -f``) reached while recording: one line, exit 2, the
    complete rows written so far stay in FILE.partial.csv and replay reads them."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (16_384, 16_384))

    out = tmp_path / "rec.csv"
    rec, sim = recording(out, preexec_fn=limit)
    try:
        code = rec.wait(timeout=60)
    finally:
        sim.kill()
        rec.kill()
    err = rec.stderr.read().strip().splitlines()
    assert code == 2 and "Traceback" not in "\n".join(err)
    assert "kept" in err[-1] and "partial" in err[-1]
    assert rows_of(tmp_path / "rec.partial.csv") >= 30


@pytest.mark.parametrize("where", ["folder", "missing", "proc"])
def test_record_checks_its_output_before_listening(tmp_path, where):
    out = {
        "folder": tmp_path,
        "missing": tmp_path / "nope" / "r.csv",
        "proc": "/proc/sracomp-cannot-write.csv",  # not writable, even as root
    }[where]
    rec = sracomp("record", "--listen", f"127.0.0.1:{free_port()}", "--out", str(out))
    code = rec.wait(timeout=60)
    err = rec.stderr.read().strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("sracomp: error:"), err


# ---------------------------------------------------------------- one-line errors
ONE_DOF = """<robot name="one"><link name="base"/><link name="tip"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="tip"/>
<origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" velocity="1" effort="1"/></joint></robot>"""


def _bad_inputs(tmp) -> dict[str, list[str]]:
    (tmp / "one.urdf").write_text(ONE_DOF)
    (tmp / "limit.urdf").write_text(ONE_DOF.replace('upper="1"', 'upper="abc"'))
    (tmp / "rate.toml").write_text('[conditions]\nname = "fast"\nrate = 1e7\n')
    (tmp / "long.toml").write_text('[conditions]\nname = "fast"\nrate = 9000\n')
    t = np.arange(0, 3000, 0.5)
    rows = "".join(f"{x:g},0,0,1.3,1,0,0,0\n" for x in t)
    (tmp / "long.csv").write_text("t,px,py,pz,qw,qx,qy,qz\n" + rows)
    return {
        "run --rate 0": ["run", "--rate", "0", "--duration", "1"],
        "run --rate -60": ["run", "--rate", "-60", "--duration", "1"],
        "1-DoF URDF": ["simulate", "--robot", str(tmp / "one.urdf"), "--out", str(tmp / "o")],
        "bad <limit>": ["simulate", "--robot", str(tmp / "limit.urdf"), "--out", str(tmp / "o")],
        "run --log /dev/full": [
            "run",
            "--log",
            "/dev/full",
            "--duration",
            "3",
            "--listen",
            f"127.0.0.1:{free_port()}",
        ],
        "rate = 1e7": [
            "simulate",
            "--config",
            str(tmp / "rate.toml"),
            "--conditions",
            "fast",
            "--out",
            str(tmp / "o"),
        ],
        "rate × duration": [
            "simulate",
            "--config",
            str(tmp / "long.toml"),
            "--conditions",
            "fast",
            "--trajectory",
            str(tmp / "long.csv"),
            "--out",
            str(tmp / "o"),
        ],
        "xsens-sim --rate 0": ["xsens-sim", "--rate", "0", "--duration", "1"],
        "xsens-sim --rate -5": ["xsens-sim", "--rate", "-5", "--duration", "1"],
    }


BAD_CASES = [
    "run --rate 0", "run --rate -60", "1-DoF URDF", "bad <limit>", "run --log /dev/full",
    "rate = 1e7", "rate × duration", "xsens-sim --rate 0", "xsens-sim --rate -5",
]  # fmt: skip


@pytest.mark.parametrize("case", BAD_CASES)
def test_bad_input_is_one_line_and_exit_2(tmp_path, case):
    """Each input that used to crash or run silently wrong: exit 2 and exactly one line on
    stderr (no native library text, no traceback), nothing written to --out."""
    argv = _bad_inputs(tmp_path)[case]
    proc = sracomp(*argv)
    code = proc.wait(timeout=120)
    err = [ln for ln in proc.stderr.read().splitlines() if ln.strip()]
    if case == "run --log /dev/full":  # the live loop's own progress lines come first
        err = err[-1:] if "Traceback" not in "\n".join(err) else err
    assert code == 2 and len(err) == 1 and err[0].startswith("sracomp: error:"), err
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------- run folders
def test_run_folder_is_written_all_or_nothing(tmp_path):
    """An older run's folder: a new run that fails half-way (its figure cannot be drawn)
    leaves it exactly as it was; one that succeeds replaces the whole run, its figure
    included when it draws none; files of other names are left alone."""
    from sracomp.evaluation.runs import RUN_FILES
    from sracomp.io.atomic import commit_files

    out = tmp_path / "run"
    old = {name: f"old {name}" for name in RUN_FILES}
    commit_files(out, {n: (lambda p, n=n: p.write_text(old[n])) for n in RUN_FILES}, RUN_FILES)
    (out / "notes.txt").write_text("mine")

    def broken(path):
        raise OSError(28, "No space left on device")

    new = {
        "metrics.json": lambda p: p.write_text("new"),
        "trajectory.csv": lambda p: p.write_text("new"),
        "figure.png": broken,
    }
    with pytest.raises(OSError):
        commit_files(out, new, RUN_FILES)
    assert {p.name: p.read_text() for p in out.iterdir()} == {**old, "notes.txt": "mine"}
    del new["figure.png"]
    commit_files(out, new, RUN_FILES)
    assert {p.name: p.read_text() for p in out.iterdir()} == {
        "metrics.json": "new",
        "trajectory.csv": "new",
        "notes.txt": "mine",
    }
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp left


def test_record_a_calibration_session_with_joint_datagrams(tmp_path, setup):
    """``record --joints``: the MVN stream plus joint-state JSON datagrams (the command
    datagram's shape) → a session CSV with each torso sample's joints, that ``calibrate``
    reads; malformed joint datagrams are counted, not raised on."""
    import threading

    from sracomp.io.session_csv import read_session_csv

    port, jport = free_port(), free_port()
    out = tmp_path / "session.csv"
    rec = sracomp("record", "--listen", f"127.0.0.1:{port}", "--out", str(out), "--joints",
                  f"127.0.0.1:{jport}", "--duration", "600")  # fmt: skip
    wait_for_line(rec, "recording a calibration session")
    names = list(setup.arm.joint_names)
    done = threading.Event()

    def send_joints() -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            k = 0
            while not done.is_set():
                q = (setup.q0 + 0.001 * k).tolist()
                s.sendto(json.dumps({"joints": names, "q": q}).encode(), ("127.0.0.1", jport))
                if k % 50 == 0:
                    s.sendto(b"not json", ("127.0.0.1", jport))
                k += 1
                time.sleep(0.005)

    sender = threading.Thread(target=send_joints)
    sender.start()
    sim = sracomp("xsens-sim", "--to", f"127.0.0.1:{port}", "--preset", "sway", "--duration", "3")
    try:  # readiness, not durations: stop the recorder once the sender has finished
        assert sim.wait(timeout=120) == 0
        time.sleep(0.3)
        rec.send_signal(signal.SIGINT)
        code = rec.wait(timeout=60)
    finally:
        done.set()
        sender.join()
        rec.kill()
    err = rec.stderr.read()
    assert code == 0 and "Traceback" not in err, err
    assert "malformed" in err
    data = read_session_csv(out, setup.arm.joint_names)
    assert len(data.t) >= 150  # 3 s at 60 Hz, minus at most a few without a fresh state
    steps = np.diff(data.q[:, 0]) / 0.001
    assert np.all(steps >= 0) and np.median(steps) > 1  # the joints as sent, in order


def test_a_process_that_ends_before_its_loop_sends_the_zero_at_exit():
    """A live process that fails (or is interrupted) after opening its outputs but before its
    loop's own stop: the atexit guard sends every sink a zero STOPPED command; disarmed (the
    loop stopped), it sends nothing more."""
    import json
    import socket
    import subprocess
    import sys

    lis = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    lis.bind(("127.0.0.1", 0))
    lis.settimeout(10.0)
    port = lis.getsockname()[1]
    code = (
        "import numpy as np\n"
        "from sracomp.app.sinks import UdpSink\n"
        "from sracomp.app.stopping import ZeroAtExit\n"
        f"sink = UdpSink('127.0.0.1', {port}, ['a', 'b'])\n"
        "guard = ZeroAtExit([sink], np.array([0.1, 0.2]))\n"
        "if {disarm}: guard.disarm()\n"
        "raise RuntimeError('start-up failed')\n"
    )
    for disarm in (False, True):
        proc = subprocess.run([sys.executable, "-c", code.replace("{disarm}", str(disarm))],
                              capture_output=True, text=True, timeout=60)  # fmt: skip
        assert proc.returncode == 1 and "start-up failed" in proc.stderr
        if disarm:
            lis.settimeout(0.5)
            with pytest.raises(TimeoutError):
                lis.recv(65535)
        else:
            msg = json.loads(lis.recv(65535))
            assert msg["status"] == "STOPPED" and msg["qdot"] == [0.0, 0.0]
