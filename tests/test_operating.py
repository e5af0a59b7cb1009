"""Operating conditions: FRFs, harmonic and unbalance response, Campbell, resonance zones."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from app.dynamics import Machine, ModelError, apply_condition, assemble, modal_analysis, preset_dict
from app.dynamics import operating as op
from app.dynamics.examples import isolated_block

CORNER = {"body": "frame", "point": [0.309, 0.316, -0.654], "direction": "z"}
NOSE = {"body": "spindle", "point": [0.0, 0.0, 0.15], "direction": "x"}


def _peaks(f, mag):
    return [f[i] for i in range(1, len(f) - 1) if mag[i] > mag[i - 1] and mag[i] > mag[i + 1]]


def test_frf_peaks_at_the_damped_natural_frequencies(fd3):
    r = modal_analysis(fd3)
    d = op.frf(fd3, CORNER, [CORNER], 1.0, 200.0, 2000)
    f, mag = np.array(d["frequency_hz"]), np.array(d["outputs"][0]["magnitude"])
    peaks = _peaks(f, mag)
    # lightly damped modes (ζ < 3 %) seen at this point: the driving-point peak lies within
    # 0.5 % of f_n (a peak sits at f_n √(1 − 2ζ²), and the band is refined there)
    light = [fn for fn, z in zip(r.natural_omega / (2 * np.pi), r.damping_ratios, strict=True)
             if z < 0.03]  # fmt: skip
    for fn in light:
        if fn < 20:
            assert min(abs(p / fn - 1) for p in peaks) < 0.005, fn


def test_frf_equals_direct_solves_and_is_reciprocal(fd3):
    d_ab = op.frf(fd3, CORNER, [NOSE], 2.0, 150.0, 300)
    d_ba = op.frf(fd3, NOSE, [CORNER], 2.0, 150.0, 300)
    assert d_ab["frequency_hz"] == d_ba["frequency_hz"]
    h_ab = np.array(d_ab["outputs"][0]["magnitude"])
    h_ba = np.array(d_ba["outputs"][0]["magnitude"])
    np.testing.assert_allclose(h_ab, h_ba, rtol=1e-8)  # H_ij = H_ji without gyroscopics
    # against one dense solve per frequency
    f_in = op.generalized_force(fd3, "frame", CORNER["point"], [0, 0, 1]).real
    row = op.point_row(fd3, "spindle", NOSE["point"], [1, 0, 0])
    for k in range(0, 300, 37):
        w = 2 * np.pi * d_ab["frequency_hz"][k]
        ref = abs((row @ op.direct_receptance(fd3, w, f_in))[0])
        assert h_ab[k] == pytest.approx(ref, rel=1e-8)


def test_frf_kinds_scale_by_i_omega(fd3):
    rec = op.frf(fd3, CORNER, [CORNER], 5.0, 50.0, 50)
    mob = op.frf(fd3, CORNER, [CORNER], 5.0, 50.0, 50, kind="mobility")
    acc = op.frf(fd3, CORNER, [CORNER], 5.0, 50.0, 50, kind="accelerance")
    w = 2 * np.pi * np.array(rec["frequency_hz"])
    m = np.array(rec["outputs"][0]["magnitude"])
    np.testing.assert_allclose(mob["outputs"][0]["magnitude"], w * m, rtol=1e-12)
    np.testing.assert_allclose(acc["outputs"][0]["magnitude"], w * w * m, rtol=1e-12)
    assert (rec["unit"], mob["unit"], acc["unit"]) == ("m/N", "m/(N·s)", "m/(N·s²)")


def test_harmonic_equals_the_steady_state_of_a_time_integration():
    k = (2e5, 3e5, 5e5)
    block = isolated_block(stiffness=k, damping=tuple(2e-3 * x for x in k))  # ζ ≈ 14–30 %
    f_hz, amp = 15.0, 50.0
    res = op.harmonic(block, f_hz, [{"body": "block", "point": [0.1, 0.05, 0.0],
                                     "force": [amp, 0.0, amp]}], [{"body": "block"}])  # fmt: skip
    X = np.array(res["q_amplitude"]) * np.exp(1j * np.radians(res["q_phase_deg"]))
    mats = assemble(block)
    n = block.n_dof
    fvec = op.generalized_force(block, "block", [0.1, 0.05, 0.0], [amp, 0.0, amp]).real
    Minv = np.linalg.inv(mats.M)
    w = 2 * np.pi * f_hz

    def rhs(t, x):
        q, v = x[:n], x[n:]
        return np.concatenate([v, Minv @ (fvec * np.cos(w * t) - mats.B @ v - mats.C @ q)])

    t_end = 3.0  # transients decay as e^(−ζωt): gone by 3 s
    t = np.linspace(t_end - 1 / f_hz, t_end, 200)
    sol = solve_ivp(rhs, (0, t_end), np.zeros(2 * n), method="DOP853", rtol=1e-10, atol=1e-14,
                    t_eval=t)  # fmt: skip
    expected = np.real(X[:, None] * np.exp(1j * w * t[None, :]))
    peak = np.abs(expected).max()
    assert np.abs(sol.y[:n] - expected).max() < 1e-5 * peak


def test_campbell_at_rest_equals_the_modal_analysis_and_the_whirl_splits(fd3):
    c = op.campbell(fd3, speeds=31)
    at_rest = np.array([m["frequency_hz"][0] for m in c["modes"]])
    r = modal_analysis(fd3)
    np.testing.assert_allclose(at_rest, r.natural_omega / (2 * np.pi), rtol=1e-9)
    # the spindle's tilting pair (≈120.2 Hz at rest) splits into backward and forward whirl,
    # more with speed; tracked by the spindle's share of each mode's kinetic energy. Shown
    # without damping: FD-3's bearing damping (ζ 11–16 % in these modes) couples the pair
    # more strongly than the spindle's small polar moment does, and masks the split of |p|.
    fd3 = apply_condition(fd3, {e.name: {"damping": 0.0} for e in fd3.elements})
    M = np.diag(assemble(fd3).M)
    tilt = [fd3.dof_index("spindle.rx"), fd3.dof_index("spindle.ry")]
    splits = []
    for rpm in (0.0, 500.0, 1000.0, 2000.0, 3000.0):
        fn, _, shapes = op.natural_frequencies(fd3, op.rotor_speeds(fd3, rpm))
        energy = np.abs(shapes) ** 2 * M[:, None]
        share = energy[tilt].sum(axis=0) / energy.sum(axis=0)
        pair = np.argsort(share)[-2:]
        splits.append(abs(fn[pair[0]] - fn[pair[1]]))
        if rpm == 3000.0:
            assert {op._whirl(fd3, shapes[:, k]) for k in pair} == {"forward", "backward"}
    assert np.all(np.diff(splits) > 0) and splits[-1] > 30 * splits[0]


def test_symmetric_rotor_matches_its_closed_form():
    """A rigid rotor (I_d, J_p) on two isotropic bearings at ±L on its axis: the tilt modes
    satisfy I_d ω² ∓ J_p Ω ω − k_θ = 0 with k_θ = 2 k L²."""
    k, L, m, i_d, j_p = 1e6, 0.2, 10.0, 0.3, 0.2
    machine = Machine.from_dict({
        "name": "rotor", "bodies": [{"name": "r", "mass": m,
                                     "inertia": [[i_d, 0, 0], [0, i_d, 0], [0, 0, j_p]]}],
        "elements": [{"name": f"b{s}", "body_a": "r", "point_a": [0, 0, s * L],
                      "stiffness": [k, k, k], "damping": [0, 0, 0]} for s in (-1, 1)],
        "rotors": [{"body": "r", "speed_rpm": {"min": 0, "max": 30000, "nominal": 20000}}],
    })  # fmt: skip
    spin = 20000.0
    fn, _, _ = op.natural_frequencies(machine, {"r": spin})
    W = 2 * math.pi * spin / 60
    kt = 2 * k * L * L
    a, b = j_p * W, math.sqrt((j_p * W) ** 2 + 4 * i_d * kt)
    forward, backward = (a + b) / (2 * i_d), (-a + b) / (2 * i_d)
    translation = math.sqrt(2 * k / m)
    expected = sorted([forward, backward, translation, translation, translation])
    np.testing.assert_allclose(sorted(2 * np.pi * fn), expected, rtol=1e-9)


def test_unbalance_response_of_a_single_dof_like_case():
    """A block on isolators in its centre plane spinning about z with an unbalance at its
    centre: x and y are each m ẍ + b ẋ + k x = UΩ² cos Ωt, |X| = UΩ²/√((k − mΩ²)² + (bΩ)²)."""
    kx, bx, mass, U = 4e5, 800.0, 100.0, 2e-3
    block = isolated_block(mass=mass, stiffness=(kx / 4, kx / 4, 5e5), damping=(bx / 4, bx / 4, 100.0),
                           depth=0.0).to_dict()  # fmt: skip
    block["rotors"] = [{"body": "block", "speed_rpm": {"min": 100, "max": 3000, "nominal": 1500},
                        "unbalance_kg_m": U}]  # fmt: skip
    machine = Machine.from_dict(block)
    res = op.unbalance_response(machine, [{"body": "block", "label": "centre"}], speeds=60)
    W = 2 * np.pi * np.array(res["speed_rpm"]) / 60
    expected = U * W**2 / np.sqrt((kx - mass * W**2) ** 2 + (bx * W) ** 2)
    got = np.array(res["points"][0]["displacement_peak_m"]["x"])
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    vx = np.array(res["points"][0]["velocity_rms_mm_s"]["x"])
    np.testing.assert_allclose(vx, 1e3 * W * expected / math.sqrt(2), rtol=1e-9)


def test_resonance_zones_of_fd3_are_where_order_lines_cross(fd3):
    z = op.resonance_zones(fd3, speeds=600)
    assert z["zones"]
    ratio = {"rotor": 1.0, "spindle": 2.105}
    for zone in z["zones"]:
        mid = 0.5 * sum(zone["drive_rpm"])
        f_exc = zone["order"] * ratio[zone["rotor"]] * mid / 60
        assert (
            abs(f_exc - zone["frequency_hz"])
            <= 1.05 * zone["damping_ratio"] * zone["frequency_hz"] + 0.5
        )
    c = op.campbell(fd3, speeds=121)
    lo, hi = z["speed_range_rpm"]
    for crit in c["critical_speeds"]:
        if lo < crit["drive_rpm"] < hi:
            assert any(zz["rotor"] == crit["rotor"] and zz["order"] == crit["order"]
                       and zz["drive_rpm"][0] - 30 <= crit["drive_rpm"] <= zz["drive_rpm"][1] + 30
                       for zz in z["zones"]), crit  # fmt: skip
    assert "nominal 2850 rpm" in z["verdict"]
    with_margin = op.resonance_zones(fd3, margin_percent=10, speeds=300)
    assert len(with_margin["zones"]) >= 1 and "±10" in with_margin["criterion"]


@pytest.mark.parametrize(
    ("v", "zone"), [(0.5, "A"), (0.71, "A"), (1.0, "B"), (3.0, "C"), (5.0, "D")]
)
def test_severity_zones_iso_10816_1_class_one(v, zone):
    assert op.severity_zone(v) == zone


def test_fd3_unbalance_at_nominal_speed(fd3):
    res = op.unbalance_response(fd3, speeds=100)
    assert res["standard"] == "iso10816-1-class-I"
    labels = [p["label"] for p in res["points"]]
    assert labels == ["frame centre", "spindle centre", "rotor centre"]
    assert all(p["nominal_zone"] in "ABCD" for p in res["points"])


@pytest.mark.parametrize(
    ("rotors", "message"),
    [
        ([{"body": "table", "speed_rpm": {"min": 0, "max": 1, "nominal": 1}}], "rotors[0].body: unknown body 'table'"),
        ([{"body": "rotor", "speed_rpm": {"min": 10, "max": 5, "nominal": 7}}], "rotors[0].speed_rpm: needs min <= nominal <= max"),
        ([{"body": "rotor"}], "rotors[0]: needs either speed_rpm"),
        ([{"body": "rotor", "speed_rpm": {"min": 0, "max": 5, "nominal": 1}, "axis": [0, 0, 0]}], "rotors[0].axis: must not be zero"),
        ([{"body": "rotor", "speed_rpm": {"min": 0, "max": 5, "nominal": 1}, "unbalance_kg_m": -1}], "rotors[0].unbalance_kg_m: must be a finite number >= 0"),
        ([{"body": "spindle", "tied_to": {"body": "frame", "ratio": 2}}], "rotors[0].tied_to.body: no rotor on body 'frame'"),
        ([{"body": "rotor", "speed_rpm": {"min": 0, "max": 5, "nominal": 1}, "orders": [0]}], "rotors[0].orders: must be a non-empty list"),
    ],
)  # fmt: skip
def test_rotor_validation(rotors, message):
    d = preset_dict("fd3") | {"rotors": rotors}
    with pytest.raises(ModelError) as err:
        Machine.from_dict(d)
    assert message in str(err.value)


def test_analyses_over_speed_need_a_rotor():
    with pytest.raises(ModelError, match="rotors: needs at least one rotor with speed_rpm"):
        op.campbell(isolated_block())
