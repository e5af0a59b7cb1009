"""Operating conditions: FRFs, harmonic and unbalance response, Campbell, resonance zones."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from app.dynamics import Machine, ModelError, apply_condition, assemble, modal_analysis, preset_dict
from app.dynamics.campbell import _whirl, campbell
from app.dynamics.examples import isolated_block
from app.dynamics.frf import frf
from app.dynamics.harmonic import direct_receptance, harmonic
from app.dynamics.points import generalized_force, point_row
from app.dynamics.severity import severity_zone
from app.dynamics.spin import gyroscopic_matrix, natural_frequencies, rotor_speeds, speed_grid
from app.dynamics.unbalance import unbalance_response
from app.dynamics.zones import resonance_zones

CORNER = {"body": "frame", "point": [0.309, 0.316, -0.654], "direction": "z"}
NOSE = {"body": "spindle", "point": [0.0, 0.0, 0.15], "direction": "x"}


def _peaks(f, mag):
    return [f[i] for i in range(1, len(f) - 1) if mag[i] > mag[i - 1] and mag[i] > mag[i + 1]]


def test_frf_peaks_at_the_damped_natural_frequencies(fd3):
    r = modal_analysis(fd3)
    d = frf(fd3, CORNER, [CORNER], 1.0, 200.0, 2000).to_dict()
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
    d_ab = frf(fd3, CORNER, [NOSE], 2.0, 150.0, 300).to_dict()
    d_ba = frf(fd3, NOSE, [CORNER], 2.0, 150.0, 300).to_dict()
    assert d_ab["frequency_hz"] == d_ba["frequency_hz"]
    h_ab = np.array(d_ab["outputs"][0]["magnitude"])
    h_ba = np.array(d_ba["outputs"][0]["magnitude"])
    np.testing.assert_allclose(h_ab, h_ba, rtol=1e-8)  # H_ij = H_ji without gyroscopics
    # against one dense solve per frequency
    f_in = generalized_force(fd3, "frame", CORNER["point"], [0, 0, 1]).real
    row = point_row(fd3, "spindle", NOSE["point"], [1, 0, 0])
    for k in range(0, 300, 37):
        w = 2 * np.pi * d_ab["frequency_hz"][k]
        ref = abs((row @ direct_receptance(fd3, w, f_in))[0])
        assert h_ab[k] == pytest.approx(ref, rel=1e-8)


def test_frf_kinds_scale_by_i_omega(fd3):
    rec = frf(fd3, CORNER, [CORNER], 5.0, 50.0, 50).to_dict()
    mob = frf(fd3, CORNER, [CORNER], 5.0, 50.0, 50, kind="mobility").to_dict()
    acc = frf(fd3, CORNER, [CORNER], 5.0, 50.0, 50, kind="accelerance").to_dict()
    w = 2 * np.pi * np.array(rec["frequency_hz"])
    m = np.array(rec["outputs"][0]["magnitude"])
    np.testing.assert_allclose(mob["outputs"][0]["magnitude"], w * m, rtol=1e-12)
    np.testing.assert_allclose(acc["outputs"][0]["magnitude"], w * w * m, rtol=1e-12)
    assert (rec["unit"], mob["unit"], acc["unit"]) == ("m/N", "m/(N·s)", "m/(N·s²)")


def test_harmonic_equals_the_steady_state_of_a_time_integration():
    k = (2e5, 3e5, 5e5)
    block = isolated_block(stiffness=k, damping=tuple(2e-3 * x for x in k))  # ζ ≈ 14–30 %
    f_hz, amp = 15.0, 50.0
    res = harmonic(block, f_hz, [{"body": "block", "point": [0.1, 0.05, 0.0],
                                     "force": [amp, 0.0, amp]}], [{"body": "block"}]).to_dict()  # fmt: skip
    X = np.array(res["q_amplitude"]) * np.exp(1j * np.radians(res["q_phase_deg"]))
    mats = assemble(block)
    n = block.n_dof
    fvec = generalized_force(block, "block", [0.1, 0.05, 0.0], [amp, 0.0, amp]).real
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
    c = campbell(fd3, speeds=31).to_dict()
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
        fn, _, shapes = natural_frequencies(fd3, rotor_speeds(fd3, rpm))
        energy = np.abs(shapes) ** 2 * M[:, None]
        share = energy[tilt].sum(axis=0) / energy.sum(axis=0)
        pair = np.argsort(share)[-2:]
        splits.append(abs(fn[pair[0]] - fn[pair[1]]))
        if rpm == 3000.0:
            assert {_whirl(fd3, shapes[:, k]) for k in pair} == {"forward", "backward"}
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
    fn, _, _ = natural_frequencies(machine, {"r": spin})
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
    res = unbalance_response(machine, [{"body": "block", "label": "centre"}], speeds=60).to_dict()
    W = 2 * np.pi * np.array(res["speed_rpm"]) / 60
    expected = U * W**2 / np.sqrt((kx - mass * W**2) ** 2 + (bx * W) ** 2)
    got = np.array(res["points"][0]["displacement_peak_m"]["x"])
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    vx = np.array(res["points"][0]["velocity_rms_mm_s"]["x"])
    np.testing.assert_allclose(vx, 1e3 * W * expected / math.sqrt(2), rtol=1e-9)


def test_resonance_zones_of_fd3_hold_the_critical_speeds_of_their_mode(fd3):
    """Each critical speed of the Campbell diagram (its own grid) inside the speed range is
    the crossing inside a zone of the same rotor, order and tracked mode (to 1e-3 rpm: both
    brentq to 1e-4 rpm), and the zone's frequency is the order line's there."""
    z = resonance_zones(fd3, speeds=300).to_dict()
    ratio = {"rotor": 1.0, "spindle": 2.105}
    for zone in z["zones"]:
        if zone["edges"] != ["band", "band"]:  # cut by the range: may not hold a crossing
            continue
        f_exc = zone["order"] * ratio[zone["rotor"]] * zone["at_drive_rpm"] / 60
        assert f_exc == pytest.approx(zone["frequency_hz"], rel=1e-6)
    c = campbell(fd3, speeds=121).to_dict()
    lo, hi = z["speed_range_rpm"]
    inside = [x for x in c["critical_speeds"] if lo < x["drive_rpm"] < hi]
    assert len(inside) >= 30
    for crit in inside:
        (zone,) = [zz for zz in z["zones"] if (zz["rotor"], zz["order"], zz["mode"])
                   == (crit["rotor"], crit["order"], crit["mode"])
                   and zz["drive_rpm"][0] <= crit["drive_rpm"] <= zz["drive_rpm"][1]]  # fmt: skip
        assert zone["at_drive_rpm"] == pytest.approx(crit["drive_rpm"], abs=1e-3)
    assert "nominal 2850 rpm" in z["verdict"]
    with_margin = resonance_zones(fd3, margin_percent=10, speeds=300).to_dict()
    assert len(with_margin["zones"]) >= 1 and "±10" in with_margin["criterion"]


@pytest.mark.parametrize(
    ("v", "zone"), [(0.5, "A"), (0.71, "A"), (1.0, "B"), (3.0, "C"), (5.0, "D")]
)
def test_severity_zones_iso_10816_1_class_one(v, zone):
    assert severity_zone(v) == zone


def test_fd3_unbalance_at_nominal_speed(fd3):
    res = unbalance_response(fd3, speeds=100).to_dict()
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
        campbell(isolated_block()).to_dict()


# ------------------------------------------------ exact zones, tracked modes, nominal speed


def _direct_roots(machine, drive_rpm):
    """Oscillatory roots of the full 2n state matrix built directly from M, B + G, C (not
    the modal basis the core uses): the independent reference."""
    mats = assemble(machine)
    n = machine.n_dof
    Minv = np.linalg.inv(mats.M)
    D = mats.B + gyroscopic_matrix(machine, rotor_speeds(machine, drive_rpm))
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ mats.C, -Minv @ D]])
    p = np.linalg.eigvals(A)
    return p[p.imag > 1e-9 * np.maximum(np.abs(p), 1.0)]


def _inside(machine, line, drive_rpm):
    """Whether any mode's half-power band holds the excitation (identity-free)."""
    p = _direct_roots(machine, drive_rpm)
    fn, zeta = np.abs(p) / (2 * np.pi), np.maximum(-p.real / np.abs(p), 0)
    fe = line(drive_rpm)
    return bool(np.any(np.abs(fe - fn) <= zeta * fn))


