"""Isolator search against closed forms: the sag of a block on four isolators, the
factor where a sag limit binds, the feasible intervals of one factor; the analytic root
sensitivity against finite differences; verdicts that must say yes and no."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from app.dynamics import Machine, ModelError, load_preset
from app.dynamics.examples import rotor_block
from app.dynamics.isolators import GRAVITY, design_isolators
from app.dynamics.scaled import ScaledModel
from app.dynamics.zones import resonance_zones

G = -GRAVITY[2]
KZ = 5e5
MASS = 100.0


def _block(nominal_rpm: float) -> Machine:
    """A 100 kg block on four isolators (kz 5e5 N/m) with a rotor in it, Jp 0.1 kg·m²."""
    return rotor_block(
        nominal_rpm,
        mass=MASS,
        inertia=(8.0, 8.0, 0.1),
        stiffness=(2e5, 3e5, KZ),
        damping=(300.0,) * 3,
    )


def test_sag_limit_binds_the_softest_isolators_for_the_least_floor_force() -> None:
    """Above resonance the floor force falls with the stiffness, so the search goes as
    soft as the sag limit L allows: m g/(4 k_z θ) = L, θ* = m g/(4 k_z L) (the block's
    isolators are symmetric about its centre: each carries m g/4 and stretches only in
    z). Tolerance 1e-3: SLSQP's ftol on the log-force, at an active constraint."""
    limit = 0.98e-3
    theta = MASS * G / (4 * KZ * limit)
    r = design_isolators(
        _block(3000.0),
        stiffness_factor_range=(0.2, 5.0),
        scope="nominal",
        max_static_deflection_m=limit,
        objective="transmitted_force",
    )
    assert r.feasible and r.binding == ""
    assert r.factors["isolator"] == pytest.approx(theta, rel=1e-3)
    assert r.static_deflection_max_m == pytest.approx(MASS * G / (4 * KZ * r.factors["isolator"]))
    assert r.static_deflection_before_m == pytest.approx(MASS * G / (4 * KZ), rel=1e-12)
    assert r.floor_force_after_n < r.floor_force_before_n
    design = Machine.from_dict(r.definition)
    z = design.elements[0].stiffness[2]
    assert z == pytest.approx(KZ * r.factors["isolator"], rel=1e-12)
    # the exact zones of the saved definition, judged again: clear at ±15 %
    assert not resonance_zones(design, margin_percent=15).nominal.inside
    assert r.verdict.startswith("Isolator 0.")
    assert "keeps every mode at least 15 % from every order at the nominal speed" in r.verdict


def _feasible_thetas(machine: Machine, margin: float, lo: float, hi: float) -> np.ndarray:
    """θ on a fine log grid where every damped root at nominal is margin from 1× (by the
    roots of the full state matrix of the machine rebuilt at θ: not the search's basis)."""
    from app.dynamics import apply_condition
    from app.dynamics.spin import natural_frequencies, rotor_speeds

    fe = machine.rotors[0].speed_rpm_nominal / 60
    ok = []
    grid = np.geomspace(lo, hi, 61)
    for t in grid:
        m = apply_condition(machine, {f"isolator-{i}": {"stiffness": t} for i in range(1, 5)})
        fn, _, _ = natural_frequencies(m, rotor_speeds(m, fe * 60))
        ok.append(bool((np.abs(fe - fn) >= margin * fn).all()))
    return grid[np.array(ok)]


def test_static_sag_against_margin_is_named_when_each_alone_holds() -> None:
    """1× at 25 Hz amid the block's modes (13–35 Hz): within 0.2–1.5× the margin wants θ
    low (every mode below); a sag limit that wants θ ≥ 0.5 leaves nothing. Each
    constraint alone can be met, so the verdict names both."""
    machine = _block(25 * 60.0)
    ok = _feasible_thetas(machine, 0.15, 0.2, 1.5)
    assert ok.size and ok.max() < 0.5  # the case decides: the margin alone needs θ < 0.5
    r = design_isolators(
        machine,
        stiffness_factor_range=(0.2, 1.5),
        scope="nominal",
        max_static_deflection_m=MASS * G / (4 * KZ * 0.5),
    )
    assert not r.feasible
    assert r.binding == "static deflection against margin"
    assert "the binding constraint is static sag against margin" in r.verdict
    assert "The best compromise, isolator" in r.verdict


