"""Identification of the three FD-3 element groups from 16 natural frequencies (0.5 % noise),
in this run: the local fit alone (multi-start bounded least squares with analytic
sensitivities, σ from (JᵀJ)⁻¹ — what `identify` did before the global checks), the full
`identify` (local fit + a profile-likelihood interval per factor + χ² goodness of fit), and a
plain finite-difference least squares (one start, every evaluation a full modal analysis).
Also the profile intervals against the local ±1.96σ. Medians of repeats.
Run: `.venv/bin/python bench/bench_identify.py`.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.dynamics import apply_condition, load_preset, modal_analysis
from app.dynamics.identify import Measured, _Problem, default_groups, identify
from bench.timing import median_time

TRUTH = {"isolator": 0.7, "spindle-bearing": 0.8, "rotor-bearing": 1.0}


def main(repeats: int = 5) -> None:
    fd3 = load_preset("fd3")
    groups = default_groups(fd3)
    cond = {e: {"stiffness": TRUTH[g]} for g, members in groups.items() for e in members}
    f = modal_analysis(apply_condition(fd3, cond)).frequencies_hz[2:]
    fm = f * (1 + 0.005 * np.random.default_rng(0).standard_normal(f.size))
    measured = Measured(fm)

    def local() -> tuple[np.ndarray, np.ndarray]:
        prob = _Problem(fd3, groups, measured, False)
        starts = [np.zeros(3)] + [np.log([0.6 if j == k else 1.0 for j in range(3)])
                                  for k in range(3)]  # fmt: skip
        best = min((prob.fit(x0) for x0 in starts), key=lambda s: s.cost)
        std = np.sqrt(np.diag(np.linalg.inv(best.J.T @ best.J)))
        return best.x, std

    evaluations = 0

    def naive_residuals(x: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        evaluations += 1
        c = {e: {"stiffness": float(x[k])} for k, m in enumerate(groups.values()) for e in m}
        model = modal_analysis(apply_condition(fd3, c)).frequencies_hz[2:]
        return (model - fm) / (0.005 * fm)

    def naive() -> object:
        return least_squares(naive_residuals, np.ones(len(groups)), jac="2-point",
                             bounds=(0.02, 5.0), x_scale="jac")  # fmt: skip

    t_local = median_time(local, repeats)
    t_full = median_time(lambda: identify(fd3, measured, groups).to_dict(), repeats)
    evaluations = 0
    t_naive = median_time(naive, repeats, warmup=0)
    n_naive = evaluations // repeats
    rep = identify(fd3, measured, groups).to_dict()
    x, std = local()
    print("## Identification: FD-3, 3 groups, 16 frequencies, 0.5 % noise (medians)")
    print(f"local fit (analytic, 4 starts):        {t_local * 1e3:8.1f} ms")
    print(f"identify (local + profiles + χ² test): {t_full * 1e3:8.1f} ms, "
          f"{rep['evaluations']} eigen-solves (18×18)")  # fmt: skip
    print(f"plain FD least squares:                {t_naive * 1e3:8.1f} ms, "
          f"{n_naive} full modal analyses")  # fmt: skip
    print(f"ratio identify / local fit:            {t_full / t_local:8.2f} ×  (the global check)")
    print(f"ratio plain FD / identify:             {t_naive / t_full:8.2f} ×")
    print("group            truth   factor  local ±1.96σ       profile 95 % interval")
    for k, g in enumerate(rep["groups"]):
        lo_l, hi_l = (math.exp(x[k] - 1.96 * std[k]), math.exp(x[k] + 1.96 * std[k]))
        lo_p, hi_p = g["stiffness_interval"]
        print(f"{g['group']:<16} {TRUTH[g['group']]:5.3f}  {g['stiffness_factor']:7.4f}  "
              f"[{lo_l:.4f}, {hi_l:.4f}]  [{lo_p:.4f}, {hi_p:.4f}]")  # fmt: skip


if __name__ == "__main__":
    main()
