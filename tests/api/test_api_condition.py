"""Technical state through the API: compare, trend, measured data (JSON, CSV), identify."""

import numpy as np
import pytest

from app.dynamics import apply_condition, load_preset, modal_analysis
from tests.api_helpers import count, db_state

WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}


def _snap(client, label, condition=None):
    r = client.post(
        "/api/machines/1/snapshots", json={"label": label, "condition": condition or {}}
    )
    assert r.status_code == 201, r.text
    return r.json()


def _measured_freqs(condition, seed=0):
    r = modal_analysis(apply_condition(load_preset("fd3"), condition))
    f = r.frequencies_hz[~r.rigid]
    return (f * (1 + 0.005 * np.random.default_rng(seed).standard_normal(f.size))).tolist()


def test_compare_with_baseline_and_between_snapshots(db_client):
    worn = _snap(db_client, "worn", WORN)
    loose = _snap(db_client, "loose bearing", {"spindle-bearing-1": {"stiffness": 0.5}})
    cmp = db_client.get(f"/api/machines/1/snapshots/compare?a={worn['id']}").json()
    assert cmp["a"]["kind"] == "baseline" and cmp["b"]["id"] == worn["id"]
    assert len(cmp["pairs"]) == 16 and len(cmp["mac"]) == 16
    lowest = cmp["pairs"][0]
    assert lowest["shift_percent"] == pytest.approx(100 * (0.7**0.5 - 1), abs=1.0)
    assert all(p["mac"] > 0.9 for p in cmp["pairs"])
    both = db_client.get(f"/api/machines/1/snapshots/compare?a={worn['id']}&b={loose['id']}").json()
    assert both["a"]["label"] == "worn" and both["b"]["label"] == "loose bearing"
    assert both["pairs"][0]["shift_percent"] > 0  # the loose bearing's isolators are intact


def test_trend_tracks_modes_by_mac(client):
    _snap(client, "as new")
    _snap(client, "worn", WORN)
    trend = client.get("/api/machines/1/trend").json()
    assert trend["baseline"]["revision"] == 1 and len(trend["baseline"]["modes"]) == 16
    assert [s["label"] for s in trend["snapshots"]] == ["as new", "worn"]
    first = trend["snapshots"][0]["modes"][0]
    assert first["baseline_mode"] == 3 and first["shift_percent"] == pytest.approx(0, abs=1e-9)
    assert trend["snapshots"][1]["modes"][0]["shift_percent"] < -10


def test_measured_json_and_csv(db_client):
    snap = _snap(db_client, "measured")
    freqs = _measured_freqs(WORN)
    r = db_client.put(f"/api/snapshots/{snap['id']}/measured", json={"frequencies_hz": freqs})
    assert r.status_code == 200 and r.json()["measured"]["frequencies_hz"] == freqs
    csv = "# from the test rig\nfrequency_hz,damping_ratio\n" + "".join(
        f"{f},0.02\n" for f in freqs
    )
    r = db_client.put(f"/api/snapshots/{snap['id']}/measured?overwrite=true", content=csv,
                   headers={"content-type": "text/csv"})  # fmt: skip
    assert r.status_code == 200
    assert r.json()["measured"]["damping_ratios"] == [0.02] * 16


