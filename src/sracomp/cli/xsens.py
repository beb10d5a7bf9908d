"""CLI commands for Xsens inputs: replay, run (live loop), record, xsens-sim."""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from sracomp.app.stopping import ZeroAtExit, stop_on_signals
from sracomp.cli.common import (
    add_engine_options,
    add_robot_options,
    announce_if_slow,
    build_setup,
    load_config,
    method_help,
    pick_conditions,
)
from sracomp.cli.common import seed as seed_type
from sracomp.errors import SracompError

if TYPE_CHECKING:
    from rich.console import Console

    from sracomp.io.mvn_stream import MvnReceiver
    from sracomp.io.partial_csv import PartialCsv
    from sracomp.motion.trajectory import TorsoSample


def cmd_replay(args: argparse.Namespace) -> int:
    """Compensation on a recording through the kinematic simulator (outputs as simulate)."""
    from sracomp.cli.runs import run_and_write
    from sracomp.evaluation.compare import validate_grid
    from sracomp.io.recordings import load_recording, recorded_conditions
    from sracomp.motion.stillness import HOME_WINDOW, homing_plan

    controller, known = load_config(args)
    validate_grid([], [args.method])
    if args.write_bag and Path(args.write_bag).exists():
        raise SracompError(
            f"{args.write_bag} exists; choose a new name (bags are never overwritten)"
        )
    traj, report = load_recording(args.file, args.segment, args)
    if args.home_at is not None:
        if not args.home_at >= 0.0:
            raise SracompError(f"--home-at must be ≥ 0 s, got {args.home_at:g}")
        traj = traj.from_time(float(traj.t[0]) + args.home_at)
        report = f"{report}\nreplaying from t = {args.home_at:g} s (--home-at)"
    plan = homing_plan(traj, HOME_WINDOW)
    note = plan.note(HOME_WINDOW)
    if note:
        report = f"{report}\n{note}"
    if args.conditions == "recorded":
        cond = recorded_conditions(traj)
    else:
        cond = pick_conditions(args.conditions, known)
    setup = build_setup(args, controller)
    rec = run_and_write(args, setup, traj, cond, None, header=report, home_at=plan.home_at)
    if args.write_bag:
        from sracomp.io.bags import write_run_bag

        out = write_run_bag(
            args.write_bag, rec.result, world_frame=args.world_frame, torso_frame=args.torso_frame
        )
        print(f"wrote the joint states, EE pose and torso TF to {out}", file=sys.stderr)
    return 0


def _sinks(args: argparse.Namespace, joints: tuple[str, ...]) -> list[object]:
    from sracomp.app.sinks import CsvSink, JsonLinesSink, UdpSink
    from sracomp.io.mvn_stream import parse_address

    sinks: list[object] = []
    if args.log:
        sinks.append(CsvSink(args.log, joints))
    if args.send:
        host, port = parse_address(args.send, "127.0.0.1")
        sinks.append(UdpSink(host, port, joints))
    if args.stdout or (not sinks and not args.simulate):
        sinks.append(JsonLinesSink(sys.stdout, joints))
    return sinks


