"""Torso velocity estimation from the sampled poses.

The controller's feed-forward term needs the torso velocity v_H (Σ_I, m/s). The paper takes it
from the suit; here the estimate is computed from the sampled poses the controller receives:

* ``fd`` — backward finite difference ``(p_k − p_{k−1}) / (t_k − t_{k−1})`` of successive samples
  (what a controller can do with nothing but the poses);
* ``sample`` — the velocity carried by the sample itself (the MVN stream's type 21, the ROS
  bridge's twist, or the simulator's truth for the oracle baseline).
"""

from __future__ import annotations

import numpy as np

from sracomp.errors import ConfigError
from sracomp.motion.trajectory import TorsoSample

ESTIMATORS = ("fd", "sample")


class FiniteDifferenceEstimator:
    """Backward finite difference of successive sample positions (zero on the first sample)."""

    name = "fd"

    def __init__(self) -> None:
        self._p_prev = np.zeros(3)
        self._t_prev = 0.0
        self.p = np.zeros(3)
        self.v = np.zeros(3)

    def reset(self, sample: TorsoSample) -> None:
        """Start from ``sample`` with zero velocity."""
        self._p_prev[:] = sample.p
        self._t_prev = sample.t
        self.p[:] = sample.p
        self.v[:] = 0.0

    def update(self, sample: TorsoSample) -> bool:
        """Take a new sample; False (estimate unchanged) if its time does not advance."""
        dt = sample.t - self._t_prev
        if not dt > 0.0:
            return False
        np.subtract(sample.p, self._p_prev, out=self.v)
        self.v /= dt
        self._p_prev[:] = sample.p
        self._t_prev = sample.t
        self.p[:] = sample.p
        return True


class SampleVelocityEstimator:
    """Velocity carried by each sample (``sample.v``); a sample without one is rejected."""

    name = "sample"

    def __init__(self) -> None:
        self._t_prev = 0.0
        self.p = np.zeros(3)
        self.v = np.zeros(3)

    def reset(self, sample: TorsoSample) -> None:
        """Start from ``sample``."""
        self._t_prev = sample.t
        self.p[:] = sample.p
        self.v[:] = 0.0 if sample.v is None else sample.v

    def update(self, sample: TorsoSample) -> bool:
        """Take a new sample; False if it has no velocity or its time does not advance."""
        if sample.v is None or not sample.t > self._t_prev:
            return False
        self._t_prev = sample.t
        self.p[:] = sample.p
        self.v[:] = sample.v
        return True


def make_estimator(name: str) -> FiniteDifferenceEstimator | SampleVelocityEstimator:
    """The estimator called ``name`` (see :data:`ESTIMATORS`)."""
    if name == "fd":
        return FiniteDifferenceEstimator()
    if name == "sample":
        return SampleVelocityEstimator()
    raise ConfigError(f"velocity estimator must be one of {', '.join(ESTIMATORS)}, not {name!r}")
