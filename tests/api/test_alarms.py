"""Alarm limits, machine status and the fleet: limits CRUD with roles, default ISO limits,
cases that must alarm and cases that must not (severity, identified factors, mode
shifts), and the fleet's rows."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from sqlalchemy import select, text

from app.db.models import Base
from app.dynamics import apply_condition, load_preset, modal_analysis
from app.dynamics.severity import SEVERITY_LIMITS
from app.services import alarms, webhooks_outbox
from tests.conftest import _role_client, make_client
from tests.live_server import poll

from .test_running_api import sine_csv, snapshot, upload

WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
_, BC, CD = SEVERITY_LIMITS["iso10816-1-class-I"]


def run_at(client, rms_mm_s: float, sid: int | None = None) -> int:
    """A running record at the frame's centre (1+X) with this overall RMS, mm/s."""
    sid = sid or snapshot(client)
    a = math.sqrt(2) * rms_mm_s * 1e-3
    r = upload(client, sid, [("r.csv", sine_csv([a]))], speed_rpm=2850)
    assert r.status_code == 201, r.text
    return sid


def status(client) -> dict:
    r = client.get("/api/machines/1/status")
    assert r.status_code == 200, r.text
    return r.json()


def limit(client, kind, target, warning, alarm):
    r = client.post(
        "/api/machines/1/limits",
        json={"kind": kind, "target": target, "warning": warning, "alarm": alarm},
    )
    assert r.status_code == 201, r.text
    return r.json()


def test_no_data_is_ok_and_the_defaults_are_the_iso_boundaries(client):
    assert status(client)["status"] == "ok" and status(client)["reasons"] == []
    lim = client.get("/api/machines/1/limits").json()
    assert lim["limits"] == []
    assert lim["defaults"] == [
        {"kind": "severity", "target": "*", "warning": BC, "alarm": CD},
        {"kind": "factor", "target": "*", "warning": 0.85, "alarm": 0.7},
    ]


@pytest.mark.parametrize(
    ("rms", "expected"),
    [
        (BC * 0.99, "ok"),  # zone B: unrestricted operation
        (BC * 1.01, "warning"),  # zone C
        (CD * 0.99, "warning"),
        (CD * 1.01, "alarm"),  # zone D
    ],
)
def test_severity_against_the_default_iso_limits(client, rms, expected):
    run_at(client, rms)
    s = status(client)
    assert s["status"] == expected
    if expected == "ok":
        assert s["reasons"] == []
    else:
        (reason,) = s["reasons"]
        assert reason["kind"] == "severity" and reason["target"] == "1+X"
        assert reason["limit"] == (CD if expected == "alarm" else BC)
        assert reason["value"] == pytest.approx(rms, rel=1e-4)
        assert f"{reason['value']:.2f} mm/s RMS" in reason["text"] and "frame" in reason["text"]
        assert "zone boundary" in reason["text"]


def test_a_stored_severity_limit_overrides_the_default_most_specific_first(client):
    run_at(client, 5.0)  # zone D: alarm by default
    assert status(client)["status"] == "alarm"
    everywhere = limit(client, "severity", "*", 6.0, 8.0)
    assert status(client)["status"] == "ok"
    node = limit(client, "severity", "1", 4.0, 7.0)  # the node beats *
    assert status(client)["status"] == "warning"
    chan = limit(client, "severity", "1+x", 3.0, 4.9)  # the channel beats the node
    assert chan["target"] == "1+X"
    s = status(client)
    assert s["status"] == "alarm" and s["reasons"][0]["limit"] == 4.9
    assert "at or above the alarm limit of 4.9 mm/s." in s["reasons"][0]["text"]
    # edit, then delete the channel's limit: the node's applies again
    r = client.put(
        f"/api/machines/1/limits/{chan['id']}",
        json={"kind": "severity", "target": "1+X", "warning": 5.5, "alarm": 9},
    )
    assert r.status_code == 200 and r.json()["warning"] == 5.5
    assert status(client)["status"] == "ok"
    assert client.delete(f"/api/machines/1/limits/{chan['id']}").status_code == 204
    assert status(client)["status"] == "warning"
    ids = [x["id"] for x in client.get("/api/machines/1/limits").json()["limits"]]
    assert ids == [everywhere["id"], node["id"]]


def test_the_latest_snapshot_counts(client):
    """An old bad record does not alarm once a newer snapshot's record is good."""
    old = snapshot(client, "old", taken_at="2026-01-01T00:00:00Z")
    new = snapshot(client, "new", taken_at="2026-03-01T00:00:00Z")
    run_at(client, 1.0, new)
    run_at(client, 6.0, old)  # uploaded later, taken earlier
    assert status(client)["status"] == "ok"