def cmd_run(args: argparse.Namespace) -> int:
    """The live loop: MVN stream in, controller, joint commands out."""

    from rich.console import Console

    from sracomp.app.builder import build_live_controller
    from sracomp.app.loop import LiveLoop
    from sracomp.io.mvn_stream import MvnReceiver, parse_address
    from sracomp.io.session_csv import SessionWriter

    check_duration_arg(args.duration)
    if not (math.isfinite(args.rate) and 1.0 <= args.rate <= 10_000.0):
        raise SracompError(f"--rate must be a number of Hz in [1, 10000], got {args.rate}")
    controller_cfg, _ = load_config(args)
    host, port = parse_address(args.listen)
    setup = build_setup(args, controller_cfg)
    controller, live_cfg = build_live_controller(
        setup.arm,
        setup.mount,
        args.method,
        args.rate,
        setup.controller,
        setup.pinned,
        still_time=args.still_time,
        timeout=args.timeout,
        rehome_after=args.rehome_after,
    )
    # options that can still be wrong (segment, character, --send's host) fail before warm-up
    receiver = MvnReceiver(host, port, args.segment, character=args.character)
    sinks = _sinks(args, setup.arm.joint_names)
    guard = ZeroAtExit(sinks, setup.q0)  # until the loop's own stop has sent its zero
    console = Console(stderr=True, soft_wrap=True)
    announce_if_slow(
        lambda text: console.print(text, highlight=False),
        "loading the compiled control step (compiled once per installation, ~15 s) …",
        lambda: controller.warm_up(setup.q0),
    )
    stop = stop_on_signals()
    rate = RateMeter()

    def status(info: dict[str, object]) -> None:
        st = receiver.stats
        _notices(console, receiver)
        err = info["ee_error_mm"]
        lat = info["latency_ms"]
        console.print(
            f"[{info['state']}] samples {info['samples']}  rate "
            f"{rate(st.samples):.1f} Hz  latency {'–' if lat is None else f'{lat:.2f} ms'}  "
            + (f"EE error {'–' if err is None else f'{err:.1f} mm'}  " if args.simulate else "")
            + f"dropped {st.dropped_total}  "
            + (f"skipped {info['skipped']}  " if info.get("skipped") else "")
            + (
                f"other characters {sum(st.other_characters.values())}  "
                if st.other_characters
                else ""
            )
            + f"controller {info['controller']}",
            highlight=False,
        )

    console.print(
        f"listening on {host}:{port} for MVN segment {args.segment} "
        f"({args.method}, {setup.arm.name}); Ctrl-C stops"
    )
    session = (
        SessionWriter(args.session, setup.arm.joint_names, force=args.force)
        if args.session
        else None
    )
    loop = LiveLoop(
        receiver,
        controller,
        setup.q0,
        sinks,
        live_cfg,
        simulate=args.simulate,
        on_status=status,
        on_message=lambda m: console.print(f"» {m}"),
        restarts=lambda: receiver.stats.restarts,
        on_sample=None if session is None else lambda s, q, a: session.write(a, s.p, s.q, q),
    )
    try:
        summary = loop.run(args.duration, should_stop=lambda: stop[0])
    finally:
        guard.disarm()  # run() ended in its stop: the zero went out, the sinks are closed
        receiver.close()
        if session is not None:
            console.print(f"» calibration session: {session.rows} samples in {session.close()}")
    line = (
        f"stopped: {summary.samples} samples, {summary.commands} commands "
        f"({summary.zero_commands} zero), {summary.homings} homing(s), "
        f"{summary.stale_events} stale event(s), {summary.skipped} skipped for a newer one, "
        f"{summary.out_of_reach} out of the arm's reach; "
        f"stream: {receiver.stats.summary()}"
    )
    if args.simulate and summary.ee_errors:
        line += (
            f"; simulated EE error RMS {1000 * summary.rms_ee_error:.2f} mm "
            f"(joints held: {1000 * summary.rms_none_error:.2f} mm)"
        )
    console.print(line)
    console.print(f"sracomp summary: {json.dumps(summary.report())}", highlight=False)
    return 0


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


RECORD_COLUMNS = ("arrival", "t", "px", "py", "pz", "qw", "qx", "qy", "qz", "vx", "vy", "vz")


def _record_row(sample: TorsoSample, arrival: float) -> list[str]:
    """One CSV row of :data:`RECORD_COLUMNS` for a torso sample that arrived at ``arrival``."""
    v = [f"{x:.9g}" for x in sample.v] if sample.v is not None else ["", "", ""]
    return [
        f"{arrival:.6f}",
        f"{sample.t:.6f}",
        *(f"{x:.9g}" for x in sample.p),
        *(f"{x:.9g}" for x in sample.q),
        *v,
    ]


