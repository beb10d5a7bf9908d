"""Fault-injection campaign: what sracomp does with bad input, floods, signals and kills.

Usage: python -m benchmarks.robustness.faults [--steps 100000] [--datagrams 100000] [--quick]
    [--json]

Classes (each row: inputs tried / handled / mishandled):

* ``bad input``: CLI invocations with bad files and options (URDFs, configs, CSV/MVNX
  recordings, rates, output paths); handled = exit 2 with exactly one ``sracomp: error:`` line
  on stderr, no traceback, nothing written to ``--out``.
* ``implausible``: a swaying wearer (2 cm, 0.5 Hz) and one injected fault — a position jump that
  stays (1 m, 0.2 m, 0.07 m), a one-frame 1 m glitch, a heading flip for 1, 5 and 60 frames, a
  suit velocity of 1000 m/s for 5 frames —
  for each live method; handled = every command from the fault on, while it lasts, is the
  controlled stop from the command in force (with the default acceleration limits: each joint
  brought towards zero by a·Δt, checked against an independent closed form; without them,
  zero), never compensation (the worst command magnitude while braking, rad/s, is reported;
  a fault that stays must latch REHOME_REQUIRED).
* ``fuzz``: ``sracomp.evaluation.faults`` on the controller (steps over rjm, ours' bounded
  solver, nbm, hqp) and on the MVN receiver (datagrams, 70 % mutated).
* ``flood``: ``sracomp run --send`` on loopback; a sender process streams a 60 Hz sway (homing),
  then the same motion as a burst of 40 000 valid datagrams (buffered samples, stamps 1 ms
  apart) as fast as it can, then 300 000 garbage datagrams, then 1 s at 60 Hz again; reported:
  the commands the driver got meanwhile, the longest gap between them, and whether
  compensation went on during the burst and after.
* ``stop``: ``sracomp run --send`` stopped by SIGINT, SIGTERM, SIGHUP, SIGPIPE and a broken
  stdout pipe while moving; handled = the last datagram is a zero with status STOPPED.
* ``hijack``: ``sracomp run --simulate`` with a still wearer streaming at 60 Hz and, from 2 s,
  a second MVN sender (another port) streaming a torso drifting 1 cm/s — with the wearer's own
  sample counters sent 1 ms earlier, with counters +3, and with far counters at twice the rate;
  handled = the EE (FK of the commanded joints, the wearer still) moves ≤ 5 mm, one homing,
  the intruder named in a warning.
* ``rejoin``, ``re-home``, ``clock`` (``faults_recovery``): the rejoin after a 1 s gap (≤ 1.2×
  the speed before it), the sway after a re-home from where a walk left the arm (≤ 1.0 rad/s
  on Gen3 lite), a sender clock 2×/10× fast or 2× slow (never homes before 1 s of arrivals,
  refused in one line), equal stamp pairs and a clock step (each rejection named).
* ``files`` (``faults_files``): 100 MB CSV and BVH takes, a 100 MB one-line MVNX, a BVH with 10⁶
  joints, absurd BVH frame times, a C3D whose header claims 65 535 frames, a ROS 2 bag folder
  without its data, a folder named like a file: each answered within 30 s, ≤ 2× its size in
  RSS above the baseline, a refusal in one line.
* ``controller`` (``faults_ros2``, with rclpy): the ROS 2 node and a velocity controller of
  another joint order (up at start, 2 s late), the right one 2 s late, none for 6 s: no
  non-zero command before the controller answered, none to a wrong one.
* ``kill``: ``sracomp record`` stopped by SIGINT, SIGTERM, SIGHUP and SIGKILL 0.8 s after a
  2.5 s, 60 Hz stream ended; reported: the samples replay reads back (FILE.csv, or
  FILE.partial.csv after SIGKILL) against the frames streamed.
* ``first step``: the live loop's handling time of the first sample after homing against the
  next 140 (median, max), after the controller's warm-up, and a step fed float32 arrays.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from benchmarks.common import free_port
from benchmarks.robustness.faults_files import run_files
from benchmarks.robustness.faults_inputs import (
    run_calibration,
    run_homing,
    run_joints,
    run_stream,
)
from benchmarks.robustness.faults_recovery import run_clock, run_rehome, run_rejoin
from benchmarks.robustness.faults_ros2 import run_controller
from sracomp.app.builder import build_live_controller
from sracomp.app.loop import LiveLoop
from sracomp.app.setup import Setup
from sracomp.app.sinks import ListSink
from sracomp.compensation.controller import CompensationController, ControllerConfig, StepStatus
from sracomp.evaluation.faults import braked, fuzz_controller, fuzz_receiver, yaw_quat
from sracomp.io.udp_arrival import listen_udp, receive
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.motion.trajectory import TorsoSample

DT = 1 / 60
LIVE_METHODS = ("rjm", "nbm", "ours", "hqp", "pink")


def sracomp(*args: str, **kw: object) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "sracomp", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


# ---------------------------------------------------------------------------- bad input
URDF = """<robot name="r"><link name="a"/>{links}{joints}</robot>"""


def _chain(n: int, limit: str = 'lower="-1" upper="1"') -> str:
    links = "".join(f'<link name="l{i}"/>' for i in range(n))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="{"a" if i == 0 else f"l{i - 1}"}"/>'
        f'<child link="l{i}"/><origin xyz="0 0 0.2"/><axis xyz="0 {i % 2} {1 - i % 2}"/>'
        f'<limit {limit} velocity="1" effort="1"/></joint>'
        for i in range(n)
    )
    return URDF.format(links=links, joints=joints)


def bad_inputs(tmp: Path) -> dict[str, list[str]]:
    """name → sracomp argv, each expected to fail with one line and exit 2."""
    w = tmp.joinpath
    w("one.urdf").write_text(_chain(1))
    w("limit.urdf").write_text(_chain(3, 'lower="-1" upper="abc"'))
    w("notxml.urdf").write_text("<robot><link name='a'>")
    w("rate.toml").write_text('[conditions]\nname = "fast"\nrate = 1e7\n')
    w("slow.toml").write_text('[conditions]\nname = "slow"\nrate = 9000\n')
    w("typo.toml").write_text("[controller]\nk_pp = 1.0\n")
    head = "t,px,py,pz,qw,qx,qy,qz\n"

    def rows(t, p="0,0,1.3", q="1,0,0,0") -> str:
        return "".join(f"{x:g},{p},{q}\n" for x in t)

    w("long.csv").write_text(head + rows(np.arange(0, 3000, 0.5)))
    w("ms.csv").write_text(head + rows(np.arange(0, 300) * 16.7))
    w("huge.csv").write_text(head + rows(np.arange(0, 3, 0.01)) + "3.01,1e300,0,1.3,1,0,0,0\n")
    w("tiny_q.csv").write_text(head + rows(np.arange(0, 3, 0.01)) + "3.01,0,0,1.3,2e-6,0,0,0\n")
    w("nan.csv").write_text(head + rows(np.arange(0, 3, 0.01)) + "3.01,nan,0,1.3,1,0,0,0\n")
    w("back.csv").write_text(head + rows(np.arange(0, 3, 0.01)) + rows([1.0]))
    w("empty.csv").write_text("")
    w("cols.csv").write_text("time,x,y,z\n0,0,0,0\n")
    w("bad.mvnx").write_text("<mvnx><subject><frames><frame index='x'/></frames></subject>")
    w("notxml.mvnx").write_bytes(b"\x00\xff garbage")
    w("jitter.toml").write_text('[conditions]\nname = "j"\njitter = 1e6\n')
    w("jumps.toml").write_text('[conditions]\nname = "jj"\njump_rate = 1e6\njump_size = 1e6\n')
    w("paper.toml").write_text('[conditions]\nname = "paper"\nrate = 30\n')
    w("imm.toml").write_text("[controller]\nimm_static_walk = inf\n")
    w("big.toml").write_text("[controller]\n" + "# padding\n" * 2_000_000)
    w("utf.toml").write_bytes(b"[controller]\nk_p = 1.0 # \xff\xfe\n")
    w("keep.csv").write_text(head + rows(np.arange(0, 3, 0.01)))
    w("keep.partial.csv").write_text(head + rows(np.arange(0, 3, 0.01)))
    w("keep2.partial.csv").write_text(head + rows([0.0, 0.01]))

    def argv(line: str) -> list[str]:
        """``line`` split at spaces; {out}, {live} and {t}/NAME (a file in tmp) filled in, each
        {listen} a port of its own (the cases all run at once)."""
        line = line.replace("{out}", f"--out {tmp / 'o'}").replace("{t}", str(tmp))
        line = line.replace("{live}", "--duration 1 --listen {listen}")
        while "{listen}" in line:
            line = line.replace("{listen}", f"127.0.0.1:{free_port()}", 1)
        return line.split()

    cases = {
        # round two (issue 26): options checked against the arm and reality, no hangs
        "run --velocity-limit 100 (URDF 1.6)": "run --velocity-limit 100 {live}",
        "run --target 0,0,0 (inside the torso)": "run --target 0,0,0 {live}",
        "run --duration nan": "run --duration nan --listen {listen}",
        "record --duration nan": "record --duration nan --listen {listen} --out {t}/nan.csv",
        "run --send nohost.invalid:9000": "run --send nohost.invalid:9000 {live}",
        "run --character 300": "run --character 300 {live}",
        "run --segment 99": "run --segment 99 {live}",
        "simulate --seed -1": "simulate --seed -1 {out}",
        "[conditions] jitter = 1e6": "simulate --config {t}/jitter.toml --conditions j {out}",
        "[conditions] jump_rate = jump_size = 1e6": "simulate --config {t}/jumps.toml --conditions"
        " jj {out}",
        "[conditions] name = 'paper' (built-in)": "simulate --config {t}/paper.toml --conditions"
        " paper {out}",
        "imm_static_walk = inf": "simulate --config {t}/imm.toml {out}",
        "config of 20 MB": "simulate --config {t}/big.toml {out}",
        "config not UTF-8": "simulate --config {t}/utf.toml {out}",
        "record --out an existing recording": "record --listen {listen} --out {t}/keep.csv"
        " --duration 1",
        "record --out beside a partial file": "record --listen {listen} --out {t}/keep2.csv"
        " --duration 1",
        # round one
        "run --rate 0": "run --rate 0 {live}",
        "run --rate -60": "run --rate -60 {live}",
        "run --timeout 0": "run --timeout 0 {live}",
        "run --log /dev/full": "run --log /dev/full --duration 3 --listen {listen}",
        "run --listen bad": "run --listen nohost:99999 --duration 1",
        "1-DoF URDF": "simulate --robot {t}/one.urdf {out}",
        "URDF bad <limit>": "simulate --robot {t}/limit.urdf {out}",
        "URDF not XML": "simulate --robot {t}/notxml.urdf {out}",
        "URDF missing": "simulate --robot {t}/none.urdf {out}",
        "[conditions] rate = 1e7": "simulate --config {t}/rate.toml --conditions fast {out}",
        "rate × duration": "simulate --config {t}/slow.toml --conditions slow --trajectory"
        " {t}/long.csv {out}",
        "config typo": "simulate --config {t}/typo.toml {out}",
        "CSV in ms": "simulate --trajectory {t}/ms.csv {out}",
        "CSV 1e300": "simulate --trajectory {t}/huge.csv {out}",
        "CSV |q| 2e-6": "simulate --trajectory {t}/tiny_q.csv {out}",
        "CSV NaN": "simulate --trajectory {t}/nan.csv {out}",
        "CSV time back": "simulate --trajectory {t}/back.csv {out}",
        "CSV empty": "replay {t}/empty.csv {out}",
        "CSV columns": "replay {t}/cols.csv {out}",
        "MVNX bad frame": "replay {t}/bad.mvnx {out}",
        "MVNX not XML": "replay {t}/notxml.mvnx {out}",
        "record --out folder": "record --listen {listen} --out {t}",
        "record --out read-only": "record --listen {listen} --out /proc/x.csv",
        "record --out no folder": "record --listen {listen} --out {t}/n/r.csv",
        "simulate --out file": "simulate --out {t}/one.urdf",
        "xsens-sim --rate 0": "xsens-sim --rate 0 --duration 1",
        "xsens-sim --rate -5": "xsens-sim --rate -5 --duration 1",
        "unknown method": "simulate --method magic {out}",
        "unknown preset": "simulate --preset moonwalk {out}",
    }
    return {name: argv(line) for name, line in cases.items()}


def run_bad_inputs(tmp: Path) -> dict:
    cases = bad_inputs(tmp)
    procs = {name: sracomp(*argv) for name, argv in cases.items()}  # all at once: ~1 min
    failures = {}
    for name, proc in procs.items():
        try:
            _, err = proc.communicate(timeout=300)
        except subprocess.TimeoutExpired:
            proc.kill()
            failures[name] = "timed out"
            continue
        lines = [ln for ln in err.splitlines() if ln.strip()]
        if name.startswith("run --log"):  # the live loop's progress lines come first
            lines = lines[-1:] if "Traceback" not in err else lines
        # "sracomp: error: ..." or argparse's "sracomp run: error: argument ..."
        one = len(lines) == 1 and re.match(r"sracomp( [\w-]+)?: error: ", lines[0])
        ok = proc.returncode == 2 and bool(one)
        if not ok:
            failures[name] = f"exit {proc.returncode}: {' | '.join(lines[-3:])[:200]}"
    for name, lines in (("keep.csv", 301), ("keep.partial.csv", 301), ("keep2.partial.csv", 3)):
        if len((tmp / name).read_text().splitlines()) != lines:
            failures[f"{name} kept"] = "an existing recording was changed"
    written = (tmp / "o").exists()
    if written:
        failures["--out untouched"] = "an output folder was written by a failing command"
    return {"tried": len(cases), "mishandled": len(failures), "failures": failures}


# ---------------------------------------------------------------------------- implausible
def _sway(k: int) -> np.ndarray:
    return np.array([0.02 * math.sin(2 * math.pi * 0.5 * k * DT), 0.0, 1.3])


def _sway_v(k: int) -> np.ndarray:
    """The sway's true velocity (m/s): what the suit's velocity channel (type 21) carries."""
    return np.array([0.02 * math.pi * math.cos(2 * math.pi * 0.5 * k * DT), 0.0, 0.0])


X = np.array([1.0, 0.0, 0.0])
FAULTS = {  # name: (p, q, v -> p, q, v of the faulty sample), frames it lasts
    "jump 1 m stays": (lambda p, q, v: (p + X, q, v), 120),
    "jump 0.2 m stays": (lambda p, q, v: (p + 0.2 * X, q, v), 120),
    "jump 0.07 m stays": (lambda p, q, v: (p + 0.07 * X, q, v), 120),
    "glitch 1 m, 1 frame": (lambda p, q, v: (p + X, q, v), 1),
    "flip 180°, 1 frame": (lambda p, q, v: (p, yaw_quat(math.pi), v), 1),
    "flip 180°, 5 frames": (lambda p, q, v: (p, yaw_quat(math.pi), v), 5),
    "flip 180°, 60 frames": (lambda p, q, v: (p, yaw_quat(math.pi), v), 60),
    "suit velocity 1000 m/s, 5 frames": (lambda p, q, v: (p, q, 1e3 * X), 5),
    # round two: a velocity channel that contradicts the poses (issue 26: rjm followed 2.5 m/s
    # at its speed limit and drove the EE 500 mm)
    "suit velocity 2.5 m/s against the poses, 2 s": (lambda p, q, v: (p, q, 2.5 * X), 120),
    "suit velocity 1.0 m/s against the poses, 2 s": (lambda p, q, v: (p, q, 1.0 * X), 120),
    "suit velocity 0.3 m/s against the poses, 2 s": (lambda p, q, v: (p, q, 0.3 * X), 120),
}
#: Faulty samples a fault may have followed: a 0.3 m/s claim differs from one step of the poses
#: by 5 mm, inside the cross-check's 6 mm noise bound (compensation/step.py); the next differs
#: by 10 mm and is refused.
MAY_FOLLOW = {"suit velocity 0.3 m/s against the poses, 2 s": 1}


def run_implausible(setup: Setup) -> dict:
    rows = []
    for method in LIVE_METHODS:
        for name, (inject, frames) in FAULTS.items():
            ctl, _ = build_live_controller(
                setup.arm,
                setup.mount,
                method,
                60.0,
                still_time=1.0,
                timeout=0.1,
                rehome_after=2.0,
            )
            ctl.reset(TorsoSample(0.0, _sway(0), yaw_quat(0.0), _sway_v(0)), setup.q0)
            acc = None
            if ctl.config.acceleration_limits:  # the default: the stop decelerates at them
                acc = ctl.limits.acceleration
                if ctl.config.max_acceleration > 0.0:
                    acc = np.full(ctl.n, ctl.config.max_acceleration)
            worst, latched, followed = 0.0, False, 0
            prev = np.zeros(ctl.n)
            for k in range(1, 120 + frames):
                p, q, v = _sway(k), yaw_quat(0.0), _sway_v(k)
                faulty = 60 <= k < 60 + frames
                if faulty:
                    p, q, v = inject(p, q, v)
                cmd = ctl.step(TorsoSample(k * DT, p, q, v), setup.q0).copy()
                if faulty:  # never followed: the controlled stop from the command in force
                    worst = max(worst, float(np.max(np.abs(cmd))))
                    followed += not np.allclose(cmd, braked(prev, acc, DT), atol=1e-12)
                prev = cmd
                latched = latched or bool(ctl.status & StepStatus.REHOME_REQUIRED)
            stays = frames > 6  # longer than the 0.1 s plausibility horizon
            ok = followed <= MAY_FOLLOW.get(name, 0) and (latched or not stays)
            rows.append(
                {
                    "method": method,
                    "fault": name,
                    "worst_rad_s": worst,
                    "followed": followed,
                    "rehome_required": latched,
                    "handled": ok,
                }
            )
    bad = [r for r in rows if not r["handled"]]
    return {"tried": len(rows), "mishandled": len(bad), "rows": rows}


# ---------------------------------------------------------------------------- fuzz
def run_fuzz(setup: Setup, steps: int, datagrams: int) -> dict:
    plan = (("rjm", 0.4, None), ("bounded", 0.4, 5.0), ("nbm", 0.19, None), ("hqp", 0.01, 5.0))
    out = {}
    for solver, share, acc in plan:
        cfg = ControllerConfig(
            solver=solver,
            dt=DT,
            rotation=True,
            acceleration_limits=acc is not None,
            max_acceleration=acc or 0.0,
        )
        ctl = CompensationController(setup.arm, setup.mount, cfg)
        rng = np.random.default_rng(sum(map(ord, solver)))
        r = fuzz_controller(
            ctl,
            setup.q0,
            max(1, int(steps * share)),
            rng,
            accel_limit=None if acc is None else np.full(ctl.n, acc),
        )
        out[solver] = r.__dict__ | {"violations": r.violations}
    rx = fuzz_receiver(datagrams, np.random.default_rng(7))
    out["receiver"] = rx.__dict__
    total = sum(v["steps"] for k, v in out.items() if k != "receiver")
    bad = sum(v["violations"] for k, v in out.items() if k != "receiver")
    return {
        "steps": total,
        "step_violations": bad,
        "datagrams": rx.fed,
        "receiver_raised": rx.raised,
        "receiver_malformed": rx.malformed,
        "detail": out,
    }


# ---------------------------------------------------------------------------- live processes
class Listener:
    """The driver's side: every command datagram with its kernel receive stamp
    (SO_TIMESTAMPNS, in time.monotonic's clock), so the gaps are the network's, not this
    process's scheduling under the flood."""

    def __init__(self) -> None:
        self.sock = listen_udp("127.0.0.1", 0)
        self.port = self.sock.getsockname()[1]
        self.got: list[tuple[float, dict]] = []

    def read(self, seconds: float, until=None) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until and until()):
            got = receive(self.sock, 0.05, time.monotonic)
            if got is not None:
                self.got.append((got[1], json.loads(got[0])))

    def moving(self) -> bool:
        return any(c["status"] == "OK" and any(c["qdot"]) for _, c in self.got)