def _union(intervals):
    out = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def _fd3_lines(fd3):
    ratio = {r.body: rotor_speeds(fd3, 1.0)[r.body] for r in fd3.rotors}
    return {
        (r.body, o): (lambda rpm, k=o * ratio[r.body] / 60: k * rpm)
        for r in fd3.rotors
        for o in r.orders
    }


@pytest.fixture(scope="module")
def fd3_zones(fd3):
    return resonance_zones(fd3).to_dict()


def test_fd3_zone_edges_equal_a_bisection_of_direct_solves(fd3, fd3_zones):
    """Every edge of the union of zones per order line (the union does not depend on which
    mode is which) is where a bisection on direct eigen-solves puts it, to 0.01 rpm (the
    requirement is 0.1 rpm; brentq runs to 1e-4 rpm, the bisection to 1e-3 rpm)."""
    lo, hi = fd3_zones["speed_range_rpm"]
    checked = 0
    for key, line in _fd3_lines(fd3).items():
        spans = [z["drive_rpm"] for z in fd3_zones["zones"] if (z["rotor"], z["order"]) == key]
        for a, b in _union(spans):
            for edge in (a, b):
                if edge in (lo, hi):
                    continue
                left, right = max(edge - 1.0, lo), min(edge + 1.0, hi)
                s_left = _inside(fd3, line, left)
                assert s_left != _inside(fd3, line, right), (key, edge)
                while right - left > 1e-3:
                    mid = 0.5 * (left + right)
                    if _inside(fd3, line, mid) == s_left:
                        left = mid
                    else:
                        right = mid
                assert abs(0.5 * (left + right) - edge) < 0.01, (key, edge)
                checked += 1
    assert checked >= 20  # FD-3: 27 union edges inside the range


