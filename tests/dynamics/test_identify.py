"""Technical state: MAC pairing and identification of element factors (model updating)."""

import itertools
import math

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import bisect, least_squares, linear_sum_assignment

from app.dynamics import Machine, apply_condition, assemble, modal_analysis
from app.dynamics.identify import (
    FACTOR_BOUNDS,
    Measured,
    compare_modal,
    default_groups,
    identify,
)
from app.dynamics.pairing import mac_matrix, pair_by_frequency, pair_by_mac, pair_damped
from bench.validation.sigma_calibration import (
    EXPECTED,
    binomial_sd,
    coverage,
    from_frequencies,
    with_shapes,
)

NOISE = 0.005  # the acceptance's 0.5 % random noise on the measured frequencies


def _measured(machine: Machine, seed: int, shapes: bool = False) -> Measured:
    rng = np.random.default_rng(seed)
    r = modal_analysis(machine)
    f = r.frequencies_hz[~r.rigid]
    f = f * (1 + NOISE * rng.standard_normal(f.size))
    if not shapes:
        return Measured(f)
    # shapes of the six isolation modes at all DOFs, 0.5 % noise of their largest component
    v = r.shapes[:, ~r.rigid][:, :6]
    v = v + NOISE * np.abs(v).max(axis=0) * rng.standard_normal(v.shape)
    return Measured(f[:6], shape_dofs=tuple(machine.dof_labels), shapes=v, mac_error=0.001)


def _factors(report) -> dict[str, float]:
    return {g["group"]: g["stiffness_factor"] for g in report["groups"]}


def test_default_groups_of_fd3(fd3):
    assert default_groups(fd3) == {
        "isolator": [f"isolator-{i}" for i in range(1, 5)],
        "spindle-bearing": ["spindle-bearing-1", "spindle-bearing-2"],
        "rotor-bearing": ["rotor-bearing-1", "rotor-bearing-2"],
    }


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize(
    ("condition", "degraded"),
    [
        ({f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}, {"isolator": 0.7}),
        ({"spindle-bearing-1": {"stiffness": 0.8}, "spindle-bearing-2": {"stiffness": 0.8}},
         {"spindle-bearing": 0.8}),
        ({}, {}),
    ],
)  # fmt: skip
def test_group_degradations_are_recovered(fd3, condition, degraded, seed):
    report = identify(fd3, _measured(apply_condition(fd3, condition), seed)).to_dict()
    assert report["identifiable"] and not report["confounded"]
    for group, factor in _factors(report).items():
        if group in degraded:
            assert factor == pytest.approx(degraded[group], rel=0.05)  # within 5 %
        elif degraded:
            assert factor == pytest.approx(1.0, abs=0.03)  # untouched: within 3 % of 1
        else:
            assert factor == pytest.approx(1.0, abs=0.02)  # no degradation: within 2 %
    assert report["rms_residual_percent"] < 1.5
    assert all("of baseline" in g["verdict"] for g in report["groups"])


@pytest.mark.parametrize("seed", range(3))
def test_one_isolator_at_60_percent_from_frequencies_and_shapes(fd3, seed):
    groups = {f"isolator-{i}": [f"isolator-{i}"] for i in range(1, 5)}
    degraded = apply_condition(fd3, {"isolator-1": {"stiffness": 0.6}})
    report = identify(fd3, _measured(degraded, seed, shapes=True), groups).to_dict()
    f = _factors(report)
    assert report["identifiable"]
    assert f["isolator-1"] == pytest.approx(0.6, rel=0.05)
    for i in (2, 3, 4):
        assert f[f"isolator-{i}"] == pytest.approx(1.0, abs=0.03)
    # the stated uncertainty covers the error
    g1 = report["groups"][0]
    assert abs(g1["stiffness_factor"] - 0.6) < 3 * g1["stiffness_std"]


def test_per_element_isolators_from_two_frequencies_are_reported_unidentifiable(fd3):
    groups = {f"isolator-{i}": [f"isolator-{i}"] for i in range(1, 5)}
    degraded = apply_condition(fd3, {"isolator-1": {"stiffness": 0.6}})
    f = modal_analysis(degraded).frequencies_hz[2:4]
    report = identify(fd3, Measured(f), groups).to_dict()
    assert not report["identifiable"]
    assert report["confounded"]
    assert all("not identifiable" in g["verdict"] for g in report["groups"])
    assert all(g["stiffness_std"] is None for g in report["groups"])


