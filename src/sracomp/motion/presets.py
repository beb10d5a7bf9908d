"""Named, seeded, reproducible torso motions (the architecture sketch's presets).

Every preset starts with 3 s of standing still (the paper's initial window t ≤ 3 s), then moves,
then stands still for 2 s. Amplitudes are displacements of the torso frame from its home
position, on the user's axes (x forward, y left, z up); "coupling" is the fraction of the main
motion that leaks into another axis, as the paper observed in its 1-D experiments.

| preset | main motion | amplitude | timing | coupling |
|---|---|---|---|---|
| ud | z (squat/stand) | 8 cm down | 2 cycles at 0.1 Hz | 25 % into x |
| lr | y (lateral sway) | ±10 cm | 2 cycles at 0.1 Hz | 10 % into z |
| fb | x (lean/step) | ±10 cm | 2 cycles at 0.1 Hz | 25 % into y |
| random3d | x, y, z | within ±8 cm | 30 s, band-limited ≤ 0.3 Hz | – |
| sway | y and x (circle) | 3 cm | 0.5 Hz for 20 s | – |

Trajectories are generated at 1 kHz; velocities are central differences of that dense signal.
Sinusoids that would start at full speed (lr, fb, sway, random3d) are faded in and out over
``ramp`` seconds with a quintic smoothstep, so velocity and acceleration stay continuous.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sracomp.errors import UnknownNameError
from sracomp.motion.trajectory import TorsoTrajectory
from sracomp.spatial import FloatArray, quat_from_axis_angle

STILL_BEFORE = 3.0
STILL_AFTER = 2.0
RATE = 1000.0
#: Default home pose of the T8 frame: 1.30 m above the floor (an adult's mid-chest).
HOME_POSITION = (0.0, 0.0, 1.30)


@dataclass(frozen=True)
class Preset:
    """A named motion: ``shape(tau)`` gives home-frame displacements (M, 3) for motion time τ."""

    name: str
    description: str
    duration: float
    main_axis: int | None  # 0 x, 1 y, 2 z; None for 3-D motions
    shape: Callable[[FloatArray, int], FloatArray]


def smoothstep(u: FloatArray) -> FloatArray:
    """Quintic smoothstep ``u³(10 − 15u + 6u²)`` on [0, 1] (C² continuous), clipped outside."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u * u)


def envelope(tau: FloatArray, duration: float, ramp: float = 1.0) -> FloatArray:
    """Fade-in over ``ramp`` s, 1 in the middle, fade-out over the last ``ramp`` s."""
    return smoothstep(tau / ramp) * smoothstep((duration - tau) / ramp)


def _ud(tau: FloatArray, seed: int) -> FloatArray:
    z = -0.08 * 0.5 * (1.0 - np.cos(2.0 * math.pi * 0.1 * tau))
    return np.stack((0.25 * z, np.zeros_like(z), z), axis=1)


def _lr(tau: FloatArray, seed: int) -> FloatArray:
    y = 0.10 * np.sin(2.0 * math.pi * 0.1 * tau) * envelope(tau, 20.0)
    return np.stack((np.zeros_like(y), y, 0.10 * y), axis=1)


def _fb(tau: FloatArray, seed: int) -> FloatArray:
    x = 0.10 * np.sin(2.0 * math.pi * 0.1 * tau) * envelope(tau, 20.0)
    return np.stack((x, 0.25 * x, np.zeros_like(x)), axis=1)


def _random3d(tau: FloatArray, seed: int) -> FloatArray:
    rng = np.random.default_rng(seed)
    out = np.zeros((tau.shape[0], 3))
    env = envelope(tau, 30.0, ramp=2.0)
    for axis in range(3):
        freqs = rng.uniform(0.03, 0.3, size=8)
        amps = rng.uniform(0.3, 1.0, size=8) / (1.0 + freqs / 0.1)
        phases = rng.uniform(0.0, 2.0 * math.pi, size=8)
        sig = np.sin(2.0 * math.pi * np.outer(tau, freqs) + phases) @ amps
        sig *= env
        out[:, axis] = 0.08 * sig / np.max(np.abs(sig))
    return out


def _sway(tau: FloatArray, seed: int) -> FloatArray:
    env = envelope(tau, 20.0)
    ph = 2.0 * math.pi * 0.5 * tau
    return np.stack((0.03 * np.cos(ph) * env, 0.03 * np.sin(ph) * env, np.zeros_like(tau)), 1)


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset("ud", "up-down: squat 8 cm, 2 cycles at 0.1 Hz, 25 % into x", 20.0, 2, _ud),
        Preset("lr", "left-right: sway ±10 cm, 2 cycles at 0.1 Hz, 10 % into z", 20.0, 1, _lr),
        Preset("fb", "forward-backward: ±10 cm, 2 cycles at 0.1 Hz, 25 % into y", 20.0, 0, _fb),
        Preset("random3d", "random 3-D within ±8 cm, band-limited ≤ 0.3 Hz", 30.0, None, _random3d),
        Preset("sway", "fast sway: 3 cm circle in x-y at 0.5 Hz", 20.0, None, _sway),
    )
}


def get_preset(name: str) -> Preset:
    """The preset called ``name``."""
    if name not in PRESETS:
        raise UnknownNameError("preset", name, list(PRESETS))
    return PRESETS[name]


def make_trajectory(
    name: str,
    *,
    seed: int = 7,
    heading: float = 0.0,
    home: tuple[float, float, float] = HOME_POSITION,
    rate: float = RATE,
) -> TorsoTrajectory:
    """The torso trajectory of preset ``name`` in Σ_I.

    Args:
        name: preset name (see :data:`PRESETS`).
        seed: random seed (only ``random3d`` uses it).
        heading: yaw of the user about the world z axis (rad); the motion axes turn with it.
        home: home position of the torso frame in Σ_I (m).
        rate: sampling rate of the generated trajectory (Hz).
    """
    preset = get_preset(name)
    total = STILL_BEFORE + preset.duration + STILL_AFTER
    t = np.arange(0.0, total + 0.5 / rate, 1.0 / rate)
    tau = np.clip(t - STILL_BEFORE, 0.0, preset.duration)
    disp = preset.shape(tau, seed)
    q_head = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), heading)
    c, s = math.cos(heading), math.sin(heading)
    r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    p = np.asarray(home, dtype=np.float64) + disp @ r.T
    q = np.tile(q_head, (t.shape[0], 1))
    w = np.zeros((t.shape[0], 3))
    return TorsoTrajectory(
        t, p, q, w=w, name=name, source=f"preset {name}: {preset.description} (seed {seed})"
    )