def _run_process(port: int, send_to: int, *extra: str) -> subprocess.Popen:
    """``sracomp run --simulate`` listening on ``port``, commands sent to ``send_to``
    (``extra``: more options, e.g. ``--method hqp``)."""
    return sracomp(
        "run", "--listen", f"127.0.0.1:{port}", "--send", f"127.0.0.1:{send_to}",
        "--still-time", "0.3", "--simulate", *extra,
    )  # fmt: skip


def _live(*extra: str):
    port = free_port()
    lis = Listener()
    run = _run_process(port, lis.port, *extra)
    sim = sracomp("xsens-sim", "--to", f"127.0.0.1:{port}", "--preset", "sway", "--loop")
    lis.read(120.0, lis.moving)
    return run, sim, lis, port


def run_stops() -> dict:
    rows = {}
    from sracomp.app.stopping import STOP_SIGNALS

    for how in (*STOP_SIGNALS, "broken stdout"):
        run, sim, lis, _ = _live(*(["--stdout"] if how == "broken stdout" else []))
        try:
            if how == "broken stdout":
                for _ in range(3):
                    run.stdout.readline()
                run.stdout.close()
            else:
                run.send_signal(getattr(signal, how))
            run.wait(timeout=30)
            lis.read(0.5)
        finally:
            sim.kill()
            run.kill()
        last = lis.got[-1][1] if lis.got else {}
        ok = last.get("status") == "STOPPED" and not any(last.get("qdot", [1]))
        rows[how] = {
            "exit": run.returncode,
            "last_status": last.get("status"),
            "last_speed": max(map(abs, last.get("qdot", [math.nan]))),
            "handled": ok,
        }
    return {
        "tried": len(rows),
        "mishandled": sum(not r["handled"] for r in rows.values()),
        "rows": rows,
    }


