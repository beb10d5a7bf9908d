"""Simulated mount-calibration sessions with a known true mount (to measure the calibration).

The wearer moves in all six torso degrees of freedom (sums of sines: ±3 cm per axis, roll ±5°,
pitch ±6°, yaw ±10°, periods 4–9 s) while the arm — mounted on the *true* mount — holds its EE
on a fixed point of the world: each sample's joints come from a position-only damped Newton
step chain from the previous ones (the EE orientation is left free, as an arm touching a point
would). The suit's samples carry its noise (default 1 mm, 0.2°, as the ``paper`` conditions),
the joints 1e-4 rad, the tracker (when asked for) 0.5 mm — assumptions stated here, not measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.spatial import FloatArray


@dataclass(frozen=True)
class Session:
    """One calibration session: per sample the time (s), the torso pose as the suit measured
    it (m in Σ_I; quaternion w, x, y, z), the measured joints (rad), and the tracker's EE
    positions (m, its frame) or None; ``point`` the true fixed EE point (m, Σ_I) and
    ``ik_error`` the largest distance of the true EE from it (m; 0 when the arm did not hold
    a point)."""

    t: FloatArray
    p_h: FloatArray
    q_h: FloatArray
    q: FloatArray
    tracked: FloatArray | None
    point: FloatArray
    ik_error: float


def torso_motion(t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The session's torso positions (K, 3) m and rotation matrices (K, 3, 3)."""
    p = np.stack(
        [0.03 * np.sin(2 * math.pi * t / 7.0),
         0.03 * np.sin(2 * math.pi * t / 5.3 + 1.0),
         1.3 + 0.03 * np.sin(2 * math.pi * t / 6.1 + 2.0)], axis=1
    )  # fmt: skip
    rpy = np.stack(
        [np.radians(5) * np.sin(2 * math.pi * t / 4.3),
         np.radians(6) * np.sin(2 * math.pi * t / 5.7 + 0.5),
         np.radians(10) * np.sin(2 * math.pi * t / 8.9 + 1.5)], axis=1
    )  # fmt: skip
    return p, Rotation.from_euler("xyz", rpy).as_matrix()


def simulate_session(
    arm: ArmModel,
    true_mount: Mount,
    q0: FloatArray,
    *,
    duration: float = 60.0,
    rate: float = 60.0,
    noise_pos: float = 0.001,
    noise_rot_deg: float = 0.2,
    noise_joint: float = 1e-4,
    tracker_noise: float | None = None,
    hold: bool = True,
    seed: int = 0,
) -> Session:
    """A fixed-point session (module docstring); with ``tracker_noise`` (m) also the EE seen
    by a tracker whose frame is turned 30° about z and shifted (1, 2, 0) m from Σ_I. With
    ``hold=False`` the arm does not hold a point but moves every joint on its own sine
    (±0.25 rad, periods 3–7 s) — what the tracker procedure needs, since a tracker looking at
    a point that does not move cannot tell its own orientation."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / rate)
    p_h, r_h = torso_motion(t)
    q = np.array(q0, dtype=np.float64)
    p_b0, _ = arm.fk(q)
    point = p_h[0] + r_h[0] @ (true_mount.p_hb + true_mount.r_hb @ p_b0)
    qs, worst, ee = [], 0.0, []
    periods = np.linspace(3.0, 7.0, arm.n)
    for k in range(len(t)):
        if not hold:
            q = np.asarray(q0) + 0.25 * np.sin(2 * math.pi * t[k] / periods + np.arange(arm.n))
            p, _ = arm.fk(q)
            qs.append(q.copy())
            ee.append(p_h[k] + r_h[k] @ (true_mount.p_hb + true_mount.r_hb @ p))
            continue
        # where the EE must be in Σ_B for the true EE to sit on the point
        target = true_mount.r_hb.T @ (r_h[k].T @ (point - p_h[k]) - true_mount.p_hb)
        for _ in range(4):
            p, _ = arm.fk(q)
            jac = arm.jacobian(q)[:3]
            q = q + jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(3), target - p)
        p, _ = arm.fk(q)
        worst = max(worst, float(np.linalg.norm(target - p)))
        qs.append(q.copy())
        ee.append(p_h[k] + r_h[k] @ (true_mount.p_hb + true_mount.r_hb @ p))
    noisy_r = Rotation.from_rotvec(rng.normal(0, math.radians(noise_rot_deg), (len(t), 3)))
    q_h = (noisy_r * Rotation.from_matrix(r_h)).as_quat()[:, [3, 0, 1, 2]]  # → w, x, y, z
    tracked = None
    if tracker_noise is not None:
        r_w = Rotation.from_euler("z", 30, degrees=True).as_matrix()
        tracked = np.array(ee) @ r_w.T + np.array([1.0, 2.0, 0.0])
        tracked = tracked + rng.normal(0, tracker_noise, tracked.shape)
    return Session(
        t=t,
        p_h=p_h + rng.normal(0, noise_pos, p_h.shape),
        q_h=q_h,
        q=np.array(qs) + rng.normal(0, noise_joint, (len(t), arm.n)),
        tracked=tracked,
        point=point,
        ik_error=worst,
    )
