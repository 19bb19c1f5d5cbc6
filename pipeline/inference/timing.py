"""Wall-clock timing of a call, for the speed figures that results and benchmarks report.

Timings on a shared machine are noisy: report them as ratios measured in one process."""
from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

__all__ = ["call_times"]


def call_times(fn: Callable[[], object], repeats: int, *, warm_up: bool = True) -> np.ndarray:
    """Wall times (s) of `repeats` calls of `fn`, after one untimed warm-up call (compiled
    kernels and caches are then ready)."""
    if repeats < 1:
        raise ValueError(f"`repeats` must be positive, got {repeats!r}")
    if warm_up:
        fn()
    times = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - start
    return times
