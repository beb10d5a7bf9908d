"""The controller a compensation node runs, from its options: the one builder
(:func:`sracomp.app.setup.build_setup`) and the live controller of ``sracomp run``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from sracomp.app.node.options import check_positive
from sracomp.app.options import RobotOptions
from sracomp.spatial import FloatArray


@dataclass
class NodeSetup:
    """A node's arm, mount, controller, live-loop settings and start posture."""

    arm: Any
    mount: Any
    controller: Any
    live: Any
    q0: FloatArray


def build_node(args: argparse.Namespace, say: Callable[[str], None] | None = None) -> NodeSetup:
    """The controller a node runs, from its options (the robot options of ``sracomp run``,
    ``method``, ``rate``, ``still_time``, ``timeout``, ``rehome_after``): the one builder,
    :func:`sracomp.app.setup.build_setup`, and the live controller of ``sracomp run``; the
    kernels are compiled if numba's cache lacks them (on two cores; ``say``, e.g. the node's
    logger, is told) and warmed at the start posture. Raises SracompError."""
    from sracomp.app.builder import build_live_controller
    from sracomp.app.setup import build_setup
    from sracomp.errors import ConfigError

    check_positive(args, ("rate", "still_time", "timeout", "rehome_after"))
    if not isinstance(args.method, str):
        raise ConfigError(f"method must be a string, not {args.method!r}")
    setup = build_setup(RobotOptions.from_namespace(args), None, say or (lambda _text: None))
    controller, live = build_live_controller(
        setup.arm,
        setup.mount,
        args.method,
        float(args.rate),
        setup.controller,
        setup.pinned,
        still_time=float(args.still_time),
        timeout=float(args.timeout),
        rehome_after=float(args.rehome_after),
    )
    controller.warm_up(setup.q0)  # the kernels load before the first real step, not during it
    return NodeSetup(setup.arm, setup.mount, controller, live, setup.q0)


def check_source(name: object, sources: Sequence[str]) -> None:
    """``source`` must be one of the node's ``sources``; ConfigError otherwise."""
    from sracomp.errors import ConfigError

    if name not in sources:
        raise ConfigError(f"source must be one of {', '.join(sources)}, not {name!r}")
