"""Identification of the three FD-3 element groups from 16 natural frequencies (0.5 % noise):
`identify` (analytic sensitivities of the linear-in-factors model, four starts) against a
plain finite-difference least squares (one start, every evaluation a full modal analysis
of the re-assembled machine), both in this run. Run: `.venv/bin/python bench/bench_identify.py`.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.dynamics import apply_condition, load_preset, modal_analysis
from app.dynamics.identify import Measured, default_groups, identify

TRUTH = {"isolator": 0.7, "spindle-bearing": 0.8, "rotor-bearing": 1.0}


def main(repeats: int = 5) -> None:
    fd3 = load_preset("fd3")
    groups = default_groups(fd3)
    cond = {e: {"stiffness": TRUTH[g]} for g, members in groups.items() for e in members}
    f = modal_analysis(apply_condition(fd3, cond)).frequencies_hz[2:]
    fm = f * (1 + 0.005 * np.random.default_rng(0).standard_normal(f.size))

    def ours() -> dict:
        return identify(fd3, Measured(fm), groups)

    evaluations = 0

    def naive_residuals(x: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        evaluations += 1
        c = {e: {"stiffness": float(x[k])} for k, m in enumerate(groups.values()) for e in m}
        model = modal_analysis(apply_condition(fd3, c)).frequencies_hz[2:]
        return (model - fm) / (0.005 * fm)

    def naive():
        return least_squares(naive_residuals, np.ones(len(groups)), jac="2-point",
                             bounds=(0.02, 5.0), x_scale="jac")  # fmt: skip

    t_ours, t_naive = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        rep = ours()
        t_ours.append(time.perf_counter() - t0)
        evaluations = 0
        t0 = time.perf_counter()
        sol = naive()
        t_naive.append(time.perf_counter() - t0)
    a, b = statistics.median(t_ours), statistics.median(t_naive)
    print("## Identification: FD-3, 3 groups, 16 frequencies, 0.5 % noise (medians)")
    ours_f = [round(g["stiffness_factor"], 3) for g in rep["groups"]]
    print(f"identify (analytic, 4 starts): {a * 1e3:8.1f} ms, {rep['evaluations']} eigen-solves "
          f"(18×18 eigh), factors {ours_f}")  # fmt: skip
    print(f"plain FD least squares:        {b * 1e3:8.1f} ms, {evaluations} full modal analyses, "
          f"factors {[round(float(x), 3) for x in sol.x]}")  # fmt: skip
    print(f"ratio (plain / identify):      {b / a:8.2f} ×   truth {list(TRUTH.values())}")


if __name__ == "__main__":
    main()