def test_fd3_no_zone_is_missed(fd3, fd3_zones):
    """A direct scan every 2 rpm: each speed inside some band lies in a reported zone."""
    lines = _fd3_lines(fd3)
    spans = {key: [z["drive_rpm"] for z in fd3_zones["zones"] if (z["rotor"], z["order"]) == key]
             for key in lines}  # fmt: skip
    for rpm in np.arange(1.0, 3000.0, 2.0):
        p = _direct_roots(fd3, rpm)
        fn, zeta = np.abs(p) / (2 * np.pi), -p.real / np.abs(p)
        for key, line in lines.items():
            if np.any(np.abs(line(rpm) - fn) <= zeta * fn):
                assert any(a - 1e-6 <= rpm <= b + 1e-6 for a, b in spans[key]), (key, rpm)


def test_fd3_spindle_4x_zone_near_35_rpm_is_found(fd3, fd3_zones):
    """The spindle's 4× (8.42 × drive rpm / 60 Hz) meets the 4.94 and 4.96 Hz modes near
    35 rpm in zones about 1 rpm wide, far narrower than the 7.5 rpm grid step."""
    near = [z for z in fd3_zones["zones"]
            if (z["rotor"], z["order"]) == ("spindle", 4.0) and z["drive_rpm"][1] < 40]  # fmt: skip
    assert sorted(round(z["frequency_hz"], 2) for z in near) == [4.94, 4.96]
    for z in near:
        a, b = z["drive_rpm"]
        assert 33 < a < b < 37 and b - a < 7.5 and z["edges"] == ["band", "band"]
        # at the crossing inside the zone the excitation equals f_n (brentq to 1e-4 rpm)
        assert 4 * 2.105 * z["at_drive_rpm"] / 60 == pytest.approx(z["frequency_hz"], rel=1e-6)
        assert z["rotor_rpm"] == pytest.approx([2.105 * a, 2.105 * b], rel=1e-12)


def _block_rotor(nominal=1500.0, damping=(200.0, 300.0, 100.0), orders=(1.0,)):
    """A block on isolators in its centre plane spinning about z: its x and y translations
    are single-DOF oscillators that no speed changes (G acts on the rotations only)."""
    block = isolated_block(mass=100.0, stiffness=(1e5, 1.5e5, 5e5), damping=damping,
                           depth=0.0).to_dict()  # fmt: skip
    block["rotors"] = [{"body": "block", "speed_rpm": {"min": 100, "max": 3000,
                        "nominal": nominal}, "unbalance_kg_m": 2e-3, "orders": list(orders)}]  # fmt: skip
    return Machine.from_dict(block)


