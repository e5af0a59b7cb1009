"""Operating conditions, FD-3: a 2,000-point FRF and a 200-speed Campbell diagram, each
against the naive approach measured in the same run (medians of repeats).
Run: `.venv/bin/python bench/bench_operating.py`.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.dynamics import assemble, load_preset
from app.dynamics import operating as op
from bench.timing import median_time

NOSE = {"body": "spindle", "point": [0.0, 0.0, 0.15], "direction": "x"}


def main() -> None:
    fd3 = load_preset("fd3")
    mats = assemble(fd3)
    f = np.geomspace(1.0, 200.0, 2000)
    w = 2 * np.pi * f
    force = op.generalized_force(fd3, "spindle", NOSE["point"], [1, 0, 0]).real
    row = op.point_row(fd3, "spindle", NOSE["point"], [1, 0, 0])
    speeds = op.rotor_speeds(fd3, 2850.0)
    G = op.gyroscopic_matrix(fd3, speeds)

    def modal_frf() -> Any:
        return op.FrequencyModel.build(fd3, speeds).receptance(w, force, row)

    def naive_frf() -> Any:
        D = mats.B + G
        return [row @ np.linalg.solve(mats.C - x * x * mats.M + 1j * x * D, force + 0j) for x in w]

    a, b = modal_frf()[0], np.array(naive_frf())[:, 0]
    err = float(np.max(np.abs(a - b) / np.abs(b)))
    t_modal, t_naive = median_time(modal_frf, 20), median_time(naive_frf, 5)

    grid = np.linspace(0, 3000, 200)

    def campbell() -> Any:
        return op.campbell(fd3, speeds=200)

    def naive_campbell() -> Any:
        Minv = np.linalg.inv(mats.M)
        out = []
        n = fd3.n_dof
        for rpm in grid:
            Gs = op.gyroscopic_matrix(fd3, op.rotor_speeds(fd3, float(rpm)))
            A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ mats.C, -Minv @ (mats.B + Gs)]])
            p, W = sla.eig(A)
            keep = p.imag > 1e-6
            order = np.argsort(np.abs(p[keep]))
            shapes = W[:n, keep][:, order]
            out.append((np.abs(p[keep][order]) / (2 * np.pi), op._whirls(fd3, shapes)))
        return out

    t_c, t_cn = median_time(campbell, 3), median_time(naive_campbell, 3)
    print("## FD-3 FRF, 2,000 frequencies, spindle at 6,000 rpm (gyroscopic)")
    print(f"modal state space (one eig + product): {t_modal * 1e3:8.2f} ms")
    print(f"naive dense solve per frequency:       {t_naive * 1e3:8.2f} ms")
    print(f"speed-up:                              {t_naive / t_modal:8.1f} ×")
    print(f"max relative difference:               {err:8.1e}")
    print("## FD-3 Campbell diagram, 200 speeds, with whirl, order lines, critical speeds")
    print(f"campbell (modal basis per speed):      {t_c * 1e3:8.1f} ms")
    print(
        f"naive 36×36 state-space eig per speed: {t_cn * 1e3:8.1f} ms (with shapes for the whirl)"
    )
    print(f"ratio (naive / ours):                  {t_cn / t_c:8.2f} ×")


if __name__ == "__main__":
    main()
