"""FD-3 against the paper's table of natural frequencies."""

import numpy as np
import pytest

from app.dynamics import Machine, modal_analysis, preset_dict, preset_names
from app.dynamics.golden import fd3_paper

PAPER = fd3_paper()
# The paper's 16 non-zero frequencies, Hz, ascending (it lists them descending).
PAPER_HZ = PAPER["natural_frequencies_hz"]


def test_preset_is_bundled_with_the_names_the_issue_fixes():
    assert "fd3" in preset_names()
    data = preset_dict("fd3")
    assert [b["name"] for b in data["bodies"]] == ["frame", "spindle", "rotor"]
    assert [e["name"] for e in data["elements"]] == [
        *(f"isolator-{i}" for i in range(1, 5)),
        "spindle-bearing-1",
        "spindle-bearing-2",
        "rotor-bearing-1",
        "rotor-bearing-2",
    ]
    assert "ZDM" in data["description"] and "-0.015" in data["description"]
    # rotor bearings join frame (1) and rotor (3), not "2-3" as the tables print
    assert {e["body_b"] for e in data["elements"][6:]} == {"rotor"}
    assert data["bodies"][0]["inertia"][0][1] == -0.0395


def test_attachment_points_reproduce_table_2(fd3: Machine):
    """Body-local bearing points plus the body's centre give the frame points of table 2."""
    pos = {b.name: b.position for b in fd3.bodies}
    table2 = PAPER["table2_points_m"]
    for e in fd3.elements:
        if e.name in table2:
            np.testing.assert_allclose(e.point_a, table2[e.name], atol=1e-12)
            np.testing.assert_allclose(pos[e.body_b] + e.point_b, table2[e.name], atol=1e-12)


def test_eighteen_modes_two_rigid_and_the_papers_frequencies(fd3: Machine):
    r = modal_analysis(fd3)
    n_rigid = PAPER["rigid_body_modes"]
    assert r.omega.size == 18 and r.rigid_body_modes == n_rigid
    assert list(r.rigid) == [True] * n_rigid + [False] * (18 - n_rigid)
    assert np.all(r.frequencies_hz[:2] == 0.0)  # reported as exactly zero
    ours = r.frequencies_hz[2:]
    # 0.5 %: the paper prints 4 significant digits and was computed in Mathematica from
    # the same data; our largest deviation is 0.25 % (see docs/validation.md).
    assert PAPER["frequency_rtol"] == 5e-3
    np.testing.assert_allclose(ours, PAPER_HZ, rtol=PAPER["frequency_rtol"])
    assert np.all(np.diff(r.frequencies_hz) >= 0)


def test_the_two_rigid_modes_are_the_free_spins(fd3: Machine):
    d = modal_analysis(fd3).to_dict()
    spins = {m["dominant_dof"] for m in d["modes"] if m["rigid_body"]}
    assert spins == {"spindle.rz", "rotor.rz"}
    for m in d["modes"][:2]:
        body = m["dominant_dof"].split(".")[0]
        assert m["energy_by_body"][body] == pytest.approx(1.0, abs=1e-12)
        assert m["energy_by_dof"][m["dominant_dof"]] == pytest.approx(1.0, abs=1e-12)


def test_energy_shares_sum_to_one(fd3: Machine):
    for m in modal_analysis(fd3).to_dict()["modes"]:
        assert sum(m["energy_by_body"].values()) == pytest.approx(1.0, abs=1e-12)
        assert sum(m["energy_by_dof"].values()) == pytest.approx(1.0, abs=1e-12)


def test_exact_damped_modes_of_fd3(fd3: Machine):
    r = modal_analysis(fd3)
    assert r.eigenvalues.size == 16  # one per pair, the rigid roots excluded
    assert np.all(r.eigenvalues.imag > 0)
    assert np.all(np.diff(r.natural_omega) >= 0)
    # light damping: natural frequencies within 0.1 % of the undamped ones
    np.testing.assert_allclose(r.natural_omega, r.omega[2:], rtol=1e-3)
    # the roots satisfy det(p²M + pB + C) = 0: check the residual of each shape
    from app.dynamics import assemble

    mats = assemble(fd3)
    for p, u in zip(r.eigenvalues, r.damped_shapes.T, strict=True):
        res = (p * p * mats.M + p * mats.B + mats.C) @ u
        scale = np.linalg.norm(mats.C, 2) * np.linalg.norm(u)
        assert np.linalg.norm(res) < 1e-11 * scale


def test_paper_method_is_close_to_exact_for_fd3(fd3: Machine):
    exact = modal_analysis(fd3)
    paper = modal_analysis(fd3, method="paper")
    assert paper.method == "paper" and paper.eigenvalues.size == 16
    # first-order perturbation: damping ratios within 5 % of the exact ones for FD-3
    np.testing.assert_allclose(paper.damping_ratios, exact.damping_ratios, rtol=0.05)
    # the paper's real part of the shape is the undamped shape
    np.testing.assert_allclose(paper.damped_shapes.real, exact.shapes[:, 2:], atol=1e-12)


def test_not_quiet_within_one_second(fd3: Machine):
    """The paper says all vibrations get quiet within 1 s: the two lowest isolation modes
    and the 13.9 Hz bounce mode take longer to decay to 1 %."""
    settle = modal_analysis(fd3).settling_times
    slow = settle > 1.0
    assert np.count_nonzero(slow) == 3
    assert settle.max() == pytest.approx(10.30, abs=0.01)


def test_lowest_k_modes(fd3: Machine):
    full = modal_analysis(fd3)
    part = modal_analysis(fd3, modes=6)
    assert part.omega.size == 6 and part.eigenvalues.size == 4
    np.testing.assert_allclose(part.omega, full.omega[:6])
    np.testing.assert_allclose(part.eigenvalues, full.eigenvalues[:4])


def test_sparse_solver_agrees_with_dense(fd3: Machine):
    dense = modal_analysis(fd3, modes=8)
    sparse = modal_analysis(fd3, modes=8, solver="sparse")
    assert sparse.solver == "sparse" and sparse.rigid_body_modes == 2
    np.testing.assert_allclose(sparse.omega, dense.omega, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(sparse.eigenvalues, dense.eigenvalues, rtol=1e-9)
    np.testing.assert_allclose(np.abs(sparse.damped_shapes), np.abs(dense.damped_shapes), atol=1e-8)
    paper_s = modal_analysis(fd3, modes=18, solver="dense", method="paper")
    assert paper_s.eigenvalues.size == 16
