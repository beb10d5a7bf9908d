"""Does a recording's velocity channel integrate to its own poses? Per MVNX file of
``../shared/fixtures``, computed here with SciPy's rotations, apart from the estimator.

Usage: python -m benchmarks.experiments.channel_consistency [--figure docs/images/…png]

Issue 37 (the MVN v4 take's 1.45×): `ours` fuses the suit's velocity channel as configured
(``kf_meas_vel`` 0.01 m/s, ``kf_meas_angvel`` 0.002 rad/s: a gyroscope's). For each file's T8
this prints the white-equivalent disagreement of each channel with the poses — each sample's
increment (position; rotation vector of R_k R_{k−1}ᵀ, Σ_I) less the channel's trapezoid
over it, √(2 · per-axis mean square) / Δt — beside the poses' own noise (third differences,
20 σ²), and the noise the estimator ends the file with (``channel_noise``, which judges the
same thing online from its tenth sample). ``--figure``: the v4 take's angular velocity as
the channel gives it and as its orientations give it (central differences), per axis.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from benchmarks import common
from sracomp.compensation.estimation import KalmanTuning, make_estimator
from sracomp.io.mvnx import read_torso
from sracomp.motion.trajectory import TorsoSample, TorsoTrajectory


def disagreement(traj: TorsoTrajectory) -> tuple[float, float, float, float]:
    """(linear m/s, angular rad/s) white-equivalent disagreement of the channel with the
    poses, and the poses' own noise (m, rad) from their third differences."""
    dt = np.diff(traj.t)
    rot = Rotation.from_quat(traj.q[:, [1, 2, 3, 0]])
    phi = (rot[1:] * rot[:-1].inv()).as_rotvec()
    e_v = np.diff(traj.p, axis=0) - 0.5 * (traj.v[1:] + traj.v[:-1]) * dt[:, None]
    e_w = phi - 0.5 * (traj.w[1:] + traj.w[:-1]) * dt[:, None]
    mean_dt = float(np.mean(dt))
    lin = math.sqrt(2.0 * np.mean(e_v**2)) / mean_dt
    ang = math.sqrt(2.0 * np.mean(e_w**2)) / mean_dt
    sig_p = math.sqrt(np.mean(np.diff(traj.p, n=3, axis=0) ** 2) / 20.0)
    sig_r = math.sqrt(np.mean(np.diff(phi, n=2, axis=0) ** 2) / 20.0)
    return lin, ang, sig_p, sig_r


def estimated(traj: TorsoTrajectory) -> tuple[float, float]:
    """The channel noise `ours`' estimator (IMM, adaptive, fusing) ends the file with."""
    est = make_estimator("imm", KalmanTuning(adaptive=True, fuse_velocity=True))
    samples = [TorsoSample(float(t), p, q, v, w)
               for t, p, q, v, w in zip(traj.t, traj.p, traj.q, traj.v, traj.w, strict=True)]
    est.reset(samples[0])
    for s in samples[1:]:
        est.update(s)
    return est.channel_noise


def figure(path: str, traj: TorsoTrajectory) -> None:
    """The take's angular velocity from its channel and from its orientations, per axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rot = Rotation.from_quat(traj.q[:, [1, 2, 3, 0]])
    central = (rot[2:] * rot[:-2].inv()).as_rotvec() / (traj.t[2:] - traj.t[:-2])[:, None]
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 6.0), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(traj.t, traj.w[:, i], label="the file's angularVelocity")
        ax.plot(traj.t[1:-1], central[:, i], label="from its orientations (central differences)")
        ax.set_ylabel(f"ω_{'xyz'[i]} (rad/s, Σ_I)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title(f"{traj.name}: T8's angular velocity, channel against poses")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"\nwrote {path}")


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--figure", default="", help="write the v4 take's figure here")
    args = parser.parse_args()
    files = sorted(Path(common.REAL_TAKES).parent.rglob("*.mvnx"))
    if not files:
        raise SystemExit(f"no MVNX file under {Path(common.REAL_TAKES).parent}")
    tuning = KalmanTuning()
    print(f"configured: {tuning.meas_vel:g} m/s, {tuning.meas_angvel:g} rad/s\n")
    print("| file | frames | linear: disagreement m/s (estimator's) | angular: rad/s (estimator's) "
          "| poses' noise mm / mrad |\n|---|---|---|---|---|")  # fmt: skip
    v4 = None
    for path in files:
        traj = read_torso(path).trajectory
        if not (traj.has_v and traj.has_w):
            print(f"| {path.name} | {len(traj.t)} | no channel | no channel | – |")
            continue
        lin, ang, sig_p, sig_r = disagreement(traj)
        r_v, r_w = estimated(traj) if len(traj.t) > 12 else (math.nan, math.nan)
        print(f"| {path.name} | {len(traj.t)} | {lin:.4f} ({r_v:.4f}) | {ang:.4f} ({r_w:.4f}) | "
              f"{1000 * sig_p:.3f} / {1000 * sig_r:.3f} |")  # fmt: skip
        if v4 is None or len(traj.t) > len(v4.t):
            v4 = traj
    if args.figure and v4 is not None:
        figure(args.figure, v4)


if __name__ == "__main__":
    main()
