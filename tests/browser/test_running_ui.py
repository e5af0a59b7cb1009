"""Running vibration and alarm limits in the Condition view: FD-3 records simulated with a
known unbalance (the spindle's at 0.2 × the definition's) are uploaded as CSV through the
page; the severity table shows the API's RMS values, the spectrum its order markers; a bad
file is refused beside the Upload button with nothing stored; a severity limit added in
the form turns the status to warning with its reason, deleting it turns it back to ok."""

from __future__ import annotations

import json

import pytest
from playwright.sync_api import expect

from app.dynamics import load_preset
from app.dynamics.measurement import FD3_MEASUREMENT_POINTS, Channel, parse_points
from app.dynamics.severity import DEFAULT_STANDARD, SEVERITY_LIMITS
from app.dynamics.simulate import running_records
from app.dynamics.uff_io import time_csv

from .conftest import ARTIFACTS, open_view, signed_in_context, wait_chart, wait_ready
from .test_navigation import AXE

SLOW_MS = 180_000  # the analysis on a loaded 2-core machine: seconds to tens of seconds
STANDARD = "iso10816-3-group1-flexible"  # zone boundaries 3.5 / 7.1 / 11 mm/s
SCALE = 0.2  # the spindle's unbalance, × the definition's
RPM = 2870.0
BAD = b"# time records\ntime_s,vel(11+X)#1\n0.0,1.0\n0.0004,abc\n"


@pytest.fixture(scope="module")
def running_csv(tmp_path_factory):
    fd3 = load_preset("fd3")
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    channels = [Channel(11, 1), Channel(11, 2), Channel(21, 1), Channel(21, 2), Channel(5, 1)]
    recs = running_records(
        fd3, pts, channels, RPM, fs=2560.0, duration_s=4.0, noise_rms=5e-3, seed=7,
        unbalance_kg_m={"spindle": SCALE * fd3.rotors[1].unbalance_kg_m},
    )  # fmt: skip
    path = tmp_path_factory.mktemp("running") / "fd3-running-2870.csv"
    path.write_text(time_csv(recs))
    return path


def _snapshot(api, server, machine, label: str) -> int:
    r = api.post(
        f"{server}/api/machines/{machine['id']}/snapshots", json={"label": label, "condition": {}}
    )
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def _stored(api, server, sid: int) -> list[dict]:
    r = api.get(f"{server}/api/snapshots/{sid}/running")
    assert r.status_code == 200, r.text
    return r.json()