FLOODER = """
import math, socket, sys, time
import numpy as np
from sracomp.io.mvn_stream import MvnSender
from sracomp.io.mvnx import MvnxFrame

port = int(sys.argv[1])
tx = MvnSender("127.0.0.1", port)
quat = np.tile([1.0, 0.0, 0.0, 0.0], (23, 1))
k = 0

def send(t):
    global k
    x = 0.02 * math.sin(2 * math.pi * 0.5 * max(0.0, t - 1.0))
    frame = MvnxFrame(k, 0, 0, quat, np.tile([x, 0.0, 1.3], (23, 1)),
                      velocity=np.zeros((23, 3)))
    for d in tx.datagrams(frame, k, round(1000 * t)):
        tx.send_raw(d)
    k += 1

def stream(t0, seconds):
    start = time.monotonic()
    for i in range(round(60 * seconds)):
        time.sleep(max(0.0, start + i / 60 - time.monotonic()))
        send(t0 + i / 60)

stream(0.0, 2.5)
print("burst", time.monotonic(), flush=True)
for j in range(13_334):  # a burst of buffered samples: stamps 1 ms apart, 40 000 datagrams
    send(2.5 + j / 1000)
print("garbage", time.monotonic(), flush=True)
junk = b"MXTP02" + bytes(range(40))
for _ in range(int(sys.argv[2])):
    tx.send_raw(junk)
print("end", time.monotonic(), flush=True)
stream(2.5 + 13.334, 1.0)
print("done", time.monotonic(), flush=True)
"""


