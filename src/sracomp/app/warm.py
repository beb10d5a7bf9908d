"""The control step's kernels compiled ahead of the first run, on two cores (``sracomp warm``).

The step's kernels are numba functions cached on disk (``cache=True``), compiled on their
first call in an installation for an arm's number of joints (the records' layout depends on
it). Compiling the whole step costs about a minute of one core; its two halves —
stages 1–2 (:func:`~sracomp.compensation.step.prepare_entry`: the gate and the estimator,
Section IV-B's frames) and 3–4 (:func:`~sracomp.compensation.step.solve_finish_entry`: the
solvers and Section IV-D's clamp) — compile in two processes at once, and the whole step then
links their cached code and compiles only its own few seconds, with the kernel of the wearer's
measured segments (:mod:`~sracomp.compensation.body_step`). ``make demo`` and ``make test``
run it; ``simulate``, ``replay``, ``compare``, ``evaluate``, ``run`` and the ROS nodes run
:func:`warm_kernels` themselves when the kernels are not cached, and say so. Not core maths
(it spawns processes and asks numba's cache on disk): the adapters call it, the core never.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from sracomp.compensation import step as kernels
from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.motion.trajectory import TorsoSample


def _controller(arm: ArmModel) -> tuple[CompensationController, np.ndarray]:
    """A controller on ``arm`` with default settings but the wearer's clearance on (the front
    ends' default: its warm-up compiles the measured segments' kernels too), and joints within
    its limits (rad)."""
    lim = arm.limits
    q = np.clip(np.zeros(arm.n), lim.lower, lim.upper)
    config = ControllerConfig(keep_clear=True)
    return CompensationController(arm, Mount.preset("right"), config), q


def _warm_stage(item: tuple[ArmModel, str]) -> float:
    """Compile (or load) one stage's kernels for ``arm`` here; the seconds it took."""
    arm, stage = item
    t0 = time.perf_counter()
    controller, q = _controller(arm)
    controller.warm_up(q, stage)
    return time.perf_counter() - t0


def kernels_cached(arm: ArmModel) -> bool:
    """Whether numba's cache holds the whole step's kernel for an arm with ``arm``'s joints
    (True too when nothing is compiled: ``NUMBA_DISABLE_JIT=1``). Asks numba's cache of
    :func:`~sracomp.compensation.step.control_step_entry` whether its index holds the
    signature the controller would call it with (without loading the code); False when the
    cache cannot tell."""
    dispatcher = kernels.control_step_entry
    cache = getattr(dispatcher, "_cache", None)
    if cache is None:  # plain Python
        return True
    controller, q = _controller(arm)
    still = TorsoSample(0.0, np.array([0.0, 0.0, 1.3]), np.array([1.0, 0.0, 0.0, 0.0]))
    controller.reset(still, q)
    args = (*controller.kernel_args(still, q), *controller.kernel_outputs())
    try:  # the index lookup numba's own load does, without loading the code
        sig = tuple(dispatcher.typeof_pyval(a) for a in args)
        key = cache._index_key(sig, dispatcher.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:  # numba's cache is not a public interface: unsure means "not cached"
        return False


def warm_kernels(
    arm: ArmModel, say: Callable[[str], None], workers: int = 2, *, force: bool = False
) -> float:
    """Compile the step's kernels for ``arm``'s number of joints unless they are cached
    (``force``: load or compile them anyway): the two halves on ``workers`` processes (1: here,
    one after the other), then the whole step here; ``say`` is told what happens. The seconds
    it took (0 when they were cached)."""
    if not force and kernels_cached(arm):
        return 0.0
    from sracomp.app.pool import map_items

    t0 = time.perf_counter()
    say(
        f"compiling the control step for {arm.n}-joint arms (once per installation and "
        f"number of joints; about {'30 s on 2 cores' if workers > 1 else '60 s'}) …"
    )
    stages = ("prepare", "solve")
    items = [(arm, s) for s in stages]
    told = lambda i, dt: say(f"  stage {stages[i]}: {dt:.1f} s")  # noqa: E731
    try:
        map_items(_warm_stage, items, workers, progress=told)
    except (OSError, RuntimeError) as exc:  # e.g. BrokenProcessPool: a main module spawn
        # cannot re-import (a script on stdin); the stages compile here instead
        say(f"  worker processes unavailable ({type(exc).__name__}): compiling here")
        map_items(_warm_stage, items, 1, progress=told)
    dt = _warm_stage((arm, "step"))
    say(f"  whole step: {dt:.1f} s; compiled in {time.perf_counter() - t0:.0f} s")
    return time.perf_counter() - t0


def warm_arms(
    arms: Sequence[ArmModel], say: Callable[[str], None], workers: int = 2, *,
    force: bool = False,
) -> dict[int, float]:
    """:func:`warm_kernels` once per number of joints among ``arms``; the seconds each took
    (0: cached), by number of joints."""
    took: dict[int, float] = {}
    for arm in arms:
        if arm.n not in took:
            took[arm.n] = warm_kernels(arm, say, workers, force=force)
    return took