@pytest.mark.parametrize(
    ("body", "path"),
    [
        ({"kind": "severity", "target": "*", "warning": 5, "alarm": 4}, "warning"),
        ({"kind": "severity", "target": "*", "warning": 0, "alarm": 4}, "warning"),
        ({"kind": "factor", "target": "isolator", "warning": 0.7, "alarm": 0.8}, "alarm"),
        ({"kind": "mode_shift", "target": "x", "warning": 1, "alarm": 2}, "target"),
        ({"kind": "severity", "target": "12+Q", "warning": 1, "alarm": 2}, "target"),
        ({"kind": "noise", "target": "*", "warning": 1, "alarm": 2}, "kind"),
        ({"kind": "severity", "target": "*", "warning": 1}, "alarm"),
    ],
)
def test_bad_limits_are_422_naming_the_field_and_store_nothing(client, body, path):
    r = client.post("/api/machines/1/limits", json=body)
    assert r.status_code == 422, r.text
    assert path in [d["path"].split(".")[-1] for d in r.json()["detail"]], r.json()
    assert client.get("/api/machines/1/limits").json()["limits"] == []


def test_limit_roles_and_unknown_ids(client, viewer_client, engineer_client):
    body = {"kind": "severity", "target": "*", "warning": 1, "alarm": 2}
    assert viewer_client.post("/api/machines/1/limits", json=body).status_code == 403
    assert viewer_client.get("/api/machines/1/limits").status_code == 200
    r = engineer_client.post("/api/machines/1/limits", json=body)
    assert r.status_code == 201
    lid = r.json()["id"]
    assert viewer_client.delete(f"/api/machines/1/limits/{lid}").status_code == 403
    assert viewer_client.put(f"/api/machines/1/limits/{lid}", json=body).status_code == 403
    assert engineer_client.put(f"/api/machines/1/limits/{lid}", json=body).status_code == 200
    assert engineer_client.delete(f"/api/machines/1/limits/{lid}").status_code == 204
    assert client.delete(f"/api/machines/1/limits/{lid}").status_code == 404
    assert client.post("/api/machines/99/limits", json=body).status_code == 404
    assert client.get("/api/machines/99/status").status_code == 404


def _identified_worn_snapshot(client) -> int:
    """A snapshot of the isolators at 70 % with measured frequencies (0.5 % noise) and an
    identification run on them (isolator factor ≈ 0.70, identifiable)."""
    sid = snapshot(client, "worn", condition=WORN)
    r = modal_analysis(apply_condition(load_preset("fd3"), WORN))
    f = r.frequencies_hz[~r.rigid]
    f = f * (1 + 0.005 * np.random.default_rng(0).standard_normal(f.size))
    assert client.put(
        f"/api/snapshots/{sid}/measured", json={"frequencies_hz": f.tolist()}
    ).status_code == 200  # fmt: skip
    rep = client.post("/api/machines/1/identify", json={"snapshot": sid})
    assert rep.status_code == 200, rep.text
    iso = rep.json()["groups"][0]
    assert iso["group"] == "isolator" and iso["stiffness_status"] == "identifiable"
    assert iso["stiffness_factor"] == pytest.approx(0.7, rel=0.05)
    return sid


def test_factor_and_mode_shift_limits_alarm_and_do_not(client):
    sid = _identified_worn_snapshot(client)
    # no stored factor limit: the default one (warning at 85 %, alarm at 70 %) raises it
    iso = client.get(f"/api/snapshots/{sid}").json()["identification"]["groups"][0]
    s = status(client)
    assert s["status"] == ("alarm" if iso["stiffness_factor"] <= 0.7 else "warning")
    (reason,) = s["reasons"]
    assert reason["kind"] == "factor" and "(the default limit)" in reason["text"]
    fac = limit(client, "factor", "isolator", 0.85, 0.75)  # 70 % ≤ 75 %: alarm
    s = status(client)
    assert s["status"] == "alarm"
    (reason,) = s["reasons"]
    assert reason["kind"] == "factor" and reason["target"] == "isolator"
    assert "isolator" in reason["text"] and "75 %" in reason["text"]
    client.put(
        f"/api/machines/1/limits/{fac['id']}",
        json={"kind": "factor", "target": "isolator", "warning": 0.75, "alarm": 0.6},
    )
    assert status(client)["status"] == "warning"
    client.put(
        f"/api/machines/1/limits/{fac['id']}",
        json={"kind": "factor", "target": "*", "warning": 0.6, "alarm": 0.5},
    )
    assert status(client)["status"] == "ok"  # 70 % is above both
    # the isolator modes drop by about 1 − √0.7 = 16 %; the bearing modes hardly move
    shift = limit(client, "mode_shift", "*", 50.0, 60.0)
    assert status(client)["status"] == "ok"
    client.put(
        f"/api/machines/1/limits/{shift['id']}",
        json={"kind": "mode_shift", "target": "*", "warning": 5.0, "alarm": 10.0},
    )
    s = status(client)
    assert s["status"] == "alarm"
    shifted = [r for r in s["reasons"] if r["kind"] == "mode_shift"]
    assert shifted and all(abs(r["value"] - 100 * (1 - math.sqrt(0.7))) < 2.5 for r in shifted)
    assert all("Mode" in r["text"] and "Hz" in r["text"] for r in shifted)


