"""The printable reports: the numbers are the API's, everything is escaped, viewers only."""

from __future__ import annotations

import html
import re

from markupsafe import escape

from app.dynamics import preset_dict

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
    r = viewer_client.get("/machines/999/report")
    assert r.status_code == 404 and r.json()["detail"][0]["path"] == "id"
    r = viewer_client.get("/snapshots/999/report")
    assert r.status_code == 404
