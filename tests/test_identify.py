"""Technical state: MAC pairing and identification of element factors (model updating)."""

import numpy as np
import pytest

from app.dynamics import Machine, apply_condition, assemble, modal_analysis
from app.dynamics.identify import (
    Measured,
    compare_modal,
    default_groups,
    identify,
    mac_matrix,
    pair_by_mac,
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
    report = identify(fd3, _measured(apply_condition(fd3, condition), seed))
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
    report = identify(fd3, _measured(degraded, seed, shapes=True), groups)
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
    report = identify(fd3, Measured(f), groups)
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
        report = identify(fd3, _measured(degraded, seed), groups)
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
    report = identify(fd3, measured, {"isolator": [f"isolator-{i}" for i in range(1, 5)]})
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
    for p in cmp["pairs"]:
        assert p["dominant_dof_a"] == p["dominant_dof_b"]
        assert p["mac"] > 0.99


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
