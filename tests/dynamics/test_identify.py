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
    2Δcost = χ²₁(0.95) = 3.841. Tolerance 2e-3 relative: both bisect to ~1e-4 in ln θ and
    re-fit to ftol 1e-8–1e-6."""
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
    limit = float(best.cost) + 3.841 / 2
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
