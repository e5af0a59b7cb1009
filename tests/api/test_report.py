"""The printable reports: the numbers are the API's, everything is escaped, viewers only."""

from __future__ import annotations

import html
import re
from collections.abc import Iterator
from typing import Any

import pytest
from markupsafe import escape

from app.dynamics import preset_dict
from tests.conftest import make_client

WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}


def _cells(page: str, table_id: str, column: int) -> list[str]:
    """The text of one column of a report table (the page is our own, regular HTML)."""
    body = page.split(f'id="{table_id}"', 1)[1].split("</table>", 1)[0]
    rows = re.findall(r"<tr[^>]*>(.*?)</tr>", body.split("<tbody>", 1)[1], flags=re.S)
    return [re.findall(r"<td[^>]*>(.*?)</td>", r, flags=re.S)[column] for r in rows]


def test_machine_report_holds_the_modal_api_s_numbers(viewer_client, client):
    page = viewer_client.get("/machines/1/report")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    text = page.text
    modal = client.post("/api/machines/1/modal", json={}).json()
    elastic = [f"{m['frequency_hz']:.3f}" for m in modal["modes"] if not m["rigid_body"]]
    # the report's undamped frequencies are the modal API's, to the printed 0.001 Hz
    assert [c for c in _cells(text, "report-modes", 1) if c != "0 (rigid-body)"] == elastic
    damped = [f"{d['damping_ratio'] * 100:.2f}" for d in modal["damped_modes"]]
    assert [c for c in _cells(text, "report-modes", 3) if c] == damped
    zones = client.post("/api/machines/1/resonance-zones", json={}).json()
    assert html.escape(zones["verdict"]) in text  # the verdict as the API words it
    assert len(_cells(text, "report-zones", 0)) == len(zones["zones"])
    severity = _cells(text, "report-severity", 2)
    assert "D" in severity and "A" in severity  # spindle in zone D, frame in A (docs/numerics.md)
    assert 'Revision</dt><dd id="revision">1,' in text
    assert "No snapshot of this revision yet" in text  # nothing to compare: said so
    # the CSP: no inline script; scripts are the versioned assets
    scripts = re.findall(r"<script([^>]*)>(.*?)</script>", text, flags=re.S)
    assert scripts and all(body.strip() == "" and "src=" in attrs for attrs, body in scripts)
    assert re.search(r'src="/static/[0-9a-f]{12}/js/report\.js"', text)


def test_snapshot_report_holds_the_comparison_and_identification(client, viewer_client):
    snap = client.post(
        "/api/machines/1/snapshots", json={"label": "worn", "condition": WORN}
    ).json()
    freqs = [d["natural_frequency_hz"] for d in snap["results"]["damped_modes"]]
    put = client.put(f"/api/snapshots/{snap['id']}/measured", json={"frequencies_hz": freqs})
    assert put.status_code == 200
    ident = client.post("/api/machines/1/identify", json={"snapshot": snap["id"]}).json()
    page = viewer_client.get(f"/snapshots/{snap['id']}/report").text
    cmp = client.get(f"/api/machines/1/snapshots/compare?a={snap['id']}").json()
    assert _cells(page, "report-comparison", 4) == [
        f"{p['shift_percent']:+.2f}" for p in cmp["pairs"]
    ]
    assert _cells(page, "report-comparison", 6) == ["sure"] * 16  # all MAC > 0.9
    for g in ident["groups"]:
        assert html.escape(g["verdict"]) in page
    assert len(_cells(page, "report-residuals", 0)) == len(ident["residuals"])
    assert "isolator-1: stiffness 70 %" in page
    # measured frequencies typed in, no FRFs: no estimate, no running records, said so
    assert "its measured data were given as values" in _section(page, "estimate")
    assert "No running measurement in this snapshot" in _section(page, "running")
    # the machine's report compares its newest snapshot and shows the identification too
    machine_page = viewer_client.get("/machines/1/report").text
    assert _cells(machine_page, "report-comparison", 4) == _cells(page, "report-comparison", 4)
    assert 'id="report-identification-verdict"' in machine_page


