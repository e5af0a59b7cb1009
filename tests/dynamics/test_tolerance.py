"""Tolerance study against closed forms and against the exact zones and unbalance response
on the same draws (independent code paths: full assembly, tracked zones)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import qmc

from app.dynamics import Machine, ModelError, apply_condition, modal_analysis
from app.dynamics.examples import rotor_block
from app.dynamics.severity import severity_zone
from app.dynamics.tolerance import tolerance_study
from app.dynamics.unbalance import unbalance_response
from app.dynamics.zones import resonance_zones


def _block(nominal_rpm: float = 1500.0) -> Machine:
    """A block on four isolators with a rotor in it (z axis, 0–6000 rpm)."""
    return rotor_block(nominal_rpm, damping=(300.0, 300.0, 300.0))


@pytest.mark.parametrize("tol", [0.1, 0.2])
def test_one_correlated_group_scales_every_mode_by_the_root_of_its_factor(tol: float) -> None:
    """θ uniform on [1 − t, 1 + t] scales every undamped ω by √θ (C ∝ θ, M fixed), so the
    median is f₀ and the 95th percentile f₀√(1 + 0.9 t). Sampling error: the empirical
    quantile of n points of a scrambled base-2 van der Corput sequence (Halton in one
    dimension) is within D* + 1/n of the true one in u, and n·D* ≤ log₂(n)/3 + 1 (the
    sequence's discrepancy bound), so ≤ 6/n; df/f = dθ/(2θ) = t·du/θ ≤ t·(6/n)/(1 − t)."""
    machine = _block()
    n = 1000
    f0 = modal_analysis(machine).frequencies_hz
    r = tolerance_study(machine, {"isolator": tol}, correlated=True, samples=n, seed=3)
    rtol = tol * (6 / n) / (1 - tol)
    assert [m.number for m in r.modes] == [1, 2, 3, 4, 5, 6]
    for m in r.modes:
        f = f0[m.number - 1]
        assert m.f_hz_p50 == pytest.approx(f, rel=rtol)
        assert m.f_hz_p95 == pytest.approx(f * math.sqrt(1 + 0.9 * tol), rel=rtol)
        assert m.f_hz_p5 == pytest.approx(f * math.sqrt(1 - 0.9 * tol), rel=rtol)


def test_in_zone_and_severity_match_the_exact_zones_on_the_same_draws() -> None:
    """Each of the study's draws judged by resonance_zones (tracked over speed, a fresh
    machine per draw) and unbalance_response: the shares agree exactly (same draws)."""
    machine = _block()
    n, tol, seed = 24, 0.2, 5
    r = tolerance_study(machine, {"isolator": tol}, correlated=True, samples=n, seed=seed)
    u = qmc.Halton(d=1, scramble=True, seed=seed).random(n)[:, 0]
    inside, zones = [], []
    for theta in 1 + (2 * u - 1) * tol:
        m = apply_condition(machine, {f"isolator-{i}": {"stiffness": theta} for i in (1, 2, 3, 4)})
        inside.append(resonance_zones(m, speeds=3).nominal.inside)
        v = unbalance_response(m, speeds=2).points[0].nominal_velocity_rms_mm_s
        assert v is not None
        zones.append(severity_zone(v))
    assert 0 < sum(inside) < n  # the case decides: some draws in a zone, some not
    assert r.p_in_zone == pytest.approx(sum(inside) / n, abs=1e-12)
    for z in "ABCD":
        assert r.p_zone[z] == pytest.approx(zones.count(z) / n, abs=1e-12)


def test_verdict_says_yes_on_a_mode_and_no_far_from_every_mode() -> None:
    f0 = modal_analysis(_block()).frequencies_hz
    on = tolerance_study(_block(60 * f0[2]), {"isolator": 0.01}, samples=64, seed=1)
    assert on.p_in_zone == 1.0
    assert "in a zone with probability 100 %" in on.verdict
    gap = 0.5 * (f0[5] + 60.0) if f0[5] < 60 else 0.5 * (f0[1] + f0[2])
    off = tolerance_study(_block(60 * gap), {"isolator": 0.01}, samples=64, seed=1)
    assert off.p_in_zone == 0.0
    assert "in a zone with probability 0 %" in off.verdict


def test_uncorrelated_elements_draw_their_own_factors() -> None:
    """Four independent draws spread the frequencies less than one shared draw (the mean
    of the factors varies less), and a single element may be named."""
    m = _block()
    one = tolerance_study(m, {"isolator": 0.2}, correlated=True, samples=256, seed=2)
    four = tolerance_study(m, {"isolator": 0.2}, correlated=False, samples=256, seed=2)
    s1 = one.modes[0].f_hz_p95 - one.modes[0].f_hz_p5
    s4 = four.modes[0].f_hz_p95 - four.modes[0].f_hz_p5
    assert s4 < 0.8 * s1
    single = tolerance_study(m, {"isolator-1": 0.2}, samples=64, seed=2)
    assert single.tolerances == {"isolator-1": 0.2}


@pytest.mark.parametrize(
    ("tolerances", "path", "rule"),
    [
        ({"nothing": 0.1}, "tolerances.nothing", "unknown group or element"),
        ({"isolator": 0.0}, "tolerances.isolator", "must be > 0"),
        ({"isolator": 1.5}, "tolerances.isolator", "≤ 0.95"),
        ({"isolator": 0.1, "isolator-2": 0.1}, "tolerances.isolator-2", "also in 'isolator'"),
        ({}, "tolerances", "at least one"),
    ],
)
def test_bad_tolerances_name_the_field(tolerances: dict[str, float], path: str, rule: str) -> None:
    with pytest.raises(ModelError) as err:
        tolerance_study(_block(), tolerances, samples=8)
    assert err.value.issues[0].path == path
    assert rule in err.value.issues[0].rule


def test_same_seed_same_answer() -> None:
    a = tolerance_study(_block(), {"isolator": 0.2}, samples=32, seed=9)
    b = tolerance_study(_block(), {"isolator": 0.2}, samples=32, seed=9)
    assert a.to_dict() == b.to_dict()
    assert np.isfinite([m.f_hz_p50 for m in a.modes]).all()
