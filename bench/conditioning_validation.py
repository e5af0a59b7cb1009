"""Prints the validation table for badly conditioned machines (markdown; its figures are
the conditioning rows of docs/validation.md's audit table): the
lowest elastic frequency and the rigid count against 50-digit mpmath references, for the
stiffness factor (dense SVD, sparse Lanczos + Rayleigh–Ritz) and for the former method
(eigenvalues of the assembled C, rigid when ω² ≤ 1e-13·ω²max), in the same run.

Run: `.venv/bin/python bench/conditioning_validation.py` (needs the dev extra: mpmath).
"""

from __future__ import annotations

import sys
from pathlib import Path

import mpmath as mp
import numpy as np
import scipy.linalg as sla

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.dynamics import Machine, assemble, load_preset, modal_analysis
from app.dynamics.examples import soft_under_stiff
from tests.test_conditioning import _mp_nullity, _mp_omega_squared, _rel


def _former(machine: Machine) -> tuple[int, float]:
    """Rigid count and lowest elastic ω (rad/s) of the former method."""
    mats = assemble(machine, sparse=False)
    lam = sla.eigh(mats.C, mats.M, eigvals_only=True)
    rigid = np.abs(lam) <= 1e-13 * np.max(np.abs(lam))
    el = lam[~rigid]
    return int(rigid.sum()), float(np.sqrt(el[0])) if el.size else float("nan")


def main() -> None:
    cases = [
        ("FD-3", load_preset("fd3")),
        ("soft 0.1 N/m under 1e8 N/m", soft_under_stiff(1e-1, 1e8)),
        ("soft 0.1 N/m under 1e11 N/m", soft_under_stiff(1e-1, 1e11)),
        ("soft 0.1 N/m under 1e12 N/m", soft_under_stiff(1e-1, 1e12)),
        ("µHz isolation + free body", soft_under_stiff(4e-8, 1e4, free_body=True)),
    ]
    print(
        "| machine | ω² span | nullity (mpmath) | rigid: factor dense / sparse / former | "
        "lowest elastic Hz | rel. error: factor dense / sparse / former |"
    )
    print("|---|---:|---:|---|---:|---|")
    for name, machine in cases:
        nullity = _mp_nullity(machine)
        ref = _mp_omega_squared(machine)
        low = ref[nullity]
        span = float(ref[-1] / low)
        k = min(nullity + 6, machine.n_dof - 2)
        dense = modal_analysis(machine, solver="dense")
        sparse = modal_analysis(machine, solver="sparse", modes=k)
        n_former, w_former = _former(machine)
        ref_w = mp.sqrt(low)
        errs = [
            _rel(dense.omega[nullity], ref_w),
            _rel(sparse.omega[nullity], ref_w),
            _rel(w_former, ref_w) if n_former == nullity else float("nan"),
        ]
        err_txt = " / ".join("—" if np.isnan(e) else f"{e:.1e}" for e in errs)
        print(
            f"| {name} | {span:.1e} | {nullity} | {dense.rigid_body_modes} / "
            f"{sparse.rigid_body_modes} / {n_former} | {float(ref_w / (2 * mp.pi)):.6g} | "
            f"{err_txt} |"
        )


if __name__ == "__main__":
    main()
