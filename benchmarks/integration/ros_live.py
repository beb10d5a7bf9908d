"""The same sway through three live pipelines, side by side in one run: `sracomp run` (MVN UDP
stream), the ROS 1 node (roscore, TF) and the ROS 2 node (Jazzy, the bridge's TF tree).

Usage: .venv-ros2/bin/python -m benchmarks.integration.ros_live [--method ours] [--repeat 2]
       [--rate 100] [--take ../shared/fixtures/real/dancer_xsens_positions.csv --rate 60]

Every pipeline streams the ``sway`` preset (or ``--take``, a recording in any format sracomp
reads, resampled to ``--rate`` and written as MVNX for all three, played once) at ``--rate``
Hz into the same controller (the same LiveLoop) with a simulated arm: ``run --simulate``
integrates its commands itself; the ROS nodes drive their simulated drivers and read the
joints back from ``/joint_states``. Each prints ``sracomp summary: {json}`` when stopped;
this script collects it: controller steps per second, arrival → command latency p50 / p99
(the loop's clock), for ROS the torso stamp → command publish latency p50 / p99, the EE error
RMS while running (mm, against the EE pose at homing; the arm as simulated, or for ROS as
read back and advanced by the commands sent since it arrived — what the loop steps from;
``read_back_rms_mm``: from the state exactly as read) and, for ROS, process start → first
command (s). Both simulated drivers publish their joints at ``--driver-hz`` (250 Hz, the ROS 1
driver's default). ROS 1 runs only where ``.venv-ros`` and ``roscore`` exist; ``--only``
picks pipelines. Runs one pipeline at a time (2 shared cores); repeats alternate between them.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common import free_port

ROOT = Path(__file__).resolve().parents[2]
PLAY_S = 14.0
#: Both simulated drivers publish /joint_states at this rate by default (the ROS 1 driver's).
DRIVER_HZ = 250.0


def start(cmd: list[str], env: dict[str, str]) -> subprocess.Popen[str]:
    log = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 - read after the process ends
    proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)  # fmt: skip
    proc.log = log  # type: ignore[attr-defined]
    return proc


def finish(proc: subprocess.Popen[str]) -> str:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    proc.log.seek(0)  # type: ignore[attr-defined]
    return proc.log.read()  # type: ignore[attr-defined]


def summary_of(text: str, what: str) -> dict:
    for line in reversed(text.splitlines()):
        if "sracomp summary: " in line:
            return json.loads(line.split("sracomp summary: ", 1)[1])
    raise SystemExit(f"{what} printed no summary:\n{text[-3000:]}")


def motion(kind: str, mvnx: str | None) -> list[str]:
    """The motion options of xsens-sim (``udp``), ``ros play`` (``ros1``), ``ros2 play``."""
    if mvnx is None:
        return ["--preset", "sway"]
    return ["--recording" if kind == "ros2" else "--mvnx", mvnx]


def take_as_mvnx(path: str, rate: float, folder: str) -> str:
    """The torso of recording ``path`` resampled to ``rate`` Hz, as an MVNX file in ``folder``."""
    from sracomp.io.mvnx import frames_from_trajectory, write_mvnx
    from sracomp.io.recordings import load_recording

    traj, _ = load_recording(path, "T8")
    out = os.path.join(folder, Path(path).stem + ".mvnx")
    with open(out, "w") as f:
        write_mvnx(f, frames_from_trajectory(traj, rate=rate), frame_rate=rate)
    return out


def run_udp(
    py: str, method: str, rate: float, mvnx: str | None = None, driver_hz: float = DRIVER_HZ
) -> dict:
    port = free_port()
    env = dict(os.environ)
    node = start([py, "-m", "sracomp", "run", "--simulate", "--method", method, "--rate",
                  str(rate), "--listen", f"127.0.0.1:{port}", "--stdout"], env)  # fmt: skip
    time.sleep(4.0)
    sim = start([py, "-m", "sracomp", "xsens-sim", *motion("udp", mvnx), "--rate", str(rate),
                 "--to", f"127.0.0.1:{port}", "--duration", str(PLAY_S)], env)  # fmt: skip
    sim.wait(timeout=PLAY_S + 60)
    finish(sim)
    return summary_of(finish(node), "run")


def run_ros2(
    py: str, method: str, rate: float, mvnx: str | None = None, driver_hz: float = DRIVER_HZ
) -> dict:
    from sracomp.ros2.rclio import loopback_env

    env = loopback_env()
    joints_log, steps_log = truth_logs()
    driver = start([py, "-m", "sracomp", "ros2", "driver", "--rate", str(driver_hz),
                    "--joints-log", joints_log], env)  # fmt: skip
    node = start([py, "-m", "sracomp", "ros2", "node", "--method", method, "--rate", str(rate),
                  "--steps-log", steps_log], env)  # fmt: skip
    time.sleep(4.0)
    play = start([py, "-m", "sracomp", "ros2", "play", *motion("ros2", mvnx), "--rate",
                  str(rate), "--duration", str(PLAY_S)], env)  # fmt: skip
    play.wait(timeout=PLAY_S + 60)
    finish(play)
    out = summary_of(finish(node), "the ROS 2 node")
    finish(driver)
    out["driver_truth_rms_mm"] = driver_truth_rms(joints_log, steps_log)
    return out


def truth_logs() -> tuple[str, str]:
    """Paths for a simulated driver's ``joints_log`` and a node's ``steps_log``."""
    logs = tempfile.mkdtemp()
    return os.path.join(logs, "joints.json"), os.path.join(logs, "steps.json")


def driver_truth_rms(joints_log: str, steps_log: str) -> float | None:
    """The EE error RMS (mm) of the simulated driver's own arm at the torso samples' instants
    (:func:`sracomp.evaluation.driver_truth.driver_truth_errors`; both nodes' default arm and
    mount)."""
    from sracomp.errors import SracompError
    from sracomp.evaluation.driver_truth import driver_truth_errors
    from sracomp.kinematics.arm import ArmModel
    from sracomp.kinematics.mount import Mount

    try:
        errs = driver_truth_errors(
            joints_log, steps_log, ArmModel.builtin("gen3lite"), Mount.preset("right")
        )
    except SracompError:
        return None
    return round(1000 * float(np.sqrt(np.mean(np.square(errs)))), 3) if errs.size else None


def run_ros1(
    py: str, method: str, rate: float, mvnx: str | None = None, driver_hz: float = DRIVER_HZ
) -> dict:
    port = free_port(socket.SOCK_STREAM)
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_HOSTNAME="127.0.0.1")
    core = start(["roscore", "-p", str(port)], env)
    time.sleep(3.0)
    joints_log, steps_log = truth_logs()
    driver = start([py, "-m", "sracomp", "ros", "driver", "--rate", str(driver_hz),
                    "--joints-log", joints_log], env)  # fmt: skip
    node = start([py, "-m", "sracomp", "ros", "node", "--method", method, "--rate", str(rate),
                  "--steps-log", steps_log], env)  # fmt: skip
    time.sleep(4.0)
    play = start([py, "-m", "sracomp", "ros", "play", *motion("ros1", mvnx), "--rate",
                  str(rate), "--duration", str(PLAY_S)], env)  # fmt: skip
    play.wait(timeout=PLAY_S + 60)
    finish(play)
    out = summary_of(finish(node), "the ROS 1 node")
    finish(driver)
    finish(core)
    out["driver_truth_rms_mm"] = driver_truth_rms(joints_log, steps_log)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--method", default="ours")
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--rate", type=float, default=100.0, help="torso stream and control rate")
    p.add_argument("--take", help="a recording to stream (once) instead of the sway")
    p.add_argument("--driver-hz", type=float, default=DRIVER_HZ,
                   help="rate of both simulated drivers' /joint_states")  # fmt: skip
    p.add_argument("--only", help="comma-separated pipelines to run: run, ros1, ros2")
    args = p.parse_args()
    pipelines = {"run (MVN UDP)": (run_udp, sys.executable)}
    ros1_py = ROOT / ".venv-ros" / "bin" / "python"
    if ros1_py.exists() and shutil.which("roscore"):
        pipelines["ROS 1 node"] = (run_ros1, str(ros1_py))
    pipelines["ROS 2 node"] = (run_ros2, sys.executable)
    if args.only:
        keep = {"run": "run (MVN UDP)", "ros1": "ROS 1 node", "ros2": "ROS 2 node"}
        chosen = {keep[k.strip()] for k in args.only.split(",")}
        pipelines = {k: v for k, v in pipelines.items() if k in chosen}
    results: dict[str, list[dict]] = {name: [] for name in pipelines}
    mvnx = take_as_mvnx(args.take, args.rate, tempfile.mkdtemp()) if args.take else None
    for rep in range(args.repeat):
        for name, (fn, py) in pipelines.items():
            print(f"[{rep + 1}/{args.repeat}] {name} …", flush=True)
            results[name].append(fn(py, args.method, args.rate, mvnx, args.driver_hz))
    keys = ["steps_per_s", "latency_p50_ms", "latency_p99_ms", "stamp_to_command_p50_ms",
            "stamp_to_command_p99_ms", "ee_rms_mm", "read_back_rms_mm", "driver_truth_rms_mm",
            "held_rms_mm", "first_command_s"]  # fmt: skip
    print(
        f"\n{args.take or 'sway'}, {args.method}, {args.rate:g} Hz, drivers' joint states "
        f"{args.driver_hz:g} Hz, {args.repeat} run(s) each (values of each run, separated by /)"
    )
    print("| pipeline | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for name, runs in results.items():
        cells = [" / ".join("–" if r.get(k) is None else f"{r[k]:g}" for r in runs) for k in keys]
        print(f"| {name} | " + " | ".join(cells) + " |")
    base = [r["ee_rms_mm"] for r in results.get("run (MVN UDP)", [])
            if r.get("ee_rms_mm") is not None]  # fmt: skip
    for key, what in (("driver_truth_rms_mm", "the driver's own arm"),
                      ("ee_rms_mm", "the node's estimate")):  # fmt: skip
        for name, runs in results.items():
            if name == "run (MVN UDP)":
                continue
            ee = [r[key] for r in runs if r.get(key) is not None]
            if base and ee:
                ratio = (sum(ee) / len(ee)) / (sum(base) / len(base))
                print(f"{name}: EE RMS ({what}) {ratio:.2f}× that of run (mean of the runs)")


if __name__ == "__main__":
    main()
