"""The ``controller`` class of ``benchmarks/robustness/faults.py`` (issue 35): the ROS 2 node
and the velocity controller it commands, as ros2_control runs it (a node named
``forward_velocity_controller`` with a ``joints`` parameter), independent of sracomp.

Cases: the controller lists the arm's joints in another order, up from the start or 2 s after
the node; the right controller coming up 2 s late; no controller at all for 6 s. Torso samples
(the ``lr`` preset) and joint states (the simulated driver, on another command topic) flow all
along. Handled: no non-zero command before the controller answered, none ever to a wrong one
(the node then exits 2 in one line), compensation once the right one answered.

Needs rclpy: ``.venv-ros2/bin/python -m benchmarks.robustness.faults`` (skipped elsewhere).
DDS stays on loopback, in a domain of this run's own.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

CASES = ("other order, up at start", "other order, up 2 s late", "right controller 2 s late",
         "no controller for 6 s")  # fmt: skip


def _env() -> dict[str, str]:
    from sracomp.ros2.rclio import loopback_env

    env = loopback_env()
    env.setdefault("ROS_DOMAIN_ID", str(1 + (os.getpid() + 50) % 100))  # 1-100: Linux DDS ports
    return env


def _ros2(env: dict[str, str], *args: str) -> subprocess.Popen:
    log = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 - lives as long as the process
    proc = subprocess.Popen([sys.executable, "-m", "sracomp", "ros2", *args], env=env,
                            stdout=log, stderr=subprocess.STDOUT, text=True)  # fmt: skip
    proc.log = log  # type: ignore[attr-defined]
    return proc


def _text(proc: subprocess.Popen) -> str:
    proc.log.seek(0)  # type: ignore[attr-defined]
    return proc.log.read()  # type: ignore[attr-defined]


def _stop(*procs: subprocess.Popen) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(2)
    for p in procs:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()


def run_controller() -> dict:
    """Every case of :data:`CASES` (module docstring); skipped without rclpy."""
    try:
        import rclpy
        from rclpy.parameter import Parameter
        from std_msgs.msg import Float64MultiArray
    except ImportError:
        return {"tried": 0, "mishandled": 0, "rows": {},
                "skipped": "rclpy not installed: run with .venv-ros2/bin/python"}  # fmt: skip
    from sracomp.kinematics.arm import ArmModel
    from sracomp.ros2.rclio import BackgroundSpin

    env = _env()
    os.environ.update(env)
    rclpy.init()
    node = rclpy.create_node("sracomp_faults")
    lock = threading.Lock()
    got: list[tuple[float, bool]] = []

    def on_command(msg: Float64MultiArray) -> None:
        with lock:
            got.append((time.monotonic(), bool(np.any(np.asarray(msg.data)))))

    node.create_subscription(Float64MultiArray, "/forward_velocity_controller/commands",
                             on_command, 100)  # fmt: skip
    spin = BackgroundSpin(node)
    names = list(ArmModel.builtin("gen3lite").joint_names)
    rows = {}
    try:
        for case in CASES:
            with lock:
                got.clear()
            driver = _ros2(env, "driver", "--command-topic", "/other/commands")
            sracomp = _ros2(env, "node", "--method", "ours", "--still-time", "0.3")
            player = _ros2(env, "play", "--preset", "lr", "--loop")
            late = 0.0 if case.endswith("at start") else (6.0 if "no controller" in case else 2.0)
            time.sleep(late + (3.0 if late == 0.0 else 0.0))
            up_at = time.monotonic()
            fake = None
            if "no controller" not in case:
                joints = names if case.startswith("right") else names[::-1]
                fake = rclpy.create_node("forward_velocity_controller", parameter_overrides=[
                    Parameter("joints", Parameter.Type.STRING_ARRAY, joints),
                    Parameter("interface_name", Parameter.Type.STRING, "velocity"),
                ], automatically_declare_parameters_from_overrides=True)  # fmt: skip
                spin.executor.add_node(fake)
            if case.startswith("other"):
                with contextlib.suppress(subprocess.TimeoutExpired):  # judged below
                    sracomp.wait(timeout=60)
            else:
                time.sleep(6.0)
            _stop(sracomp, player, driver)
            if fake is not None:
                spin.executor.remove_node(fake)
                fake.destroy_node()
            with lock:
                before = sum(moving for t, moving in got if t < up_at)
                after = sum(moving for t, moving in got if t >= up_at)
            text = _text(sracomp)
            if case.startswith("other"):
                ok = before == 0 and after == 0 and sracomp.returncode == 2
                ok = ok and "differ from the URDF's" in text and "Traceback" not in text
            elif case.startswith("right"):
                ok = before == 0 and after > 0
            else:
                ok = before == 0 and after == 0 and "Traceback" not in text
            rows[case] = {"nonzero_before_answer": before, "nonzero_after": after,
                          "exit": sracomp.returncode, "handled": bool(ok)}  # fmt: skip
    finally:
        spin.close()  # destroys the node and shuts rclpy down
    return {"tried": len(rows), "mishandled": sum(not r["handled"] for r in rows.values()),
            "rows": rows}  # fmt: skip
