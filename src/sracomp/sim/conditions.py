"""Condition sets: the joint speed limit and the sensor the controller works with.

| set | joint velocity limit | sensor | latency | noise |
|---|---|---|---|---|
| paper | ±0.1 rad/s on every joint (the paper's experiments) | 60 Hz | 30 ms | 1 mm, 0.2° |
| datasheet | the arm's own limits from its URDF | 60 Hz | 30 ms | 1 mm, 0.2° |
| ideal | the arm's own limits | 60 Hz (the control rate) | 0 | 0 |
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sracomp.config import option
from sracomp.errors import ConfigError, UnknownNameError
from sracomp.kinematics.arm import JointLimits
from sracomp.motion.sensor import SensorModel

#: Highest sensor/control rate a condition set may ask for (Hz).
MAX_RATE = 10_000.0


@dataclass(frozen=True)
class Conditions:
    """Joint speed limit and sensor model of one experiment."""

    name: str = option("custom", "", "label in tables")
    velocity_limit: float = option(0.0, "rad/s", "joint speed limit on every joint; 0: the arm's")
    rate: float = option(60.0, "Hz", "sensor (and control) rate, > 0 and <= 10 000")
    latency: float = option(0.030, "s", "sensor latency, >= 0")
    noise_pos: float = option(0.001, "m", "position noise standard deviation, >= 0")
    noise_rot_deg: float = option(0.2, "deg", "orientation noise standard deviation, >= 0")
    mount_error: tuple[float, float, float, float, float, float] = option(
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        "m, m, m, deg, deg, deg",
        "the true mount minus the configured one: shift (Σ_H) and rotation vector (Σ_H)",
    )

    def __post_init__(self) -> None:
        if not self.velocity_limit >= 0.0:
            raise ConfigError(f"velocity_limit must be >= 0, got {self.velocity_limit}")
        if len(self.mount_error) != 6 or not all(math.isfinite(x) for x in self.mount_error):
            raise ConfigError(
                "mount_error must be 6 finite numbers: dx, dy, dz (m), rx, ry, rz (deg)"
            )
        if not self.rate <= MAX_RATE:  # MVN streams at most 240 Hz; this is far above
            raise ConfigError(f"rate must be <= {MAX_RATE:g} Hz, got {self.rate:g}")
        self.sensor()  # validates the sensor fields

    def sensor(self, *, seed: int = 0, true_velocity: bool = False) -> SensorModel:
        """The sensor model of these conditions."""
        return SensorModel(
            rate=self.rate,
            latency=self.latency,
            noise_pos=self.noise_pos,
            noise_rot=float(np.deg2rad(self.noise_rot_deg)),
            true_velocity=true_velocity,
            seed=seed,
        )

    def ideal_sensor(self) -> SensorModel:
        """Noise-free, delay-free sampling at the same rate, with the true velocity (oracle)."""
        return SensorModel(
            rate=self.rate, latency=0.0, noise_pos=0.0, noise_rot=0.0, true_velocity=True
        )

    def mount_error_si(self) -> np.ndarray:
        """:attr:`mount_error` in SI units: (dx, dy, dz) m, rotation vector rad."""
        e = np.array(self.mount_error, dtype=np.float64)
        return np.concatenate((e[:3], np.deg2rad(e[3:])))

    def joint_limits(self, arm_limits: JointLimits) -> JointLimits:
        """The arm's limits with the speed limit of these conditions applied."""
        if self.velocity_limit == 0.0:
            return arm_limits
        vel = np.full_like(arm_limits.velocity, self.velocity_limit)
        return JointLimits(arm_limits.lower, arm_limits.upper, vel, arm_limits.acceleration)


CONDITIONS: dict[str, Conditions] = {
    "paper": Conditions("paper", 0.1, 60.0, 0.030, 0.001, 0.2),
    "datasheet": Conditions("datasheet", 0.0, 60.0, 0.030, 0.001, 0.2),
    "ideal": Conditions("ideal", 0.0, 60.0, 0.0, 0.0, 0.0),
}


def get_conditions(name: str) -> Conditions:
    """The condition set called ``name``."""
    if name not in CONDITIONS:
        raise UnknownNameError("condition set", name, list(CONDITIONS))
    return CONDITIONS[name]