def test_symmetric_isolators_are_not_a_confident_wrong_answer(fd3):
    """From frequencies alone, diagonally opposite isolators look alike: the report must
    either find isolator-1 or say which isolators it cannot tell apart."""
    groups = {f"isolator-{i}": [f"isolator-{i}"] for i in range(1, 5)}
    degraded = apply_condition(fd3, {"isolator-1": {"stiffness": 0.6}})
    for seed in range(3):
        report = identify(fd3, _measured(degraded, seed), groups).to_dict()
        f = _factors(report)
        right = f["isolator-1"] == pytest.approx(0.6, abs=0.1)
        if not right:
            assert not report["identifiable"] or any(
                abs(g["stiffness_factor"] - (0.6 if g["group"] == "isolator-1" else 1.0))
                < 3 * (g["stiffness_std"] or 1)
                for g in report["groups"]
            )


def test_damping_factors_when_damping_is_measured(fd3):
    degraded = apply_condition(fd3, {f"isolator-{i}": {"damping": 0.5} for i in range(1, 5)})
    r = modal_analysis(degraded)
    measured = Measured(r.natural_omega[:6] / (2 * np.pi), damping_ratios=r.damping_ratios[:6])
    report = identify(fd3, measured, {"isolator": [f"isolator-{i}" for i in range(1, 5)]}).to_dict()
    g = report["groups"][0]
    assert report["damping_fitted"]
    assert g["damping_factor"] == pytest.approx(0.5, rel=0.05)
    assert g["stiffness_factor"] == pytest.approx(1.0, abs=0.02)


def test_mac_pairing_survives_a_swap_of_mode_order():
    """Two nearly equal frequencies: stiffening one direction moves its mode above the other;
    by index the modes swap, by MAC they stay paired with themselves."""
    from app.dynamics.examples import isolated_block

    a = isolated_block(stiffness=(2.0e5, 3.1e5, 5e5))
    b = isolated_block(stiffness=(3.0e5, 3.1e5, 5e5))
    ra, rb = modal_analysis(a).to_dict(), modal_analysis(b).to_dict()
    dom_a = [m["dominant_dof"] for m in ra["modes"]]
    dom_b = [m["dominant_dof"] for m in rb["modes"]]
    assert dom_a != dom_b  # the order changed
    cmp = compare_modal(ra, rb, assemble(a).M)
    for p in cmp.pairs:
        assert p.dominant_dof_a == p.dominant_dof_b
        assert p.mac > 0.99


def test_mac_matrix_properties(fd3):
    r = modal_analysis(fd3)
    M = assemble(fd3).M
    mac = mac_matrix(r.shapes, r.shapes, M)
    np.testing.assert_allclose(np.diag(mac), 1.0, atol=1e-12)
    np.testing.assert_allclose(mac - np.diag(np.diag(mac)), 0.0, atol=1e-12)  # M-orthogonal
    assert pair_by_mac(mac) == [(i, i) for i in range(18)]


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({}, "measured.frequencies_hz: required"),
        ({"frequencies_hz": [4.9, -1]}, "measured.frequencies_hz[1]: must be a finite number > 0"),
        ({"frequencies_hz": [4.9], "damping_ratios": [0.1, 0.2]}, "one value per frequency"),
        ({"frequencies_hz": [4.9], "shape_dofs": ["frame.w"]}, "unknown DOF label 'frame.w'"),
        ({"frequencies_hz": [4.9], "frequency_error": 2}, "relative error between 0 and 1"),
        ({"frequencies_hz": [4.9], "colour": 1}, "measured.colour: unknown field"),
    ],
)
def test_measured_data_validation(fd3, data, message):
    from app.dynamics import ModelError

    with pytest.raises(ModelError, match=message.replace("[", r"\[").replace("]", r"\]")):
        Measured.from_dict(data, fd3)


def _with_spindle_damper(machine: Machine) -> Machine:
    """FD-3 plus a damper-only element (no stiffness) across the spindle's free spin: its
    rigid-body mode is damped, which adds an overdamped root below every elastic one."""
    d = machine.to_dict()
    d["elements"].append({"name": "spin-damper", "body_a": "spindle", "point_a": [0.05, 0, 0],
                          "body_b": "frame", "point_b": [0.05, 0, 0],
                          "stiffness": [0, 0, 0], "damping": [0, 30.0, 0]})  # fmt: skip
    return Machine.from_dict(d)


def _own_roots(machine: Machine) -> dict[int, complex]:
    """Reference: each elastic mode's damped root by homotopy, B → sB from s = 1e-7 (roots at
    ±iω_r, one per mode) to s = 1, tracking the roots by nearest distance in 400 log steps
    of the companion-form eigenvalues (a direct dense solve, independent of the code)."""
    m = assemble(machine, sparse=False)
    n = m.M.shape[0]
    lam, _ = sla.eigh(m.C, m.M)
    elastic = np.flatnonzero(lam > 1e-9 * lam.max())
    w = np.sqrt(lam[elastic])

    def roots(s: float) -> np.ndarray:
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-np.linalg.solve(m.M, m.C), -s * np.linalg.solve(m.M, m.B)]])  # fmt: skip
        return sla.eigvals(A)

    scales = np.geomspace(1e-7, 1.0, 400)
    p = roots(scales[0])
    track = p[np.argmin(np.abs(p[None, :] - 1j * w[:, None]), axis=1)]
    for s in scales[1:]:
        p = roots(s)
        _, cols = linear_sum_assignment(np.abs(track[:, None] - p[None, :]))
        track = p[cols]
    return {int(k) + 1: complex(t) for k, t in zip(elastic, track, strict=True)}