def check_duration_arg(duration: float | None) -> None:
    """``--duration``: a finite number of seconds > 0 (NaN would never end a loop)."""
    if duration is not None and not (math.isfinite(duration) and duration > 0.0):
        raise SracompError(f"--duration must be a finite number of seconds > 0, got {duration}")


def cmd_record(args: argparse.Namespace) -> int:
    """Save the received torso samples (with arrival times) as a CSV that replay reads; with
    ``--joints`` a mount-calibration session instead (see :func:`_record_session`)."""
    from rich.console import Console

    check_duration_arg(args.duration)
    from sracomp.io.mvn_stream import MvnReceiver, parse_address
    from sracomp.io.partial_csv import PartialCsv, check_csv_out

    host, port = parse_address(args.listen)
    out = Path(args.out)
    check_csv_out(out, force=args.force)  # before listening
    console = Console(stderr=True, soft_wrap=True)
    stop = stop_on_signals()
    if hasattr(signal, "SIGXFSZ"):  # a file-size limit is then a write error, like a full disk
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    if args.joints:
        return _record_session(args, host, port, out, console, stop)
    with MvnReceiver(host, port, args.segment, character=args.character) as receiver:
        writer = PartialCsv(out, RECORD_COLUMNS, force=args.force)
        console.print(
            f"recording MVN segment {args.segment} from {host}:{port} to {out} (rows kept in "
            f"{writer.partial.name} until the end); Ctrl-C stops"
        )
        _record_loop(args, receiver, stop, console,
                     lambda s, arrival: writer.row(_record_row(s, arrival)), writer)  # fmt: skip
        if writer.rows == 0:
            raise SracompError(f"no samples received on {host}:{port}; nothing written")
        console.print(
            f"wrote {writer.rows} samples to {writer.path}; stream: {receiver.stats.summary()}"
        )
    return 0


def _record_loop(
    args: argparse.Namespace,
    receiver: MvnReceiver,
    stop: list[bool],
    console: Console,
    take: Callable[[TorsoSample, float], None],
    writer: PartialCsv,
    each_cycle: Callable[[], None] = lambda: None,
) -> None:
    """Hand every sample the receiver queues to ``take(sample, arrival)`` (s from the start)
    until a stop signal or ``--duration``, the last held pose included; then finish
    ``writer`` (renamed, or kept as the partial file after a write error)."""
    start = time.monotonic()
    try:
        while not stop[0]:
            if args.duration is not None and time.monotonic() - start >= args.duration:
                break
            sample = receiver.poll(0.1)
            each_cycle()
            while sample is not None:
                take(sample, receiver.last_arrival - start)
                sample = receiver.take()
            writer.tick()
            _notices(console, receiver)
        receiver.flush()
        while (sample := receiver.take()) is not None:
            take(sample, receiver.last_arrival - start)
    finally:
        writer.finish()


def _record_session(
    args: argparse.Namespace,
    host: str,
    port: int,
    out: Path,
    console: Console,
    stop: list[bool],
) -> int:
    """``record --joints``: a mount-calibration session — each torso sample with the newest
    joint state that arrived at most 50 ms before it (samples without one are counted, not
    written), in the session format ``sracomp calibrate`` reads."""
    from sracomp.io.joint_stream import JointStateReceiver
    from sracomp.io.mvn_stream import MvnReceiver, parse_address
    from sracomp.io.session_csv import SessionWriter
    from sracomp.kinematics.arm import ArmModel

    arm = ArmModel.load(args.robot, args.base_frame, args.ee_frame)
    jhost, jport = parse_address(args.joints)
    skipped = [0]
    with MvnReceiver(host, port, args.segment, character=args.character) as receiver:
        joints = JointStateReceiver(jhost, jport, arm.joint_names)
        writer = SessionWriter(out, arm.joint_names, option="--out", force=args.force)
        console.print(
            f"recording a calibration session: MVN segment {args.segment} from {host}:{port}, "
            f"joint states of {arm.name} from {jhost}:{jport}, to {out} (rows kept in "
            f"{writer.partial.name} until the end); Ctrl-C stops"
        )

        def take(sample: TorsoSample, arrival: float) -> None:
            q = joints.at(receiver.last_arrival)
            if q is None:
                skipped[0] += 1
            else:
                writer.write(arrival, sample.p, sample.q, q)

        try:
            _record_loop(args, receiver, stop, console, take, writer, joints.poll)
        finally:
            joints.close()
    if writer.rows == 0:
        raise SracompError(
            f"no torso sample with a joint state within 50 ms ({joints.received} joint states, "
            f"{joints.dropped} malformed, {skipped[0]} torso samples without one); nothing "
            "written"
        )
    console.print(
        f"wrote {writer.rows} samples to {writer.path}; {skipped[0]} torso samples had no joint "
        f"state within 50 ms; joint states: {joints.received} received, {joints.dropped} "
        f"malformed; stream: {receiver.stats.summary()}"
    )
    return 0


