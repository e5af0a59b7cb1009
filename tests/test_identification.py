"""The identification use case (app/services/identification.py) ends with the machine's
status re-judged, on every path that runs it: the synchronous route, the identify job and
each item of the re-identify batch. The stored status row is read directly (GET .../status
would re-evaluate it itself and hide a path that forgot)."""

from __future__ import annotations

import numpy as np
import pytest

from app.dynamics import apply_condition, load_preset, modal_analysis
from app.store import alarms as alarm_store

from .live_server import poll
from .test_alarms import WORN, limit
from .test_running_api import snapshot

#: generous: a job of seconds may queue behind the worker pool's start on a loaded box
JOB_TIMEOUT_S = 240.0


def _worn_snapshot_with_data(client) -> int:
    """A snapshot of the isolators at 70 % with their measured frequencies (0.5 % noise,
    seeded): an identification finds the isolator factor ≈ 0.70, identifiable."""
    sid = snapshot(client, "worn", condition=WORN)
    r = modal_analysis(apply_condition(load_preset("fd3"), WORN))
    f = r.frequencies_hz[~r.rigid]
    f = f * (1 + 0.005 * np.random.default_rng(0).standard_normal(f.size))
    put = client.put(f"/api/snapshots/{sid}/measured", json={"frequencies_hz": f.tolist()})
    assert put.status_code == 200, put.text
    return sid


def _stored_status(client) -> tuple[str, list[dict], object]:
    with client.app.state.session_factory() as session, session.begin():
        row = alarm_store.get_status(session, 1)
        assert row is not None
        return row.status, row.reasons, row.updated_at


def _finished(client, response) -> dict:
    assert response.status_code == 202, response.text
    url = response.headers["Location"]
    job = poll(
        lambda: (j := client.get(url).json())["state"] in ("done", "failed", "cancelled") and j,
        "the job to finish",
        JOB_TIMEOUT_S,
    )
    assert job["state"] == "done", job
    return job


def _identify(client, path: str, sid: int) -> None:
    if path == "route":
        r = client.post("/api/machines/1/identify", json={"snapshot": sid})
        assert r.status_code == 200, r.text
    elif path == "job":
        r = client.post(
            "/api/machines/1/identify",
            json={"snapshot": sid},
            headers={"Prefer": "respond-async"},
        )
        _finished(client, r)
    else:
        job = _finished(client, client.post("/api/machines/1/batch/reidentify"))
        summary = client.get(job["result_url"]).json()
        assert summary["done"] == 1 and summary["failed"] == 0, summary


@pytest.mark.parametrize("path", ["route", "job", "batch"])
def test_every_identification_path_re_judges_the_status(client, path):
    sid = _worn_snapshot_with_data(client)
    limit(client, "factor", "isolator", 0.85, 0.75)  # a limit change re-judges: no report yet
    status, reasons, _ = _stored_status(client)
    assert (status, reasons) == ("ok", [])
    _identify(client, path, sid)
    status, reasons, _ = _stored_status(client)
    assert status == "alarm"  # the identified 70 % is at or below the 75 % alarm limit
    assert [(r["kind"], r["target"]) for r in reasons] == [("factor", "isolator")]


@pytest.mark.parametrize("path", ["route", "batch"])
def test_a_factor_within_the_limits_is_re_judged_ok(client, path):
    sid = _worn_snapshot_with_data(client)
    limit(client, "factor", "isolator", 0.6, 0.5)  # 70 % is above both
    _, _, before = _stored_status(client)
    _identify(client, path, sid)
    status, reasons, after = _stored_status(client)
    assert (status, reasons) == ("ok", [])
    assert after > before  # evaluated again, and found ok
