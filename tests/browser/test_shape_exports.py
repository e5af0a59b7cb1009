"""In the browser: the mode shape as solids that loop until paused, CSV and
chart exports, the printable report, the maintenance flow."""

from __future__ import annotations

import csv
import itertools
from datetime import UTC, datetime, timedelta

from playwright.sync_api import expect

from .conftest import ARTIFACTS, STIFFNESS_70, open_view, wait_chart, wait_title

FRAMES = "() => Number(document.getElementById('mode-chart').dataset.frame || 0)"


def _animation_frames(page, n: int) -> None:
    """Let the browser paint ``n`` frames (a condition: n requestAnimationFrame callbacks)."""
    page.evaluate(
        "(n) => new Promise((done) => { let k = 0;"
        " const tick = () => (++k >= n ? done() : requestAnimationFrame(tick));"
        " requestAnimationFrame(tick); })",
        n,
    )


def test_mode_shape_is_solids_that_loop_until_paused(page):
    open_view(page, "modes")
    page.select_option("#mode-index", "15")  # the rotor's local tilt
    wait_title(page, "mode-chart", "mode 15")
    kinds = page.evaluate("() => document.getElementById('mode-chart').data.map((t) => t.type)")
    assert kinds[:3] == ["mesh3d", "scatter3d", "mesh3d"]  # bodies drawn as solids
    # the scene fills its panel
    box = page.locator("#mode-chart").bounding_box()
    scene = page.locator("#mode-chart .gl-container canvas").first.bounding_box()
    # the title's 60 px and nothing else taken off
    assert scene["width"] >= 0.95 * box["width"] and scene["height"] >= 0.85 * box["height"]
    page.click("#mode-play")
    expect(page.locator("#mode-chart")).to_have_attribute("data-playing", "true")
    # more frames than one period has (24): the animation has looped and keeps running
    page.wait_for_function(f"() => ({FRAMES})() > 24 + 6", timeout=60_000)
    page.screenshot(path=str(ARTIFACTS / "mode-shape-playing.png"))
    page.click("#mode-pause")
    expect(page.locator("#mode-chart")).to_have_attribute("data-playing", "false")
    _animation_frames(page, 2)  # a frame already under way may still be counted
    stopped = page.evaluate(FRAMES)
    _animation_frames(page, 30)  # half a second at 60 Hz: frames every 60 ms would show
    assert page.evaluate(FRAMES) == stopped
    # one set of controls: the chart has no buttons of its own
    assert page.locator("#mode-chart .updatemenu-button").count() == 0


WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
WEAK = {"isolator-1": {"stiffness": 0.9}}  # FD-3's close 4.9 Hz pair turns: MAC 0.6


def _csv(download) -> list[list[str]]:
    with open(download.path(), encoding="utf-8", newline="") as f:
        return list(csv.reader(f))


def test_tables_download_as_csv_and_charts_as_png_and_svg(page):
    open_view(page, "modes")
    wait_chart(page, "frequency-chart", 2)
    with page.expect_download() as d:
        page.get_by_role("button", name="Download the modes table as CSV").click()
    rows = _csv(d.value)
    assert d.value.suggested_filename.endswith(".csv")
    assert rows[0][:3] == ["mode", "f, Hz (undamped)", "f_n, Hz (damped)"]  # units in headers
    assert len(rows) == 1 + 18 and all(len(r) == len(rows[0]) for r in rows)
    shown = page.locator("#modes-table tbody tr:not(.rigid) td:nth-child(2)").all_inner_texts()
    assert [r[1] for r in rows[1:] if not r[1].startswith("0 (")] == shown
    for fmt, magic in (("PNG", b"\x89PNG"), ("SVG", b"<svg")):
        with page.expect_download() as d:
            page.get_by_role(
                "button", name=f"Download the natural frequencies chart as {fmt}"
            ).click()
        assert d.value.suggested_filename.endswith("." + fmt.lower())
        with open(d.value.path(), "rb") as f:
            assert f.read(4) == magic


def test_the_report_prints_without_navigation(page, server, machine, api):
    snap = api.post(
        f"{server}/api/machines/{machine['id']}/snapshots",
        json={"label": "worn", "condition": WORN},
    ).json()
    for url in (f"/machines/{machine['id']}/report", f"/snapshots/{snap['id']}/report"):
        page.goto(server + url)
        page.wait_for_selector("body[data-state=ready]", timeout=60_000)
        assert page.locator(".chart[data-state=failed]").count() == 0
        assert page.locator(".chart[data-state=drawn]").count() >= 2
        expect(page.locator("#print")).to_be_visible()
        page.emulate_media(media="print")
        expect(page.locator("nav")).to_be_hidden()
        expect(page.locator("#print")).to_be_hidden()
        expect(page.locator("#report-modes")).to_be_visible()
        name = "report-machine" if url.startswith("/machines") else "report-snapshot"
        page.screenshot(path=str(ARTIFACTS / f"{name}-print.png"), full_page=True)
        page.emulate_media(media="screen")


