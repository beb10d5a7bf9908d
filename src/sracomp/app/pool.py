"""Batches on this machine's cores: one function mapped over picklable items in worker processes.

``compare`` (its blocks of runs) and ``evaluate`` (its jobs) both go through :func:`map_items`:
with one worker the items run here, one after the other; with more, in a process pool of fresh
interpreters (``spawn``: numba's and Pinocchio's state is not fork-safe). Every item's result is
computed by the same function from the same arguments either way, so the results are the same
to the last digit; only their arrival order differs, and the returned list is in the items'
order.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")


def default_workers() -> int:
    """Worker processes by default: every core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def map_items(
    fn: Callable[[T], R],
    items: Sequence[T],
    workers: int = 1,
    progress: Callable[[int, R], None] | None = None,
) -> list[R]:
    """``[fn(item) for item in items]``, on ``workers`` processes (at most one per item).

    ``fn`` must be a module-level function and the items picklable when ``workers`` > 1.
    ``progress(index, result)`` is told of each result as it arrives.
    """
    workers = min(workers, len(items))
    if workers <= 1:
        out = []
        for i, item in enumerate(items):
            out.append(fn(item))
            if progress is not None:
                progress(i, out[-1])
        return out
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    context = multiprocessing.get_context("spawn")
    results: dict[int, R] = {}
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures = {pool.submit(fn, item): i for i, item in enumerate(items)}
        for future in as_completed(futures):
            i = futures[future]
            results[i] = future.result()
            if progress is not None:
                progress(i, results[i])
    return [results[i] for i in range(len(items))]
