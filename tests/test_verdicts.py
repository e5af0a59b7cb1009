"""Verdicts in plain language with what to do, on cases where wear, a
resonance, a severe vibration or a change must be reported and where it must not."""

from __future__ import annotations

import re

import numpy as np
import pytest

from app.dynamics import apply_condition, modal_analysis
from app.dynamics.identify import Measured, identify
from app.dynamics.operating import resonance_zones, unbalance_response
from app.dynamics.verdicts import comparison, identification_group, severity

NOISE = 0.005  # 0.5 % random noise on the measured frequencies, as test_identify


def _measured(machine, seed=0):
    rng = np.random.default_rng(seed)
    r = modal_analysis(machine)
    f = r.frequencies_hz[~r.rigid]
    return Measured(f * (1 + NOISE * rng.standard_normal(f.size)))


WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}


@pytest.mark.parametrize("seed", range(2))
def test_worn_isolators_are_reported_with_the_repair(fd3, seed):
    report = identify(fd3, _measured(apply_condition(fd3, WORN), seed)).to_dict()
    # 30 % ± 1 %: identified within 5 % (test_identify), printed to the per cent
    assert report["verdict"].startswith("The four isolators have lost about 3")
    assert re.search(
        r"have lost about 3\d % of their stiffness \(± \d(\.\d)? %\)\.", report["verdict"]
    )
    assert "The largest change: mode" in report["verdict"] and " fell from " in report["verdict"]
    assert report["action"].startswith("Inspect the rubber mounts, and replace them")
    iso = next(g for g in report["groups"] if g["group"] == "isolator")
    assert iso["action"].startswith("Inspect the rubber mounts")
    # the bearings were not touched: not called worn
    for g in report["groups"]:
        if g["group"] != "isolator":
            assert "lost" not in g["plain"], g["plain"]
    # the numbers stay beside the words
    assert iso["stiffness_factor"] == pytest.approx(0.7, rel=0.05)


@pytest.mark.parametrize("seed", range(2))
def test_an_unchanged_machine_is_not_called_worn(fd3, seed):
    report = identify(fd3, _measured(fd3, seed)).to_dict()
    assert "lost" not in report["verdict"] and "stiffer" not in report["verdict"]
    assert "No sign of wear" in report["verdict"]
    assert report["action"] == "No action needed; measure again at the next inspection."


def _group(factor, interval, status="identifiable", std=0.01):
    return {"group": "spindle-bearing", "elements": ["spindle-bearing-1", "spindle-bearing-2"],
            "stiffness_factor": factor, "stiffness_interval": interval,
            "stiffness_std": std, "stiffness_status": status}  # fmt: skip


@pytest.mark.parametrize(
    ("factor", "interval", "status", "changed", "words"),
    [
        (0.80, [0.78, 0.82], "identifiable", -1, "have lost about 20 % of their stiffness"),
        (1.20, [1.18, 1.22], "identifiable", 1, "are about 20 % stiffer than designed"),
        (0.99, [0.97, 1.01], "identifiable", 0, "show no sign of wear"),
        # 0.93 but the interval reaches 0.97: within the material threshold, not reported
        (0.93, [0.89, 0.97], "identifiable", None, "may have changed"),
        (0.60, [0.02, 3.0], "not identifiable", None, "cannot tell how stiff"),
        (0.02, [0.02, 0.03], "at bound", None, "not a confident answer"),
    ],
)
def test_group_verdicts_say_worn_exactly_when_the_interval_shows_it(
    factor, interval, status, changed, words
):
    v = identification_group(_group(factor, interval, status))
    assert v["changed"] == changed
    assert words in v["plain"]
    assert (
        v["plain"].startswith("The two spindle bearings")
        or "the two spindle bearings" in v["plain"]
    )
    if changed == -1:
        assert "wear or lost preload" in v["action"]
    if changed == 0:
        assert v["action"] == "No action needed for these."


def _point(label, zone, v):
    return {"label": label, "nominal_zone": zone, "nominal_velocity_rms_mm_s": v}


def test_severity_is_judged_at_the_worst_point():
    points = [_point("frame centre", "A", 0.35), _point("spindle centre", "D", 12.8)]
    unb = {"nominal_rpm": 2850.0, "points": points}
    v = severity(unb, "rotor")
    assert v["verdict"] == (
        "At 2850 rpm of the rotor the vibration is highest at the spindle centre: 12.8 mm/s "
        "RMS, zone D, severe enough to damage the machine. The frame centre stays in zone A."
    )
    assert v["action"].startswith("Do not run at this speed")
    calm = severity({"nominal_rpm": 2850.0, "points": [_point("frame centre", "A", 0.35)]}, "rotor")
    assert "zone A" in calm["verdict"] and calm["action"] == "No action needed."


def test_fd3_unbalance_verdict_names_zone_d_at_the_spindle(fd3):
    unb = unbalance_response(fd3, speeds=50).to_dict()
    worst = max(unb["points"], key=lambda p: p["nominal_velocity_rms_mm_s"])
    assert worst["nominal_zone"] == "D"
    assert f"highest at the {worst['label']}" in unb["verdict"] and "zone D" in unb["verdict"]
    assert unb["action"].startswith("Do not run")