def _pairs_agree(page) -> list[bool]:
    """The comparison table's and chart's pairs and their uncertain marks, which must agree."""
    wait_chart(page, "shift-chart")
    rows = page.locator("#cmp-table tbody tr")
    table = [(rows.nth(i).locator("td").first.inner_text().replace(" ", ""),
              "uncertain" in (rows.nth(i).get_attribute("class") or ""))
             for i in range(rows.count())]  # fmt: skip
    chart = page.evaluate(
        "() => { const t = document.getElementById('shift-chart').data[0];"
        " return t.x.map((x, i) => [x, t.customdata[i] === 'uncertain']); }"
    )
    assert [tuple(c) for c in chart] == table  # same pairs (by MAC), same marks
    return [u for _, u in table]


def test_comparison_table_and_chart_agree_and_mark_weak_pairs(page, server, machine, api):
    mid = machine["id"]
    weak = api.post(
        f"{server}/api/machines/{mid}/snapshots", json={"label": "weak", "condition": WEAK}
    )
    worn = api.post(
        f"{server}/api/machines/{mid}/snapshots", json={"label": "worn", "condition": WORN}
    )
    open_view(page, "condition")
    page.select_option("#cmp-a", "")
    page.select_option("#cmp-b", str(weak.json()["id"]))
    page.click("#cmp-run")
    marks = _pairs_agree(page)
    assert sum(marks) == 2  # the turned 4.9 Hz pair, and only it
    expect(page.locator("#cmp-table tr.uncertain td.pairing").first).to_have_text(
        "uncertain (weak MAC)"
    )
    wait_title(page, "shift-chart", "uncertain pairing")
    page.screenshot(path=str(ARTIFACTS / "comparison-weak-pairs.png"), full_page=True)
    page.select_option("#cmp-b", str(worn.json()["id"]))
    page.click("#cmp-run")
    page.wait_for_function(
        "() => !(document.getElementById('shift-chart')?.layout?.title?.text || '')"
        ".includes('uncertain')"
    )
    assert sum(_pairs_agree(page)) == 0
    # the trend's numbers as CSV: one row per snapshot and tracked mode, as the API has them
    with page.expect_download() as d:
        page.get_by_role("button", name="Download the trend as CSV").click()
    rows = _csv(d.value)
    assert rows[0] == ["snapshot", "label", "taken at (UTC)", "baseline mode", "f_n, Hz",
                       "shift, %", "ζ, %", "MAC"]  # fmt: skip
    trend = api.get(f"{server}/api/machines/{mid}/trend").json()
    expected = [(s["id"], m["baseline_mode"], m["frequency_hz"]) for s in trend["snapshots"]
                for m in s["modes"]]  # fmt: skip
    assert [(int(r[0]), int(r[3]), float(r[4])) for r in rows[1:]] == expected
    assert len(expected) == 2 * 16


def test_new_measurement_in_one_flow_and_no_silent_overwrite(page, server, machine, api):
    mid = machine["id"]
    # the worn machine's frequencies stand for the measurement
    ref = api.post(
        f"{server}/api/machines/{mid}/snapshots", json={"label": "worn model", "condition": WORN}
    )
    freqs = [d["natural_frequency_hz"] for d in ref.json()["results"]["damped_modes"]]
    open_view(page, "condition")
    expect(page.locator("#id-snapshot")).to_have_value(str(ref.json()["id"]))  # the newest
    page.select_option("#id-snapshot", "new")
    page.fill("#id-new-label", "May survey")
    page.fill("#id-measured-at", "2026-05-04")
    page.fill("#id-csv", "frequency_hz\n" + "\n".join(f"{f:.5f}" for f in freqs))
    page.click("#id-run")
    expect(page.locator("#id-verdicts li").first).to_contain_text(STIFFNESS_70)
    snaps = api.get(f"{server}/api/machines/{mid}/snapshots").json()
    new = next(s for s in snaps if s["label"] == "May survey")
    stored = api.get(f"{server}/api/snapshots/{new['id']}").json()
    assert stored["taken_at"].startswith("2026-05-04") and stored["measured_at"].startswith(
        "2026-05-04"
    )
    assert stored["identification"]["groups"][0]["group"] == "isolator"
    expect(page.locator("#id-snapshot")).to_have_value(str(new["id"]))
    # new data for the same snapshot: asked first; Cancel keeps the stored data
    page.fill("#id-csv", "frequency_hz\n4.1\n")
    page.click("#id-run")
    expect(page.locator("#dialog")).to_be_visible()
    expect(page.locator("#dialog-text")).to_contain_text("already has measured data")
    page.screenshot(path=str(ARTIFACTS / "measurement-overwrite-asked.png"))
    page.click("#dialog-cancel")
    expect(page.locator("#dialog")).to_be_hidden()
    assert (
        len(api.get(f"{server}/api/snapshots/{new['id']}").json()["measured"]["frequencies_hz"])
        == 16
    )
    page.click("#id-run")
    page.click("#dialog-ok")
    page.wait_for_function(
        "() => document.getElementById('id-residuals')?.querySelectorAll('tbody tr').length === 1"
    )
    assert api.get(f"{server}/api/snapshots/{new['id']}").json()["measured"]["frequencies_hz"] == [
        4.1
    ]