GARBAGE = 300_000  # datagrams: ~0.5 s of garbage, longer than the 100 ms timeout

HIJACKER = """
import math, sys, time
import numpy as np
from sracomp.io.mvn_stream import MvnSender
from sracomp.io.mvnx import MvnxFrame

port, case, seconds = int(sys.argv[1]), sys.argv[2], float(sys.argv[3])
wearer, intruder = MvnSender("127.0.0.1", port), MvnSender("127.0.0.1", port)
quat = np.tile([1.0, 0.0, 0.0, 0.0], (23, 1))

def send(tx, x, k, t):
    frame = MvnxFrame(k, 0, 0, quat, np.tile([x, 0.0, 1.3], (23, 1)), velocity=np.zeros((23, 3)))
    for d in tx.datagrams(frame, k, round(1000 * t)):
        tx.send_raw(d)

start = time.monotonic()
for k in range(round(60 * seconds)):
    time.sleep(max(0.0, start + k / 60 - time.monotonic()))
    t = k / 60
    if t >= 2.0:  # the wearer homed (0.3 s still): the intruder starts, drifting 1 cm/s
        drift = 0.01 * (t - 2.0)
        if case == "same counters":
            send(intruder, drift, k, t)
        elif case == "counters +3":
            send(intruder, drift, k + 3, t)
        else:  # far counters at twice the rate
            send(intruder, drift, 100_000 + 2 * k, t)
            send(intruder, drift, 100_000 + 2 * k + 1, t + 1 / 120)
        time.sleep(0.001)  # the intruder's datagrams arrive 1 ms before the wearer's
    send(wearer, 0.0, k, t)  # the wearer stands still
"""