def test_per_mode_errors_in_json_and_csv(client):
    """Per-mode errors (as the modal estimate stores them) are kept, one per mode, from JSON
    and from CSV columns; a list of the wrong length is a 422 naming the field, storing
    nothing. An identification uses them (the report echoes them)."""
    snap = _snap(client, "measured")
    url = f"/api/snapshots/{snap['id']}/measured"
    freqs = _measured_freqs(WORN)
    errors = [0.004 + 0.0001 * i for i in range(len(freqs))]
    body = {"frequencies_hz": freqs, "frequency_error": errors, "damping_error": 0.2}
    r = client.put(url, json=body)
    assert r.status_code == 200 and r.json()["measured"]["frequency_error"] == errors
    csv = "frequency_hz,damping_ratio,frequency_error,damping_error\n" + "".join(
        f"{f},0.02,{e},0.15\n" for f, e in zip(freqs, errors, strict=True)
    )
    r = client.put(url + "?overwrite=true", content=csv, headers={"content-type": "text/csv"})
    assert r.status_code == 200, r.text
    stored = r.json()["measured"]
    assert stored["frequency_error"] == errors and stored["damping_error"] == [0.15] * 16
    before = db_state(client)
    r = client.put(url + "?overwrite=true", json=body | {"frequency_error": errors[:3]})
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "measured.frequency_error"
    assert "one value per frequency (16)" in r.json()["message"]
    assert db_state(client) == before
    rep = client.post("/api/machines/1/identify", json={"snapshot": snap["id"]})
    assert rep.status_code == 200 and rep.json()["frequency_error"] == errors


def test_measured_data_are_not_overwritten_silently(db_client):
    """Data already stored: a second PUT without overwrite=true is a 409 naming the flag and
    changes nothing; with it, the data are replaced. Data on an empty snapshot need none."""
    snap = _snap(db_client, "measured")
    url = f"/api/snapshots/{snap['id']}/measured"
    first, second = {"frequencies_hz": [4.5, 4.6]}, {"frequencies_hz": [4.4]}
    assert db_client.put(url, json=first).status_code == 200
    before = db_state(db_client)
    r = db_client.put(url, json=second)
    assert r.status_code == 409, r.text
    body = r.json()
    assert body["error"] == "conflict" and body["detail"][0]["path"] == "overwrite"
    assert "already has measured data" in body["message"] and "overwrite=true" in body["message"]
    assert db_state(db_client) == before
    assert db_client.get(f"/api/snapshots/{snap['id']}").json()["measured"] == first
    r = db_client.put(url + "?overwrite=true", json=second)
    assert r.status_code == 200 and r.json()["measured"] == second


def test_measured_at_dates_the_data_and_the_identified_state(db_client):
    """The data are dated when measured (default: the snapshot's date); the state identified
    from them is dated then too, not when it was identified."""
    snap = db_client.post(
        "/api/machines/1/snapshots",
        json={"label": "field", "taken_at": "2026-03-01T08:00:00Z"},
    ).json()
    assert snap["measured_at"] is None  # no data yet
    url = f"/api/snapshots/{snap['id']}/measured"
    r = db_client.put(url, json={"frequencies_hz": _measured_freqs(WORN)})
    assert r.json()["measured_at"].startswith("2026-03-01T08:00:00")
    r = db_client.put(
        url + "?overwrite=true&measured_at=2026-03-05T10:30:00Z",
        json={"frequencies_hz": _measured_freqs(WORN)},
    )
    assert r.status_code == 200 and r.json()["measured_at"].startswith("2026-03-05T10:30:00")
    report = db_client.post(
        "/api/machines/1/identify", json={"snapshot": snap["id"], "save_as": "identified"}
    ).json()
    saved = db_client.get(f"/api/snapshots/{report['saved_snapshot']}").json()
    assert saved["taken_at"].startswith("2026-03-05T10:30:00")
    assert saved["measured_at"].startswith("2026-03-05T10:30:00")