def test_trend_of_200_snapshots_has_limit_lines_and_readable_axes(page, server, machine, api):
    mid = machine["id"]
    for k in range(200):
        factor = 1.0 - 0.3 * k / 199
        body = {
            "label": f"week {k}",
            "taken_at": (datetime(2023, 1, 1, tzinfo=UTC) + timedelta(days=7 * k)).isoformat(),
            "condition": {f"isolator-{i}": {"stiffness": factor} for i in range(1, 5)},
        }
        assert api.post(f"{server}/api/machines/{mid}/snapshots", json=body).status_code == 201
    open_view(page, "condition")
    wait_chart(page, "trend-chart", 8)
    chart = "document.getElementById('trend-chart')"
    shapes = page.evaluate(f"() => {chart}.layout.shapes.map((s) => s.y0)")
    assert 5 in shapes and -5 in shapes  # the limit lines
    legend = page.locator("#trend-chart .legend .traces").count()
    assert legend == 16  # one entry per elastic mode of FD-3
    drawn = page.evaluate(
        f"() => {chart}.data.filter((t) => t.showlegend !== false && t.visible === true).length"
    )
    assert drawn == 8  # the 8 that changed most drawn, the others one click away
    for axis in ("xtick", "x2tick"):
        boxes = [page.locator(f"#trend-chart .{axis} text").nth(i).bounding_box()
                 for i in range(page.locator(f"#trend-chart .{axis} text").count())]  # fmt: skip
        boxes = [b for b in boxes if b and b["width"] > 0]
        assert len(boxes) <= 10
        boxes.sort(key=lambda b: b["x"])
        for a, b in itertools.pairwise(boxes):
            assert a["x"] + a["width"] <= b["x"] + 0.5  # tick labels do not overlap
    page.locator("#trend-chart").screenshot(path=str(ARTIFACTS / "trend-200-snapshots.png"))


def test_trend_of_a_loose_rotor_bearing_draws_the_rotor_modes(page, server, machine, api):
    """Before: the chart drew the 8 lowest modes, so the modes a loose rotor bearing moves
    (the rotor's, 90–120 Hz on FD-3) were left out and the snapshot looked unchanged. Now
    the modes that changed most are drawn: the rotor's, by the model's own shifts."""
    mid = machine["id"]
    for label, condition in (
        ("as new", {}),
        ("loose rotor bearing", {"rotor-bearing-1": {"stiffness": 0.4}}),
    ):
        body = {"label": label, "condition": condition}
        assert api.post(f"{server}/api/machines/{mid}/snapshots", json=body).status_code == 201
    trend = api.get(f"{server}/api/machines/{mid}/trend").json()
    loose = trend["snapshots"][-1]["modes"]
    moved = {m["baseline_mode"] for m in loose if abs(m["shift_percent"] or 0) > 5}
    dof = {b["mode"]: b["dominant_dof"] for b in trend["baseline"]["modes"]}
    assert moved and all(dof[n].startswith("rotor.") for n in moved)  # the model's account
    open_view(page, "condition")
    wait_chart(page, "trend-chart")
    drawn = page.evaluate(
        "() => document.getElementById('trend-chart').data"
        ".filter((t) => t.showlegend !== false && t.visible === true).map((t) => t.name)"
    )
    numbers = {int(name.split()[1]) for name in drawn}
    assert moved <= numbers, (moved, drawn)  # every mode that moved over 5 % is drawn
    assert any("rotor." in name for name in drawn)
    page.locator("#trend-chart").screenshot(path=str(ARTIFACTS / "trend-loose-rotor-bearing.png"))