def run_hijack(case: str, seconds: float = 10.0) -> dict:
    """A still wearer streams at 60 Hz; from 2 s on a second sender on the network (another
    port) streams a torso drifting 1 cm/s — ``case``: with the wearer's own sample counters
    sent 1 ms earlier, with counters +3, or with far counters at twice the rate. The arm's EE
    (forward kinematics of the commanded joints, the torso still) must stay within 5 mm."""
    port = free_port()
    lis = Listener()
    run = _run_process(port, lis.port)
    lis.read(3.0)
    tx = subprocess.Popen([sys.executable, "-c", HIJACKER, str(port), case, str(seconds)])
    while tx.poll() is None:
        lis.read(0.05)
    lis.read(0.3)
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=30)
    arm = ArmModel.builtin("gen3lite")
    homed = [c["q"] for _, c in lis.got if c["status"] == "HOMED"]
    qs = [c["q"] for _, c in lis.got if c["q"] is not None]
    moved = 0.0
    if homed:
        home = arm.fk(np.array(homed[0]))[0]
        moved = max(float(np.linalg.norm(arm.fk(np.array(q))[0] - home)) for q in qs)
    compensating = sum(c["status"] == "OK" and any(c["qdot"]) for _, c in lis.got)
    warned = "ignoring MVN datagrams from 127.0.0.1:" in err
    handled = len(homed) == 1 and 1000 * moved <= 5.0 and warned
    return {"ee_moved_mm": 1000 * moved, "homings": len(homed), "moving_commands": compensating,
            "warned": warned, "exit": run.returncode, "handled": handled}  # fmt: skip


