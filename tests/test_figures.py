"""The run figure: the paper's six panels, and the clearance panel where the run's clearance
index was evaluated."""

from __future__ import annotations

import matplotlib
import numpy as np

from sracomp.evaluation.experiments import run_experiment
from sracomp.evaluation.figures import run_figure
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import get_conditions


def _drawn(result, tmp_path, monkeypatch):
    """The figure run_figure drew (kept from its close) and the PNG's height (px)."""
    import matplotlib.pyplot as plt

    kept = []
    monkeypatch.setattr(plt, "close", kept.append)
    run_figure(result, tmp_path / "figure.png")
    return kept[0], matplotlib.image.imread(tmp_path / "figure.png").shape[0]


def test_the_clearance_panel_draws_each_parts_clearance_in_mm(setup, tmp_path, monkeypatch):
    rec = run_experiment(setup, "rjm", make_trajectory("ud"), get_conditions("paper"))
    result = rec.result
    assert result.clearance and set(result.clearance) >= {"head", "trunk"}
    fig, height = _drawn(result, tmp_path, monkeypatch)
    panel = [ax for ax in fig.axes if ax.get_title().startswith("(g) clearance")]
    assert len(panel) == 1 and len(fig.axes) == 7
    lines = {ln.get_label(): ln for ln in panel[0].get_lines()}
    head = lines["head"].get_ydata()
    # the envelope of a short run is the series itself: the head's clearance in mm
    assert np.allclose(np.sort(head), np.sort(1000.0 * result.clearance["head"]))
    result.clearance = None
    fig, bare = _drawn(result, tmp_path, monkeypatch)
    assert len(fig.axes) == 6 and bare < height
