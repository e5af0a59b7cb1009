"""8 concurrent mid-size analyses with one BLAS thread per process against OpenBLAS's own
default (one thread per core), in one run.

Each configuration is a pool of 8 worker processes (as 8 requests' analyses in flight in
the service's workers, or 8 instances on one host), each running the full modal analysis
(every mode, dense) of a 10-body chain (60 DOF) over and over; measured: the median
wall time of one analysis and the throughput of the 8 together. The one-thread arm limits
its workers with threadpoolctl as the service's worker initializer does; the default arm
removes the thread variables from its workers' environment before numpy loads.
Run: `.venv/bin/python bench/bench_blas.py` (part of `make bench`).
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.blas import ENV_VARS  # noqa: E402  (no numpy: app.blas imports none)

PROCESSES = 8


def init(threads: int | None) -> None:
    """Worker start: ``threads`` BLAS threads (None: the library's default)."""
    if threads is None:
        # importing app (this module did) set the variables; numpy is not loaded yet in
        # this spawned worker, so without them its BLAS starts with its own default
        for name in ENV_VARS:
            os.environ.pop(name, None)
    else:
        from app.blas import limit

        limit(threads)
    import app.dynamics  # noqa: F401  (numpy, scipy and the core loaded here)


def batch(bodies: int, repeats: int) -> tuple[list[float], int]:
    """``repeats`` full modal analyses of a chain; their times, s, and the BLAS threads."""
    from threadpoolctl import threadpool_info

    from app.dynamics import modal_analysis
    from app.dynamics.examples import chain

    machine = chain(bodies)
    modal_analysis(machine)  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        modal_analysis(machine)  # every mode: the dense path
        times.append(time.perf_counter() - t0)
    threads = max(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")
    return times, threads


def run(threads: int | None, bodies: int, repeats: int) -> tuple[float, float, int]:
    """(median s per analysis, analyses per second of the 8, BLAS threads seen)."""
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(
        PROCESSES, mp_context=ctx, initializer=init, initargs=(threads,)
    ) as ex:
        list(ex.map(batch, [bodies] * PROCESSES, [1] * PROCESSES))  # all started and warm
        t0 = time.perf_counter()
        results = list(ex.map(batch, [bodies] * PROCESSES, [repeats] * PROCESSES))
        wall = time.perf_counter() - t0
    times = [t for ts, _ in results for t in ts]
    return statistics.median(times), len(times) / wall, max(n for _, n in results)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bodies", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=30)
    args = ap.parse_args()
    one = run(1, args.bodies, args.repeats)
    default = run(None, args.bodies, args.repeats)
    cores = os.cpu_count()
    dof = 6 * args.bodies
    print(f"## {PROCESSES} concurrent full modal analyses, {args.bodies}-body chain ({dof} DOF), "
          f"{cores} cores")  # fmt: skip
    for name, (median, rate, threads) in (("1 BLAS thread", one), ("library default", default)):
        print(f"{name:16s} ({threads} threads): median {median * 1e3:8.1f} ms per analysis, "
              f"{rate:7.1f} analyses/s")  # fmt: skip
    print(f"default / one thread, median time: {default[0] / one[0]:6.2f} x; "
          f"throughput one / default: {one[1] / default[1]:5.2f} x")  # fmt: skip


if __name__ == "__main__":
    main()