def test_upload_running_records_severity_unbalance_charts(
    page, api, server, machine, running_csv, tmp_path
):
    sid = _snapshot(api, server, machine, "running survey")
    open_view(page, "condition")
    # the standards offered are the endpoint's (keys, labels, order), its default chosen;
    # the newest snapshot is chosen
    served = api.get(f"{server}/api/standards").json()
    options = page.locator("#rn-standard option").evaluate_all(
        "els => els.map(e => [e.value, e.textContent])"
    )
    assert options == [[s["key"], s["label"]] for s in served]
    assert served[0]["default"] and served[0]["key"] == DEFAULT_STANDARD
    expect(page.locator("#rn-standard")).to_have_value(DEFAULT_STANDARD)
    expect(page.locator("#rn-snapshot")).to_have_value(str(sid))
    expect(page.locator("#rn-none")).to_be_visible()

    # a bad file: the 422 names the file and its line beside the button; nothing is stored
    bad = tmp_path / "bad.csv"
    bad.write_bytes(BAD)
    page.set_input_files("#rn-files", str(bad))
    page.click("#rn-upload")
    feedback = page.locator("#rn-upload-feedback.error")
    expect(feedback).to_contain_text("files[bad.csv].line 4", timeout=SLOW_MS)
    assert _stored(api, server, sid) == []

    # the good records, speed blank (estimated), a standard chosen
    page.set_input_files("#rn-files", str(running_csv))
    page.select_option("#rn-standard", STANDARD)
    page.click("#rn-upload")
    page.wait_for_selector("#rn-table tbody tr", timeout=SLOW_MS)
    expect(page.locator("#rn-upload-feedback")).to_have_count(0)
    runs = _stored(api, server, sid)
    assert len(runs) == 1
    res = runs[0]["result"]
    assert res["standard"] == STANDARD and res["speed_estimated"]

    # the table: the API's RMS values to the digits shown, worst first, with the zones
    rows = page.locator("#rn-table tbody tr")
    shown = [
        (r.get_attribute("data-channel"), r.locator("td").nth(2).text_content(),
         r.locator("td").nth(3).text_content())
        for r in rows.all()
    ]  # fmt: skip
    expected = sorted(res["channels"], key=lambda c: -c["velocity_rms_mm_s"])
    assert shown == [(c["channel"], f"{c['velocity_rms_mm_s']:.2f}", c["zone"]) for c in expected]
    assert "10–1000 Hz, mm/s" in page.locator("#rn-table thead").text_content()
    summary = page.locator("#rn-summary")
    expect(summary).to_contain_text(f"speed {res['speed_rpm']:.1f} rpm (estimated")
    assert abs(res["speed_rpm"] - RPM) < 0.05
    expect(summary).to_contain_text("3.50 / 7.10 / 11.00 mm/s RMS")
    # the unbalance in words beside the model's: 0.2 × at the spindle
    spindle = next(u for u in res["unbalance"] if u["rotor"] == "spindle")
    assert spindle["ratio"] == pytest.approx(SCALE, rel=0.02)
    li = page.locator("#rn-unbalance li[data-rotor=spindle]")
    expect(li).to_contain_text(f"{spindle['ratio']:.2f} × the model's")
    expect(li).to_contain_text(f"balance grade {spindle['grade']}")
    expect(li).to_contain_text("kg·m")

    # the spectrum with the orders marked (layout shapes), the waterfall drawn
    wait_chart(page, "rn-spectrum")
    wait_chart(page, "rn-waterfall")
    worst = next(c for c in res["channels"] if c["channel"] == res["worst_channel"])
    xs = page.evaluate("() => document.getElementById('rn-spectrum').layout.shapes.map(s => s.x0)")
    assert xs == pytest.approx([p["frequency_hz"] for p in worst["peaks"]])
    assert len(xs) >= 2
    # another channel redraws the spectrum at it
    other = expected[-1]["channel"]
    page.select_option("#rn-channel", other)
    page.wait_for_function(
        "() => (document.getElementById('rn-spectrum')?.layout?.title?.text || '')"
        f".includes({other!r})"
    )
    ARTIFACTS.mkdir(exist_ok=True)
    page.locator("#running").screenshot(path=str(ARTIFACTS / "running-ui-section.png"))