def cmd_xsens_sim(args: argparse.Namespace) -> int:
    """Stream a preset or an MVNX recording as the MVN network stream (types 21 and 02)."""
    from rich.console import Console

    from sracomp.io.mvn_stream import MvnSender, check_character, parse_address, stream_frames
    from sracomp.io.mvnx import MvnxReader, frames_from_trajectory
    from sracomp.motion.presets import make_trajectory
    from sracomp.spatial import rpy_to_matrix

    host, port = parse_address(args.to, "127.0.0.1")
    console = Console(stderr=True, soft_wrap=True)
    types = _message_types(args.types)
    if args.rate is not None and not (math.isfinite(args.rate) and 0.0 < args.rate <= 10_000):
        raise SracompError(f"--rate must be a number of Hz > 0 and <= 10000, got {args.rate:g}")
    check_duration_arg(args.duration)
    if not math.isfinite(args.heading):
        raise SracompError(f"--heading must be a finite number of degrees, got {args.heading}")
    check_character(args.character)  # before "streaming …" is said (MvnSender checks it too)
    if args.mvnx:
        reader = MvnxReader(args.mvnx)
        first = next(iter(reader.frames()), None)  # validates the header and the first frame
        if first is None or reader.header is None:
            raise SracompError(f"{args.mvnx}: no normal frames to stream")
        rate = args.rate or reader.header.frame_rate

        def frames():
            yield from MvnxReader(args.mvnx).frames()

        what = f"{args.mvnx} ({reader.header.frame_rate:g} Hz)"
    else:
        traj = make_trajectory(args.preset)
        if args.heading:
            # The wearer faces args.heading degrees from the world x axis, as a real suit's
            # world frame is never aligned with the body: no exactly-identity orientations
            # (which the xsens_mvn_ros bridge skips in TF) unless --heading 0 asks for them.
            traj = traj.in_world(rpy_to_matrix(0.0, 0.0, math.radians(args.heading)))
        rate = args.rate or 60.0

        def frames():
            yield from frames_from_trajectory(traj, rate=rate)

        what = f"preset {args.preset} ({traj.duration:.0f} s, heading {args.heading:g}°)"
    stop = stop_on_signals()
    start = time.monotonic()

    def should_stop() -> bool:
        late = args.duration is not None and time.monotonic() - start >= args.duration
        return stop[0] or late

    console.print(
        f"streaming {what} at {rate:g} Hz to {host}:{port} as character {args.character}, "
        f"types {', '.join(f'{t:02X}' for t in types)}"
        f"{' (old MVN header)' if args.legacy_header else ''}"
        f"{' in a loop' if args.loop else ''}; Ctrl-C stops"
    )
    total = 0
    with MvnSender(
        host, port, types=types, character=args.character, legacy=args.legacy_header
    ) as sender:
        while True:
            total += stream_frames(sender, frames(), rate, should_stop=should_stop)
            if should_stop() or not args.loop:
                break
    console.print(f"sent {total} frames ({sender.sent} datagrams)")
    return 0