ISOLATORS = [f"isolator-{i}" for i in range(1, 5)]


@pytest.mark.parametrize("damper", [False, True], ids=["fd3", "damper-on-spindle"])
def test_each_mode_is_compared_with_its_own_damped_root(fd3, damper):
    """§5: the comparison's ζ of each elastic mode is that of its own root (homotopy
    reference, to 1e-9: two dense solves of the same root). With the damper, the damped list
    starts with the spindle's overdamped rigid root, so taking ζ by list position is wrong
    (checked below, so this test fails on the old pairing); FD-3 alone is unchanged."""
    machine = _with_spindle_damper(fd3) if damper else fd3
    ref = _own_roots(machine)
    r = modal_analysis(machine).to_dict()
    cmp = compare_modal(r, r, assemble(machine).M).to_dict()
    assert len(cmp["pairs"]) == 16
    by_position = []
    for k, p in enumerate(cmp["pairs"]):
        root = ref[p["mode_a"]]
        zeta = -root.real / abs(root)
        assert p["damping_ratio_a"] == pytest.approx(zeta, abs=1e-9)
        assert p["damping_ratio_b"] == pytest.approx(zeta, abs=1e-9)
        by_position.append(abs(r["damped_modes"][k]["damping_ratio"] - zeta) < 1e-9)
    assert all(by_position) is not damper


def test_damped_roots_are_paired_one_to_one_at_heavy_damping(fd3):
    """§6.1: isolators at 80 % stiffness, 150 % damping: close modes (90.48/90.68/90.70 Hz)
    where the nearest |p| is one root twice; the MAC assignment gives each mode its own."""
    machine = apply_condition(fd3, {n: {"stiffness": 0.8, "damping": 1.5} for n in ISOLATORS})
    ref = _own_roots(machine)
    r = modal_analysis(machine)
    el = np.flatnonzero(~r.rigid)
    own = pair_damped(r.shapes[:, el], r.damped_shapes, assemble(machine).M, r.omega[el],
                      r.natural_omega)  # fmt: skip
    assert sorted(own) == list(range(16))  # one to one
    for k, j in zip(el, own, strict=True):
        assert r.eigenvalues[j] == pytest.approx(ref[int(k) + 1], rel=1e-9)


def test_squared_log_cost_does_not_cross_close_modes():
    """Two measured modes both below two close model modes (a softened group): Σ|ln f_m/f_x|
    is the same for both assignments, so the solver may cross them; the squared cost does not
    tie."""
    model, meas = np.array([10.0, 10.2]), np.array([9.8, 9.9])
    straight = abs(math.log(10.0 / 9.8)) + abs(math.log(10.2 / 9.9))
    crossed = abs(math.log(10.2 / 9.8)) + abs(math.log(10.0 / 9.9))
    assert straight == pytest.approx(crossed, rel=1e-12)
    assert pair_by_frequency(model, meas) == [0, 1]


@settings(max_examples=60, deadline=None)
@given(
    model=st.lists(st.floats(1.0, 200.0), min_size=1, max_size=6, unique=True),
    meas=st.lists(st.floats(1.0, 200.0), min_size=1, max_size=6),
)
def test_frequency_pairing_is_the_brute_force_optimum_and_monotone(model, meas):
    """Against every one-to-one map (brute force): the assignment attains the minimum of
    Σ(ln f_m/f_x)², and sorted measured modes get increasing model modes (no crossing)."""
    meas = meas[: len(model)]
    fm, fx = np.array(model), np.array(meas)
    got = pair_by_frequency(fm, fx)
    assert len(set(got)) == len(got)

    def cost(assign):
        return sum(math.log(fm[j] / fx[i]) ** 2 for i, j in enumerate(assign))

    best = min(cost(p) for p in itertools.permutations(range(len(fm)), len(fx)))
    assert cost(got) == pytest.approx(best, rel=1e-9, abs=1e-15)
    order = np.argsort(fx, kind="stable")
    chosen = fm[np.array(got)[order]]
    assert np.all(np.diff(chosen) >= 0) or len(set(fx.tolist())) < len(fx)


