"""What noise do real MVN torso samples carry? The suit's error model against real T8 data.

Usage: python -m benchmarks.experiments.real_noise [FIXTURES_DIR]   (default
    ../shared/fixtures/real)

For each real take with a T8 trajectory (the emokine dancer's segment positions at 240 Hz, the
MVN 2019 v4 upper-body export at 60 Hz) it prints, per take:

* the white-noise level the controller's online estimator would infer (``kf_adaptive``: the
  variance of third differences is 20 σ² for white noise) — for positions (mm) and, where the
  take has orientations, rotation increments (deg);
* the residual of a local cubic fit over 0.1 s (Savitzky–Golay), RMS (mm / deg): an upper bound
  of the white noise, since the motion's own curvature is in it too;
* the log-log slope of the positions' power spectrum between 5 Hz and a third of the sample
  rate (Welch): white noise would flatten it towards 0, a smooth fused output falls steeply
  (about −4 or below).

Against the simulated suit (``paper``/``datasheet``/``suit`` conditions: 1 mm and 0.2° white
noise): a real, fused MVN output carries far less white noise than that, which is why the
default method must let clean input through (strong tracking, docs/beyond-paper.md). Drift
cannot be measured on these files: they have no reference.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from scipy.signal import savgol_filter, welch

from sracomp.io.recordings import load_recording
from sracomp.spatial import relative_rotvec


def third_difference_sigma(x: np.ndarray) -> float:
    """σ (per axis) of white noise whose third differences have the variance of ``x``'s."""
    d3 = np.diff(x, n=3, axis=0)
    return float(math.sqrt(np.mean(d3**2) / 20.0))


def spectral_slope(t: np.ndarray, x: np.ndarray) -> float:
    """Log-log slope of the summed power spectrum of ``x`` (N, 3) between 5 Hz and rate / 3."""
    rate = 1.0 / float(np.median(np.diff(t)))
    f, pxx = welch(x - x.mean(axis=0), fs=rate, axis=0, nperseg=min(256, len(x)))
    band = (f >= 5.0) & (f <= rate / 3.0)
    if np.count_nonzero(band) < 3:
        return math.nan
    return float(np.polyfit(np.log(f[band]), np.log(pxx[band].sum(axis=1)), 1)[0])


def main() -> int:
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "../shared/fixtures/real")
    takes = [p for p in sorted(folder.glob("*")) if p.suffix in (".csv", ".mvnx")]
    if not takes:
        print(f"no MVN takes (.csv, .mvnx) in {folder}")
        return 1
    print("| take | rate Hz | white σ (3rd diff.) | cubic-fit residual RMS | PSD slope |")
    print("|---|---|---|---|---|")
    for path in takes:
        traj, _ = load_recording(str(path), "T8")
        rate = 1.0 / float(np.median(np.diff(traj.t)))
        n = max(5, round(0.1 * rate) | 1)
        pos = traj.p
        resid = pos - savgol_filter(pos, n, 3, axis=0)
        phi = relative_rotvec(traj.q, traj.q[0])
        rotating = float(np.ptp(phi)) > 1e-9
        sigma = f"{1000 * third_difference_sigma(pos):.4f} mm"
        rms = f"{1000 * math.sqrt(np.mean(np.sum(resid**2, axis=1) / 3)):.4f} mm"
        if rotating:
            rot_res = phi - savgol_filter(phi, n, 3, axis=0)
            sigma += f", {math.degrees(third_difference_sigma(phi)):.4f}°"
            rms += f", {math.degrees(math.sqrt(np.mean(np.sum(rot_res**2, axis=1) / 3))):.4f}°"
        slope = spectral_slope(traj.t, pos)
        print(f"| {path.name} | {rate:.0f} | {sigma} | {rms} | {slope:.1f} |")
    print("\nsimulated suit (paper / datasheet / suit conditions): 1 mm, 0.2° white noise "
          "(PSD slope 0 at its floor)")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
