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
| lean | pitch about a point at hip height | ±10° | 2 cycles at 0.1 Hz | – |
| twist | yaw about the torso's vertical axis | ±15° | 2 cycles at 0.1 Hz | – |
| random6d | x, y, z and roll, pitch, yaw | ±6 cm, ±8° (yaw ±12°) | 30 s, ≤ 0.3 Hz | – |

The last three rotate the torso: the paper's assumption P1 does not hold for them.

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
from sracomp.spatial import (
    FloatArray,
    quat_from_axis_angle,
    quat_from_rotvec,
    quat_multiply,
    quat_to_matrix,
)

STILL_BEFORE = 3.0
STILL_AFTER = 2.0
RATE = 1000.0
#: Default home pose of the T8 frame: 1.30 m above the floor (an adult's mid-chest).
HOME_POSITION = (0.0, 0.0, 1.30)


@dataclass(frozen=True)
class Preset:
    """A named motion.

    ``shape(tau, seed)`` gives home-frame displacements (M, 3) of the torso origin for motion
    time τ; ``rotation(tau, seed)``, when set, gives rotation vectors (M, 3, rad) of the torso
    relative to its home orientation, applied about ``pivot`` (m, home frame, relative to the
    torso origin).
    """

    name: str
    description: str
    duration: float
    main_axis: int | None  # 0 x, 1 y, 2 z; None for 3-D motions
    shape: Callable[[FloatArray, int], FloatArray]
    rotation: Callable[[FloatArray, int], FloatArray] | None = None
    pivot: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def rotates(self) -> bool:
        """True if the torso turns (P1 does not hold)."""
        return self.rotation is not None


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
    return _band_limited(tau, seed, (0.08, 0.08, 0.08))


def _sway(tau: FloatArray, seed: int) -> FloatArray:
    env = envelope(tau, 20.0)
    ph = 2.0 * math.pi * 0.5 * tau
    return np.stack((0.03 * np.cos(ph) * env, 0.03 * np.sin(ph) * env, np.zeros_like(tau)), 1)


def _still(tau: FloatArray, seed: int) -> FloatArray:
    return np.zeros((tau.shape[0], 3))


def _lean(tau: FloatArray, seed: int) -> FloatArray:
    pitch = math.radians(10.0) * np.sin(2.0 * math.pi * 0.1 * tau) * envelope(tau, 20.0)
    return np.stack((np.zeros_like(pitch), pitch, np.zeros_like(pitch)), axis=1)


def _twist(tau: FloatArray, seed: int) -> FloatArray:
    yaw = math.radians(15.0) * np.sin(2.0 * math.pi * 0.1 * tau) * envelope(tau, 20.0)
    return np.stack((np.zeros_like(yaw), np.zeros_like(yaw), yaw), axis=1)


def _band_limited(tau: FloatArray, seed: int, amplitudes: tuple[float, ...]) -> FloatArray:
    """Sums of sinusoids ≤ 0.3 Hz per axis, faded in/out, scaled to ±amplitude (seeded)."""
    rng = np.random.default_rng(seed)
    out = np.zeros((tau.shape[0], len(amplitudes)))
    env = envelope(tau, float(tau[-1]) if tau[-1] > 0 else 30.0, ramp=2.0)
    for axis, amplitude in enumerate(amplitudes):
        freqs = rng.uniform(0.03, 0.3, size=8)
        amps = rng.uniform(0.3, 1.0, size=8) / (1.0 + freqs / 0.1)
        phases = rng.uniform(0.0, 2.0 * math.pi, size=8)
        sig = np.sin(2.0 * math.pi * np.outer(tau, freqs) + phases) @ amps
        sig *= env
        out[:, axis] = amplitude * sig / np.max(np.abs(sig))
    return out


def _random6d_translation(tau: FloatArray, seed: int) -> FloatArray:
    return _band_limited(tau, seed + 100, (0.06, 0.06, 0.06))


def _random6d_rotation(tau: FloatArray, seed: int) -> FloatArray:
    deg = math.radians
    return _band_limited(tau, seed + 200, (deg(8.0), deg(8.0), deg(12.0)))


#: Hip height relative to T8 (m): the lean pivots about a point this far below the torso origin.
HIP_BELOW_T8 = 0.35

PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset("ud", "up-down: squat 8 cm, 2 cycles at 0.1 Hz, 25 % into x", 20.0, 2, _ud),
        Preset("lr", "left-right: sway ±10 cm, 2 cycles at 0.1 Hz, 10 % into z", 20.0, 1, _lr),
        Preset("fb", "forward-backward: ±10 cm, 2 cycles at 0.1 Hz, 25 % into y", 20.0, 0, _fb),
        Preset("random3d", "random 3-D within ±8 cm, band-limited ≤ 0.3 Hz", 30.0, None, _random3d),
        Preset("sway", "fast sway: 3 cm circle in x-y at 0.5 Hz", 20.0, None, _sway),
        Preset(
            "lean",
            "lean: pitch ±10° at 0.1 Hz about a point at hip height",
            20.0,
            None,
            _still,
            _lean,
            (0.0, 0.0, -HIP_BELOW_T8),
        ),
        Preset(
            "twist",
            "twist: yaw ±15° at 0.1 Hz about the torso's vertical axis",
            20.0,
            None,
            _still,
            _twist,
        ),
        Preset(
            "random6d",
            "random 6-D: ±6 cm and ±8° (yaw ±12°), band-limited ≤ 0.3 Hz",
            30.0,
            None,
            _random6d_translation,
            _random6d_rotation,
        ),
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
    r_head = quat_to_matrix(q_head)
    q = np.tile(q_head, (t.shape[0], 1))
    w: FloatArray | None = np.zeros((t.shape[0], 3))
    if preset.rotation is not None:
        # Torso turned by R(φ) (home frame) about the pivot: its origin moves by (R − E)(−pivot).
        rotvec = preset.rotation(tau, seed)
        pivot = np.asarray(preset.pivot)
        for i, phi in enumerate(rotvec):
            r = quat_to_matrix(quat_from_rotvec(phi))
            disp[i] += (r - np.eye(3)) @ (-pivot)
            q[i] = quat_multiply(q_head, quat_from_rotvec(phi))
        w = None  # from the quaternions, by central differences at 1 kHz
    p = np.asarray(home, dtype=np.float64) + disp @ r_head.T
    return TorsoTrajectory(
        t, p, q, w=w, name=name, source=f"preset {name}: {preset.description} (seed {seed})"
    )