def _poles(machine: Machine) -> tuple[np.ndarray, np.ndarray]:
    r = modal_analysis(machine)
    return r.natural_omega / (2 * np.pi), r.damping_ratios


def test_stiffness_and_damping_changed_together_are_recovered(fd3):
    """§6.2: isolators at 80 % stiffness and 150 % damping, from all 16 poles (|p| and ζ,
    exact): back within 1 % and 3 % (the issue's bounds), the other groups at 1; the fit is
    exact, so it is consistent with any stated error."""
    truth = apply_condition(fd3, {n: {"stiffness": 0.8, "damping": 1.5} for n in ISOLATORS})
    f, zeta = _poles(truth)
    report = identify(fd3, Measured(f, damping_ratios=zeta)).to_dict()
    assert report["identifiable"] and report["goodness_of_fit"]["acceptable"]
    want = {"isolator": (0.8, 1.5), "spindle-bearing": (1.0, 1.0), "rotor-bearing": (1.0, 1.0)}
    for g in report["groups"]:
        k, c = want[g["group"]]
        assert g["stiffness_factor"] == pytest.approx(k, rel=0.01)
        assert g["damping_factor"] == pytest.approx(c, rel=0.03)
        assert g["stiffness_status"] == g["damping_status"] == "identifiable"


FRAME = tuple(f"frame.{c}" for c in ("x", "y", "z", "rx", "ry", "rz"))


def _frame_shapes(truth: Machine, seed: int) -> Measured:
    """Six isolation modes with frame shapes, 0.5 % noise (the issue's case)."""
    rng = np.random.default_rng(seed)
    r = modal_analysis(truth)
    f = r.frequencies_hz[~r.rigid][:6] * (1 + NOISE * rng.standard_normal(6))
    idx = [truth.dof_index(d) for d in FRAME]
    v = r.shapes[:, ~r.rigid][:, :6][idx]
    v = v + NOISE * np.abs(v).max(axis=0) * rng.standard_normal(v.shape)
    return Measured(f, shape_dofs=FRAME, shapes=v)


@pytest.mark.parametrize("seed", [2, 11, 17, 27])
def test_bearings_unseen_by_frame_shapes_are_never_a_confident_answer(fd3, seed):
    """§6.3: frame shapes of the isolation modes cannot see the bearings. With seeds 11, 17,
    27 the old local rules said "identifiable" with a spindle bearing at 5–8 % ± 0.1–1.4 %
    (truth 100 %); with seed 2 the best fit lies in a spurious basin with both bearings soft
    (rotor bearing 6 %, interval 5–8 %), which only the profile's restart at the baseline
    value exposes. Now: not identifiable, the bearing intervals reach the bound and contain
    the truth, while the isolators (which the data do see) are identified."""
    truth = apply_condition(fd3, {n: {"stiffness": 0.7} for n in ISOLATORS})
    report = identify(fd3, _frame_shapes(truth, seed)).to_dict()
    assert not report["identifiable"]
    g = {x["group"]: x for x in report["groups"]}
    assert g["isolator"]["stiffness_status"] == "identifiable"
    lo, hi = g["isolator"]["stiffness_interval"]
    assert lo < 0.7 < hi
    for name in ("spindle-bearing", "rotor-bearing"):
        b = g[name]
        assert b["stiffness_status"] != "identifiable" and b["stiffness_std"] is None
        lo, hi = b["stiffness_interval"]
        assert lo < 1.0 <= hi == pytest.approx(FACTOR_BOUNDS[1])
        assert "±" not in b["verdict"]
    assert any("spindle" in a for a in report["measure_next"])


def _freqs(machine: Machine, seed: int | None = None) -> np.ndarray:
    r = modal_analysis(machine)
    f = r.frequencies_hz[~r.rigid]
    if seed is None:
        return f
    return f * (1 + NOISE * np.random.default_rng(seed).standard_normal(f.size))


TWO = {"isolator": ISOLATORS, "spindle-bearing": ["spindle-bearing-1", "spindle-bearing-2"]}


