"""Shared fixtures: the built-in arms, mounts and setups are built once per session."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from sracomp.app.setup import Setup
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.motion.trajectory import TorsoSample

SHARED = Path(__file__).resolve().parents[1].parent / "shared"

# MuJoCo fixes its OpenGL backend when first imported: headless EGL unless there is a display.
if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(autouse=True, scope="session")
def _posture_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """The tests' posture cache lives in a temporary folder, never in the user's home."""
    os.environ["SRACOMP_CACHE"] = str(tmp_path_factory.mktemp("sracomp-cache"))


@pytest.fixture(scope="session")
def gen3lite() -> ArmModel:
    return ArmModel.builtin("gen3lite")


@pytest.fixture(scope="session")
def panda() -> ArmModel:
    return ArmModel.builtin("panda")


@pytest.fixture(scope="session")
def right_mount() -> Mount:
    return Mount.preset("right")


@pytest.fixture(scope="session")
def setup(gen3lite, right_mount) -> Setup:
    return Setup.create(gen3lite, right_mount)


@pytest.fixture(scope="session")
def setup_no_accel(setup) -> Setup:
    """The default setup with acceleration limits off (the paper's commands): for tests of
    one step's maths or of an immediate zero, which the acceleration limit would shape."""
    import dataclasses

    from sracomp.compensation.controller import ControllerConfig

    return dataclasses.replace(setup, controller=ControllerConfig(acceleration_limits=False),
                               pinned=frozenset({"acceleration_limits"}))  # fmt: skip


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def random_q(arm: ArmModel, rng: np.random.Generator) -> np.ndarray:
    lo = np.maximum(arm.limits.lower, -np.pi)
    hi = np.minimum(arm.limits.upper, np.pi)
    return rng.uniform(lo, hi)


# ---------------------------------------------------------------- subprocess helpers
def free_port() -> int:
    """A free UDP port on the loopback interface."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sracomp(*args: str, **popen: object) -> subprocess.Popen:
    """``python -m sracomp args`` as a child process, text pipes for stdout and stderr."""
    return subprocess.Popen(
        [sys.executable, "-m", "sracomp", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **popen,
    )


def wait_for_line(proc, marker: str, timeout: float = 60.0) -> str:
    """Read ``proc``'s stderr until a line contains ``marker`` (the process is ready then);
    returns what was read. A watchdog kills the process if the line never comes."""
    timer = threading.Timer(timeout, proc.kill)
    timer.start()
    seen = ""
    try:
        for line in proc.stderr:
            seen += line
            if marker in line:
                return seen
    finally:
        timer.cancel()
    raise AssertionError(f"{marker!r} never printed; stderr: {seen}")


def wait_until(ready, what: str, timeout: float = 60.0) -> float:
    """Poll ``ready()`` until true (seconds waited); fail naming ``what`` after ``timeout``."""
    import time

    start = time.monotonic()
    while not ready():
        if time.monotonic() - start > timeout:
            pytest.fail(f"no {what} within {timeout:g} s")
        time.sleep(0.05)
    return time.monotonic() - start


#: Processes started by :func:`logged`; whatever a test leaves running (it failed before
#: stopping them) is stopped after it, so that no node outlives its test.
_SPAWNED: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def _reap_children():
    yield
    while _SPAWNED:
        proc = _SPAWNED.pop()
        if proc.poll() is None:
            proc.send_signal(2)  # SIGINT: a node still sends its zero
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def logged(*args: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    """``python -m sracomp args`` with its output in a file (a full pipe would block a node's
    logging); :func:`output` reads it."""
    import tempfile

    log = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 - lives as long as the process
    proc = subprocess.Popen([sys.executable, "-m", "sracomp", *args], env=env, stdout=log,
                            stderr=subprocess.STDOUT, text=True)  # fmt: skip
    proc.log = log
    _SPAWNED.append(proc)
    return proc


def output(proc: subprocess.Popen) -> str:
    """All that a :func:`logged` process printed so far."""
    proc.log.seek(0)
    return proc.log.read()


def stop_cleanly(*procs: subprocess.Popen, sig: int = 2) -> None:
    """Send ``sig`` (SIGINT); each process must then exit with status 0 and no traceback
    within 30 s."""
    for proc in procs:
        proc.send_signal(sig)
    for proc in procs:
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail(f"{proc.args[3:5]} did not stop on signal {sig}:\n{output(proc)[-3000:]}")
        text = output(proc)
        assert proc.returncode == 0, text[-3000:]
        assert "Traceback" not in text, text[-3000:]


def held_rms(ee, torso, running) -> tuple[float, float]:
    """From EE and torso positions sampled in the world while a live loop ran (and whether it
    was RUNNING at each sample): the EE's RMS drift from where it was half a second (25 samples
    at 50 Hz) after homing, and the torso's over the same samples — what the EE would have
    done riding the body (m). Fails when the loop never ran."""
    ee, torso, running = np.array(ee), np.array(torso), np.array(running)
    assert running.any(), "the loop never reached RUNNING"
    start = int(np.argmax(running)) + 25
    err = np.linalg.norm(ee[start:] - ee[start], axis=1)
    none = np.linalg.norm(torso[start:] - torso[start], axis=1)
    return float(np.sqrt(np.mean(err**2))), float(np.sqrt(np.mean(none**2)))


def latest_stop(speed: float, timeout: float, rate: float, accel: float = 5.0) -> float:
    """The latest a live loop's zero may come after its last valid sample (s), from a command
    of ``speed`` (rad/s, its fastest joint) braked at ``accel`` (rad/s²; the Gen3 lite's) one
    period (1/``rate``) at a time: the ramp of n = ⌈speed / (accel / rate)⌉ commands starts
    early enough to end by ``timeout``, but not before half of it — plus one period for the
    loop to wake."""
    n = max(1, math.ceil(speed / (accel / rate) - 1e-9))
    start = max(timeout - (n - 1) / rate, timeout / 2)
    return start + (n - 1) / rate + 1 / rate


class Constant:
    """A solver that asks for the same command at every step (set as a controller's
    ``solver``: the step's shaping, clearance and limits then act on a known command)."""

    def __init__(self, u: np.ndarray) -> None:
        self.u = np.asarray(u, dtype=float)

    def reset(self) -> None:
        pass

    def solve(self, task) -> np.ndarray:
        return self.u.copy()


def still(t: float) -> TorsoSample:
    """A torso standing still at (0, 0, 1.3) m, identity orientation, at time ``t`` (s)."""
    return TorsoSample(t, np.array([0.0, 0.0, 1.3]), np.array([1.0, 0.0, 0.0, 0.0]))
