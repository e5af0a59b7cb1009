"""Operating conditions, FD-3: a 2,000-point FRF and a 200-speed Campbell diagram, each
against the naive approach measured in the same run, and the exact resonance zones (modes
tracked by MAC, edges by brentq) against the former grid method (medians of repeats).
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
from app.dynamics.campbell import _whirls, campbell
from app.dynamics.points import generalized_force, point_row
from app.dynamics.spin import (
    FrequencyModel,
    SpinModel,
    drive,
    gyroscopic_matrix,
    natural_frequencies,
    rotor_speeds,
)
from app.dynamics.zones import resonance_zones
from bench.timing import median_time

NOSE = {"body": "spindle", "point": [0.0, 0.0, 0.15], "direction": "x"}


def main() -> None:
    fd3 = load_preset("fd3")
    mats = assemble(fd3)
    f = np.geomspace(1.0, 200.0, 2000)
    w = 2 * np.pi * f
    force = generalized_force(fd3, "spindle", NOSE["point"], [1, 0, 0]).real
    row = point_row(fd3, "spindle", NOSE["point"], [1, 0, 0])
    speeds = rotor_speeds(fd3, 2850.0)
    G = gyroscopic_matrix(fd3, speeds)

    def modal_frf() -> Any:
        return FrequencyModel.build(fd3, speeds).receptance(w, force, row)

    def naive_frf() -> Any:
        D = mats.B + G
        return [row @ np.linalg.solve(mats.C - x * x * mats.M + 1j * x * D, force + 0j) for x in w]

    a, b = modal_frf()[0], np.array(naive_frf())[:, 0]
    err = float(np.max(np.abs(a - b) / np.abs(b)))
    t_modal, t_naive = median_time(modal_frf, 20), median_time(naive_frf, 5)

    grid = np.linspace(0, 3000, 200)

    def modal_campbell() -> Any:
        return campbell(fd3, speeds=200).to_dict()

    def naive_campbell() -> Any:
        Minv = np.linalg.inv(mats.M)
        out = []
        n = fd3.n_dof
        for rpm in grid:
            Gs = gyroscopic_matrix(fd3, rotor_speeds(fd3, float(rpm)))
            A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ mats.C, -Minv @ (mats.B + Gs)]])
            p, W = sla.eig(A)
            keep = p.imag > 1e-6
            order = np.argsort(np.abs(p[keep]))
            shapes = W[:n, keep][:, order]
            out.append((np.abs(p[keep][order]) / (2 * np.pi), _whirls(fd3, shapes)))
        return out

    t_c, t_cn = median_time(modal_campbell, 3), median_time(naive_campbell, 3)
    t_z, t_g = (
        median_time(lambda: resonance_zones(fd3).to_dict(), 3),
        median_time(lambda: grid_zones(fd3, 400), 3),
    )
    exact = resonance_zones(fd3).to_dict()["zones"]
    grid = grid_zones(fd3, 400)
    missed, worst = compare_zones(exact, grid)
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
    print("## FD-3 resonance zones, 400 speeds: exact (tracked modes, brentq edges) vs grid")
    print(f"exact zones:                           {t_z * 1e3:8.1f} ms ({len(exact)} zones)")
    print(f"grid zones (the former method):        {t_g * 1e3:8.1f} ms ({len(grid)} zones)")
    print(f"ratio (exact / grid):                  {t_z / t_g:8.2f} ×")
    print(f"zones the grid misses:                 {missed:8d}")
    print(f"largest grid edge error:               {worst:8.2f} rpm (exact: brentq to 1e-4 rpm)")


def grid_zones(machine: Any, speeds: int) -> list[dict[str, Any]]:
    """The former method, kept here as the baseline: modes sorted by frequency at each of
    ``speeds`` grid speeds, zones read off the grid points inside the half-power band."""
    d = drive(machine)
    grid = np.linspace(d.speed_rpm_min, d.speed_rpm_max, speeds)
    spin = SpinModel(machine)
    data = [natural_frequencies(machine, rotor_speeds(machine, float(x)), spin)[:2]
            for x in grid]  # fmt: skip
    F, Z = np.array([a for a, _ in data]), np.array([b for _, b in data])
    out = []
    for r in machine.rotors:
        ratio = rotor_speeds(machine, 1.0)[r.body]
        for order in r.orders:
            fe = order * ratio * grid / 60.0
            for k in range(F.shape[1]):
                inside = np.abs(fe - F[:, k]) <= F[:, k] * Z[:, k]
                edges = np.flatnonzero(np.diff(np.concatenate([[0], inside, [0]])))
                for lo, hi in zip(edges[::2], edges[1::2] - 1, strict=True):
                    out.append({"rotor": r.body, "order": order,
                                "frequency_hz": float(F[(lo + hi) // 2, k]),
                                "drive_rpm": [float(grid[lo]), float(grid[hi])]})  # fmt: skip
    return out


def compare_zones(exact: list[dict[str, Any]], grid: list[dict[str, Any]]) -> tuple[int, float]:
    """Exact zones no grid zone of the same order line overlaps, and the largest edge error
    of the grid zone nearest in frequency among those that overlap (rpm)."""
    missed, worst = 0, 0.0
    for z in exact:
        a, b = z["drive_rpm"]
        same = [g for g in grid if (g["rotor"], g["order"]) == (z["rotor"], z["order"])
                and g["drive_rpm"][0] <= b and a <= g["drive_rpm"][1]]  # fmt: skip
        if not same:
            missed += 1
            continue
        g = min(same, key=lambda g: abs(g["frequency_hz"] - z["frequency_hz"]))
        worst = max(worst, abs(g["drive_rpm"][0] - a), abs(g["drive_rpm"][1] - b))
    return missed, worst


if __name__ == "__main__":
    main()
