"""The benchmarks' one timing rule: the median of repeats after a warm-up."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping
from typing import Any


def median_time(
    fn: Callable[[], Any],
    repeats: int,
    warmup: int = 1,
    clock: Callable[[], float] = time.perf_counter,
) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls, s (``clock=time.process_time``:
    this process's CPU time instead, which other processes' load does not inflate)."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return statistics.median(times)


def interleaved_medians(
    fns: Mapping[str, Callable[[], Any]],
    repeats: int,
    warmup: int = 1,
    clock: Callable[[], float] = time.process_time,
) -> dict[str, float]:
    """Median time of each of ``fns`` over ``repeats`` rounds, s; every round calls each
    once in turn, so a change of the machine's load falls on all of them alike (default
    clock: this process's CPU time, which other processes' load does not inflate)."""
    for _ in range(warmup):
        for fn in fns.values():
            fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = clock()
            fn()
            times[name].append(clock() - t0)
    return {name: statistics.median(ts) for name, ts in times.items()}


def one_blas_thread() -> None:
    """Run the rest of this process on one BLAS thread (as the service's workers do)."""
    from app import blas

    blas.limit(1)
