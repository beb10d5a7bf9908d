"""What the benchmark scripts share: their option parser with the batch options declared once,
and the default arm on its default mount."""

from __future__ import annotations

import argparse
import socket
from pathlib import Path

#: The repository's root (the scripts run from it: ``python -m benchmarks.GROUP.NAME``).
ROOT = Path(__file__).resolve().parents[1]
#: The real takes beside the repository (``../shared/fixtures/real``).
REAL_TAKES = ROOT.parent / "shared" / "fixtures" / "real"


def parser(doc: str | None, **defaults: object) -> argparse.ArgumentParser:
    """A script's parser, described by its docstring's first line, with the batch options it
    names in ``defaults`` (``presets``, ``methods``, ``conditions``: comma-separated names;
    ``seeds``: how many, ≥ 1; ``out``: a folder; ``jobs=True``: worker processes) and their
    defaults."""
    p = argparse.ArgumentParser(description=(doc or "").splitlines()[0])
    helps = {
        "presets": "comma-separated torso motion presets",
        "methods": "comma-separated methods (sracomp info describes them)",
        "conditions": "comma-separated condition sets",
        "out": "output folder",
    }
    for name, default in defaults.items():
        if name == "jobs":
            from sracomp.cli.common import add_jobs_option

            add_jobs_option(p)  # default: every core; the same results as 1
        elif name == "seeds":
            p.add_argument("--seeds", type=_seeds, default=default, help="sensor seeds 0…N−1")
        else:
            p.add_argument(f"--{name}", default=default, help=helps.get(name))
    return p


def _seeds(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return value


def default_setup() -> object:
    """The default arm (Gen3 lite) on the right-shoulder preset at its working posture without
    the wearer's clearance (the front ends' ``--clearance 0``; their default keeps 8 cm): the
    benchmarks' tables were measured so; ``benchmarks.experiments.clearance`` puts both side
    by side."""
    from sracomp.app.setup import Setup
    from sracomp.kinematics.arm import ArmModel
    from sracomp.kinematics.mount import Mount

    return Setup.create(ArmModel.builtin("gen3lite"), Mount.preset("right"))


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port free on 127.0.0.1 now (UDP by default; ``socket.SOCK_STREAM`` for TCP)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