def test_the_resonance_action_follows_the_nominal_speed(fd3):
    z = resonance_zones(fd3, speeds=100).to_dict()
    assert z["nominal"]["inside"]  # FD-3: the spindle's 1× in the bearing modes' band
    assert z["action"].startswith("Avoid running long at this speed")
    assert all(x["distance_rpm"] >= 0 for x in z["zones"])
    assert min(x["distance_rpm"] for x in z["zones"]) == 0.0  # the zone that holds it
    # a margin so narrow that no zone holds the nominal speed: no "avoid"
    narrow = resonance_zones(fd3, margin_percent=0.01, speeds=100).to_dict()
    if not narrow["nominal"]["inside"]:
        assert not narrow["action"].startswith("Avoid")


def _pair(shift, mac=0.99, f=10.0):
    return {"mode_a": 7, "mode_b": 7, "mac": mac, "frequency_a_hz": f,
            "frequency_b_hz": f * (1 + shift / 100), "shift_percent": shift,
            "dominant_dof_b": "frame.rx"}  # fmt: skip


def test_a_comparison_reports_a_change_only_above_the_threshold():
    same = comparison([_pair(0.4), _pair(-1.9)])
    assert same["verdict"].startswith("The modes have not changed: the largest shift is 1.9 %")
    assert same["action"] == "No action needed."
    moved = comparison([_pair(-16.3), _pair(0.5)])
    assert moved["verdict"].startswith("One of 2 modes changed by 2 % or more.")
    assert "fell from 10.00 to 8.37 Hz (-16.3 %)" in moved["verdict"]
    assert "Identify" in moved["action"]
    weak = comparison([_pair(0.1, mac=0.6)])
    assert "uncertain" in weak["verdict"]


ISOLATORS = [f"isolator-{i}" for i in range(1, 5)]
#: the words a group's sentence may use for each state of its stiffness: a confident one
#: says how the group is; anything else says that it cannot
CONFIDENT_WORDS = ("have lost about", "stiffer than designed", "show no sign of wear",
                   "may have changed")  # fmt: skip
DOUBT_WORDS = {
    "rejected": ("No confident answer about",),
    "not identifiable": ("cannot tell how stiff",),
    "not determined": ("say nothing about",),
    "at bound": ("not a confident answer",),
}


def _case(fd3, name):
    """Three real reports: a rejected fit (the rotor bearings changed but only the
    isolators fitted), a not identifiable one (four isolators from two frequencies) and an
    identifiable one (worn isolators, all 16 frequencies)."""
    if name == "rejected":
        cond = WORN | {n: {"stiffness": 0.5} for n in ("rotor-bearing-1", "rotor-bearing-2")}
        return identify(fd3, _measured(apply_condition(fd3, cond)), {"isolator": ISOLATORS})
    if name == "not identifiable":
        f = modal_analysis(apply_condition(fd3, {"isolator-1": {"stiffness": 0.6}}))
        groups = {n: [n] for n in ISOLATORS}
        return identify(fd3, Measured(f.frequencies_hz[2:4]), groups)
    return identify(fd3, _measured(apply_condition(fd3, WORN)))


@pytest.mark.parametrize("name", ["rejected", "not identifiable", "identifiable"])
def test_every_verdict_sentence_agrees_with_the_status(fd3, name):
    report = _case(fd3, name).to_dict()
    accepted = report["goodness_of_fit"]["acceptable"]
    assert accepted is (name != "rejected")  # the case is what it says
    statuses = {g["stiffness_status"] for g in report["groups"]}
    if name == "identifiable":
        assert statuses == {"identifiable"}
    else:
        assert "identifiable" not in statuses
    for g in report["groups"]:
        state = "rejected" if not accepted and g["stiffness_status"] != "not determined" else (
            g["stiffness_status"])  # fmt: skip
        words = CONFIDENT_WORDS if state == "identifiable" else DOUBT_WORDS[state]
        assert any(w in g["plain"] for w in words), (state, g["plain"])
        if state != "identifiable":
            assert not any(w in g["plain"] for w in CONFIDENT_WORDS), g["plain"]
            assert "of baseline" not in g["verdict"] and "±" not in g["verdict"]
            assert g["plain"] in report["verdict"]  # the report repeats the doubt
        else:
            assert "cannot" not in g["plain"] and "No confident" not in g["plain"]
    if not accepted:
        assert report["verdict"].startswith("The model does not match the measurement")
        worst = f"{report['goodness_of_fit']['worst_hz'][0]:.2f}"
        assert worst in report["verdict"]
        assert report["action"].startswith("Check the measurement before replacing parts")
    if name != "identifiable":
        assert not any(w in report["verdict"] for w in CONFIDENT_WORDS), report["verdict"]
        assert "No action needed" not in report["action"]
    else:
        assert "have lost about" in report["verdict"] and "cannot" not in report["verdict"]
