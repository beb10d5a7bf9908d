"""Seeded fuzzing of the controller step (≥ 10⁵ steps over the solvers) and of the MVN
receiver (145 000 datagrams, 70 % of them — ≥ 10⁵ — mutated), with
:mod:`sracomp.evaluation.faults` (see there for what is injected and checked): no NaN, no limit
exceeded, nothing implausible followed; the receiver never raises nor hands out a malformed
sample.
"""

from __future__ import annotations

import numpy as np
import pytest

from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.evaluation.faults import fuzz_controller, fuzz_receiver

DT = 1 / 60


@pytest.mark.parametrize(
    ("solver", "steps", "accel"),
    [("rjm", 40_000, False), ("bounded", 40_000, True), ("nbm", 20_000, False),
     ("hqp", 1_500, True)],
)  # fmt: skip
def test_controller_fuzz(setup, solver, steps, accel):
    cfg = ControllerConfig(solver=solver, dt=DT, rotation=True, acceleration_limits=accel,
                           max_acceleration=5.0 if accel else 0.0)  # fmt: skip
    c = CompensationController(setup.arm, setup.mount, cfg)
    rng = np.random.default_rng(sum(map(ord, solver)))  # seeded per solver
    r = fuzz_controller(c, setup.q0, steps, rng, accel_limit=np.full(c.n, 5.0) if accel else None)
    assert r.steps == steps and r.injected > 0.03 * steps and r.other_faults > 0.03 * steps
    assert r.violations == 0, r
    if not accel:  # without acceleration limits the controlled stop is an immediate zero
        assert r.worst_after_implausible == 0.0


def test_receiver_fuzz():
    r = fuzz_receiver(145_000, np.random.default_rng(7))
    assert r.fed == r.counted == 145_000 and r.mutated >= 100_000
    assert r.raised == 0 and r.malformed == 0, r
    assert r.samples > 1_000  # the valid datagrams still get through
