"""The bundled presets (app/dynamics/presets/): every one validates; the blank machine is
the format's smallest; the design templates have no free motion, sag within their limits
under gravity, and modes checked against closed forms and independent reduced models."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from app.dynamics import Machine, ModelError, modal_analysis, preset_dict, preset_names
from app.dynamics.solids import box_inertia, box_mount_points, cylinder_inertia, inertia_tensor
from app.dynamics.static import static_deflection
from app.dynamics.unbalance import unbalance_response
from app.dynamics.zones import resonance_zones

TEMPLATES = ["body-on-isolators", "motor-pump", "rotor-on-frame"]
G = 9.80665


def _machine(d: dict[str, Any]) -> Machine:
    return Machine.from_dict(d)


def test_the_listing_has_fd3_first_then_the_templates_and_the_blank() -> None:
    assert preset_names() == ["fd3", "blank", *TEMPLATES]


@pytest.mark.parametrize("name", ["fd3", "blank", *TEMPLATES])
def test_every_preset_validates_and_describes_itself(name: str) -> None:
    d = preset_dict(name)
    _machine(d)
    assert len(d["description"]) > 200


def test_the_blank_machine_is_the_smallest_valid_one() -> None:
    d = preset_dict("blank")
    assert set(d) == {"name", "description", "bodies"}
    assert [set(b) for b in d["bodies"]] == [{"name", "mass", "inertia"}]
    r = modal_analysis(_machine(d))
    assert r.rigid_body_modes == 6  # nothing holds it yet
    # one less is not a machine: the validator wants at least one body
    with pytest.raises(ModelError, match="bodies"):
        _machine({**d, "bodies": []})
    want = inertia_tensor(box_inertia(0.5, 0.4, 0.3, 100.0))
    np.testing.assert_allclose(d["bodies"][0]["inertia"], want, rtol=1e-11, atol=0)


@pytest.mark.parametrize("name", TEMPLATES)
def test_templates_have_no_free_motion_and_sag_within_limits(name: str) -> None:
    machine = _machine(preset_dict(name))
    r = modal_analysis(machine)
    assert r.rigid_body_modes == 0 and r.omega.size == 6 * len(machine.bodies)
    assert r.frequencies_hz.min() > 2.0
    s = static_deflection(machine)
    assert s.over_limit == [] and 3e-3 < s.max_sag_m < 6e-3  # rubber: a few mm
    weight = G * sum(b["mass"] for b in preset_dict(name)["bodies"])
    assert s.floor_total_n[2] == pytest.approx(-weight, rel=1e-9)  # the floor carries it all


@pytest.mark.parametrize(
    ("name", "body", "moments"),
    [
        ("body-on-isolators", "body", box_inertia(0.8, 0.6, 0.5, 250.0)),
        ("motor-pump", "frame", box_inertia(1.6, 0.7, 0.2, 320.0)),
        ("motor-pump", "motor", box_inertia(0.75, 0.45, 0.45, 230.0)),
        ("motor-pump", "pump", box_inertia(0.6, 0.45, 0.5, 180.0)),
        ("rotor-on-frame", "frame", box_inertia(1.5, 0.6, 0.15, 250.0)),
        ("rotor-on-frame", "rotor", cylinder_inertia(0.18, 1.2, 150.0, "x")),
    ],
)
def test_template_inertias_are_the_solids_their_descriptions_name(
    name: str, body: str, moments: tuple[float, float, float]
) -> None:
    b = next(b for b in preset_dict(name)["bodies"] if b["name"] == body)
    np.testing.assert_allclose(b["inertia"], inertia_tensor(moments), rtol=1e-11, atol=0)


def test_body_on_isolators_bounces_at_the_closed_form() -> None:
    """Symmetric isolators: the bounce is decoupled, f = sqrt(4 kz / m) / 2π. Tolerance
    1e-9 relative: the dense eigen-solver's rounding on a 6-DOF problem whose ω² span one
    decade is about 1e-14, and any coupling (an isolator out of place) is orders larger."""
    d = preset_dict("body-on-isolators")
    kz = d["elements"][0]["stiffness"][2]
    assert all(e["stiffness"][2] == kz for e in d["elements"])
    m = d["bodies"][0]["mass"]
    r = modal_analysis(_machine(d))
    z = r.dof_labels.index("body.z")
    bounce = int(np.argmax(r.energy[z]))
    assert r.energy[z, bounce] > 1 - 1e-12
    assert r.frequencies_hz[bounce] == pytest.approx(
        math.sqrt(4 * kz / m) / (2 * math.pi), rel=1e-9
    )
    # and the closed form can fail: one isolator moved breaks the symmetry and the bounce
    d["elements"][0]["point_a"][0] += 0.1
    moved = modal_analysis(_machine(d))
    assert moved.energy[z].max() < 1 - 1e-6


def _merged(d: dict[str, Any]) -> Machine:
    """The template's bodies welded into one rigid body (mass, centre of mass, inertia by
    the parallel-axis rule) on its floor elements alone: the reference for the modes where
    the whole unit moves on its isolators."""
    bodies = {b["name"]: b for b in d["bodies"]}
    mass = sum(b["mass"] for b in bodies.values())
    centre = sum(b["mass"] * np.array(b.get("position", [0, 0, 0])) for b in bodies.values()) / mass
    inertia = np.zeros((3, 3))
    for b in bodies.values():
        r = np.array(b.get("position", [0, 0, 0])) - centre
        inertia += np.array(b["inertia"]) + b["mass"] * (r @ r * np.eye(3) - np.outer(r, r))
    floor = []
    for e in d["elements"]:
        if e.get("body_b") is None:
            at = np.array(bodies[e["body_a"]].get("position", [0, 0, 0])) + e["point_a"] - centre
            floor.append({**e, "body_a": "unit", "point_a": at.tolist(), "point_b": None})
    unit = {"name": "unit", "mass": mass, "inertia": inertia.tolist(), "position": centre.tolist()}
    return _machine({"name": "merged", "bodies": [unit], "elements": floor})


def _isolated(d: dict[str, Any], running_hz: float) -> bool:
    """Isolation verdict: the six lowest modes below running / √2, the rest above 2× running."""
    f = np.sort(modal_analysis(_machine(d)).frequencies_hz)
    return bool(f[5] < running_hz / math.sqrt(2) and f[6] > 2 * running_hz)


def test_motor_pump_moves_as_one_unit_on_its_isolators_below_the_running_speed() -> None:
    d = preset_dict("motor-pump")
    assert [b["name"] for b in d["bodies"]] == ["frame", "motor", "pump"]
    assert d["rotors"][0]["speed_rpm"]["nominal"] == 1480.0
    low = np.sort(modal_analysis(_machine(d)).frequencies_hz)[:6]
    ref = np.sort(modal_analysis(_merged(d)).frequencies_hz)
    # feet ~1000× stiffer than the isolators: the welded unit is within a few per mille
    np.testing.assert_allclose(low, ref, rtol=1e-2)
    assert _isolated(d, 1480 / 60)
    # the verdict both ways: isolators 20× stiffer put the unit's modes near the speed
    for e in d["elements"]:
        if e.get("body_b") is None:
            e["stiffness"] = [20 * k for k in e["stiffness"]]
    assert not _isolated(d, 1480 / 60)


def test_rotor_on_frame_alone_on_rigid_supports_matches_closed_forms() -> None:
    """The rotor with its bearings and coupling on the ground (frame removed): symmetric
    bearings decouple its bounce, sqrt(2 kz / m), and its torsion, sqrt(kt / Jp), 1e-9."""
    d = preset_dict("rotor-on-frame")
    rotor = next(b for b in d["bodies"] if b["name"] == "rotor")
    held = [{**e, "body_b": None, "point_b": None} for e in d["elements"] if e.get("body_b")]
    alone = _machine({"name": "rotor", "bodies": [rotor], "elements": held})
    r = modal_analysis(alone)
    assert r.rigid_body_modes == 0
    bearings = [e for e in held if e["name"].startswith("bearing")]
    kz = sum(e["stiffness"][2] for e in bearings)
    kt = next(e for e in held if e["name"] == "coupling")["rotational_stiffness"][0]
    for label, omega in (("rotor.z", math.sqrt(kz / rotor["mass"])),
                         ("rotor.rx", math.sqrt(kt / rotor["inertia"][0][0]))):  # fmt: skip
        j = int(np.argmax(r.energy[r.dof_labels.index(label)]))
        assert r.omega[j] == pytest.approx(omega, rel=1e-9)
    # without the coupling the rotor spins freely: exactly one free motion
    loose = [e for e in d["elements"] if e["name"] != "coupling"]
    assert modal_analysis(_machine({**d, "elements": loose})).rigid_body_modes == 1


def test_rotor_on_frame_isolated_below_its_running_speed() -> None:
    d = preset_dict("rotor-on-frame")
    running = d["rotors"][0]["speed_rpm"]["nominal"] / 60
    f = np.sort(modal_analysis(_machine(d)).frequencies_hz)
    assert f[5] < running / math.sqrt(2)  # the frame's six modes on the isolators
    assert f[6] > 1.3 * running  # the coupling's torsion, the first above
    np.testing.assert_allclose(f[:6], np.sort(modal_analysis(_merged(d)).frequencies_hz), rtol=2e-2)


@pytest.mark.parametrize(
    ("name", "body", "size", "inset"),
    [
        ("body-on-isolators", "body", (0.8, 0.6, 0.5), 0.05),
        ("motor-pump", "frame", (1.6, 0.7, 0.2), 0.1),
        ("motor-pump", "motor", (0.75, 0.45, 0.45), 0.05),
        ("motor-pump", "pump", (0.6, 0.45, 0.5), 0.05),
        ("rotor-on-frame", "frame", (1.5, 0.6, 0.15), 0.1),
    ],
)
def test_template_points_are_the_bottom_corners_their_descriptions_name(
    name: str, body: str, size: tuple[float, float, float], inset: float
) -> None:
    """Each body's first four element ends (isolators or feet) sit at the corners of its
    bottom face, ``inset`` in; a foot's frame end is the same point in the frame's axes."""
    d = preset_dict(name)
    bodies = {b["name"]: np.array(b.get("position", [0.0, 0.0, 0.0])) for b in d["bodies"]}
    ends = [e for e in d["elements"] if e["body_a"] == body][:4]
    want = box_mount_points(*size, inset=inset)
    np.testing.assert_allclose([e["point_a"] for e in ends], want, rtol=0, atol=1e-12)
    for e in ends:
        if e.get("body_b"):
            at = bodies[body] + e["point_a"] - bodies[e["body_b"]]
            np.testing.assert_allclose(e["point_b"], at, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["motor-pump", "rotor-on-frame"])
def test_templates_run_clear_of_resonance_with_acceptable_unbalance_severity(name: str) -> None:
    """At the nominal speed no resonance zone holds the drive and the unbalance response is
    in severity zone A or B; both verdicts also the other way: at a zone's own speed the
    nominal is inside it, and ten times the unbalance is past zone B."""
    machine = _machine(preset_dict(name))
    zones = resonance_zones(machine, speeds=120)
    assert zones.zones and not zones.nominal.inside
    crossing = zones.zones[zones.nominal.zones[0] if zones.nominal.zones else 0].at_drive_rpm
    assert resonance_zones(machine, speeds=120, nominal_rpm=crossing).nominal.inside
    worst = max(unbalance_response(machine, speeds=60).points, key=_nominal_rms)
    assert worst.nominal_zone in ("A", "B")
    d = preset_dict(name)
    for rotor in d["rotors"]:
        rotor["unbalance_kg_m"] *= 10
    worse = max(unbalance_response(_machine(d), speeds=60).points, key=_nominal_rms)
    assert worse.nominal_zone in ("C", "D")


def _nominal_rms(point: Any) -> float:
    return float(point.nominal_velocity_rms_mm_s or 0.0)