def test_default_factor_limits_are_settings(tmp_path):
    """FACTOR_WARNING and FACTOR_ALARM set the default factor limits: below both, the
    worn isolators (≈ 70 %) raise nothing; above the warning, a warning."""
    with make_client(tmp_path / "low", factor_warning=0.6, factor_alarm=0.5) as c:
        _identified_worn_snapshot(c)
        assert status(c)["status"] == "ok"
        defaults = c.get("/api/machines/1/limits").json()["defaults"]
        assert {"kind": "factor", "target": "*", "warning": 0.6, "alarm": 0.5} in defaults
    with make_client(tmp_path / "high", factor_warning=0.9, factor_alarm=0.5) as c:
        _identified_worn_snapshot(c)
        assert status(c)["status"] == "warning"


def test_fleet_rows(client):
    # a second machine with no data at all
    fd3 = client.get("/api/machines/1").json()["definition"]
    r = client.post("/api/machines", json={**fd3, "name": "A second shaper"})
    assert r.status_code == 201, r.text
    sid = _identified_worn_snapshot(client)
    run_at(client, 5.0, sid)
    rows = client.get("/api/fleet").json()
    assert [row["name"] for row in rows] == ["A second shaper", "FD-3"]
    empty, fd = rows
    assert empty["status"] == "ok" and empty["last_measurement_at"] is None
    assert empty["worst_zone"] is None and empty["worn_elements"] == []
    assert empty["identified_at"] is None  # never identified: no worn flag means nothing
    assert fd["status"] == "alarm" and fd["worst_zone"] == "D"
    assert fd["worst_velocity_rms_mm_s"] == pytest.approx(5.0, rel=1e-4)
    assert len(fd["worn_elements"]) == 1 and fd["worn_elements"][0].startswith("isolator 7")
    taken = client.get(f"/api/snapshots/{sid}").json()["taken_at"][:19]
    assert fd["last_measurement_at"].startswith(taken) and fd["identified_at"].startswith(taken)