def run_record_hijack(case: str, tmp: Path, seconds: float = 6.0) -> dict:
    """``sracomp record`` with the same still wearer and intruder as :func:`run_hijack`: the
    recording must hold no intruder row (the wearer stands at x = 0; the intruder drifts from
    it) and the intruder must be named in a warning (the issue: 239 of 360 rows, no word)."""
    import csv

    port = free_port()
    out = tmp / f"hijack-{case.replace(' ', '_')}.csv"
    rec = sracomp("record", "--listen", f"127.0.0.1:{port}", "--out", str(out))
    time.sleep(2.0)  # listening
    tx = subprocess.Popen([sys.executable, "-c", HIJACKER, str(port), case, str(seconds)])
    tx.wait(timeout=seconds + 30)
    time.sleep(0.8)
    rec.send_signal(signal.SIGINT)
    _, err = rec.communicate(timeout=30)
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    intruder = sum(abs(float(r["px"])) > 1e-9 for r in rows)
    warned = "ignoring MVN datagrams from 127.0.0.1:" in err
    ok = intruder == 0 and warned and len(rows) > 0
    return {"rows": len(rows), "intruder_rows": intruder, "warned": warned,
            "exit": rec.returncode, "handled": ok}  # fmt: skip


def stale_stops(got: list[tuple[float, dict]]) -> list[float]:
    """Each controlled stop for missing input, as the driver received it: from the last
    compensating command before its first STALE_INPUT command (the last valid sample's) to its
    zero (ms); a spell that ends in compensation again before the zero counts too, as the time
    to that command."""
    out, last_ok, open_at = [], None, None
    for t, c in got:
        if c["status"] == "OK":
            if open_at is not None:
                out.append(1000 * (t - open_at))
                open_at = None
            last_ok = t
        elif c["status"] == "STALE_INPUT" and open_at is None and last_ok is not None:
            open_at, last_ok = last_ok, None
        if open_at is not None and not any(c["qdot"]):
            out.append(1000 * (t - open_at))
            open_at = None
    return out


def run_flood(method: str = "rjm") -> dict:
    """A sender process streams a 60 Hz sway (2.5 s, homing), then the same motion as a burst of
    40 000 datagrams (13 334 buffered samples, stamps 1 ms apart), then GARBAGE garbage
    datagrams, then 1 s more at 60 Hz; the listener here reads the commands all along."""
    port = free_port()
    lis = Listener()
    run = _run_process(port, lis.port, "--method", method)
    lis.read(3.0)  # the run is listening (its first commands came)
    tx = subprocess.Popen(
        [sys.executable, "-c", FLOODER, str(port), str(GARBAGE)], stdout=subprocess.PIPE, text=True
    )
    marks: dict[str, float] = {}

    def read_marks() -> None:
        for line in tx.stdout:
            name, t = line.split()
            marks[name] = float(t)

    reader = threading.Thread(target=read_marks)
    reader.start()
    while tx.poll() is None:
        lis.read(0.05)
    reader.join()
    lis.read(0.3)
    run.send_signal(signal.SIGINT)
    run.wait(timeout=30)
    lis.read(0.3)
    t0, t1, t2 = marks["burst"], marks["garbage"], marks["end"]
    during = [t for t, _ in lis.got if t0 <= t <= t2 + 0.2]
    gaps = np.diff([t0, *during, t2 + 0.2])
    moving = [t for t, c in lis.got if c["status"] == "OK" and any(c["qdot"])]
    after = [t for t in moving if t > marks["done"] - 1.0]
    zero_ms = stale_stops([(t, c) for t, c in lis.got if t >= t0])
    return {
        "zero_after_last_valid_ms": max(zero_ms, default=None),
        "stale_stops": len(zero_ms),
        "burst_datagrams_per_s": 40_000 / (t1 - t0),
        "garbage_datagrams": GARBAGE,
        "garbage_datagrams_per_s": GARBAGE / (t2 - t1),
        "commands_during_floods": len(during),
        "compensating_commands_during_burst": sum(t0 <= t <= t1 + 0.1 for t in moving),
        "longest_command_gap_ms": 1000 * float(gaps.max()),
        "compensating_after_floods": len(after),
        "exit": run.returncode,
    }


def _read_rows(path: Path) -> int:
    from sracomp.io.torso_csv import read_torso_csv

    try:
        return len(read_torso_csv(path).t)
    except Exception:
        return 0


