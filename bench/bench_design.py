"""The design studies on FD-3 against one modal analysis, in this run: the isolator design
(default groups by name stem, margin 15 % at the nominal speed; the default scope, the
whole operating range, is timed too: it proves infeasible and also searches for the
binding constraint), and the tolerance study at 1000 samples (rubber ±20 %, one factor per
group). Medians of repeats, in wall time and in this process's CPU time; each ratio is to
the median of one exact modal analysis of FD-3 measured just before that study, on the same
clock. The CPU-time ratio is the one to read on a shared machine: other processes' load
inflates wall times unevenly (a 2 ms modal analysis and a 15 s search see different loads).
Run: `.venv/bin/python bench/bench_design.py [repeats]`.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.blas import limit
from app.dynamics import load_preset, modal_analysis
from app.dynamics.isolators import design_isolators
from app.dynamics.tolerance import tolerance_study
from bench.timing import median_time


def main(repeats: int = 3) -> None:
    limit(1)  # one BLAS thread, as the app's analysis workers run (and no CPU spent spinning)
    fd3 = load_preset("fd3")

    def modal_time(clock: Any) -> float:
        return median_time(lambda: modal_analysis(fd3), max(20, 10 * repeats), clock=clock)

    runs = {
        "isolator design, scope nominal": lambda: design_isolators(fd3, scope="nominal"),
        "isolator design, scope range (infeasible)": lambda: design_isolators(fd3),
        "tolerance, 1000 samples": lambda: tolerance_study(
            fd3, {"isolator": 0.2}, correlated=True, samples=1000, seed=1
        ),
    }
    for name, fn in runs.items():
        for label, clock in (("wall", time.perf_counter), ("CPU", time.process_time)):
            t_modal = modal_time(clock)
            t = median_time(fn, repeats, warmup=0, clock=clock)
            print(
                f"{name}, {label}: {t:.2f} s (median of {repeats}) = {t / t_modal:.0f} modal "
                f"analyses of FD-3 (exact, 18 DOF; {1e3 * t_modal:.2f} ms each, just before)"
            )
    d = design_isolators(fd3, scope="nominal")
    print(f"  evaluations of the nominal search: {d.evaluations}; feasible {d.feasible}")
    print(f"  {d.verdict}")
    r = tolerance_study(fd3, {"isolator": 0.2}, correlated=True, samples=1000, seed=1)
    print(f"  {r.verdict}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
