"""``sracomp xsens-sim``: a preset or an MVNX recording streamed as the MVN network stream."""

from __future__ import annotations

import argparse
import math
import time

from sracomp.app.stopping import stop_on_signals
from sracomp.cli.stream import check_duration_arg
from sracomp.errors import SracompError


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


def add_command(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``xsens-sim``."""
    from sracomp.io.mvn_protocol import DEFAULT_PORT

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