def _sdof(k_total, b_total, mass=100.0):
    """f_n (Hz) and ζ of m ẍ + b ẋ + k x = 0: |p| = √(k/m), ζ = b / (2√(km))."""
    return math.sqrt(k_total / mass) / (2 * math.pi), b_total / (2 * math.sqrt(k_total * mass))


@pytest.mark.parametrize("margin", [None, 5.0])
def test_single_dof_zone_edges_are_analytic(margin):
    """Order·Ω/60 = f_n(1 ± ζ) (or f_n(1 ± margin)): Ω = 60 f_n (1 ± ζ)/order exactly.
    Tolerance 1e-3 rpm: brentq runs to 1e-4 rpm on roots exact to ~1e-14."""
    machine = _block_rotor(orders=(1.0, 3.0))
    z = resonance_zones(machine, margin_percent=margin, speeds=50).to_dict()
    for k_total, b_total in ((4e5, 800.0), (6e5, 1200.0)):
        fn, zeta = _sdof(k_total, b_total)
        half = zeta if margin is None else margin / 100
        for order in (1.0, 3.0):
            mine = [zz for zz in z["zones"] if zz["order"] == order
                    and zz["frequency_hz"] == pytest.approx(fn, rel=1e-9)]  # fmt: skip
            assert len(mine) == 1, (fn, order)
            expected = [60 * fn * (1 - half) / order, 60 * fn * (1 + half) / order]
            assert mine[0]["drive_rpm"] == pytest.approx(expected, abs=1e-3)
            assert mine[0]["damping_ratio"] == pytest.approx(zeta, rel=1e-9)
            assert mine[0]["at_drive_rpm"] == pytest.approx(60 * fn / order, abs=1e-3)


def test_zones_straddling_the_range_ends_are_clipped_and_say_so():
    """The 1× zone of the 10.07 Hz mode (566–642 rpm) cut by a range of 600–3000 rpm."""
    d = _block_rotor().to_dict()
    d["rotors"][0]["speed_rpm"] = {"min": 600, "max": 3000, "nominal": 1500}
    z = resonance_zones(Machine.from_dict(d), speeds=40).to_dict()
    fn, zeta = _sdof(4e5, 800.0)
    (zone,) = [x for x in z["zones"] if x["frequency_hz"] == pytest.approx(fn, rel=1e-9)]
    assert zone["drive_rpm"] == pytest.approx([600.0, 60 * fn * (1 + zeta)], abs=1e-3)
    assert zone["edges"] == ["range", "band"]


@pytest.mark.parametrize(
    ("nominal", "inside"), [(604.0, True), (1500.0, False), (642.8, False), (566.5, True)]
)
def test_verdict_says_inside_exactly_when_the_nominal_speed_is(nominal, inside):
    """The 10.07 Hz x mode's zone is 566.2–642.3 rpm (closed form); the y mode's (12.33 Hz,
    ζ 4.9 %) is 703.6–776.5 rpm and the rotations lie above 1800 rpm, so each nominal speed
    here is inside that one zone or clear of all, with the distance stated."""
    machine = _block_rotor(nominal=nominal)
    z = resonance_zones(machine, speeds=30).to_dict()
    fn, zeta = _sdof(4e5, 800.0)
    lo, hi = 60 * fn * (1 - zeta), 60 * fn * (1 + zeta)
    assert (lo <= nominal <= hi) == inside
    assert z["nominal"]["inside"] == inside
    assert ("is inside a resonance zone" in z["verdict"]) == inside
    assert f"nominal {nominal:.0f} rpm of the block" in z["verdict"]
    if inside:
        (i,) = z["nominal"]["zones"]
        assert z["zones"][i]["frequency_hz"] == pytest.approx(fn, rel=1e-9)
    else:
        gaps = [abs(nominal - e) for zz in z["zones"] for e in zz["drive_rpm"]]
        assert f"is {min(gaps):.1f} rpm away" in z["verdict"]


