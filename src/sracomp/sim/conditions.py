"""Condition sets: the joint speed limit and the sensor the controller works with.

| set | joint velocity limit | sensor | latency | noise | beyond white noise |
|---|---|---|---|---|---|
| paper | ±0.1 rad/s on every joint (the paper's experiments) | 60 Hz | 30 ms | 1 mm, 0.2° | |
| datasheet | the arm's own limits from its URDF | 60 Hz | 30 ms | 1 mm, 0.2° | |
| suit | the arm's own limits | 60 Hz | 30 ms + jitter | 1 mm, 0.2° | drift, jumps, loss |
| ideal | the arm's own limits | 60 Hz (the control rate) | 0 | 0 | |

Every set but ``ideal`` streams the suit's velocity channel (MVN types 21/22: the fusion
filter's segment velocity and angular velocity in Σ_I), modelled as the true velocity 10 ms
late plus white noise of 0.01 m/s and 0.1 °/s per axis. Where the figures come from, and which
are assumptions (docs/beyond-paper.md, "The suit's error model"):

* 60 Hz, the 17-sensor MVN suit: the paper (Section V). 30 ms: the paper's measured latency.
* 1 mm / 0.2°: the first release's white noise (kept so results stay comparable).
* 0.1 °/s angular-rate noise: an MTw's gyroscope noise density (0.01 °/s/√Hz, Paulich et al.,
  "Xsens MTw Awinda", Xsens white paper 2018) over the 60 Hz output's band, rounded up for
  residual bias — derived.
* 0.01 m/s velocity noise and 10 ms lag: an assumption. The filter's velocity is the
  accelerometer integrated and corrected by the body model's contacts; a 0.2° tilt error alone
  leaks 0.03 m/s² of gravity, integrated over the correction's ~0.3 s.
* ``suit``: drift 0.1 mm/√s (standing in place, the contact model anchors the body: an
  assumption — walking drifts by about 1 % of the distance instead), re-anchoring jumps of 2 mm
  every 20 s on average (an assumption), 1 % packet loss (an assumption: Awinda's radio recovers
  short losses itself, Xsens MTw manual), 3 ms mean latency jitter (an assumption: a LAN and the
  receiver's scheduler).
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
    suit_velocity: bool = option(
        True, "", "the sensor streams the suit's velocity channel (MVN types 21/22)"
    )
    noise_vel: float = option(0.01, "m/s", "suit velocity noise standard deviation, >= 0")
    noise_angvel_deg: float = option(0.1, "deg/s", "suit angular velocity noise, >= 0")
    velocity_lag: float = option(0.01, "s", "suit velocity channel's lag behind the pose, >= 0")
    drift: float = option(0.0, "m/√s", "position drift: random walk per axis, >= 0")
    jump_rate: float = option(0.0, "1/s", "re-anchoring jumps per second (Poisson), >= 0")
    jump_size: float = option(0.0, "m", "size of a re-anchoring jump (it stays), >= 0")
    loss: float = option(0.0, "", "probability that a sample is lost, in [0, 1)")
    jitter: float = option(0.0, "s", "mean extra arrival delay (exponential), >= 0")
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
            velocity=self.suit_velocity and not true_velocity,
            noise_vel=self.noise_vel,
            noise_angvel=float(np.deg2rad(self.noise_angvel_deg)),
            velocity_lag=self.velocity_lag,
            drift=self.drift,
            jump_rate=self.jump_rate,
            jump_size=self.jump_size,
            loss=self.loss,
            jitter=self.jitter,
            seed=seed,
        )

    def ideal_sensor(self) -> SensorModel:
        """Noise-free, delay-free sampling at the same rate, with the true velocity (oracle)."""
        return SensorModel.exact(self.rate)

    def mount_error_si(self) -> np.ndarray:
        """:attr:`mount_error` in SI units: (dx, dy, dz) m, rotation vector rad."""
        e = np.array(self.mount_error, dtype=np.float64)
        return np.concatenate((e[:3], np.deg2rad(e[3:])))

    def joint_limits(self, arm_limits: JointLimits) -> JointLimits:
        """The arm's limits with the speed limit of these conditions applied (never above the
        arm's own: ConfigError)."""
        if self.velocity_limit == 0.0:
            return arm_limits
        if np.any(self.velocity_limit > arm_limits.velocity + 1e-12):
            raise ConfigError(
                f"conditions {self.name!r}: velocity_limit {self.velocity_limit:g} rad/s is above "
                f"the arm's own joint speed limits (as low as {float(arm_limits.velocity.min()):g}"
                " rad/s); an arm is never commanded beyond them"
            )
        vel = np.full_like(arm_limits.velocity, self.velocity_limit)
        return JointLimits(arm_limits.lower, arm_limits.upper, vel, arm_limits.acceleration)


CONDITIONS: dict[str, Conditions] = {
    "paper": Conditions("paper", 0.1, 60.0, 0.030, 0.001, 0.2),
    "datasheet": Conditions("datasheet", 0.0, 60.0, 0.030, 0.001, 0.2),
    "suit": Conditions(
        "suit",
        0.0,
        60.0,
        0.030,
        0.001,
        0.2,
        drift=0.0001,
        jump_rate=0.05,
        jump_size=0.002,
        loss=0.01,
        jitter=0.003,
    ),
    # The white noise of real, fused MVN T8 output (benchmarks/experiments/real_noise.py on the
    # dancer at 240 Hz and the MVN 2019 v4 take at 60 Hz: at most 0.011 mm and 0.002° from third
    # differences, 0.027 mm / 0.003° from a cubic fit's residual), rounded up: a hundred times
    # below the simulated suit's 1 mm / 0.2°. Latency and velocity lag as the others; drift
    # cannot be measured without a reference and is left out.
    "mvn": Conditions(
        "mvn", 0.0, 60.0, 0.030, 0.00003, 0.003, noise_vel=0.001, noise_angvel_deg=0.01
    ),
    "ideal": Conditions(
        "ideal", 0.0, 60.0, 0.0, 0.0, 0.0, noise_vel=0.0, noise_angvel_deg=0.0, velocity_lag=0.0
    ),
}


def get_conditions(name: str) -> Conditions:
    """The condition set called ``name``."""
    if name not in CONDITIONS:
        raise UnknownNameError("condition set", name, list(CONDITIONS))
    return CONDITIONS[name]