def _message_types(text: str) -> tuple[int, ...]:
    """``"02,20,21"`` → message types, in the order given."""
    from sracomp.io.mvn_stream import SENDER_TYPES

    try:
        types = tuple(int(t, 16) for t in text.split(",") if t.strip())
    except ValueError:
        types = ()
    if not types or 0x02 not in types or any(t not in SENDER_TYPES for t in types):
        known = ",".join(f"{t:02X}" for t in SENDER_TYPES)
        raise SracompError(f"--types {text!r}: give a list of {known} that includes 02")
    return types


def add_commands(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register replay, run, record and xsens-sim."""
    from sracomp.app.loop import LiveConfig
    from sracomp.config import field_default
    from sracomp.io.mvn_protocol import DEFAULT_PORT

    p = sub.add_parser("replay", help="run the compensation on a recording (MVNX, CSV, bag)")
    p.add_argument(
        "file",
        help="recording: .mvnx, .csv (t,px,py,pz,qw,qx,qy,qz), .c3d (markers), .bvh, a ROS 1 "
        ".bag or a ROS 2 bag folder (sqlite3 or MCAP)",
    )
    p.add_argument("--method", default="rjm", help=method_help())
    p.add_argument(
        "--conditions",
        default="recorded",
        help="recorded (the file's rate, no added delay or noise), paper, datasheet, ideal",
    )
    p.add_argument("--segment", default="T8", help="MVNX segment used as the torso")
    g = p.add_argument_group("optical motion capture (C3D markers, BVH)")
    g.add_argument(
        "--markers",
        metavar="A,B,C",
        help="C3D: three or more torso markers the torso pose is fitted to",
    )
    g.add_argument(
        "--heading",
        type=float,
        metavar="DEG",
        help="C3D: the subject's forward direction in the lab (deg about the up axis; default: "
        "from the markers' left/right or front/back names)",
    )
    g.add_argument(
        "--joint",
        help="BVH: the joint used as the torso (default: the first of T8, Chest4, Spine2, …, "
        "Spine the file has; the choice is printed)",
    )
    g.add_argument(
        "--units",
        choices=("m", "cm", "mm", "in"),
        help="C3D/BVH length unit (default: the C3D file's POINT:UNITS; for BVH, the unit that "
        "makes the skeleton 1-2.5 m tall)",
    )
    g.add_argument(
        "--up",
        choices=("y", "z"),
        help="C3D/BVH up axis (default: C3D's POINT:Y_SCREEN, else z; BVH y)",
    )
    g = p.add_argument_group("bags (the Xsens bridge's TF or link states)")
    g.add_argument(
        "--bag-source",
        choices=("auto", "tf", "link_states"),
        default="auto",
        help="where the torso pose comes from (default: TF if present)",
    )
    g.add_argument("--world-frame", default="world", help="TF parent frame")
    g.add_argument(
        "--torso-frame",
        default="skeleton_t8",
        help="TF child frame / link state name of the torso",
    )
    g.add_argument(
        "--link-states-topic",
        default="/xsens/link_states",
        help="LinkStateArray topic",
    )
    g.add_argument(
        "--write-bag",
        metavar="OUT.bag",
        help="also write the commanded joint states, EE pose and torso TF as a bag "
        "(ROS 1 for .bag, else a ROS 2 MCAP bag folder)",
    )
    p.add_argument(
        "--home-at",
        type=float,
        metavar="T",
        help="start the replay (and its 0.5 s homing) T s into the recording; without it, "
        "replay homes at the start and warns if the torso moved more than 10 mm there",
    )
    p.add_argument("--out", default="runs/replay", help="output folder")
    p.add_argument("--seed", type=seed_type, default=0, help="sensor noise seed")
    p.add_argument("--no-figure", action="store_true", help="skip figure.png")
    add_robot_options(p)
    add_engine_options(p)
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("run", help="live loop: MVN network stream in, joint commands out")
    p.add_argument("--listen", default=f"0.0.0.0:{DEFAULT_PORT}", help="host:port to listen on")
    p.add_argument("--segment", default="T8", help="MVN segment carrying the torso")
    p.add_argument(
        "--character",
        type=int,
        help="MVN character id to follow (default: the first one seen)",
    )
    p.add_argument("--method", default="rjm", help=method_help(live=True))
    p.add_argument("--rate", type=float, default=60.0, help="stream rate in Hz")
    p.add_argument(
        "--still-time",
        type=float,
        default=field_default(LiveConfig, "still_time"),
        help="stand still this long (s) before homing",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=field_default(LiveConfig, "timeout"),
        help="zero command after this long (s) without a valid sample",
    )
    p.add_argument(
        "--rehome-after",
        type=float,
        default=field_default(LiveConfig, "rehome_after"),
        help="re-home after this long (s) without a valid sample",
    )
    p.add_argument(
        "--simulate", action="store_true", help="integrate a simulated arm and report its EE error"
    )
    p.add_argument("--stdout", action="store_true", help="JSON lines on stdout (the default sink)")
    p.add_argument("--log", metavar="FILE.csv", help="CSV log of every command")
    p.add_argument("--send", metavar="HOST:PORT", help="send each command as a JSON datagram")
    p.add_argument(
        "--session",
        metavar="FILE.csv",
        help="also record a mount-calibration session (torso samples + joints) for "
        "sracomp calibrate",
    )
    p.add_argument("--duration", type=float, help="stop after this many seconds")
    p.add_argument(
        "--force",
        action="store_true",
        help="--session may replace an existing recording (never done otherwise)",
    )
    add_robot_options(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("record", help="record the MVN stream's torso samples to CSV")
    p.add_argument("--listen", default=f"0.0.0.0:{DEFAULT_PORT}", help="host:port to listen on")
    p.add_argument("--segment", default="T8", help="MVN segment to record")
    p.add_argument(
        "--character",
        type=int,
        help="MVN character id to follow (default: the first one seen)",
    )
    p.add_argument("--out", required=True, help="output CSV (replay reads it)")
    p.add_argument("--duration", type=float, help="stop after this many seconds")
    p.add_argument(
        "--force",
        action="store_true",
        help="replace an existing recording or partial file (never done otherwise)",
    )
    g = p.add_argument_group("calibration session (sracomp calibrate reads it)")
    g.add_argument(
        "--joints",
        metavar="HOST:PORT",
        help="also receive the arm's joint states as JSON datagrams "
        '({"joints": [...], "q": [...]}) and write a calibration session',
    )
    g.add_argument("--robot", default="gen3lite", help="built-in arm or URDF, for joint names")
    g.add_argument("--base-frame", help="URDF link used as the arm base frame Σ_B")
    g.add_argument("--ee-frame", help="URDF link used as the end-effector frame Σ_E")
    p.set_defaults(func=cmd_record)

    p = sub.add_parser("xsens-sim", help="stream a preset or MVNX file as the MVN network stream")
    p.add_argument("--to", default=f"127.0.0.1:{DEFAULT_PORT}", help="host:port to send to")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--preset", default="ud", help="torso motion preset")
    src.add_argument("--mvnx", help="MVNX recording to stream instead of a preset")
    p.add_argument("--rate", type=float, help="frame rate in Hz (default: 60, or the file's)")
    p.add_argument("--loop", action="store_true", help="start again at the end")
    p.add_argument("--duration", type=float, help="stop after this many seconds")
    p.add_argument(
        "--types",
        default="02,20,21",
        help="message types per frame, in order, of 02,20,21,22,25 (the default: pose, joint "
        "angles, linear kinematics, as MVN sends them)",
    )
    p.add_argument("--character", type=int, default=0, help="character id")
    p.add_argument(
        "--legacy-header",
        action="store_true",
        help="the header of older MVN versions (7 reserved bytes, payload size 0)",
    )
    p.add_argument(
        "--heading",
        type=float,
        default=20.0,
        help="presets: the wearer's heading in the world in degrees (0 streams "
        "exactly-identity orientations)",
    )
    p.set_defaults(func=cmd_xsens_sim)