def test_a_hostile_name_is_escaped(client, viewer_client):
    hostile = '<script>alert("x")</script> & <img src=x onerror=alert(1)>'
    fd3 = preset_dict("fd3") | {"name": '<script>alert("n")</script>', "description": hostile}
    r = client.post("/api/machines", json=fd3)
    assert r.status_code == 201, r.text
    mid = r.json()["id"]
    snap = client.post(
        f"/api/machines/{mid}/snapshots", json={"label": "<b>bold</b>", "notes": hostile}
    ).json()
    for url in (f"/machines/{mid}/report", f"/snapshots/{snap['id']}/report"):
        page = viewer_client.get(url).text
        assert "<script>alert" not in page and "<img src=x" not in page and "<b>bold" not in page
        assert str(escape(hostile)) in page and str(escape('<script>alert("n")</script>')) in page


def test_reports_need_a_viewer_and_name_unknown_ids(anonymous_client, viewer_client):
    for url in ("/machines/1/report", "/snapshots/1/report"):
        r = anonymous_client.get(url)
        assert r.status_code == 401 and r.json()["error"] == "unauthorized"
    # a person opened the link: an HTML page that says which id, not JSON
    for url, what in (
        ("/machines/999/report", "machine 999"),
        ("/snapshots/999/report", "snapshot 999"),
    ):
        r = viewer_client.get(url)
        assert r.status_code == 404 and r.headers["content-type"].startswith("text/html")
        assert f"There is no report here: {what} not found." in r.text
        assert r.headers["cache-control"] == "no-store"


# ------------------------------------------------- what a snapshot's report says was measured


def _esc(text: str) -> str:
    """``text`` as the report's template escapes it."""
    return str(escape(text))


def _headers(page: str, table_id: str) -> list[str]:
    """The header cells of a report table."""
    head = page.split(f'id="{table_id}"', 1)[1].split("</thead>", 1)[0]
    return re.findall(r"<th[^>]*>(.*?)</th>", head, flags=re.S)


def _section(page: str, section_id: str) -> str:
    return page.split(f'<section id="{section_id}">', 1)[1].split("</section>", 1)[0]


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> Iterator[dict[str, Any]]:
    """FD-3 with its demo history (four snapshots with FRFs and running records); the
    worn one ("isolators at 70 %") estimated from its FRFs and identified from that."""
    with make_client(
        tmp_path_factory.mktemp("report-demo"), seed_demo_history=True, analysis_workers=0
    ) as c:
        snaps = c.get("/api/machines/1/snapshots").json()
        worn = next(s["id"] for s in snaps if s["label"] == "isolators at 70 %")
        est = c.post(f"/api/snapshots/{worn}/modal-estimate", json={"shapes": True})
        assert est.status_code == 200, est.text
        ident = c.post("/api/machines/1/identify", json={"snapshot": worn, "damping": False})
        assert ident.status_code == 200, ident.text
        yield {"client": c, "snaps": snaps, "worn": worn, "est": est.json(), "ident": ident.json()}


@pytest.mark.xdist_group("report-demo")
def test_the_measured_severity_per_point_is_the_running_api_s(demo):
    """The worn isolators' and the loose bearing's reports list every record's RMS velocity
    (to the printed 0.01 mm/s) and zone as GET …/snapshots/{id}/running answers them, and
    the worst; the model's prediction stays apart, labelled as the model."""
    c = demo["client"]
    for s in demo["snaps"][2:]:
        page = c.get(f"/snapshots/{s['id']}/report").text
        runs = c.get(f"/api/snapshots/{s['id']}/running").json()
        assert len(runs) == 1
        res = runs[0]["result"]
        assert _cells(page, "report-running-1", 0) == [ch["channel"] for ch in res["channels"]]
        assert _cells(page, "report-running-1", 3) == [
            f"{ch['velocity_rms_mm_s']:.2f}" for ch in res["channels"]
        ]
        assert _cells(page, "report-running-1", 4) == [ch["zone"] for ch in res["channels"]]
        worst = max(res["channels"], key=lambda ch: ch["velocity_rms_mm_s"])
        line = page.split('id="report-running-worst-1"', 1)[1].split("</p>", 1)[0]
        assert f"{worst['channel']} ({worst['label']})" in line
        assert (
            f"{worst['velocity_rms_mm_s']:.2f} mm/s RMS measured, zone {res['worst_zone']}" in line
        )
        assert "measured velocity RMS, mm/s" in _headers(page, "report-running-1")
        # the model's severity is under the model's heading, not the measured section
        assert "<h2>Model: operating speeds, resonance and severity</h2>" in page
        assert "report-severity" not in _section(page, "running")
    # worn isolators: the spindle nose is measured in zone D
    worn = c.get(f"/snapshots/{demo['worn']}/report").text
    channels, zones = (_cells(worn, "report-running-1", k) for k in (0, 4))
    assert dict(zip(channels, zones, strict=True))["11+Y"] == "D"