def _symmetric_rotor(damping=0.0, vmax=12000.0):
    k, L, m, i_d, j_p = 1e6, 0.2, 10.0, 0.3, 0.2
    return Machine.from_dict({
        "name": "rotor", "bodies": [{"name": "r", "mass": m,
                                     "inertia": [[i_d, 0, 0], [0, i_d, 0], [0, 0, j_p]]}],
        "elements": [{"name": f"b{s}", "body_a": "r", "point_a": [0, 0, s * L],
                      "stiffness": [k, k, k], "damping": [damping] * 3} for s in (-1, 1)],
        "rotors": [{"body": "r", "speed_rpm": {"min": 0, "max": vmax, "nominal": 5000}}],
    }), (k, L, m, i_d, j_p)  # fmt: skip


def test_campbell_tracks_modes_through_crossings_where_sorting_swaps_them():
    """Symmetric rigid rotor: the backward tilt whirl (I_d ω² + J_p Ω ω − k_θ = 0) falls
    through the three translation modes √(2k/m) at Ω = (k_θ − I_d ω_t²)/(J_p ω_t) = 2135
    rpm. Each tracked line equals one closed-form curve at every speed (rel 1e-9); the 4th
    line in sorted order does not. Critical speeds of the 1× line against the closed forms
    Ω = √(k_θ/(I_d ∓ J_p)) and ω_t, to 1e-3 rpm (brentq to 1e-4 rpm)."""
    machine, (k, L, m, i_d, j_p) = _symmetric_rotor()
    c = campbell(machine, speeds=41).to_dict()
    kt, wt = 2 * k * L * L, math.sqrt(2 * k / m)

    def curves(rpm):
        W = 2 * np.pi * np.asarray(rpm) / 60
        root = np.sqrt((j_p * W) ** 2 + 4 * i_d * kt)
        return {"forward": (j_p * W + root) / (2 * i_d), "backward": (-j_p * W + root) / (2 * i_d),
                "translation": np.full_like(W, wt)}  # fmt: skip

    rpm = np.array(c["speed_rpm"])
    assert len(c["modes"]) == 5
    matched = []
    for mode in c["modes"]:
        w = 2 * np.pi * np.array(mode["frequency_hz"])
        ref = curves(mode["speed_rpm"])
        name = [n for n, r in ref.items() if np.allclose(w, r, rtol=1e-9)]
        assert len(name) == 1, mode["mode"]
        matched.append(name[0])
        if name[0] != "translation":  # the whirl label agrees with the curve away from rest
            assert set(mode["whirl"][1:]) == {name[0]}
    assert sorted(matched) == ["backward", "forward"] + ["translation"] * 3
    # sorted order: the 4th lowest is the backward whirl at rest and a translation later
    sorted4 = np.array([np.sort(2 * np.pi * natural_frequencies(machine, {"r": x})[0])[3]
                        for x in rpm])  # fmt: skip
    assert not any(np.allclose(sorted4, r, rtol=1e-6) for r in curves(rpm).values())
    crit = {(x["whirl"] or "translation", round(x["drive_rpm"], 6)) for x in c["critical_speeds"]}
    expected = {
        "backward": 60 * math.sqrt(kt / (i_d + j_p)) / (2 * math.pi),
        "forward": 60 * math.sqrt(kt / (i_d - j_p)) / (2 * math.pi),
        "translation": 60 * wt / (2 * math.pi),
    }
    for name, value in expected.items():
        assert any(n == name and abs(x - value) < 1e-3 for n, x in crit), name
    assert len(c["critical_speeds"]) == 5  # forward, backward, three translations


def test_a_mode_that_becomes_oscillatory_with_speed_starts_a_track():
    """Overdamped at rest (ζ 1.29 in tilt, 1.12 in translation), the tilt pair turns
    oscillatory as soon as the rotor spins: tracks begin there, zones say 'mode'."""
    machine, _ = _symmetric_rotor(damping=5000.0, vmax=60000.0)
    assert natural_frequencies(machine, {"r": 0.0})[0].size == 0
    c = campbell(machine, speeds=30).to_dict()
    assert len(c["modes"]) == 2 and all(m["speed_rpm"][0] < 0.1 for m in c["modes"])
    z = resonance_zones(machine, speeds=30).to_dict()
    assert z["zones"] and all(zz["edges"][0] == "mode" for zz in z["zones"])
    _assert_finite(c)
    _assert_finite(z)