def test_profile_interval_matches_an_independent_bisection(fd3):
    """§6.3: the reported 95 % interval of the isolator factor against a bisection of an
    independent profile: full modal analyses of the conditioned machine, the bearing factor
    re-fitted by least squares (finite differences) at each trial value, edges where
    2Δcost = χ²₂(0.95) = 5.991 (two factors: the intervals are simultaneous). Tolerance
    2e-3 relative: both bisect to ~1e-4 in ln θ and re-fit to ftol 1e-8–1e-6."""
    truth = apply_condition(fd3, {n: {"stiffness": 0.7} for n in ISOLATORS})
    fx = _freqs(truth, seed=3)
    report = identify(fd3, Measured(fx), TWO).to_dict()

    def res(ti: float, tb: float) -> np.ndarray:
        c = {n: {"stiffness": ti} for n in ISOLATORS}
        c |= {n: {"stiffness": tb} for n in TWO["spindle-bearing"]}
        return (_freqs(apply_condition(fd3, c)) - fx) / (NOISE * fx)

    def profile(ti: float) -> float:
        sol = least_squares(lambda z: res(ti, z[0]), [1.0], bounds=FACTOR_BOUNDS, xtol=1e-10)
        return float(sol.cost)

    best = least_squares(lambda z: res(*z), [0.7, 1.0], bounds=FACTOR_BOUNDS, xtol=1e-12)
    limit = float(best.cost) + 5.991 / 2
    ti = float(best.x[0])
    lo = math.exp(bisect(lambda t: profile(math.exp(t)) - limit, math.log(ti) - 0.05,
                         math.log(ti), xtol=1e-5))  # fmt: skip
    hi = math.exp(bisect(lambda t: profile(math.exp(t)) - limit, math.log(ti),
                         math.log(ti) + 0.05, xtol=1e-5))  # fmt: skip
    iso = report["groups"][0]
    assert iso["stiffness_status"] == "identifiable"
    assert iso["stiffness_interval"] == pytest.approx([lo, hi], rel=2e-3)
    assert iso["stiffness_factor"] == pytest.approx(ti, rel=1e-4)


def test_goodness_of_fit_rejects_a_model_that_cannot_fit(fd3):
    """§6.3: the rotor bearings lost half their stiffness but only the isolators are fitted:
    the final χ² (checked against a direct sum over a modal analysis at the reported factor,
    with the report's pairing)
    is far beyond χ²₁₅, so the report says the model does not fit and is not identifiable.
    The same data with the bearings fitted too is accepted."""
    cond = {n: {"stiffness": 0.7} for n in ISOLATORS}
    cond |= {n: {"stiffness": 0.5} for n in ("rotor-bearing-1", "rotor-bearing-2")}
    fx = _freqs(apply_condition(fd3, cond), seed=0)
    bad = identify(fd3, Measured(fx), {"isolator": ISOLATORS}).to_dict()
    k = bad["groups"][0]["stiffness_factor"]
    direct = modal_analysis(apply_condition(fd3, {n: {"stiffness": k} for n in ISOLATORS}))
    paired = direct.frequencies_hz[[row["model_mode"] - 1 for row in bad["residuals"]]]
    chi2 = float(np.sum(((paired - fx) / (NOISE * fx)) ** 2))
    gof = bad["goodness_of_fit"]
    assert gof["chi2"] == pytest.approx(chi2, rel=1e-6) and gof["dof"] == 15
    assert gof["p_value"] < 1e-3 and not gof["acceptable"] and not bad["identifiable"]
    assert "does not fit" in gof["text"]
    good = identify(fd3, Measured(fx)).to_dict()
    assert good["goodness_of_fit"]["acceptable"] and good["identifiable"]


@pytest.mark.parametrize(("factor", "at_bound"), [(0.012, True), (0.05, False)])
def test_a_factor_at_the_bound_is_never_a_confident_answer(fd3, factor, at_bound):
    """§6.3: isolators at 1.2 % (below the search bound 2 %): the estimate sits at the bound,
    reported as such with no σ; at 5 % (inside) they are identified, interval around it."""
    truth = apply_condition(fd3, {n: {"stiffness": factor} for n in ISOLATORS})
    report = identify(fd3, Measured(_freqs(truth, seed=1)), TWO).to_dict()
    iso = report["groups"][0]
    if at_bound:
        assert iso["stiffness_status"] == "at bound" and iso["stiffness_std"] is None
        assert iso["stiffness_factor"] == pytest.approx(FACTOR_BOUNDS[0])
        assert "search bound" in iso["verdict"] and not report["identifiable"]
        assert report["at_bound"] == ["isolator.stiffness"]
    else:
        assert iso["stiffness_status"] == "identifiable" and report["identifiable"]
        lo, hi = iso["stiffness_interval"]
        assert lo < factor < hi and report["at_bound"] == []


def test_stated_sigma_is_calibrated(fd3):
    """§6.4, small and seeded: 30 noisy runs from frequencies only and 10 with shapes, two
    factors each (80 estimates): ±1σ covers the truth 53–84 % of the time and ±2σ at least
    88 % (68.3 % and 95.4 % expected, ±3 binomial s.d. of 80). A σ stated half or twice as
    large as it is fails (±1σ would cover 38 % or 95 %). The 400-estimate study, with its
    figures: bench/validation/sigma_calibration.py."""
    z = np.concatenate([from_frequencies(fd3, 30), with_shapes(fd3, 10)])
    one, two = coverage(z)
    sd1, sd2 = binomial_sd(z.size)
    assert abs(one - EXPECTED[0]) <= 3 * sd1 and two >= EXPECTED[1] - 3 * sd2, (one, two)