@pytest.mark.xdist_group("report-demo")
def test_the_status_and_its_reasons_are_the_status_api_s(demo):
    c = demo["client"]
    page = c.get(f"/snapshots/{demo['worn']}/report").text
    status = c.get("/api/machines/1/status").json()
    assert status["status"] == "alarm"  # FD-3's spindle in zone D (the loose bearing's data)
    assert f"Status: {status['status']}" in _section(page, "status")
    reasons = page.split('id="report-status-reasons"', 1)[1].split("</ul>", 1)[0]
    items = re.findall(r"<li[^>]*><strong>(.*?)</strong>: (.*?)</li>", reasons, flags=re.S)
    assert items == [(r["level"], _esc(r["text"])) for r in status["reasons"]]
    # it says whose data the status was judged on: the latest running records are the
    # loose bearing's, the latest identification this snapshot's
    basis = page.split('id="report-status-basis"', 1)[1].split("</p>", 1)[0]
    assert "the running records of “loose rotor bearing”" in basis
    assert "this snapshot's identification" in basis


@pytest.mark.xdist_group("report-demo")
def test_the_modal_estimate_is_paired_with_the_model_s_modes(demo):
    """Measured frequency and damping beside the paired model mode's: the estimate's as
    GET …/modal-estimate answers it, the model's from the modal API (revision 1)."""
    c = demo["client"]
    page = c.get(f"/snapshots/{demo['worn']}/report").text
    est = c.get(f"/api/snapshots/{demo['worn']}/modal-estimate").json()
    assert est["modes"] == demo["est"]["modes"]
    modal = c.post("/api/machines/1/modal", json={"revision": 1}).json()
    damped = {d["number"]: d for d in modal["damped_modes"]}
    modes = est["modes"]
    assert _cells(page, "report-estimate", 0) == [str(m["number"]) for m in modes]
    assert _cells(page, "report-estimate", 1) == [f"{m['frequency_hz']:.3f}" for m in modes]
    assert _cells(page, "report-estimate", 3) == [f"{100 * m['damping_ratio']:.2f}" for m in modes]
    assert _cells(page, "report-estimate", 4) == [
        f"{damped[m['number']]['natural_frequency_hz']:.3f}" for m in modes
    ]
    assert _cells(page, "report-estimate", 5) == [
        f"{100 * damped[m['number']]['damping_ratio']:.2f}" for m in modes
    ]
    shifts = [float(v) for v in _cells(page, "report-estimate", 6)]
    # isolators at 70 %: the frame modes measured about 16 % below the model as designed
    assert shifts[0] == pytest.approx(-16.3, abs=0.5)
    for w in est["warnings"]:
        assert _esc(w) in _section(page, "estimate")


@pytest.mark.xdist_group("report-demo")
def test_the_identification_gives_its_status_words(demo):
    c = demo["client"]
    ident = demo["ident"]
    page = c.get(f"/snapshots/{demo['worn']}/report").text
    groups = ident["groups"]
    assert _cells(page, "report-groups", 0) == [g["group"] for g in groups]
    assert _cells(page, "report-groups", 3) == [g["stiffness_status"] for g in groups]
    assert _cells(page, "report-groups", 4) == [_esc(g["stiffness_reason"]) for g in groups]
    statuses = {g["group"]: g["stiffness_status"] for g in groups}
    # worn isolators pinned down, the bearings not determined by a frame-mode estimate
    assert statuses["isolator"] == "identifiable"
    assert statuses["spindle-bearing"] != "identifiable"
    verdict = page.split('id="report-identification-verdict"', 1)[1].split("</p>", 1)[0]
    assert ident["identifiable"] is False and "Not identifiable" in verdict
    assert _esc(ident["goodness_of_fit"]["text"]) in verdict
    doubts = page.split('id="report-identification-doubts"', 1)[1].split("</ul>", 1)[0]
    assert "kept at the design values (no confident answer): spindle-bearing" in doubts