@pytest.mark.parametrize(
    ("csv", "message"),
    [
        ("frequency_hz\n4.9\n5.0,1\n", "csv line 3: 2 values, the header has 1"),
        ("frequency_hz\n4.9\nfast\n", "csv line 3: frequency_hz: 'fast' is not a number"),
        ("frequency_hz\n-4.9\n", "csv line 2: frequency_hz: must be > 0"),
        ("freq\n4.9\n", "csv line 1: the header must start with frequency_hz"),
        ("frequency_hz,frame.w\n4.9,1\n", "measured.shape_dofs[0]: unknown DOF label 'frame.w'"),
        ("", "csv: empty"),
        (
            "frequency_hz,frequency_error\n4.9,0.01\n5.0,0\n",
            "measured.frequency_error[1]: must be a relative error between 0 and 1",
        ),
        ("frequency_hz,mac_error,mac_error\n4.9,0.01,0.01\n", "mac_error: duplicate column"),
    ],
)
def test_bad_csv_names_the_line_and_stores_nothing(client, csv, message):
    snap = _snap(client, "measured")
    before = db_state(client)
    r = client.put(f"/api/snapshots/{snap['id']}/measured", content=csv,
                   headers={"content-type": "text/csv"})  # fmt: skip
    assert r.status_code == 422 and message in r.json()["message"], r.text
    assert db_state(client) == before


def test_identify_from_a_snapshot_stores_the_report_and_saves_the_state(db_client):
    snap = _snap(db_client, "field measurement")
    db_client.put(f"/api/snapshots/{snap['id']}/measured",
               json={"frequencies_hz": _measured_freqs(WORN)})  # fmt: skip
    r = db_client.post(
        "/api/machines/1/identify", json={"snapshot": snap["id"], "save_as": "identified"}
    )
    assert r.status_code == 200, r.text
    report = r.json()
    iso = report["groups"][0]
    assert iso["group"] == "isolator" and iso["stiffness_factor"] == pytest.approx(0.7, rel=0.05)
    assert iso["verdict"].startswith("isolator: stiffness 7")
    stored = db_client.get(f"/api/snapshots/{snap['id']}").json()
    assert stored["identification"]["groups"][0]["stiffness_factor"] == iso["stiffness_factor"]
    assert report["saved_flagged"] is False  # a confident answer: no flag
    saved = db_client.get(f"/api/snapshots/{report['saved_snapshot']}").json()
    assert saved["label"] == "identified" and saved["notes"] == "identified state"
    assert saved["condition"]["isolator-1"]["stiffness"] == pytest.approx(iso["stiffness_factor"])
    fig = db_client.get(f"/api/machines/1/charts/identification?a={snap['id']}").json()
    assert [t["name"] for t in fig["data"]] == ["measured", "identified model", "baseline"]


@pytest.mark.slow  # one profile per element of FD-3 (about two minutes under load); the core test of the same case runs in the fast loop
def test_identify_inline_per_element_unidentifiable(client):
    before = count(client, "snapshots")
    r = client.post(
        "/api/machines/1/identify",
        json={"measured": {"frequencies_hz": _measured_freqs({})[:2]}, "per_element": True},
    )
    assert r.status_code == 200
    assert r.json()["identifiable"] is False and r.json()["confounded"]
    assert count(client, "snapshots") == before


@pytest.mark.parametrize(
    ("body", "message", "status"),
    [
        ({}, "measured: required (or a snapshot with measured data)", 422),
        ({"measured": {"frequencies_hz": [4.9]}, "groups": {"iso": ["isolator-9"]}},
         "groups.iso: unknown element 'isolator-9'", 422),
        ({"measured": {"frequencies_hz": []}}, "measured.frequencies_hz: must be a non-empty list", 422),
        ({"snapshot": 99}, "snapshot 99 not found", 404),
        ({"measured": {"frequencies_hz": [4.9]}, "save_as": ""}, "save_as: String should have at least 1 character", 422),
    ],
)  # fmt: skip
def test_identify_errors_store_nothing(client, body, message, status):
    before = db_state(client)
    r = client.post("/api/machines/1/identify", json=body)
    assert r.status_code == status and message in r.json()["message"], r.text
    assert db_state(client) == before


def test_snapshot_without_measured_data(client):
    snap = _snap(client, "no data")
    r = client.post("/api/machines/1/identify", json={"snapshot": snap["id"]})
    assert r.status_code == 422 and "has no measured data" in r.json()["message"]