# ------------------------------------------------- pairing, re-pairing, rejection, errors

SPINDLE = ["spindle-bearing-1", "spindle-bearing-2"]
ROTOR = ["rotor-bearing-1", "rotor-bearing-2"]


def test_close_damped_roots_are_paired_by_their_own_roots(fd3):
    """Isolators k×0.8 with damping ×0.6 plus spindle bearings k×0.7: two modes at 100.700
    and 100.713 Hz undamped have |p| in the reverse order (checked here on the modal
    analysis, the independent reference). Pairing the measured poles with the undamped
    frequencies swapped their damping ratios (spindle-bearing damping 0.917, reported
    identifiable). Paired with the damped roots on |p| and ζ, the exact poles give back
    the truth: within 1e-6 (the least-squares tolerance; the data are exact), inside the
    interval."""
    cond = {n: {"stiffness": 0.8, "damping": 0.6} for n in ISOLATORS}
    cond |= {n: {"stiffness": 0.7} for n in SPINDLE}
    r = modal_analysis(apply_condition(fd3, cond))
    elastic = r.frequencies_hz[~r.rigid]
    close = np.flatnonzero(np.abs(elastic - 100.7) < 0.05)
    assert len(close) == 2
    own = pair_damped(
        r.shapes[:, ~r.rigid], r.damped_shapes, assemble(fd3).M,
        2 * np.pi * elastic, r.natural_omega,
    )  # fmt: skip
    wn = r.natural_omega[[own[i] for i in close]]
    assert wn[0] > wn[1]  # the higher undamped mode has the lower |p|
    report = identify(fd3, Measured(r.natural_omega / (2 * np.pi), damping_ratios=r.damping_ratios))
    want = {"isolator": (0.8, 0.6), "spindle-bearing": (0.7, 1.0), "rotor-bearing": (1.0, 1.0)}
    assert report.goodness_of_fit.acceptable
    for g in report.groups:
        k, c = want[g.group]
        assert g.stiffness_factor == pytest.approx(k, rel=1e-6)
        assert g.damping_factor == pytest.approx(c, rel=1e-6)
        assert g.stiffness_status == g.damping_status == "identifiable"
        assert g.damping_interval is not None
        assert g.damping_interval[0] < c < g.damping_interval[1]
        assert g.stiffness_interval[0] < k < g.stiffness_interval[1]


def _lowest(truth: Machine, n: int, seed: int) -> Measured:
    """The n lowest undamped frequencies of ``truth`` with the stated 0.5 % noise."""
    r = modal_analysis(truth)
    f = np.sort(r.frequencies_hz[~r.rigid])[:n]
    return Measured(f * (1 + NOISE * np.random.default_rng(seed).standard_normal(n)))


def test_a_change_of_pairing_across_the_interval_is_not_identifiable(fd3):
    """Rotor bearings at 5 % drop their modes to about 20 Hz, among the frame modes. From the
    six lowest frequencies (seed 0) the best fit pairs them otherwise: spindle bearings at
    2.7 % with an interval of 2.7–2.8 % (truth 100 %), which was reported identifiable. The
    pairing changes across that group's range (the truth's pairing fits nearly as well),
    so it is not identifiable, and the reason says so in words."""
    truth = apply_condition(fd3, {n: {"stiffness": 0.05} for n in ROTOR})
    report = identify(fd3, _lowest(truth, 6, seed=0))
    g = {x.group: x for x in report.groups}
    spindle = g["spindle-bearing"]
    assert spindle.stiffness_factor < 0.1  # the re-paired fit: far from the truth …
    assert spindle.stiffness_status == "not identifiable"  # … and not called a confident one
    assert "pairing" in spindle.stiffness_reason and "Hz" in spindle.stiffness_reason
    assert "pairing" in spindle.plain and not report.identifiable
    assert spindle not in report.confident_groups()
    for x in report.groups:  # no group is confidently wrong
        lo, hi = x.stiffness_interval
        truth_k = 0.05 if x.group == "rotor-bearing" else 1.0
        assert x.stiffness_status != "identifiable" or lo <= truth_k <= hi