def run_kills(tmp: Path) -> dict:
    """Each stop of ``record`` after a 2.5 s stream has ended (and > 0.5 s more, one flush):
    every streamed frame should be read back."""
    rows = {}
    for how in ("SIGINT", "SIGTERM", "SIGHUP", "SIGKILL"):
        out = tmp / f"rec-{how}.csv"
        port = free_port()
        rec = sracomp("record", "--listen", f"127.0.0.1:{port}", "--out", str(out))
        for line in rec.stderr:
            if "recording MVN segment" in line:
                break
        sim = sracomp(
            "xsens-sim", "--to", f"127.0.0.1:{port}", "--preset", "sway", "--duration", "2.5"
        )
        said = sim.communicate(timeout=60)[1]
        sent = int(said.split("sent ")[-1].split(" frames")[0]) if "sent " in said else 0
        time.sleep(0.8)
        rec.send_signal(getattr(signal, how))
        rec.wait(timeout=30)
        path = out if how != "SIGKILL" else out.with_name(f"{out.stem}.partial.csv")
        recovered = _read_rows(path)
        # the documented recovery path: the same command again must not touch what is there
        again = subprocess.run(
            [sys.executable, "-m", "sracomp", "record", "--listen", f"127.0.0.1:{free_port()}",
             "--out", str(out), "--duration", "1"], capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        rows[how] = {
            "file": path.name,
            "samples_recovered": recovered,
            "frames_streamed": sent,
            "exit": rec.returncode,
            "rerun_exit": again.returncode,
            "samples_after_rerun": _read_rows(path),
        }
    return rows


# ---------------------------------------------------------------------------- first step
def run_first_step(setup: Setup) -> dict:
    """The live loop's handling time (ms) of the first sample after homing against the others
    (median and max over the next 140), after the controller's warm-up; and one step fed
    float32 arrays (a new argument type must not recompile the kernels)."""

    class Silent:
        last_arrival = math.nan

        def poll(self, timeout: float) -> None:
            return None

    out = {}
    for method in ("rjm", "ours", "hqp"):
        ctl, live = build_live_controller(
            setup.arm, setup.mount, method, 60.0, still_time=0.5, timeout=0.1, rehome_after=2.0
        )
        ctl.warm_up(setup.q0)
        loop = LiveLoop(Silent(), ctl, setup.q0, [ListSink()], live, simulate=True)
        took, states = [], []
        for k in range(200):
            s = TorsoSample(k * DT, _sway(k), yaw_quat(0.3))
            t0 = time.perf_counter()
            loop.handle_sample(s, k * DT)
            took.append(time.perf_counter() - t0)
            states.append(loop.state)
        i = states.index("RUNNING") + 1  # the first sample handled while running
        rest = took[i + 1 :]
        t0 = time.perf_counter()
        f32 = np.float32
        ctl.step(TorsoSample(10.0, _sway(0).astype(f32), yaw_quat(0.3).astype(f32)),
                 setup.q0.astype(f32))  # fmt: skip
        out[method] = {
            "first_ms": 1e3 * took[i],
            "median_ms": 1e3 * float(np.median(rest)),
            "max_ms": 1e3 * max(rest),
            "float32_step_ms": 1e3 * (time.perf_counter() - t0),
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000, help="fuzzed controller steps")
    parser.add_argument(
        "--datagrams", type=int, default=145_000, help="fuzzed datagrams (70 %% mutated)"
    )
    parser.add_argument("--quick", action="store_true", help="skip the process classes")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    setup = Setup.create(ArmModel.builtin("gen3lite"), Mount.preset("right"))
    report: dict = {}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        steps = [
            ("first step", lambda: run_first_step(setup)),
            ("implausible", lambda: run_implausible(setup)),
            ("joint states", lambda: run_joints(setup, LIVE_METHODS)),
            ("homing while turning", lambda: run_homing(setup, LIVE_METHODS)),
            ("live stream checks", run_stream),
            ("calibration", lambda: run_calibration(setup)),
            ("rejoin", lambda: run_rejoin(setup, LIVE_METHODS)),
            ("re-home", lambda: run_rehome(setup, LIVE_METHODS)),
            ("clock", lambda: run_clock(setup)),
            ("fuzz", lambda: run_fuzz(setup, args.steps, args.datagrams)),
        ]
        if not args.quick:
            steps += [
                ("bad input", lambda: run_bad_inputs(tmp)),
                ("stop", run_stops),
                ("flood", lambda: {m: run_flood(m) for m in ("rjm", "hqp")}),
                ("hijack", lambda: _rows({**{c: run_hijack(c) for c in HIJACK_CASES},
                                          **{f"record, {c}": run_record_hijack(c, tmp)
                                             for c in HIJACK_CASES}})),
                ("kill", lambda: run_kills(tmp)),
                ("files", lambda: run_files(tmp)),
                ("controller", run_controller),
            ]
        for name, fn in steps:
            print(f"… {name}", file=sys.stderr)
            t0 = time.perf_counter()
            report[name] = fn()
            report[name + " (s)"] = round(time.perf_counter() - t0, 1)
    if args.json:
        print(json.dumps(report, indent=2, default=float))
        return
    print_report(report)


HIJACK_CASES = ("same counters", "counters +3", "far counters at 2x rate")


def _rows(rows: dict[str, dict]) -> dict:
    return {"tried": len(rows), "mishandled": sum(not r["handled"] for r in rows.values()),
            "rows": rows}  # fmt: skip


def _worst(rows: list[dict], key: str, **match: str) -> float:
    return max(
        (x[key] if x[key] is not None else math.inf)
        for x in rows
        if all(x[k] == v for k, v in match.items())
    )


DETAILS = {
    "implausible": lambda rows: f"worst |θ̇| while braking {_worst(rows, 'worst_rad_s'):.3g} rad/s",
    "joint states": lambda rows: (
        f"frozen: stopped ≤ "
        f"{_worst(rows, 'stopped_after_s', case='frozen'):.2f} s after the motion began, silent: "
        f"≤ {_worst(rows, 'stopped_after_s', case='silent'):.3f} s after the last state; travel "
        f"meanwhile ≤ {_worst(rows, 'travel_rad'):.2f} rad"
    ),
    "homing while turning": lambda rows: (
        f"worst |θ̇| in the 0.5 s after homing {_worst(rows, 'worst_after_homing_rad_s'):.3f} rad/s"
    ),
    "rejoin": lambda rows: "peak after the gap / before ≤ " + "{:.2f}".format(
        max(r["peak_after_rad_s"] / r["peak_before_rad_s"] for r in rows)),
    "re-home": lambda rows: "the sway after the re-home ≤ {:.2f} rad/s; {} returns".format(
        max(r["peak_after_rehome_rad_s"] for r in rows), sum(r["returns"] for r in rows)),
    "clock": lambda rows: "; ".join(
        f"{r['case']}: " + ("homed" if r.get("homed_at_s") else "refused or named")
        for r in rows),
    "files": lambda rows: "; ".join(
        f"{k}: exit {r['exit']}, {r['seconds']} s, +{r['rss_above_baseline_mb']} MB"
        for k, r in rows.items()),
    "controller": lambda rows: "non-zero commands before the controller answered: {}".format(
        sum(r["nonzero_before_answer"] for r in rows.values())),
    "hijack": lambda rows: (
        "the EE moved ≤ " + f"{max(r.get('ee_moved_mm', 0.0) for r in rows.values()):.2f} mm "
        "while a second sender drifted 1 cm/s (its datagrams dropped, named in a warning); "
        f"record kept {sum(r.get('intruder_rows', 0) for r in rows.values())} intruder rows"
    ),
}


#: The classes of the summary table, in order.
CLASSES = ("bad input", "implausible", "joint states", "homing while turning",
           "live stream checks", "calibration", "rejoin", "re-home", "clock", "stop", "hijack",
           "files", "controller")  # fmt: skip


def print_report(r: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console(width=110)
    t = Table(title="fault classes")
    for col in ("class", "tried", "handled", "mishandled", "detail"):
        t.add_column(col)
    for name in CLASSES:
        if name in r and "skipped" in r[name]:
            t.add_row(name, "0", "-", "-", r[name]["skipped"])
        elif name in r:
            c = r[name]
            detail = "; ".join(f"{k}: {v}" for k, v in c.get("failures", {}).items())
            bad = [x for x in (c["rows"].values() if isinstance(c.get("rows"), dict)
                               else c.get("rows", [])) if not x["handled"]]  # fmt: skip
            detail += DETAILS[name](c["rows"]) if name in DETAILS else ""
            if bad:
                detail += "; mishandled: " + "; ".join(str(x) for x in bad)[:300]
            t.add_row(
                name,
                str(c["tried"]),
                str(c["tried"] - c["mishandled"]),
                str(c["mishandled"]),
                detail,
            )
    f = r["fuzz"]
    t.add_row(
        "fuzz: controller steps",
        str(f["steps"]),
        str(f["steps"] - f["step_violations"]),
        str(f["step_violations"]),
        "NaN, limit, acceleration, followed-jump checks",
    )
    bad_rx = f["receiver_raised"] + f["receiver_malformed"]
    t.add_row(
        "fuzz: datagrams",
        str(f["datagrams"]),
        str(f["datagrams"] - bad_rx),
        str(bad_rx),
        f"{f['detail']['receiver']['mutated']} mutated, "
        f"{f['detail']['receiver']['samples']} samples out",
    )
    con.print(t)
    for method, fl in r.get("flood", {}).items():
        con.print(
            f"flood ({method}): 40 000 valid datagrams at {fl['burst_datagrams_per_s']:.0f}/s "
            f"({fl['compensating_commands_during_burst']} compensating commands meanwhile), then "
            f"{fl['garbage_datagrams']} garbage at {fl['garbage_datagrams_per_s']:.0f}/s: "
            f"{fl['commands_during_floods']} commands, longest gap "
            f"{fl['longest_command_gap_ms']:.1f} ms (kernel stamps at the driver; target <= 50), "
            f"zero {fl['zero_after_last_valid_ms']:.1f} ms after the last compensating command "
            f"(target <= 117); {fl['compensating_after_floods']} compensating commands in the 1 s "
            "of normal stream after"
        )
    if "kill" in r:
        for how, k in r["kill"].items():
            con.print(
                f"record stopped by {how}: {k['samples_recovered']} samples read back from "
                f"{k['file']} ({k['frames_streamed']} frames streamed), exit {k['exit']}; the "
                f"same command again: exit {k['rerun_exit']}, {k['samples_after_rerun']} "
                "samples kept"
            )
    if "stop" in r:
        for how, s in r["stop"]["rows"].items():
            con.print(
                f"run stopped by {how}: last datagram {s['last_status']}, |θ̇| "
                f"{s['last_speed']:.3g} rad/s, exit {s['exit']}"
            )
    for m, s in r["first step"].items():
        con.print(
            f"live loop, {m}: first sample after homing {s['first_ms']:.2f} ms, the next 140 "
            f"median {s['median_ms']:.2f} ms, max {s['max_ms']:.2f} ms; a float32 step "
            f"{s['float32_step_ms']:.2f} ms"
        )


if __name__ == "__main__":
    main()
