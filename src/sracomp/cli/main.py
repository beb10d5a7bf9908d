"""``sracomp`` command line: the parser of every command (each module of ``sracomp.cli``
registers its own: simulate and compare, replay, run, record, xsens-sim, warm, evaluate,
posture, ros and ros2, bench, calibrate, info) and the entry point.

Errors a user can cause are printed as one line on stderr with exit code 2; nothing is written
until the work it belongs to has succeeded.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from sracomp.cli import info, ros, simulate
from sracomp.cli.calibrate import add_calibrate_parser
from sracomp.cli.common import (
    OneLineParser,
    join_negative_values,
)
from sracomp.errors import SracompError, one_line


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    parser = OneLineParser(
        prog="sracomp",
        description="Human motion compensation for a supernumerary robotic arm.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    simulate.add_simulate(sub)
    simulate.add_compare(sub)
    from sracomp.cli import record, replay, run, xsens_sim
    from sracomp.cli.evaluate import add_command as add_evaluate
    from sracomp.cli.posture import add_command as add_posture
    from sracomp.cli.warm import add_command as add_warm

    for command in (replay, run, record, xsens_sim):  # the help lists them in this order
        command.add_command(sub)
    add_warm(sub)
    add_evaluate(sub)
    add_posture(sub)

    ros.add_command(sub)
    info.add_bench(sub)
    add_calibrate_parser(sub)

    info.add_info(sub)
    return parser




def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sracomp`` console script."""
    try:
        return _main(argv)
    finally:
        try:
            sys.stdout.flush()
        except (BrokenPipeError, ValueError):
            _quiet_stdout()


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(join_negative_values(list(sys.argv[1:] if argv is None else argv)))
    try:
        return int(args.func(args))
    except SracompError as exc:
        message = one_line(exc)  # always one line, of a readable length
        sys.stderr.write(f"sracomp: error: {message}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("sracomp: interrupted\n")
        return 130
    except BrokenPipeError:
        _quiet_stdout()
        sys.stderr.write("sracomp: error: output closed by its reader (broken pipe)\n")
        return 2
    except OSError as exc:
        where = f" ({exc.filename})" if exc.filename else ""
        sys.stderr.write(f"sracomp: error: {one_line(f'{exc.strerror or exc}{where}')}\n")
        return 2


def _quiet_stdout() -> None:
    """Point stdout at /dev/null: its reader is gone, and Python's final flush would otherwise
    print a second error."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
