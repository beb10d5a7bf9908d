"""Mean and confidence interval over seeds, and the seed-aggregated RMS matrix."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sracomp.evaluation.compare import CompareRow, rows_to_matrix
from sracomp.evaluation.stats import mean_interval


def test_interval_matches_the_closed_form():
    # 1..10: mean 5.5, sample sd sqrt(55/6); t_{0.975, 9} = 2.2621571628 (statistical tables)
    mean, half = mean_interval(range(1, 11))
    assert mean == pytest.approx(5.5)
    assert half == pytest.approx(2.2621571628 * math.sqrt(55 / 6) / math.sqrt(10), rel=1e-9)
    # two values 1, 3: sd = sqrt(2), so the half-width is t_{0.975, 1} = 12.7062047362
    assert mean_interval([1.0, 3.0])[1] == pytest.approx(12.7062047362)


def test_interval_covers_the_true_mean_at_its_level():
    rng = np.random.default_rng(3)
    hits = 0
    trials = 4000
    for _ in range(trials):
        mean, half = mean_interval(rng.normal(2.0, 0.5, size=10))
        hits += abs(mean - 2.0) <= half
    assert 0.935 <= hits / trials <= 0.965  # binomial sd of the rate ≈ 0.0034


def test_single_value_and_bad_input():
    mean, half = mean_interval([4.2])
    assert mean == 4.2 and math.isnan(half)
    with pytest.raises(ValueError):
        mean_interval([])
    with pytest.raises(ValueError):
        mean_interval([1.0, 2.0], level=1.0)


def _row(**kw) -> CompareRow:
    fields = {f.name: 0.0 for f in dataclasses.fields(CompareRow)}
    fields.update(conditions="paper", preset="ud", method="rjm", engine="kinematic", axis="z")
    fields.update(kw)
    return CompareRow(**fields)


def test_matrix_summarises_repeated_cells_over_seeds():
    rms = [0.008, 0.009, 0.010]
    rows = [_row(rms_pos=v) for v in rms] + [_row(method="ours", rms_pos=0.001)]
    mean, half = mean_interval([1000 * v for v in rms])
    lines = rows_to_matrix(rows, "paper").splitlines()
    assert lines[0] == "| preset | rjm | ours |"
    assert lines[2] == f"| ud | {mean:.2f} ± {half:.2f} | 1.00 |"


def test_compare_cli_over_seeds(tmp_path, capsys):
    import json

    from sracomp.cli.main import main

    out = tmp_path / "c"
    argv = ["compare", "--presets", "ud", "--methods", "none,rjm", "--seeds", "2", "--seed", "5"]
    code = main([*argv, "--out", str(out), "--no-figure"])
    err = capsys.readouterr().err
    assert code == 0, err
    data = json.loads((out / "compare.json").read_text())
    assert data["meta"]["seeds"] == [5, 6]
    by_method: dict[str, list[float]] = {}
    for r in data["seed_rows"]:
        by_method.setdefault(r["method"], []).append(1000 * r["rms_pos"])
    assert {m: len(v) for m, v in by_method.items()} == {"none": 2, "rjm": 2}
    # two seeds: half-width = t_{0.975, 1} · |a − b| / 2 (sd of two values = |a − b| / √2)
    a, b = by_method["rjm"]
    text = (out / "compare_seeds.md").read_text()
    assert f"{(a + b) / 2:.2f} ± {12.7062047362 * abs(a - b) / 2:.2f}" in text
    assert a != b  # the seeds differ
    # compare.md keeps the first seed's full table
    assert f"{a:.2f}" in (out / "compare.md").read_text()
    code = main(["compare", "--presets", "ud", "--methods", "rjm", "--seeds", "0", "--out", "x"])
    assert code != 0 and "--seeds must be at least 1" in capsys.readouterr().err