@pytest.mark.parametrize("seed", range(2))
def test_soft_rotor_bearings_seen_in_every_mode_stay_identifiable(fd3, seed):
    """The same 5 % rotor bearings from all 16 frequencies: no other pairing fits, so every
    group stays identifiable, and the pairing check gives no reason against it. The truth
    lies within the 95 % interval widened 1.5× about the estimate (≈ ±2.9σ: a 0.4 % chance
    to miss; the 95 % interval itself misses one time in twenty, as it should — seed 0's
    spindle bearings, 99.1 % with 98.2–99.97 %)."""
    truth = apply_condition(fd3, {n: {"stiffness": 0.05} for n in ROTOR})
    report = identify(fd3, Measured(_freqs(truth, seed)))
    want = {"isolator": 1.0, "spindle-bearing": 1.0, "rotor-bearing": 0.05}
    assert report.identifiable and report.goodness_of_fit.acceptable
    for g in report.groups:
        lo, hi = np.log(g.stiffness_interval)
        x = math.log(g.stiffness_factor)
        assert g.stiffness_status == "identifiable" and g.stiffness_reason == ""
        assert x - 1.5 * (x - lo) <= math.log(want[g.group]) <= x + 1.5 * (hi - x)
    assert len(report.confident_groups()) == 3


def test_a_rejected_fit_makes_no_confident_statement(fd3):
    """Isolators at 70 % and rotor bearings at 50 %, only the isolators fitted: χ² rejects
    the fit, so no factor is identifiable (the isolator factor alone looks confident: a
    narrow interval); the text names the modes that carry χ², largest first (checked
    against the residual rows' own contributions), and what to check."""
    cond = {n: {"stiffness": 0.7} for n in ISOLATORS} | {n: {"stiffness": 0.5} for n in ROTOR}
    report = identify(fd3, Measured(_freqs(apply_condition(fd3, cond), seed=0)),
                      {"isolator": ISOLATORS})  # fmt: skip
    gof = report.goodness_of_fit
    assert not gof.acceptable and not report.identifiable
    (iso,) = report.groups
    assert iso.stiffness_interval[1] - iso.stiffness_interval[0] < 0.05  # looks confident
    assert iso.stiffness_status == "not identifiable" and iso.stiffness_std is None
    assert "does not fit" in iso.stiffness_reason
    assert report.confident_groups() == [] and report.confounded == []
    rows = sorted(report.residuals, key=lambda r: -r.chi2)
    assert gof.worst_hz == [r.measured_hz for r in rows[:3]]
    assert sum(r.chi2 for r in report.residuals) == pytest.approx(gof.chi2, rel=1e-9)
    for r in rows[:3]:
        assert f"{r.measured_hz:.2f} Hz" in gof.text
    assert all(
        w in gof.text for w in ("wrong pairing", "a mode the model lacks", "bad measurement")
    )


def test_confident_groups_of_a_stored_report():
    """The one rule, on the stored JSON too: identifiable in an accepted fit."""
    from app.dynamics.identify import confident_groups

    groups = [{"group": "a", "stiffness_status": "identifiable"},
              {"group": "b", "stiffness_status": "not identifiable"}]  # fmt: skip
    ok = {"groups": groups, "goodness_of_fit": {"acceptable": True}}
    assert [g["group"] for g in confident_groups(ok)] == ["a"]
    assert confident_groups(ok | {"goodness_of_fit": {"acceptable": False}}) == []
    assert confident_groups(None) == [] and confident_groups({}) == []


def test_per_mode_errors_scale_each_residual(fd3):
    """A list of per-mode errors equal to the scalar gives the same fit; doubling one mode's
    frequency error divides its χ² term by four (checked against the direct sum at the
    reported factors, with the report's pairing)."""
    truth = apply_condition(fd3, {n: {"stiffness": 0.7} for n in ISOLATORS})
    fx = _freqs(truth, seed=3)
    same = identify(fd3, Measured(fx, frequency_error=[NOISE] * fx.size), TWO)
    scalar = identify(fd3, Measured(fx), TWO)
    assert same.goodness_of_fit.chi2 == pytest.approx(scalar.goodness_of_fit.chi2, rel=1e-9)
    errors = np.full(fx.size, NOISE)
    errors[5] *= 2
    rep = identify(fd3, Measured(fx, frequency_error=errors.tolist()), TWO)
    assert rep.frequency_error == pytest.approx(errors.tolist())
    cond = {n: {"stiffness": g.stiffness_factor} for g in rep.groups for n in g.elements}
    direct = modal_analysis(apply_condition(fd3, cond)).frequencies_hz
    paired = direct[[r.model_mode - 1 for r in rep.residuals]]
    terms = ((paired - fx) / (errors * fx)) ** 2
    assert [r.chi2 for r in rep.residuals] == pytest.approx(terms.tolist(), rel=1e-6, abs=1e-9)


