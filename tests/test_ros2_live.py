"""ROS 2 Jazzy integration with real rclpy: bridge player → compensation node → simulated driver.

Runs where rclpy and the message packages built from ros2/msgs import (``make test`` runs it in
.venv-ros2); skipped elsewhere. DDS stays on the loopback interface (rclio.loopback_env).
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

pytestmark = pytest.mark.ros2
rclpy = pytest.importorskip("rclpy")
pytest.importorskip("tf2_msgs.msg")
pytest.importorskip("xsens_mvn_msgs.msg")

from conftest import held_rms, latest_stop, logged, output, stop_cleanly, wait_until  # noqa: E402
from sracomp.ros2.rclio import loopback_env  # noqa: E402

ENV = loopback_env()
# a DDS domain of this run's own: another ROS 2 system on the machine (domain 0, or another
# test run) can neither see these nodes nor be seen by them
ENV.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ.update(ENV)  # this process's participant too
TIMEOUT = 0.1
RATE = 120.0
#: tf2_msgs/msg/TFMessage's type hash in ROS 2 Jazzy, as the real package's publishers announce
#: it (e.g. in `ros2 topic info -v /tf` and in the Zenoh bridge's liveliness tokens).
JAZZY_TFMESSAGE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"


class Listener:
    """The test's own node: commands, status, TF (the EE in the world) and joint states."""

    def __init__(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import DurabilityPolicy, QoSProfile
        from std_msgs.msg import Float64MultiArray
        from tf2_msgs.msg import TFMessage

        from sracomp.io.tftree import TfTree
        from sracomp.ros2.cdr import tf_links
        from sracomp.ros2.rclio import BackgroundSpin

        rclpy.init()
        self.node = rclpy.create_node("sracomp_test")
        self.lock = threading.Lock()
        self.commands: list[tuple[float, np.ndarray]] = []
        self.status: dict[str, str] = {}
        self.states: list[str] = []
        self.tree = TfTree(tolerance=math.inf)  # the latest of every link, as tf2's Time(0)

        def on_tf(data, static=False):  # raw bytes: this process must keep up with the flood
            with self.lock:
                for parent, child, stamp, p, q in tf_links(data):
                    self.tree.update(parent, child, stamp, p, q, static)

        def on_command(msg):
            with self.lock:
                self.commands.append((time.monotonic(), np.array(msg.data)))

        def on_status(msg):
            with self.lock:
                self.status = {kv.key: kv.value for kv in msg.status[0].values}
                self.states.append(msg.status[0].message)

        static = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.subs = [
            self.node.create_subscription(TFMessage, "/tf", on_tf, 200, raw=True),
            self.node.create_subscription(
                TFMessage, "/tf_static", lambda m: on_tf(m, True), static, raw=True
            ),
            self.node.create_subscription(
                Float64MultiArray, "/forward_velocity_controller/commands", on_command, 100
            ),
            self.node.create_subscription(DiagnosticArray, "/sracomp/status", on_status, 10),
        ]
        self.spin = BackgroundSpin(self.node)

    def lookup(self, frame: str):
        with self.lock:
            return self.tree.lookup("world", frame)

    def reset(self) -> None:
        with self.lock:
            self.commands.clear()
            self.status = {}
            self.states.clear()


@pytest.fixture(scope="module")
def listener():
    lis = Listener()
    yield lis
    lis.spin.close()


def sracomp(*args):
    """A ``sracomp ros2`` process, DDS on loopback, its output in a file."""
    return logged("ros2", *args, env=ENV)


def stop(*procs, sig=signal.SIGINT) -> None:
    stop_cleanly(*procs, sig=sig)


def test_built_message_types_have_the_real_type_hashes(listener):
    """tf2_msgs/TFMessage, TF2Error and xsens_mvn_msgs/LinkStateArray as built from ros2/msgs:
    the hash a live publisher announces equals the one computed (by rosbags, independently of
    rosidl) from the published definitions — for tf2_msgs rosbags' own copy of the Jazzy
    package's — and TFMessage's equals the real Jazzy package's; the service and the action
    of tf2_msgs are there too."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    from tf2_msgs.action import LookupTransform
    from tf2_msgs.msg import TF2Error, TFMessage
    from tf2_msgs.srv import FrameGraph
    from xsens_mvn_msgs.msg import LinkStateArray

    assert FrameGraph.Response().frame_yaml == "" and LookupTransform.Goal().advanced is False
    store = get_typestore(Stores.ROS2_JAZZY)
    root = os.path.join(os.path.dirname(__file__), "..", "ros2", "msgs", "xsens_mvn_msgs", "msg")
    for name in ("LinkState", "LinkStateArray"):
        with open(os.path.join(root, f"{name}.msg")) as f:
            store.register(get_types_from_msg(f.read(), f"xsens_mvn_msgs/msg/{name}"))
    node = listener.node
    pubs = {"/hash_tf": node.create_publisher(TFMessage, "/hash_tf", 1),
            "/hash_err": node.create_publisher(TF2Error, "/hash_err", 1),
            "/hash_ls": node.create_publisher(LinkStateArray, "/hash_ls", 1)}  # fmt: skip
    try:
        announced = {}
        for topic in pubs:
            (info,) = node.get_publishers_info_by_topic(topic)
            announced[topic] = str(info.topic_type_hash)
    finally:
        for pub in pubs.values():
            node.destroy_publisher(pub)
    assert announced["/hash_tf"] == store.hash_rihs01("tf2_msgs/msg/TFMessage")
    assert announced["/hash_tf"] == JAZZY_TFMESSAGE_HASH
    # TF2Error: rosbags' Jazzy store carries the real package's definition
    assert announced["/hash_err"] == store.hash_rihs01("tf2_msgs/msg/TF2Error")
    assert announced["/hash_ls"] == store.hash_rihs01("xsens_mvn_msgs/msg/LinkStateArray")
    print(f"\ntype hashes: TFMessage {announced['/hash_tf']}, TF2Error "
          f"{announced['/hash_err']}, LinkStateArray {announced['/hash_ls']}")  # fmt: skip


def test_player_node_and_driver(listener, tmp_path):
    """Sway through the bridge-shaped TF tree: the EE held in the world, the zero command one
    timeout after the stream ends, the session recorded as MCAP and replayed by `replay`."""
    from sracomp.evaluation.driver_truth import driver_truth_errors
    from sracomp.kinematics.arm import ArmModel
    from sracomp.kinematics.mount import Mount

    listener.reset()
    ee_frame = ArmModel.builtin("gen3lite").ee_frame
    bag = tmp_path / "session"
    capture = _capture_off_loopback(tmp_path)
    recorder = sracomp("record", "--out", str(bag))
    joints_log, steps_log = tmp_path / "joints.json", tmp_path / "steps.json"
    driver = sracomp("driver", "--rate", "250", "--joints-log", str(joints_log))  # default 1 kHz
    t_start = time.monotonic()
    session = tmp_path / "session.csv"
    node = sracomp("node", "--method", "ours", "--timeout", str(TIMEOUT), "--rate", str(RATE),
                   "--steps-log", str(steps_log), "--session", str(session),
                   "--session-tracker-frame", ee_frame)  # fmt: skip
    wait_until(lambda: listener.commands, "a first command from the node")
    first_command = time.monotonic() - t_start
    wait_until(lambda: listener.status, "status from the node")
    player = sracomp("play", "--preset", "sway", "--duration", "11")
    ee, torso, running = [], [], []
    while player.poll() is None:
        e, b = listener.lookup(ee_frame), listener.lookup("skeleton_t8")
        if e is None or b is None:
            time.sleep(0.02)
            continue
        ee.append(e[1])
        torso.append(b[1])
        running.append(listener.status.get("state") == "RUNNING")
        time.sleep(0.02)
    stopped = time.monotonic()
    time.sleep(1.0)
    assert player.returncode == 0, output(player)
    assert any(running), f"the node never ran: {listener.status}\n{output(node)[-3000:]}"
    rms_err, rms_none = held_rms(ee, torso, running)
    assert rms_none > 0.01
    assert rms_err < 0.2 * rms_none
    with listener.lock:
        commands = list(listener.commands)
        status = dict(listener.status)
    moving = [t for t, c in commands if np.any(c)]
    zeros = [t for t, c in commands if not np.any(c) and t > stopped - 0.5]
    assert moving and zeros
    assert all(np.all(np.isfinite(c)) for _, c in commands)
    last_moving = max(moving)
    assert any(t > last_moving for t in zeros)
    node_reaction = float(status["stale_reaction_ms"]) / 1000.0  # measured by the node itself
    # the stop for missing input ends in its zero by the timeout, or — from a speed its ramp
    # cannot shed in half of it — as soon as the acceleration limit allows
    # (the command in force when the stream stopped: the fastest of the ramp's last 0.5 s)
    speed = max(
        float(np.max(np.abs(c))) for t, c in commands if last_moving - 0.5 < t <= last_moving
    )
    assert TIMEOUT - 0.002 <= node_reaction <= latest_stop(speed, TIMEOUT, RATE) + 0.02
    stop(node, driver)
    assert "the controller's joints match the URDF's" in output(node)  # asked the driver's
    # the calibration session it recorded, as the ROS 1 node does: torso from TF, the joints
    # at each sample's arrival, the EE's TF standing in for a tracker
    from sracomp.io.session_csv import read_session_csv

    data = read_session_csv(session, ArmModel.builtin("gen3lite").joint_names)
    assert len(data.t) > 500 and np.ptp(data.q, axis=0).max() > 0.01  # the arm moved
    assert data.tracked is not None and np.all(np.isfinite(data.tracked[-100:]))
    # the driver's own arm at the torso samples' instants, from its log of every tick
    truth = driver_truth_errors(str(joints_log), str(steps_log), ArmModel.builtin("gen3lite"),
                                Mount.preset("right"))  # fmt: skip
    assert truth.size > 300  # most of the 11 s at 100 Hz
    truth_rms = float(np.sqrt(np.mean(truth**2)))
    assert truth_rms < 0.2 * rms_none
    stop(recorder)
    packets = capture()
    # the recorded session: replay reads its TF tree by default
    out = tmp_path / "replayed"
    replay = subprocess.run(
        [sys.executable, "-m", "sracomp", "replay", str(bag), "--method", "ours", "--out",
         str(out), "--no-figure"],
        env=ENV, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert replay.returncode == 0, replay.stdout[-2000:] + replay.stderr[-2000:]
    assert "torso from TF world → skeleton_t8" in replay.stdout + replay.stderr
    rate = len(moving) / (max(moving) - min(moving))
    print(
        f"\nROS 2 loop: EE error RMS {1000 * rms_err:.2f} mm on TF vs {1000 * rms_none:.1f} mm "
        f"riding the body; commands {rate:.0f} Hz while compensating; TF stamp → command "
        f"p50 {status['latency_p50_ms']} ms, p99 {status['latency_p99_ms']} ms; zero command "
        f"{1000 * node_reaction:.0f} ms after the last valid sample; node start → first command "
        f"{first_command:.1f} s; UDP packets not to 127.0.0.1: {packets}; the driver's own arm "
        f"{1000 * truth_rms:.3f} mm RMS at the torso samples' instants"
    )
    if packets is not None:
        assert packets == 0


def _capture_off_loopback(tmp_path):
    """Count UDP packets to any address but 127.0.0.1 on every interface while the test runs
    (tcpdump, as root); returns a function that stops the capture and gives the count (None
    where tcpdump cannot run)."""
    if shutil.which("tcpdump") is None or os.geteuid() != 0:
        return lambda: None
    log = tmp_path / "tcpdump.txt"
    with open(log, "w") as f:
        proc = subprocess.Popen(["tcpdump", "-i", "any", "-n", "-q", "-l", "udp and not dst host "
                                 "127.0.0.1"], stdout=f, stderr=subprocess.DEVNULL)  # fmt: skip
    time.sleep(1.0)

    def finish():
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=10)
        return sum(1 for line in log.read_text().splitlines() if " IP" in line)

    return finish


def _publish_torso(node, samples):
    """Publish ``samples`` [(stamp offset s, p, q)] on /link_states at 100 Hz, stamped with the
    ROS clock plus the offset."""
    from xsens_mvn_msgs.msg import LinkState, LinkStateArray

    from sracomp.ros2.rclio import set_quat, set_vec, stamp_msg

    pub = node.create_publisher(LinkStateArray, "/link_states", 10)
    try:
        for offset, p, q in samples:
            now = node.get_clock().now().nanoseconds * 1e-9
            s = LinkState()
            s.header.stamp, s.header.frame_id = stamp_msg(now + offset), "skeleton_t8"
            set_vec(s.pose.position, p)
            set_quat(s.pose.orientation, q)
            msg = LinkStateArray(states=[s])
            msg.header.stamp, msg.header.frame_id = s.header.stamp, "world"
            pub.publish(msg)
            time.sleep(0.01)
    finally:
        node.destroy_publisher(pub)


def test_link_states_with_a_nan_and_a_future_stamp(listener):
    """LinkStateArray source: a NaN pose and a sample stamped 10⁶ s ahead are never followed;
    the samples after them are (the node stays RUNNING and keeps the EE still)."""
    listener.reset()
    driver = sracomp("driver")
    node = sracomp("node", "--source", "link_states", "--method", "rjm")
    wait_until(lambda: listener.status, "status from the node")
    p0, q0 = np.array([0.0, 0.0, 1.3]), np.array([1.0, 0.0, 0.0, 0.0])
    still = [(0.0, p0, q0)] * 200  # 2 s still: homes
    _publish_torso(listener.node, still)
    wait_until(lambda: listener.status.get("state") == "RUNNING", "RUNNING", 20)
    bad = [(0.0, np.array([np.nan, 0.0, 1.3]), q0), (1e6, p0 + [0.3, 0, 0], q0)]
    # then 2 cm sideways over a second, held
    moved = [(0.0, p0 + [0.02 * min(k, 100) / 100, 0.0, 0.0], q0) for k in range(150)]
    # 1 s still first: on a busy machine the wait above can outlast the 2 s input gap after
    # which the node re-homes, and it must be RUNNING again when the bad samples come
    _publish_torso(listener.node, [*still[:100], *bad, *moved])
    time.sleep(0.6)
    with listener.lock:
        commands = [c for _, c in listener.commands]
        status, states = dict(listener.status), list(listener.states)
    stop(node, driver)
    assert all(np.all(np.isfinite(c)) for c in commands)
    assert int(status["torso_samples_from_the_future"]) >= 1
    assert states[-1] == "RUNNING", states[-10:]
    assert any(np.any(c) for c in commands)  # the 2 cm move after the bad samples is followed
    assert "publishers on the torso topic" not in output(node)  # one at a time here


def test_a_second_publisher_of_the_torso_topic_is_warned_of(listener):
    """DDS knows every publisher of the torso topic: a second one is named in a warning and in
    the status (only the wearer's suit should move the arm)."""
    from xsens_mvn_msgs.msg import LinkStateArray

    listener.reset()
    node = sracomp("node", "--source", "link_states", "--method", "rjm")
    wait_until(lambda: listener.status, "status from the node")
    first = listener.node.create_publisher(LinkStateArray, "/link_states", 10)
    other = rclpy.create_node("another_suit")
    second = other.create_publisher(LinkStateArray, "/link_states", 10)
    try:
        wait_until(lambda: listener.status.get("torso_publishers") == "2", "two publishers", 20)
        time.sleep(0.3)
        assert "2 publishers on the torso topic /link_states" in output(node)
    finally:
        stop(node)
        listener.node.destroy_publisher(first)
        other.destroy_publisher(second)
        other.destroy_node()


def _lifecycle(node, name: str, transition: str):
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    if transition == "get":
        client = node.create_client(GetState, f"/{name}/get_state")
        request = GetState.Request()
    else:
        client = node.create_client(ChangeState, f"/{name}/change_state")
        request = ChangeState.Request()
        request.transition = Transition(id=getattr(Transition, f"TRANSITION_{transition}"))
    try:
        assert client.wait_for_service(timeout_sec=30), f"no /{name} lifecycle service"
        future = client.call_async(request)
        deadline = time.monotonic() + 60
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert future.done(), f"{transition} did not answer"
        result = future.result()
    finally:
        node.destroy_client(client)
    return result.current_state.label if transition == "get" else result.success


def test_lifecycle_transitions(listener):
    """--no-autostart: nothing is commanded until configure + activate; deactivate ends with a
    zero command and nothing after it; cleanup and shutdown end the node cleanly."""
    listener.reset()
    node = sracomp("node", "--no-autostart", "--method", "rjm")
    n = listener.node
    assert _lifecycle(n, "sracomp", "get") == "unconfigured"
    time.sleep(0.5)
    assert not listener.commands
    assert _lifecycle(n, "sracomp", "CONFIGURE")
    assert _lifecycle(n, "sracomp", "get") == "inactive"
    assert _lifecycle(n, "sracomp", "ACTIVATE")
    wait_until(lambda: len(listener.commands) > 10, "commands after activate")
    assert _lifecycle(n, "sracomp", "DEACTIVATE")
    time.sleep(0.5)
    with listener.lock:
        commands = list(listener.commands)
    assert not np.any(commands[-1][1])  # the last command is a zero
    count = len(commands)
    time.sleep(0.5)
    assert len(listener.commands) == count  # and none after it
    assert _lifecycle(n, "sracomp", "CLEANUP")
    assert _lifecycle(n, "sracomp", "get") == "unconfigured"
    stop(node)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_every_stop_signal_ends_in_a_zero(listener, sig):
    """While compensating (non-zero commands), a stop signal: the last command is a zero."""
    listener.reset()
    driver = sracomp("driver")
    node = sracomp("node", "--method", "rjm", "--still-time", "0.5")
    wait_until(lambda: listener.status, "status from the node")
    player = sracomp("play", "--preset", "lr", "--loop")
    try:
        try:
            wait_until(lambda: any(np.any(c) for _, c in list(listener.commands)[-5:]),
                       "compensating commands", 60)  # fmt: skip
        except pytest.fail.Exception:
            pytest.fail(f"no compensating commands within 60 s; {len(listener.commands)} "
                        f"commands heard; the node said:\n{output(node)[-3000:]}\nthe player:"
                        f"\n{output(player)[-1500:]}\nthe driver:\n{output(driver)[-1500:]}")
        stop(node, sig=sig)
        time.sleep(0.3)
        with listener.lock:
            last = listener.commands[-1][1]
        assert not np.any(last), f"last command after {sig!r}: {last}"
    finally:
        stop(player, driver)


@pytest.mark.parametrize("late", [0.0, 4.0])
def test_a_controller_with_other_joints_is_never_commanded(listener, late):
    """The forward controller (its node, as ros2_control runs it) lists the arm's joints in
    another order — up from the start, or coming up ``late`` s after the node, joint states
    and torso samples flowing meanwhile: the node keeps asking, commands nothing meanwhile,
    then reads its ``joints`` parameter, refuses (exit 2, one line) and never sends a non-zero
    command."""
    from rclpy.parameter import Parameter

    from sracomp.kinematics.arm import ArmModel

    listener.reset()
    names = list(ArmModel.builtin("gen3lite").joint_names)
    driver = sracomp("driver", "--command-topic", "/other/commands")  # joints, no controller
    node = sracomp("node", "--method", "rjm", "--still-time", "0.3")
    player = sracomp("play", "--preset", "lr", "--loop")
    if late:
        time.sleep(late)
        with listener.lock:
            assert not any(np.any(c) for _, c in listener.commands)  # waited, not commanded
        assert node.poll() is None, output(node)
    fake = rclpy.create_node("forward_velocity_controller", parameter_overrides=[
        Parameter("joints", Parameter.Type.STRING_ARRAY, names[::-1]),
        Parameter("interface_name", Parameter.Type.STRING, "velocity"),
    ], automatically_declare_parameters_from_overrides=True)  # fmt: skip
    listener.spin.executor.add_node(fake)
    try:
        assert node.wait(timeout=120) == 2, output(node)
        text = output(node)
        assert "differ from the URDF's" in text and "Traceback" not in text, text[-2000:]
        with listener.lock:
            assert not any(np.any(c) for _, c in listener.commands)
    finally:
        stop(player, driver)
        listener.spin.executor.remove_node(fake)
        fake.destroy_node()


def test_bad_parameters_are_one_line_errors():
    """A parameter of the wrong type, a source that does not exist, joints that are not the
    controller's: exit 2, one line naming it, no traceback."""
    cases = [
        (["--ros-args", "-p", "rate:=abc"], "rate"),
        (["--source", "bogus"], "source must be one of"),
        (["--controller-joints", "a,b,c"], "controller_joints"),
        (["--command-topic", "/cmd_vel"], "is not a controller's ~/commands"),
    ]
    for args, needle in cases:
        proc = sracomp("node", *args)
        assert proc.wait(timeout=120) == 2, output(proc)
        text = output(proc)
        assert needle in text and "Traceback" not in text, text[-2000:]


def test_tf_bytes_parser_against_rclpy_serializer():
    """sracomp.ros2.cdr reads what rclpy's typesupport serializes: frame names of every
    length (alignment), a leading '/', stamps and poses; ``wanted`` filters; truncated bytes
    are a CdrError, never a wrong transform."""
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import serialize_message
    from tf2_msgs.msg import TFMessage

    from sracomp.ros2.cdr import CdrError, tf_links

    rng = np.random.default_rng(5)
    msg, expected = TFMessage(), []
    for i in range(9):
        tr = TransformStamped()
        tr.header.stamp.sec, tr.header.stamp.nanosec = int(rng.integers(0, 2**31)), 1000 * i + 7
        tr.header.frame_id = "/" * (i % 2) + "p" * i
        tr.child_frame_id = f"child_{'x' * i}_ü"
        p, q = rng.normal(size=3), rng.normal(size=4)
        tr.transform.translation.x, tr.transform.translation.y, tr.transform.translation.z = p
        r = tr.transform.rotation
        r.x, r.y, r.z, r.w = q
        msg.transforms.append(tr)
        expected.append(("p" * i, tr.child_frame_id, tr.header.stamp.sec + 1e-9 * (1000 * i + 7),
                         tuple(p), (q[3], q[0], q[1], q[2])))  # fmt: skip
    data = serialize_message(msg)
    links = tf_links(data)
    assert [(a, b) for a, b, *_ in links] == [(a, b) for a, b, *_ in expected]
    for got, want in zip(links, expected, strict=True):
        assert got[2] == pytest.approx(want[2], abs=1e-9)
        assert np.array_equal(got[3], want[3]) and np.array_equal(got[4], want[4])
    assert [b for _, b, *_ in tf_links(data, {expected[3][1]})] == [expected[3][1]]
    assert tf_links(serialize_message(TFMessage())) == []
    for cut in (3, 9, len(data) // 2, len(data) - 1):
        with pytest.raises(CdrError):
            tf_links(data[:cut])


def test_parameters_from_a_yaml_file_and_the_one_command_sim(listener, tmp_path):
    """--params-file sets the node's parameters (a flag would still win); `sracomp ros2 sim`
    brings driver + node + player up with one command, reaches RUNNING and stops cleanly."""
    params = tmp_path / "sracomp.yaml"
    params.write_text("sracomp:\n  ros__parameters:\n    method: nbm\n    still_time: 0.5\n")
    node = sracomp("node", "--ros-args", "--params-file", str(params))
    wait_until(lambda: "configured nbm" in output(node), "the node configured from the YAML", 60)
    stop(node)
    listener.reset()
    sim = sracomp("sim", "--preset", "lr", "--method", "rjm", "--duration", "8")
    assert sim.wait(timeout=120) == 0, output(sim)[-3000:]
    text = output(sim)
    assert "Traceback" not in text, text[-3000:]
    assert "RUNNING" in listener.states, text[-3000:]
    assert "homed after" in text


def test_a_parameter_request_whose_answer_is_lost_is_sent_again(monkeypatch):
    """ask_parameters with a service whose first answer never comes (a lost response, as
    rclpy's 'failed to send response (timeout)' under load): the request goes out again after
    PARAMETERS_RETRY, the second answer is taken, and asking stops; a late first answer after
    that is ignored."""
    from rcl_interfaces.msg import ParameterType, ParameterValue

    from sracomp.ros2 import rclio

    now = [100.0]
    monkeypatch.setattr(rclio.time, "monotonic", lambda: now[0])

    class Future:
        def __init__(self) -> None:
            self.callbacks, self.value = [], None

        def add_done_callback(self, cb) -> None:
            self.callbacks.append(cb)

        def result(self):
            return self.value

        def finish(self, value) -> None:
            self.value = value
            for cb in self.callbacks:
                cb(self)

    class Client:
        def __init__(self) -> None:
            self.calls: list[Future] = []

        def service_is_ready(self) -> bool:
            return True

        def call_async(self, request) -> Future:
            self.calls.append(Future())
            return self.calls[-1]

    class Timer:
        def __init__(self, cb) -> None:
            self.cb, self.cancelled = cb, False

        def cancel(self) -> None:
            self.cancelled = True

    class Node:
        def create_client(self, kind, name):
            self.client = Client()
            return self.client

        def create_timer(self, period, cb):
            self.timer = Timer(cb)
            return self.timer

    class Answer:
        def __init__(self, joints: list[str]) -> None:
            self.values = [ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY,
                                          string_array_value=joints)]  # fmt: skip

    node, got = Node(), []
    rclio.ask_parameters(node, "/ctrl", ["joints"], got.append)
    node.timer.cb()
    assert len(node.client.calls) == 1
    node.timer.cb()  # within the retry interval: no second request yet
    assert len(node.client.calls) == 1
    now[0] += rclio.PARAMETERS_RETRY + 0.01
    node.timer.cb()  # the first answer was lost: asked again
    assert len(node.client.calls) == 2
    node.client.calls[1].finish(Answer(["a", "b"]))
    assert got == [{"joints": ["a", "b"]}] and node.timer.cancelled
    node.client.calls[0].finish(Answer(["late"]))  # the lost one after all: ignored
    assert got == [{"joints": ["a", "b"]}]
