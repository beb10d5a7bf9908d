"""ROS 1 integration with a real roscore: TF player → compensation node → simulated driver.

Runs where Debian's rospy is importable (``make test`` runs it in .venv-ros); skipped elsewhere.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest

from conftest import held_rms, latest_stop, logged, output, stop_cleanly, wait_until

pytestmark = pytest.mark.ros
rospy = pytest.importorskip("rospy")

TIMEOUT = 0.1
RATE = 120.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def master():
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_HOSTNAME="127.0.0.1")
    proc = subprocess.Popen(
        ["roscore", "-p", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    import rosgraph

    os.environ.update(ROS_MASTER_URI=env["ROS_MASTER_URI"], ROS_HOSTNAME="127.0.0.1")
    for _ in range(100):
        if rosgraph.is_master_online(env["ROS_MASTER_URI"]):
            break
        time.sleep(0.1)
    else:
        proc.kill()
        pytest.fail("roscore did not come up")
    rospy.init_node("sracomp_test", anonymous=True, disable_signals=True)  # once per process
    yield env
    rospy.signal_shutdown("tests done")
    os.killpg(proc.pid, signal.SIGINT)
    proc.wait(timeout=20)


def sracomp(env, *args):
    """A ``sracomp ros`` process, its output in a file."""
    return logged("ros", *args, env=env)


def stop(*procs) -> None:
    stop_cleanly(*procs)


def test_tf_player_node_and_driver(master, tmp_path):
    import tf2_ros
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray

    driver = sracomp(master, "driver")
    session = tmp_path / "session.csv"
    node = sracomp(
        master, "node", "--method", "ours", "--still-time", "1.0", "--timeout", str(TIMEOUT),
        "--session", str(session), "--session-tracker-frame", "tool_frame",
    )  # fmt: skip
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)
    commands: list[tuple[float, float]] = []  # arrival, the command's fastest joint (rad/s)
    status: dict[str, str] = {}
    rospy.Subscriber(
        "/joint_group_velocity_controller/command",
        Float64MultiArray,
        lambda m: commands.append((time.monotonic(), max(map(abs, m.data), default=0.0))),
    )
    rospy.Subscriber(
        "/sracomp/status",
        DiagnosticArray,
        lambda m: status.update({kv.key: kv.value for kv in m.status[0].values}),
    )
    wait_until(lambda: status, "the node's first status")  # up and subscribed
    player = sracomp(master, "play", "--preset", "sway", "--duration", "11")
    ee, torso, running = [], [], []
    last_tf = None
    while player.poll() is None:
        try:
            e = buffer.lookup_transform("world", "tool_frame", rospy.Time(0))
            b = buffer.lookup_transform("world", "skeleton_t8", rospy.Time(0))
        except tf2_ros.TransformException:
            time.sleep(0.02)
            continue
        last_tf = time.monotonic()
        ee.append([e.transform.translation.x, e.transform.translation.y, e.transform.translation.z])
        torso.append(
            [b.transform.translation.x, b.transform.translation.y, b.transform.translation.z]
        )
        running.append(status.get("state") == "RUNNING")
        time.sleep(0.02)
    stopped = time.monotonic()
    time.sleep(1.0)
    assert player.returncode == 0, output(player)
    assert any(running), f"the node never ran: {status}"
    rms_err, rms_none = held_rms(ee, torso, running)
    assert rms_none > 0.01
    assert rms_err < 0.2 * rms_none
    # the watchdog: the first zero command after the stream stopped, at most a period late
    assert last_tf is not None
    zeros = [t for t, speed in commands if not speed and t > stopped - 0.5]
    moving = [t for t, speed in commands if speed]
    assert zeros and moving
    last_moving = max(moving)
    first_zero = min(t for t in zeros if t > last_moving)
    seen = first_zero - last_moving  # as this (busy) process received them
    time.sleep(0.6)  # one more status message
    node_reaction = float(status["stale_reaction_ms"]) / 1000.0  # measured by the node itself
    # the stop for missing input ends in its zero by the timeout, or — from a speed its ramp
    # cannot shed in half of it — as soon as the acceleration limit allows
    # (the command in force when the stream stopped: the fastest of the ramp's last 0.5 s)
    speed = max(v for t, v in commands if last_moving - 0.5 < t <= last_moving)
    assert TIMEOUT - 0.002 <= node_reaction <= latest_stop(speed, TIMEOUT, RATE)
    assert seen < 1.0
    latency = float(status["latency_stamp_to_command_ms"])
    print(
        f"\nROS loop: EE error RMS {1000 * rms_err:.2f} mm on TF vs {1000 * rms_none:.1f} mm "
        f"riding the body; TF stamp → command publish {latency:.2f} ms; zero command "
        f"{1000 * node_reaction:.0f} ms after the last valid sample (node's clock), "
        f"{1000 * seen:.0f} ms as received here"
    )
    stop(node, driver)
    # the calibration session the node recorded: torso from TF, joints from /joint_states,
    # and — the EE's TF standing in for an optical tracker — the tracker columns. The sway
    # only translates the torso, so the tracker procedure can find the mount's rotation but not
    # its lever arm, and must say so; what it reports must cover the truth (the simulated
    # driver's right-shoulder preset), started from a wrong guess.
    from sracomp.io.session_csv import read_session_csv
    from sracomp.kinematics.arm import ArmModel
    from sracomp.kinematics.mount import Mount
    from sracomp.kinematics.mount_fit import calibrate_mount
    from sracomp.spatial import rotation_angle_between

    arm = ArmModel.builtin("gen3lite")
    data = read_session_csv(session, arm.joint_names)
    assert len(data.t) > 500 and np.ptp(data.q, axis=0).max() > 0.01  # the arm moved
    assert data.tracked is not None
    ee_b = np.array([arm.fk(q)[0] for q in data.q])
    truth = Mount.preset("right")
    start = Mount(truth.p_hb + [0.01, -0.01, 0.01], truth.r_hb)
    fit = calibrate_mount(data.t, data.p_h, data.q_h, ee_b, start, data.tracked)
    angle = rotation_angle_between(fit.mount.r_hb, truth.r_hb)
    print(
        f"ROS session: {len(data.t)} samples; tracker calibration: rotation off by "
        f"{np.degrees(angle):.3f}° (± {np.degrees(fit.std[3:].max()):.3f}°), poorly observed "
        f"{fit.poorly_observed}"
    )
    assert {"x", "y", "z"} <= set(fit.poorly_observed)
    assert np.all(np.abs(fit.mount.p_hb - truth.p_hb) <= 4 * fit.std[:3])
    # the fit's σ is statistical; the rows' streams are a few ms apart — the joints at the
    # torso sample's arrival (1–2 ms after its stamp), the stand-in tracker at TF's latest
    # common time (up to one 10 ms torso period before) — which on the sway biases the rotation
    # by about a tenth of a degree (measured 0.12–0.14° ± 0.035°; 0.18–0.25° when the rows took
    # the joints as read, up to 4 ms old): allowed as a fixed 0.1° beyond 4σ
    assert angle <= 4 * fit.std[3:].max() + np.radians(0.1)


def test_launch_file_runs_the_whole_loop(master):
    """The launch file of the package in ros/: TF player + node + simulated arm, no hardware."""
    from pathlib import Path

    from diagnostic_msgs.msg import DiagnosticArray

    root = Path(__file__).resolve().parents[1]
    env = dict(master)
    env["ROS_PACKAGE_PATH"] = f"{root / 'ros'}:{env.get('ROS_PACKAGE_PATH', '')}"
    env["PATH"] = f"{Path(sys.executable).parent}:{env['PATH']}"  # python3 = this interpreter
    log = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 - lives as long as the process
    proc = subprocess.Popen(
        [
            "roslaunch",
            "--wait",
            "sracomp",
            "sracomp.launch",
            "play:=true",
            "sim_arm:=true",
            "preset:=sway",
            "method:=rjm",
        ],
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    states: list[str] = []
    sub = rospy.Subscriber(
        "/sracomp/status", DiagnosticArray, lambda m: states.append(m.status[0].message)
    )
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and "RUNNING" not in states:
        time.sleep(0.2)
    sub.unregister()
    os.killpg(proc.pid, signal.SIGINT)
    proc.wait(timeout=30)
    log.seek(0)
    out = log.read()
    assert "RUNNING" in states, out[-3000:]
    assert "Traceback" not in out, out[-3000:]


def test_link_states_source(master):
    """The torso from /xsens/link_states (message classes generated at run time)."""
    from diagnostic_msgs.msg import DiagnosticArray

    node = sracomp(
        master,
        "node",
        "--source",
        "link_states",
        "--method",
        "rjm",
        "--command-topic",
        "/ls_test/command",
    )
    driver = sracomp(master, "driver", "--command-topic", "/ls_test/command")
    states: list[str] = []
    sub = rospy.Subscriber(
        "/sracomp/status", DiagnosticArray, lambda m: states.append(m.status[0].message)
    )
    wait_until(lambda: states, "the node's first status")
    player = sracomp(master, "play", "--preset", "lr", "--duration", "6", "--link-states")
    assert player.wait(timeout=60) == 0, output(player)
    sub.unregister()
    stop(node, driver)
    assert "RUNNING" in states


def test_pose_source_and_the_controllers_joints(master):
    """The torso from a geometry_msgs/PoseStamped topic (as in ROS 2); a ros_control controller
    whose joints differ from the URDF's (on the parameter server) is never commanded."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import Float64MultiArray

    topic = "/pose_test_controller/command"
    driver = sracomp(master, "driver", "--command-topic", topic)
    node = sracomp(master, "node", "--source", "pose", "--pose-topic", "/pose_test/torso",
                   "--command-topic", topic, "--method", "rjm")  # fmt: skip
    states: list[str] = []
    sub = rospy.Subscriber(
        "/sracomp/status", DiagnosticArray, lambda m: states.append(m.status[0].message)
    )
    pub = rospy.Publisher("/pose_test/torso", PoseStamped, queue_size=10)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 40.0 and "RUNNING" not in states:
        msg = PoseStamped()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = "world"
        msg.pose.position.z = 1.3  # a wearer standing still: homed, then compensating
        msg.pose.orientation.w = 1.0
        pub.publish(msg)
        time.sleep(1 / 60)
    sub.unregister()
    stop(node, driver)
    assert "RUNNING" in states, output(node)
    assert "the controller's joints match the URDF's" in output(node)

    # a controller with the joints in another order, its parameters set 4 s after the node
    # started: the node waits (commanding nothing), then refuses
    names = rospy.get_param(f"{topic.rsplit('/', 1)[0]}/joints")
    commands: list[float] = []
    rospy.Subscriber("/wrong_controller/command", Float64MultiArray,
                     lambda m: commands.append(max(map(abs, m.data), default=0.0)))  # fmt: skip
    wrong = sracomp(master, "node", "--command-topic", "/wrong_controller/command")
    time.sleep(4.0)
    assert wrong.poll() is None and not commands, output(wrong)
    rospy.set_param("/wrong_controller/joints", names[::-1])  # the joints first: judged on them
    rospy.set_param("/wrong_controller/type", "velocity_controllers/JointGroupVelocityController")
    assert wrong.wait(timeout=60) == 2, output(wrong)
    assert "differ from the URDF's" in output(wrong)
    assert not any(commands)
    # a topic that is no controller's, and no controller_joints: refused at once
    nowhere = sracomp(master, "node", "--command-topic", "/cmd_vel")
    assert nowhere.wait(timeout=60) == 2 and "is not a controller's /command" in output(nowhere)