def test_nominal_speed_off_the_grid_is_evaluated_exactly(fd3):
    """With the nominal speed between grid points, its severity equals a direct solve at
    exactly that speed (rel 1e-12: the same arithmetic, only the speed matters), and the
    zones' nominal status equals a direct eigen-solve there."""
    d = preset_dict("fd3")
    d["rotors"][0]["speed_rpm"]["nominal"] = 2851.37
    machine = Machine.from_dict(d)
    for grid in (speed_grid(machine, 100), speed_grid(machine, 7, from_zero=True)):
        assert 2851.37 in grid.tolist()
    res = unbalance_response(machine, speeds=100).to_dict()
    assert res["nominal_rotor_rpm"] == {"rotor": 2851.37, "spindle": 2.105 * 2851.37}
    sp = rotor_speeds(machine, 2851.37)
    for point in res["points"]:
        row = point_row(machine, point["body"], point["point"])
        v2 = np.zeros(3)
        for r in machine.rotors:
            w = 2 * np.pi * sp[r.body] / 60
            f = generalized_force(machine, r.body, r.unbalance_point,
                                     r.unbalance_kg_m * w**2 * np.array([1, -1j, 0]))  # fmt: skip
            v2 += (w * np.abs(row @ direct_receptance(machine, w, f, sp))) ** 2 / 2
        ref = 1e3 * math.sqrt(v2.max())
        assert point["nominal_velocity_rms_mm_s"] == pytest.approx(ref, rel=1e-12)
        assert point["nominal_zone"] == severity_zone(ref)
    z = resonance_zones(machine).to_dict()
    p = _direct_roots(machine, 2851.37)
    fn, zeta = np.abs(p) / (2 * np.pi), -p.real / np.abs(p)
    for key, line in _fd3_lines(machine).items():
        n_in = int(np.sum(np.abs(line(2851.37) - fn) <= zeta * fn))
        held = [i for i in z["nominal"]["zones"]
                if (z["zones"][i]["rotor"], z["zones"][i]["order"]) == key]  # fmt: skip
        assert len(held) == n_in, key
    assert "spindle 6002 rpm" in z["verdict"]


