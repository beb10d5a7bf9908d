"""``sracomp record``: the MVN stream's torso samples to a CSV that replay reads, or with
``--joints`` a mount-calibration session."""

from __future__ import annotations

import argparse
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from sracomp.app.stopping import stop_on_signals
from sracomp.cli.stream import _notices, add_stream_options, check_duration_arg
from sracomp.errors import SracompError

if TYPE_CHECKING:
    from rich.console import Console

    from sracomp.io.mvn_stream import MvnReceiver
    from sracomp.io.partial_csv import PartialCsv
    from sracomp.motion.trajectory import TorsoSample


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


def cmd_record(args: argparse.Namespace) -> int:
    """Save the received torso samples (with arrival times) as a CSV that replay reads; with
    ``--joints`` a mount-calibration session instead (see :func:`_record_session`)."""
    from rich.console import Console

    check_duration_arg(args.duration)
    from sracomp.io.mvn_stream import MvnReceiver, parse_address, parse_source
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
    with MvnReceiver(host, port, args.segment, character=args.character,
                     source=parse_source(args.source)) as receiver:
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
            f"wrote {writer.on_disk} samples to {writer.path}; stream: {receiver.stats.summary()}"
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
    from sracomp.io.mvn_stream import MvnReceiver, parse_address, parse_source
    from sracomp.io.session_csv import SessionWriter
    from sracomp.kinematics.arm import ArmModel

    arm = ArmModel.load(args.robot, args.base_frame, args.ee_frame)
    jhost, jport = parse_address(args.joints)
    skipped = [0]
    with MvnReceiver(host, port, args.segment, character=args.character,
                     source=parse_source(args.source)) as receiver:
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
        f"wrote {writer.on_disk} samples to {writer.path}; {skipped[0]} torso samples had no "
        f"joint state within 50 ms; joint states: {joints.received} received, {joints.dropped} "
        f"malformed; stream: {receiver.stats.summary()}"
    )
    return 0


def add_command(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``record``."""
    p = sub.add_parser("record", help="record the MVN stream's torso samples to CSV")
    add_stream_options(p, "MVN segment to record")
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
