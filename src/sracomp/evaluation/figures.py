"""Figures: the paper's six-panel run figure and the comparison bar chart (matplotlib, Agg).

An adapter: matplotlib is imported here only, when a figure is drawn.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sracomp.body.clearance import NEAR
from sracomp.evaluation.compare import CompareRow
from sracomp.sim.kinematic import SimulationResult
from sracomp.spatial import relative_rotvec

_AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def relative_rotvec_deg(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Rotation vector (deg) of ``q ⊗ q_ref⁻¹`` per row of q (w, x, y, z): the rotation since
    ``q_ref`` expressed in the frame both are given in (Σ_B for the EE orientation)."""
    return np.degrees(relative_rotvec(q, q_ref))


#: A line of the run figure is drawn from at most this many buckets' minimum and maximum (a
#: panel is ~500 pixels wide): a long take's figure costs kB, not its 600 000 rows, and
#: keeps every peak.
PLOT_BUCKETS = 2000


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = PLOT_BUCKETS) -> tuple:
    """``(t, y)`` (N,) thinned to each of ``buckets`` equal runs' minimum and maximum, in
    time order (unchanged when N ≤ 2 × buckets): what a plot of all N points shows."""
    n = len(t)
    if n <= 2 * buckets:
        return t, y
    edges = np.linspace(0, n, buckets + 1).astype(int)
    runs = list(itertools.pairwise(edges))
    lo = np.array([a + int(np.argmin(y[a:b])) for a, b in runs])
    hi = np.array([a + int(np.argmax(y[a:b])) for a, b in runs])
    idx = np.sort(np.concatenate((lo, hi)))
    return t[idx], y[idx]


def _line(ax: Any, t: np.ndarray, y: np.ndarray, **kw: Any) -> None:
    ax.plot(*envelope(t, y), **kw)


def _clearance_panel(fig: Any, row: Any, result: SimulationResult, t_eval: float) -> None:
    """Panel (g), spanning the last row: each body part's clearance over the run (mm)."""
    for ax in row:
        ax.remove()
    ax = fig.add_subplot(row[0].get_gridspec()[-1, :])
    t = result.clearance_t
    ax.axvspan(t_eval, float(result.t[-1]), color="0.9", zorder=0)
    for part, d in (result.clearance or {}).items():
        _line(ax, t, 1000.0 * d, lw=1.0, label=part)
    ax.axhline(1000.0 * NEAR, color="k", ls="--", lw=0.8, label="d_s (keep_clear)")
    ax.axhline(0.0, color="r", lw=0.8)
    ax.axvline(result.t_home, color="0.3", ls="--", lw=0.8)
    ax.set_title("(g) clearance of the links the joints move from the wearer, per part "
                 "(mm; < 0: overlap)", fontsize=10)  # fmt: skip
    ax.legend(loc="upper right", fontsize=7, ncol=3)
    ax.grid(alpha=0.3)
    ax.set_xlabel("time (s)")