@pytest.mark.parametrize(
    ("data", "path", "rule"),
    [
        ({"frequency_error": [0.01]}, "measured.frequency_error", "one value per frequency (2)"),
        ({"damping_error": [0.1, 0.0]}, "measured.damping_error[1]", "between 0 and 1"),
        ({"mac_error": [0.01, -1]}, "measured.mac_error[1]", "between 0 and 1"),
        ({"frequency_error": [0.01, True]}, "measured.frequency_error[1]", "between 0 and 1"),
        ({"mac_error": "small"}, "measured.mac_error", "or a list of them per mode"),
    ],
)
def test_per_mode_errors_are_validated(fd3, data, path, rule):
    from app.dynamics import ModelError

    with pytest.raises(ModelError) as err:
        Measured.from_dict({"frequencies_hz": [4.9, 11.5]} | data, fd3)
    assert any(i.path == path and rule in i.rule for i in err.value.issues), err.value.issues


def test_per_mode_errors_from_json(fd3):
    m = Measured.from_dict(
        {"frequencies_hz": [4.9, 11.5], "frequency_error": [0.01, 0.02], "mac_error": 0.003}, fd3
    )
    assert m.per_mode("frequency_error").tolist() == [0.01, 0.02]
    assert m.per_mode("mac_error").tolist() == [0.003, 0.003]
    assert m.per_mode("damping_error").tolist() == [0.10, 0.10]  # the default


@pytest.mark.parametrize("spurious", [True, False])
def test_a_pole_matching_no_model_mode_is_not_matched(fd3, spurious):
    """Six isolation modes with shapes at every DOF, and (yes case) a seventh pole whose
    shape is orthogonal to every elastic model mode's (MAC 0 by construction, from the
    null space): it is listed as not matched and left out, and the fit is that of the six
    alone (the same factors to 1e-9). Without it, nothing is listed."""
    from scipy.linalg import null_space

    from app.dynamics.identify import NOT_MATCHED_MAC

    truth = apply_condition(fd3, {n: {"stiffness": 0.7} for n in ISOLATORS})
    six = _measured(truth, seed=1, shapes=True)
    r = modal_analysis(fd3)
    v = null_space(r.shapes[:, ~r.rigid].T)[:, :1]  # orthogonal to every elastic mode
    assert mac_matrix(v, r.shapes[:, ~r.rigid]).max() < 1e-12 < NOT_MATCHED_MAC
    data = six
    if spurious:
        data = Measured(np.append(six.frequencies_hz, 33.0), shape_dofs=six.shape_dofs,
                        shapes=np.hstack([six.shapes, v]), mac_error=six.mac_error)  # fmt: skip
    groups = {"isolator": ISOLATORS}
    report = identify(fd3, data, groups)
    if spurious:
        assert [(n.measured_hz, n.best_mac) for n in report.not_matched] == [
            (33.0, pytest.approx(0.0, abs=1e-12))
        ]
        assert 33.0 not in [row.measured_hz for row in report.residuals]
        alone = identify(fd3, six, groups)
        assert report.groups[0].stiffness_factor == pytest.approx(
            alone.groups[0].stiffness_factor, rel=1e-9
        )
    else:
        assert report.not_matched == []
    assert len(report.residuals) == 6


@settings(max_examples=60, deadline=None)
@given(q=st.floats(0.001, 0.999), dof=st.integers(1, 400))
def test_chi2_quantile_and_tail_are_scipy_stats(q, dof):
    """The χ² quantile and tail the fit's test and intervals use (from scipy.special, to
    keep scipy.stats out of every start) equal scipy.stats.chi2's to 1e-12 relative: the
    same special functions, so only rounding may differ."""
    from scipy.stats import chi2

    from app.dynamics.identify import _chi2_ppf, chdtrc, chdtri

    assert _chi2_ppf(q, dof) == pytest.approx(float(chi2.ppf(q, dof)), rel=1e-12)
    assert float(chdtri(dof, q)) == pytest.approx(float(chi2.isf(q, dof)), rel=1e-12)
    x = float(chi2.ppf(q, dof))
    assert float(chdtrc(dof, x)) == pytest.approx(float(chi2.sf(x, dof)), rel=1e-12)


def test_a_verdicts_interval_has_the_decimals_that_tell_its_ends_apart():
    """A confident factor reads in whole percent unless its 95 % interval's ends would
    then be equal ("75% (95% interval 75%–75%)" said nothing): then one decimal, or two."""
    from app.dynamics.identify import _percent

    def shown(lo: float, factor: float, hi: float) -> str:
        return _percent({"interval": (lo, hi), "factor": factor, "std": None})

    assert shown(0.69, 0.75, 0.81) == "75% (95% interval 69%–81%)"
    assert shown(0.7494, 0.7507, 0.7516) == "75.1% (95% interval 74.9%–75.2%)"
    assert shown(0.74996, 0.75, 0.75004) == "75.00% (95% interval 75.00%–75.00%)"
    assert shown(0.7499, 0.75, 0.7501) == "75.00% (95% interval 74.99%–75.01%)"