@pytest.mark.xdist_group("report-demo")
def test_the_trend_shows_the_modes_that_changed_most_up_to_the_snapshot(demo):
    """The trend table's columns: the baseline modes that moved furthest from the
    baseline over the snapshots up to this one (largest |shift|, ties by number, as the
    trend chart orders them), each snapshot's shift as GET …/trend answers it."""
    c = demo["client"]
    page = c.get(f"/snapshots/{demo['worn']}/report").text
    trend = c.get("/api/machines/1/trend").json()
    upto = [s["id"] for s in trend["snapshots"]].index(demo["worn"]) + 1
    rows = trend["snapshots"][:upto]
    furthest = {
        b["mode"]: max(abs(m["shift_percent"]) for s in rows for m in s["modes"]
                       if m["baseline_mode"] == b["mode"])
        for b in trend["baseline"]["modes"]
    }  # fmt: skip
    shown = sorted(furthest, key=lambda n: (-furthest[n], n))[:6]
    heads = _headers(page, "report-trend")[2:]
    assert [int(re.match(r"mode (\d+)", h).group(1)) for h in heads] == shown
    assert _cells(page, "report-trend", 0) == [_esc(s["label"]) for s in rows]
    for k, n in enumerate(shown):
        shifts = [next(m for m in s["modes"] if m["baseline_mode"] == n) for s in rows]
        assert _cells(page, "report-trend", 2 + k) == [f"{m['shift_percent']:+.2f}" for m in shifts]
    # isolators at 70 %: the frame modes moved about 16 %
    assert furthest[shown[0]] == pytest.approx(16.3, abs=0.5)


def test_a_snapshot_without_measurements_says_so(client, viewer_client):
    """A snapshot with no running records, no estimate and no identification: each
    section says so in words, with no table and no model figure in their place."""
    snap = client.post("/api/machines/1/snapshots", json={"label": "bare"}).json()
    page = viewer_client.get(f"/snapshots/{snap['id']}/report").text
    running = _section(page, "running")
    assert "No running measurement in this snapshot" in running and "<table" not in running
    estimate = _section(page, "estimate")
    assert "No modal estimate in this snapshot" in estimate and "<table" not in estimate
    ident = _section(page, "identification")
    assert "No identification has been run on this snapshot" in ident and "<table" not in ident
    status = client.get("/api/machines/1/status").json()
    assert status == status | {"status": "ok", "reasons": []}
    assert "Status: ok" in _section(page, "status")
    assert "Nothing measured yet on this machine" in _section(page, "status")
    # the trend holds this snapshot, the model in its condition: the baseline's modes
    assert set(_cells(page, "report-trend", 2)) == {"+0.00"}


def test_a_snapshot_of_an_older_revision_has_no_trend_and_says_why(client):
    snap = client.post("/api/machines/1/snapshots", json={"label": "before the edit"}).json()
    got = client.get("/api/machines/1")
    definition = got.json()["definition"]
    definition["elements"][0]["stiffness"][2] *= 1.1
    r = client.put("/api/machines/1", json=definition, headers={"If-Match": got.headers["etag"]})
    assert r.status_code == 200 and r.json()["revision"] == 2
    trend = client.get("/api/machines/1/trend").json()
    note = next(s["note"] for s in trend["snapshots"] if s["id"] == snap["id"])
    section = _section(client.get(f"/snapshots/{snap['id']}/report").text, "trend")
    assert "<table" not in section and "No trend for this snapshot" in section
    assert "revision 2 against its baseline, and this one is of revision 1" in section
    assert _esc(note) in section