def test_a_state_that_is_not_a_confident_answer_is_saved_only_with_the_flag(db_client):
    """§6.3: isolators at 1.2 % (below the 2 % search bound): the identified state is stored
    with the flag in its notes and with the report (identifiable false, factor at bound)."""
    cond = {f"isolator-{i}": {"stiffness": 0.012} for i in range(1, 5)}
    groups = {"isolator": [f"isolator-{i}" for i in range(1, 5)],
              "spindle-bearing": ["spindle-bearing-1", "spindle-bearing-2"]}  # fmt: skip
    r = db_client.post(
        "/api/machines/1/identify",
        json={"measured": {"frequencies_hz": _measured_freqs(cond)}, "groups": groups,
              "save_as": "guess"},
    )  # fmt: skip
    assert r.status_code == 200, r.text
    report = r.json()
    assert report["at_bound"] == ["isolator.stiffness"] and report["saved_flagged"] is True
    saved = db_client.get(f"/api/snapshots/{report['saved_snapshot']}").json()
    assert "NOT A CONFIDENT ANSWER" in saved["notes"] and "isolator.stiffness" in saved["notes"]
    assert saved["identification"]["identifiable"] is False
    assert saved["identification"]["groups"][0]["stiffness_status"] == "at bound"


#: isolators at 70 % and rotor bearings at 50 %, only the isolators fitted: χ² rejects
#: the fit, though the isolator factor alone (≈ 70 %, a narrow interval) looks confident
REJECTED = WORN | {f"rotor-bearing-{i}": {"stiffness": 0.5} for i in (1, 2)}
ISOLATOR_ONLY = {"isolator": [f"isolator-{i}" for i in range(1, 5)]}


def test_a_rejected_fit_saves_no_factor(client):
    r = client.post(
        "/api/machines/1/identify",
        json={"measured": {"frequencies_hz": _measured_freqs(REJECTED)},
              "groups": ISOLATOR_ONLY, "save_as": "rejected"},
    )  # fmt: skip
    assert r.status_code == 200, r.text
    report = r.json()
    assert report["goodness_of_fit"]["acceptable"] is False
    iso = report["groups"][0]
    assert iso["stiffness_factor"] == pytest.approx(0.7, rel=0.05)  # it would look worn
    assert iso["stiffness_status"] == "not identifiable" and report["saved_flagged"] is True
    saved = client.get(f"/api/snapshots/{report['saved_snapshot']}").json()
    assert not any(name.startswith("isolator") for name in saved["condition"])  # design values
    assert "does not fit" in saved["notes"] and "kept at the design values" in saved["notes"]


def test_an_accepted_fit_saves_only_its_confident_groups(client):
    """Worn isolators from the ten lowest frequencies: the isolators are identifiable, the
    bearings are not (their simultaneous intervals span changes of pairing; with only six
    frequencies the isolators' does too): only the isolators' factors are saved, and the
    notes say which groups kept their design values."""
    r = client.post(
        "/api/machines/1/identify",
        json={"measured": {"frequencies_hz": _measured_freqs(WORN)[:10]}, "save_as": "ten"},
    )
    assert r.status_code == 200, r.text
    report = r.json()
    status = {g["group"]: g["stiffness_status"] for g in report["groups"]}
    assert report["goodness_of_fit"]["acceptable"] and status["isolator"] == "identifiable"
    doubtful = [g for g, s in status.items() if s != "identifiable"]
    assert doubtful  # the case has both kinds
    saved = client.get(f"/api/snapshots/{report['saved_snapshot']}").json()
    iso = report["groups"][0]
    assert saved["condition"]["isolator-1"]["stiffness"] == pytest.approx(iso["stiffness_factor"])
    for g in report["groups"]:
        if g["group"] in doubtful:
            assert not any(e in saved["condition"] for e in g["elements"])
    assert "kept at the design values" in saved["notes"]
