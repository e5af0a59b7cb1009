"""The factor engine (one modal basis, rows scaled) against the analyses of the machine
rebuilt at the same factors: modal, unbalance, transmitted forces, static deflection."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from app.dynamics import Machine, apply_condition, load_preset, modal_analysis
from app.dynamics.scaled import ScaledModel
from app.dynamics.static import STANDARD_GRAVITY, static_deflection
from app.dynamics.transmitted import transmitted_forces
from app.dynamics.unbalance import unbalance_response


def _with_bushing() -> Machine:
    """FD-3 with a rotational stiffness on isolator-1 (a bushing's rows in G)."""
    d: dict[str, Any] = load_preset("fd3").to_dict()
    d["elements"][0]["rotational_stiffness"] = [2e4, 3e4, 1e4]
    d["elements"][0]["rotational_damping"] = [5.0, 5.0, 5.0]
    return Machine.from_dict(d)


@pytest.mark.parametrize("machine", [load_preset("fd3"), _with_bushing()], ids=["fd3", "bushing"])
def test_scaled_rows_agree_with_the_rebuilt_machine(machine: Machine) -> None:
    """Agreement to 1e-9 relative: both sides are direct dense solves of the same
    equations in different bases (the rounding of a 6 × 6 … 36 × 36 solve is ~1e-13)."""
    factors = {"isolator-1": 0.5, "isolator-3": 1.7, "spindle-bearing-2": 2.5}
    damping = {"isolator-2": 0.4, "rotor-bearing-1": 3.0}
    model = ScaledModel(machine)
    k_rows, b_rows = model.rows(factors), model.rows(damping)
    condition: dict[str, dict[str, float]] = {}
    for name, f in factors.items():
        condition.setdefault(name, {})["stiffness"] = f
    for name, f in damping.items():
        condition.setdefault(name, {})["damping"] = f
    rebuilt = apply_condition(machine, condition)
    modal = modal_analysis(rebuilt)
    assert model.undamped_omega(k_rows) == pytest.approx(modal.omega[~modal.rigid], rel=1e-9)
    points = [{"body": p.body, "point": list(p.point)} for p in machine.measurement_points]
    u = unbalance_response(rebuilt, points, speeds=2)
    worst = max(p.nominal_velocity_rms_mm_s or 0.0 for p in u.points)
    assert model.severity(k_rows, b_rows) == pytest.approx(worst, rel=1e-9)
    t = transmitted_forces(rebuilt, speeds=2)
    assert model.floor_force(k_rows, b_rows) == pytest.approx(t.nominal_floor_total_n, rel=1e-9)
    s = static_deflection(rebuilt)
    sag = model.sag(k_rows, STANDARD_GRAVITY)
    assert sag == pytest.approx(np.array([e.sag_m for e in s.elements]), rel=1e-9, abs=1e-15)