def test_margin_binds_when_no_factor_clears_the_modes() -> None:
    """Within 0.8–1.25× nothing moves the block's modes 15 % from 1× at 25 Hz."""
    machine = _block(25 * 60.0)
    assert _feasible_thetas(machine, 0.15, 0.8, 1.25).size == 0
    r = design_isolators(machine, stiffness_factor_range=(0.8, 1.25), scope="nominal")
    assert not r.feasible and not r.zones_clear
    assert r.binding == "margin"
    assert "No factors within 0.8–1.25× keep every mode 15 % from every order" in r.verdict


def test_a_feasible_design_lies_in_the_feasible_interval() -> None:
    """The search's factor for 1× at 25 Hz over 0.2–5×: within a grid step (ratio 1.055)
    of the θ the direct solve finds feasible, and its verdict says the modes are clear."""
    machine = _block(25 * 60.0)
    r = design_isolators(machine, scope="nominal")
    ok = _feasible_thetas(machine, 0.15, 0.2, 5.0)
    assert r.feasible and r.zones_clear
    assert np.abs(np.log(ok / r.factors["isolator"])).min() <= np.log(25.0) / 60
    assert r.nominal_margin >= 0.15
    assert r.verdict.startswith("Isolator ") and "keeps every mode at least 15 %" in r.verdict


def test_root_sensitivity_matches_finite_differences() -> None:
    """∂p/∂ln θ_g from the left and right eigenvectors (FD-3 at its nominal speed,
    gyroscopic) against central differences of step 1e-6 (error ~1e-6 relative)."""
    fd3 = load_preset("fd3")
    model = ScaledModel(fd3)
    names = [e.name for e in fd3.elements]
    masks = np.array([[n.startswith(g) for n in names] for g in ("isolator", "spindle")], float)
    masks = np.repeat(masks, 3, axis=1)
    ones = np.ones(model.k.size)
    ev = model.evaluate(ones, left=True)
    dp = model.root_sensitivity(ev, masks)
    h = 1e-6
    for g in range(2):
        up = model.evaluate(1 + (np.exp(h) - 1) * masks[g]).p
        down = model.evaluate(1 + (np.exp(-h) - 1) * masks[g]).p
        fd = (up - down) / (2 * h)
        assert np.allclose(dp[g], fd, rtol=1e-4, atol=1e-6 * np.abs(ev.p).max())


@pytest.mark.parametrize(
    ("kwargs", "path"),
    [
        ({"groups": {"isolator": ["nothing"]}}, "groups.isolator"),
        ({"groups": {"a": ["isolator-1"], "b": ["isolator-1"]}}, "groups.b"),
        ({"stiffness_factor_range": (2.0, 1.0)}, "stiffness_factor_range"),
        ({"margin": 1.5}, "margin"),
        ({"max_static_deflection_m": -1.0}, "max_static_deflection_m"),
        ({"scope": "everywhere"}, "scope"),
    ],
)
def test_bad_input_names_the_field(kwargs: dict[str, Any], path: str) -> None:
    with pytest.raises(ModelError) as err:
        design_isolators(_block(1500.0), **kwargs)
    assert err.value.issues[0].path == path


def test_tuned_damping_is_searched_and_applied() -> None:
    """With tune_damping each group gets a damping factor in the range too, and the design's
    definition carries both factors on every element of the group."""
    machine = _block(25 * 60.0)
    r = design_isolators(machine, scope="nominal", tune_damping=True)
    assert set(r.damping_factors) == {"isolator"}
    phi, theta = r.damping_factors["isolator"], r.factors["isolator"]
    assert 0.2 <= phi <= 5.0 and r.feasible
    design = Machine.from_dict(r.definition)
    for before, after in zip(machine.elements, design.elements, strict=True):
        assert after.stiffness == pytest.approx(before.stiffness * theta, rel=1e-12)
        assert after.damping == pytest.approx(before.damping * phi, rel=1e-12)