def run_figure(result: SimulationResult, path: str | Path, title: str = "") -> None:
    """Six panels as in the paper's Figs. 8–9, saved as PNG at ``path``.

    (a) human motion w.r.t. Σ_H,t0, (b) joint velocity, (c) joint position, (d) EE motion w.r.t.
    Σ_B,t0, (e) EE orientation w.r.t. Σ_B,t0, (f) EE position in Σ_I (the optical tracker)
    minus the reference the indices use (the EE's true pose at homing); where the run's
    clearance index was evaluated, (g) the clearance of the links the joints move from each
    body part (mm), with the dampers' safety distance. Every panel marks the homing instant
    (dashed) and shades the evaluation window. A long run's lines are drawn from their
    min/max envelope (:func:`envelope`).
    """
    plt = _pyplot()
    t = result.t
    clear = bool(result.clearance) and result.clearance_t is not None
    fig, axes = plt.subplots(4 if clear else 3, 2, figsize=(12, 13 if clear else 10),
                             sharex=True, squeeze=False)  # fmt: skip
    home = int(np.argmax(t >= result.t_home))
    human = (result.torso_p - result.torso_p[home]) @ result.home_r.T * 1000.0
    ee_b = (result.ee_p_b - result.ee_p_b[home]) * 1000.0
    ee_w = (result.ee_p - result.home_ee_p) * 1000.0
    rot = relative_rotvec_deg(result.ee_q_b, result.ee_q_b[home])
    t_eval = float(result.meta.get("evaluation_from_s", result.t_home))
    panels = [
        (axes[0, 0], human, "(a) human motion w.r.t. Σ_H,t0 (mm)"),
        (axes[1, 1], ee_b, "(d) EE motion w.r.t. Σ_B,t0 (mm)"),
        (axes[2, 0], rot, "(e) EE orientation w.r.t. Σ_B,t0, rotation vector (deg)"),
        (axes[2, 1], ee_w, "(f) EE position in Σ_I minus the reference (EE at homing) (mm)"),
    ]
    for ax in axes.flat:
        ax.axvline(result.t_home, color="0.3", ls="--", lw=0.8)
        ax.axvspan(t_eval, float(t[-1]), color="0.9", zorder=0)
    axes[0, 0].text(result.t_home, 1.0, " homed", transform=axes[0, 0].get_xaxis_transform(),
                    va="top", fontsize=8, color="0.3")  # fmt: skip
    for ax, data, label in panels:
        for i, name in enumerate("xyz"):
            _line(ax, t, data[:, i], color=_AXIS_COLOURS[i], label=name, lw=1.0)
        ax.set_title(label, fontsize=10)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    vel_lim = result.limits.velocity
    for j, name in enumerate(result.joint_names):
        _line(axes[0, 1], t, result.qdot[:, j], lw=1.0, label=name)
        _line(axes[1, 0], t, result.q[:, j], lw=1.0, label=name)
    if np.allclose(vel_lim, vel_lim[0]):
        for sign in (-1, 1):
            axes[0, 1].axhline(sign * vel_lim[0], color="k", ls="--", lw=0.8)
    axes[0, 1].set_title("(b) joint velocity command (rad/s)", fontsize=10)
    axes[1, 0].set_title("(c) joint position (rad)", fontsize=10)
    for ax in (axes[0, 1], axes[1, 0]):
        ax.legend(loc="upper right", fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
    if clear:
        _clearance_panel(fig, axes[3], result, t_eval)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(title or str(result.meta.get("method", "")), fontsize=12)
    fig.tight_layout()
    fig.savefig(path, dpi=90, format="png")
    plt.close(fig)


def compare_figure(rows: Sequence[CompareRow], path: str | Path) -> None:
    """Bar chart of RMS EE position error (mm, log scale): presets × methods, per condition set."""
    plt = _pyplot()
    conds = list(dict.fromkeys(r.conditions for r in rows))
    presets = list(dict.fromkeys(r.preset for r in rows))
    methods = list(dict.fromkeys(r.method for r in rows))
    width_in = max(6.0, 0.35 * len(presets) * len(methods) ** 0.5 * 2)
    fig, axes = plt.subplots(1, len(conds), figsize=(width_in * len(conds), 4.5), squeeze=False)
    width = 0.8 / max(1, len(methods))
    x = np.arange(len(presets))
    for ax, cond in zip(axes[0], conds, strict=True):
        for i, method in enumerate(methods):
            rms = {
                r.preset: 1000.0 * r.rms_pos
                for r in rows
                if (r.conditions, r.method) == (cond, method)
            }
            vals = [rms.get(preset, np.nan) for preset in presets]
            ax.bar(x + (i - (len(methods) - 1) / 2) * width, vals, width, label=method)
        ax.set_xticks(x, presets)
        ax.set_yscale("log")
        ax.set_ylabel("RMS EE position error (mm)")
        ax.set_title(f"conditions: {cond}")
        ax.grid(axis="y", alpha=0.3, which="both")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(methods), fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    fig.savefig(path, dpi=90, format="png")
    plt.close(fig)
