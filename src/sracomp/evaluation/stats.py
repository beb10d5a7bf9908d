"""Summary statistics over repeated runs (seeds): mean and a Student-t confidence interval."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def mean_interval_text(values: Sequence[float], fmt: str = ".2f") -> str:
    """``values`` as "mean ± half-width" of :func:`mean_interval` in format ``fmt``; the value
    alone where there is a single one (no interval)."""
    mean, half = mean_interval(values)
    return f"{mean:{fmt}}" if len(values) == 1 else f"{mean:{fmt}} ± {half:{fmt}}"


def mean_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float]:
    """Mean of ``values`` and the half-width of its two-sided ``level`` confidence interval.

    The interval is the Student-t one for the mean of independent samples,
    ``t_{(1+level)/2, n-1} · s / √n`` with ``s`` the sample standard deviation (ddof = 1); the
    seeds of a benchmark are such samples. With a single value the half-width is NaN (no spread
    can be estimated from one run). Units are those of ``values``.
    """
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or x.size == 0:
        raise ValueError("mean_interval needs a non-empty 1-D sequence")
    if not 0.0 < level < 1.0:
        raise ValueError(f"confidence level must be in (0, 1), got {level}")
    mean = float(x.mean())
    if x.size == 1:
        return mean, float("nan")
    # imported here: scipy.stats costs about a second of start-up, which every command that
    # only imports this module (simulate, replay) would pay
    from scipy import stats

    half = float(stats.t.ppf(0.5 + level / 2.0, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size))
    return mean, half