def test_a_limit_added_in_the_form_warns_and_deleting_it_clears(
    page, api, server, machine, running_csv
):
    sid = _snapshot(api, server, machine, "running survey")
    r = api.post(
        f"{server}/api/snapshots/{sid}/running",
        files=[("files", (running_csv.name, running_csv.read_bytes(), "text/csv"))],
        data={"standard": STANDARD},
    )
    assert r.status_code == 201, r.text
    worst = max(c["velocity_rms_mm_s"] for c in r.json()["result"]["channels"])
    assert worst < SEVERITY_LIMITS[STANDARD][1]  # zone B or better: no default is reached
    open_view(page, "condition")
    # the stored records are shown without an upload; the ISO defaults listed as defaults
    page.wait_for_selector("#rn-table tbody tr", timeout=SLOW_MS)
    status = page.locator("#al-status")
    expect(status).to_have_text("ok")
    defaults = page.locator("#al-limits tbody tr[data-limit=default]")
    expect(defaults.first).to_contain_text("ISO default")
    assert defaults.first.locator("td").nth(2).text_content() == "7.1"
    # and the identified factor's default limits (85 % warning, 70 % alarm)
    factor = page.locator("#al-limits tbody tr[data-limit=default][data-kind=factor]")
    expect(factor).to_contain_text("default (where no stored factor limit covers a group")
    assert [factor.locator("td").nth(k).text_content() for k in (2, 3)] == ["0.85", "0.7"]

    # a severity limit on every channel, warning below the worst, alarm far above
    page.select_option("#al-kind", "severity")
    page.fill("#al-target", "*")
    page.fill("#al-warning", f"{worst / 2:.2f}")
    page.fill("#al-alarm", "100")
    page.click("#al-add")
    expect(status).to_have_text("warning", timeout=SLOW_MS)
    reason = page.locator("#al-reasons li[data-level=warning]").first
    expect(reason).to_contain_text("mm/s RMS")
    expect(reason).to_contain_text("warning limit")
    stored = api.get(f"{server}/api/machines/{machine['id']}/limits").json()["limits"]
    assert [(x["kind"], x["target"], x["alarm"]) for x in stored] == [("severity", "*", 100.0)]
    assert api.get(f"{server}/api/machines/{machine['id']}/status").json()["status"] == "warning"
    # the stored limit is listed first with its delete button; delete it: ok again
    first = page.locator("#al-limits tbody tr").first
    expect(first).to_have_attribute("data-limit", str(stored[0]["id"]))
    expect(first).to_contain_text("stored")
    page.click(f"#al-delete-{stored[0]['id']}")
    expect(status).to_have_text("ok", timeout=SLOW_MS)
    expect(page.locator("#al-reasons")).to_contain_text("No limit is reached")
    expect(page.locator("#al-limits tbody tr[data-limit=default]").first).to_be_visible()
    assert api.get(f"{server}/api/machines/{machine['id']}/limits").json()["limits"] == []

    # a limit the API refuses (a severity warning above its alarm): told beside the button
    page.fill("#al-warning", "200")
    page.click("#al-add")
    expect(page.locator("#al-add-feedback.error")).to_contain_text("0 < warning ≤ alarm")
    assert api.get(f"{server}/api/machines/{machine['id']}/limits").json()["limits"] == []


def test_axe_passes_on_the_condition_view_with_running_records(
    browser, api, server, admin_key, machine, running_csv
):
    assert AXE.exists(), "axe-core missing: run `make test` (npm ci installs it)"
    sid = _snapshot(api, server, machine, "running survey")
    r = api.post(
        f"{server}/api/snapshots/{sid}/running",
        files=[("files", (running_csv.name, running_csv.read_bytes(), "text/csv"))],
        data={"standard": STANDARD, "speed_rpm": str(RPM)},
    )
    assert r.status_code == 201, r.text
    # CSP bypassed for this context only, so that the test can inject axe-core itself
    context = signed_in_context(
        browser, server, admin_key, viewport={"width": 1280, "height": 900}, bypass_csp=True
    )
    try:
        pg = context.new_page()
        pg.goto(f"{server}/?machine={machine['id']}&view=condition")
        wait_ready(pg, "condition")
        pg.wait_for_selector("#rn-table tbody tr", timeout=SLOW_MS)
        wait_chart(pg, "rn-spectrum")
        pg.wait_for_selector("#al-limits tbody tr")
        expect(pg.locator("#rn-summary")).to_contain_text("(as given)")
        pg.add_script_tag(path=str(AXE))
        violations = pg.evaluate(
            """async () => (await axe.run(document, {resultTypes: ['violations']}))
               .violations.filter(v => ['serious', 'critical'].includes(v.impact))
               .map(v => `${v.id}: ${v.nodes.slice(0, 3).map(n => n.target).join(' | ')}`)"""
        )
        assert violations == [], json.dumps(violations, ensure_ascii=False)
    finally:
        context.close()