def _assert_finite(doc, path="result"):
    """Every number in a result document is finite (documented nulls: none here)."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            _assert_finite(v, f"{path}.{k}")
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            _assert_finite(v, f"{path}[{i}]")
    elif isinstance(doc, float):
        assert math.isfinite(doc), path
    else:
        assert doc is None or isinstance(doc, (str, int, bool)), path


def _undamped_block(nominal=1500.0):
    return _block_rotor(nominal=nominal, damping=(0.0, 0.0, 0.0))


def test_undamped_frf_at_a_pole_is_marked_not_nan():
    """Undamped x translation at f_n = √(k/m)/2π; the band starts exactly there. The FRF is
    unbounded at f_n: listed in unbounded_at_hz, not sampled (nor within 1e-9 of it), and
    every other point finite; it still rises towards the pole as 1/|k − mω²|."""
    machine = _undamped_block()
    fn, _ = _sdof(4e5, 0.0)
    x_in = {"body": "block", "direction": "x"}
    d = frf(machine, x_in, [x_in], fn, 20.0, 200).to_dict()
    _assert_finite(d)
    assert d["unbounded_at_hz"][0] == pytest.approx(fn, rel=1e-12)
    f = np.array(d["frequency_hz"])
    assert np.min(np.abs(f - fn)) > 1e-9 * fn
    mag = np.array(d["outputs"][0]["magnitude"])
    near = np.abs(f / fn - 1) < 1e-3
    np.testing.assert_allclose(mag[near], 1 / np.abs(4e5 - 100 * (2 * np.pi * f[near]) ** 2),
                               rtol=1e-6)  # fmt: skip


def test_undamped_harmonic_and_unbalance_at_a_pole_say_so():
    fn, _ = _sdof(4e5, 0.0)
    machine = _undamped_block(nominal=60 * fn)
    with pytest.raises(ModelError, match=r"frequency_hz: is the undamped natural frequency"):
        harmonic(
            machine, fn, [{"body": "block", "force": [1.0, 0, 0]}], [{"body": "block"}]
        ).to_dict()
    res = unbalance_response(machine, speeds=30).to_dict()
    assert res["nominal_unbounded"] and res["unbounded_speeds_rpm"] == [60 * fn]
    assert 60 * fn not in res["speed_rpm"]
    for p in res["points"]:
        assert p["nominal_velocity_rms_mm_s"] is None and p["nominal_zone"] == "D"
        p["nominal_velocity_rms_mm_s"] = 0.0  # the documented null, checked above
    _assert_finite(res)


def test_every_operating_result_is_finite(fd3):
    """FD-3 as is and with no damping at all (every mode undamped)."""
    undamped = apply_condition(fd3, {e.name: {"damping": 0.0} for e in fd3.elements})
    for machine in (fd3, undamped):
        fn = natural_frequencies(machine, rotor_speeds(machine, 2850.0))[0]
        _assert_finite(frf(machine, CORNER, [NOSE], float(fn[0]), float(fn[-1]), 300,
                              speed_rpm=2850.0).to_dict())  # fmt: skip
        _assert_finite(campbell(machine, speeds=20).to_dict())
        _assert_finite(resonance_zones(machine, speeds=60).to_dict())
        _assert_finite(unbalance_response(machine, speeds=40).to_dict())


def test_two_crossings_between_the_same_two_samples_are_both_found():
    """An oscillator whose natural frequency is a parabola in speed, ω(Ω) = ω₀ + α(Ω − Ω₀)²,
    against a constant excitation just above ω₀: the two crossings Ω₀ ± √((ω_e − ω₀)/α)
    are 2 rpm apart, between two samples 10 rpm apart (g keeps its sign on every sample;
    its sampled extremum is searched). Tolerance 1e-3 rpm (brentq to 1e-4 rpm)."""
    from app.dynamics.tracking import Tracker

    w0, alpha, c0, zeta = 60.0, 0.5, 503.0, 0.02

    def state(rpm):
        w = w0 + alpha * (rpm - c0) ** 2
        return np.array([[0.0, 1.0], [-(w**2), -2 * zeta * w]])

    tr = Tracker(state, 1, np.arange(0.0, 1001.0, 10.0))
    (track,) = tr.tracks
    we = w0 + alpha * 1.0**2  # the roots at Ω₀ ± 1 rpm

    def natural(p):
        return np.abs(p) / (2 * np.pi)

    roots = tr.crossings(track, 0.0, we / (2 * np.pi), natural, 0.0, 1000.0)
    assert roots == pytest.approx([c0 - 1.0, c0 + 1.0], abs=1e-3)


def test_a_veering_between_grid_points_is_refined_and_followed_continuously():
    """Two modes with stiffnesses k₁ + sΩ and k₂ coupled by ε veer at Ω = 100 rpm over
    ~2ε/s = 2 rpm, less than the 10 rpm grid step. Paired straight from 90 to 110 rpm the
    shapes say 'swap' (the frequency would jump across the gap); the tracker finds the
    pairing ambiguous at 100 rpm, bisects, and each track equals one branch of the
    closed-form eigenvalues √eig(K(Ω)) (rel 1e-3: damping c = 0.01 shifts |p| by ~1e-7)."""
    from app.dynamics.tracking import Sample, Tracker, pair

    k1, k2, s, eps, c = 100.0, 200.0, 1.0, 1.0, 0.01

    def stiffness(rpm):
        return np.array([[k1 + s * rpm, eps], [eps, k2]])

    def state(rpm):
        return np.block([[np.zeros((2, 2)), np.eye(2)], [-stiffness(rpm), -c * np.eye(2)]])

    links, ambiguous = pair(Sample.of(90.0, state(90.0)), Sample.of(110.0, state(110.0)))
    assert sorted(links) == [(0, 1), (1, 0)] and not ambiguous  # the shapes alone: a swap
    tr = Tracker(state, 2, np.arange(0.0, 201.0, 10.0))
    assert any(95 <= x < 100 for x in tr.rpm) and any(100 < x <= 105 for x in tr.rpm)
    for branch, track in enumerate(tr.tracks):
        ref = [np.sqrt(np.linalg.eigvalsh(stiffness(x)))[branch] for x in track.rpm]
        np.testing.assert_allclose(np.abs(track.p), ref, rtol=1e-3)
