"""``sracomp run``: the live loop — the MVN stream in, the controller, joint commands out."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING

from sracomp.app.stopping import ZeroAtExit, stop_on_signals
from sracomp.cli.common import (
    add_robot_options,
    announce_if_slow,
    build_setup,
    load_config,
    method_help,
)
from sracomp.cli.stream import (
    RateMeter,
    _notices,
    add_live_loop_options,
    add_stream_options,
    check_duration_arg,
)
from sracomp.errors import SracompError

if TYPE_CHECKING:
    from rich.console import Console

    from sracomp.app.summary import LiveSummary
    from sracomp.io.mvn_stream import MvnReceiver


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
    from sracomp.io.mvn_stream import MvnReceiver, parse_address, parse_source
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
    receiver = MvnReceiver(host, port, args.segment, character=args.character,
                           source=parse_source(args.source))
    sinks = _sinks(args, setup.arm.joint_names)
    guard = ZeroAtExit(sinks, setup.q0)  # until the loop's own stop has sent its zero
    console = Console(stderr=True, soft_wrap=True)
    announce_if_slow(
        lambda text: console.print(text, highlight=False),
        "loading the compiled control step (compiled once per installation, ~15 s) …",
        lambda: controller.warm_up(setup.q0),
    )
    stop = stop_on_signals()
    status = _status_printer(console, receiver, args.simulate)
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
            where = session.close()
            console.print(f"» calibration session: {session.on_disk} samples in {where}")
    console.print(_summary_line(summary, receiver, args.simulate))
    console.print(f"sracomp summary: {json.dumps(summary.report())}", highlight=False)
    return 0


def _status_printer(
    console: Console, receiver: MvnReceiver, simulate: bool
) -> Callable[[dict[str, object]], None]:
    """The live loop's status callback: one line on the console per status period."""
    rate = RateMeter()

    def status(info: dict[str, object]) -> None:
        st = receiver.stats
        _notices(console, receiver)
        err = info["ee_error_mm"]
        lat = info["latency_ms"]
        console.print(
            f"[{info['state']}] samples {info['samples']}  rate "
            f"{rate(st.samples):.1f} Hz  latency {'–' if lat is None else f'{lat:.2f} ms'}  "
            + (f"EE error {'–' if err is None else f'{err:.1f} mm'}  " if simulate else "")
            + f"dropped {st.dropped_total}  "
            + (f"skipped {info['skipped']}  " if info.get("skipped") else "")
            + (
                f"other characters {sum(st.other_characters.values())}  "
                if st.other_characters
                else ""
            )
            + (
                f"other senders {sum(st.other_senders.values())}  " if st.other_senders else ""
            )
            + f"controller {info['controller']}",
            highlight=False,
        )

    return status


def _summary_line(summary: LiveSummary, receiver: MvnReceiver, simulate: bool) -> str:
    """What the run did, in one line, when it stops."""
    line = (
        f"stopped: {summary.samples} samples, {summary.commands} commands "
        f"({summary.zero_commands} zero), {summary.homings} homing(s), "
        f"{summary.stale_events} stale event(s), {summary.skipped} skipped for a newer one, "
        f"{summary.out_of_reach} out of the arm's reach; "
        f"stream: {receiver.stats.summary()}"
    )
    if simulate and summary.ee_errors:
        line += (
            f"; simulated EE error RMS {1000 * summary.rms_ee_error:.2f} mm "
            f"(joints held: {1000 * summary.rms_none_error:.2f} mm)"
        )
    return line


def add_command(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``run``."""
    p = sub.add_parser("run", help="live loop: MVN network stream in, joint commands out")
    add_stream_options(p, "MVN segment carrying the torso")
    p.add_argument("--method", default="rjm", help=method_help(live=True))
    p.add_argument("--rate", type=float, default=60.0, help="stream rate in Hz")
    add_live_loop_options(p)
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