def test_concurrent_refreshes_report_one_change(client):
    """Four threads refresh a machine whose stored status is gone (ok by default) while
    its data say alarm: exactly one sees the change (the one the webhooks would hear)."""
    run_at(client, 6.0)
    with client.app.state.engine.begin() as conn:
        conn.execute(text("DELETE FROM machine_status"))
    changes, errors = [], []
    settings = client.app.state.settings

    def refresh() -> None:
        try:
            with client.app.state.session_factory() as session:
                _, change = alarms.refresh(session, settings, 1)
            changes.append(change)
        except Exception as exc:  # surfaced below
            errors.append(exc)

    threads = [threading.Thread(target=refresh) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert sorted(c is not None for c in changes) == [False, False, False, True]
    assert status(client)["status"] == "alarm"


def test_a_rejected_fit_raises_no_alarm_and_no_worn_flag(client):
    """Isolators at 70 % and rotor bearings at 50 %, only the isolators fitted: the χ² test
    rejects the fit. Its isolator factor (≈ 70 %, interval below WORN_BELOW) would raise
    the factor alarm and the worn flag if its status alone counted; it raises neither
    (the yes case: test_factor_and_mode_shift_limits_alarm_and_do_not, test_fleet_rows)."""
    from app.services.fleet import WORN_BELOW

    cond = WORN | {f"rotor-bearing-{i}": {"stiffness": 0.5} for i in (1, 2)}
    sid = snapshot(client, "rejected", condition=cond)
    r = modal_analysis(apply_condition(load_preset("fd3"), cond))
    f = r.frequencies_hz[~r.rigid]
    f = f * (1 + 0.005 * np.random.default_rng(0).standard_normal(f.size))
    assert client.put(
        f"/api/snapshots/{sid}/measured", json={"frequencies_hz": f.tolist()}
    ).status_code == 200  # fmt: skip
    groups = {"isolator": [f"isolator-{i}" for i in range(1, 5)]}
    rep = client.post("/api/machines/1/identify", json={"snapshot": sid, "groups": groups})
    assert rep.status_code == 200, rep.text
    report = rep.json()
    (iso,) = report["groups"]
    assert not report["goodness_of_fit"]["acceptable"]
    assert iso["stiffness_factor"] < 0.75 and iso["stiffness_interval"][1] < WORN_BELOW
    limit(client, "factor", "isolator", 0.85, 0.75)  # 70 % would be an alarm
    assert status(client)["status"] == "ok"
    fd = next(row for row in client.get("/api/fleet").json() if row["name"] == "FD-3")
    assert fd["worn_elements"] == [] and fd["status"] == "ok"


# ------------------------------------------------------------------ reads write nothing


def _content(client) -> dict[str, list[str]]:
    """Every row of every table: the database's whole content, comparable."""
    with client.app.state.engine.connect() as db:
        return {
            t.name: sorted(repr(tuple(row)) for row in db.execute(select(t)))
            for t in Base.metadata.sorted_tables
        }


def _stored_status(client) -> dict | None:
    """FD-3's machine_status row as stored (read past the API)."""
    with client.app.state.engine.connect() as db:
        row = db.execute(text("SELECT status, updated_at FROM machine_status WHERE machine_id = 1"))
        found = row.first()
    return None if found is None else {"status": found[0], "updated_at": found[1]}


def test_a_viewers_status_and_fleet_reads_write_nothing_and_fire_no_webhook(tmp_path, database_url):
    """Before: each GET of /status, /fleet or the report re-judged and wrote the status row
    (its updated_at every time), and sent a webhook when the judgement differed. Now the
    database is the same row for row after any number of reads, on SQLite and
    PostgreSQL, and the receiver hears nothing."""
    from tests.webhook_receiver import LOOPBACK, receiving

    from .test_webhooks import add_hook

    settings = {"database_url": database_url, "webhook_allowed_networks": LOOPBACK}
    with make_client(tmp_path, **settings) as client, receiving() as receiver:
        add_hook(client, receiver.url)
        run_at(client, 6.0)  # zone D: the upload judges alarm, the hook hears of it
        poll(lambda: len(receiver.requests) == 1, "the upload's webhook", 60)
        viewer = _role_client(client, "viewer")
        assert viewer.get("/api/whoami").status_code == 200  # its last_used_at written now
        report = viewer.get("/machines/1/report")  # its analyses cached now
        assert report.status_code == 200 and "alarm" in report.text
        before = _content(client)
        for _ in range(3):
            s = viewer.get("/api/machines/1/status")
            assert s.status_code == 200 and s.json()["status"] == "alarm"
            fleet = viewer.get("/api/fleet")
            assert fleet.status_code == 200
            assert next(r for r in fleet.json() if r["id"] == 1)["status"] == "alarm"
            assert viewer.get("/machines/1/report").status_code == 200
        assert _content(client) == before
        assert webhooks_outbox.wait_idle(60) and len(receiver.requests) == 1


def test_every_input_change_re_judges_the_status_without_a_read(db_client):
    """Limits, a snapshot created, measured data stored, a measurement uploaded, a
    snapshot deleted: each judges the status in its own request (identification and
    running uploads: the tests above). Read past the API: no GET takes part."""
    c = db_client
    start = _stored_status(c)
    assert start is not None and start["status"] == "ok"  # judged at start-up

    def judged_since(previous: dict) -> dict:
        now = _stored_status(c)
        assert now is not None and now["updated_at"] > previous["updated_at"]
        return now

    shift = limit(c, "mode_shift", "*", 5.0, 10.0)
    at = judged_since(start)
    sid = snapshot(c, "worn", condition=WORN)  # its isolator modes drop by about 16 %
    at = judged_since(at)
    assert at["status"] == "alarm"
    modes = c.get(f"/api/snapshots/{sid}").json()["results"]["modes"]
    measured = {"frequencies_hz": [m["frequency_hz"] for m in modes[2:6]]}
    assert c.put(f"/api/snapshots/{sid}/measured", json=measured).status_code == 200
    at = judged_since(at)
    files = [("files", ("r.csv", sine_csv([1e-3]), "text/csv"))]
    r = c.post(f"/api/snapshots/{sid}/measurements", files=files, data={"speed_rpm": "2850"})
    assert r.status_code == 201, r.text
    at = judged_since(at)
    assert c.delete(f"/api/snapshots/{sid}").status_code == 204
    at = judged_since(at)
    assert at["status"] == "ok"  # the latest snapshot is gone: no shift left
    c.put(
        f"/api/machines/1/limits/{shift['id']}",
        json={"kind": "mode_shift", "target": "*", "warning": 1.0, "alarm": 2.0},
    )
    judged_since(at)


def test_start_up_judges_the_machines_never_judged(tmp_path):
    """A database whose statuses were only ever judged on reads (or a seeded demo
    history): the next start judges each machine once, and a read shows it."""
    with make_client(tmp_path) as c:
        run_at(c, 6.0)
        with c.app.state.engine.begin() as db:
            db.execute(text("DELETE FROM machine_status"))
        assert _stored_status(c) is None
    with make_client(tmp_path) as again:  # the same file, started again
        assert _stored_status(again)["status"] == "alarm"
        assert status(again)["status"] == "alarm"
