"""Verdicts in plain language with what to do, the glossary, and the operating-speeds view
in a real Chromium; each test saves a screenshot in test-artifacts/."""

from __future__ import annotations

import csv
import math

from playwright.sync_api import expect

from .conftest import ARTIFACTS, open_view, signed_in_context, wait_chart, wait_ready
from .test_navigation import AXE

WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
TERMS = ["MAC", "ζ", "half-power band", "confounded", "whirl", "rigid-body mode", "severity zone"]


def snap(page, name: str) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"verdicts-{name}.png"), full_page=True)


def _open_operating(page) -> None:
    page.click("nav [data-view=operating]")
    page.wait_for_selector("#view-operating[data-state=ready]", timeout=60_000)
    for chart in ("op-campbell", "op-unbalance"):
        wait_chart(page, chart)


def test_operating_verdicts_come_in_three_parts_and_zones_are_ranked(page):
    _open_operating(page)
    # FD-3: the nominal speed is inside a resonance zone, the spindle in severity zone D
    expect(page.locator("#op-zones-verdict-text")).to_contain_text("inside a resonance zone")
    # the verdict is said once on the page, not again beside its block
    said = page.locator("#op-zones-verdict-text").inner_text()
    assert page.locator("#view-operating").inner_text().count(said) == 1
    # a machine never measured is a design: the advice changes the design, not a repair
    expect(page.locator("#op-zones-verdict-action")).to_contain_text("Move the mode")
    expect(page.locator("#op-severity-verdict-text")).to_contain_text("zone D")
    expect(page.locator("#op-severity-verdict-action")).to_contain_text(
        "Not acceptable as designed"
    )
    # the numbers one click away
    numbers = page.locator("#op-zones-verdict-numbers")
    expect(numbers.locator("table")).to_be_hidden()
    numbers.locator("summary").click()
    expect(numbers.locator("table")).to_be_visible()
    expect(numbers).to_contain_text("the spindle then turns at")
    # the slider's verdict in the motor's rpm and the spindle's own
    page.fill("#op-nominal", "1000")
    page.dispatch_event("#op-nominal", "input")  # the marker and the ranking move at once
    page.dispatch_event("#op-nominal", "change")  # the server judges the released speed
    expect(page.locator("#op-zones-verdict-text")).to_contain_text(
        "1000 rpm of the rotor (spindle 2105 rpm)"
    )
    # zones ranked by their distance from that speed
    distances = [
        float(t) for t in page.locator("#op-zones tbody tr td:nth-child(10)").all_inner_texts()
    ]
    assert distances == sorted(distances) and len(distances) > 1
    rows = page.locator("#op-zones tbody tr")
    first = [float(rows.nth(0).locator("td").nth(k).inner_text()) for k in (5, 6)]
    assert max(first[0] - 1000, 1000 - first[1], 0) == distances[0]
    # the zones table downloads as CSV, as shown (ranked), with the units in its headers
    with page.expect_download() as d:
        page.get_by_role("button", name="Download the resonance zones as CSV").click()
    with open(d.value.path(), encoding="utf-8", newline="") as f:
        table = list(csv.reader(f))
    assert table[0][:4] == ["rotor", "order", "mode", "f_n, Hz"]
    assert [float(r[9]) for r in table[1:]] == distances
    snap(page, "operating")


def test_charts_shade_only_the_operating_range_and_keep_labels_on_their_lines(page):
    _open_operating(page)
    fig = page.evaluate(
        """() => { const d = document.getElementById('op-unbalance');
                   return {shapes: d.layout.shapes, annotations: d.layout.annotations,
                           range: d.layout.yaxis.range, x: d.data[0].x}; }"""
    )
    lo, hi = min(fig["x"]), max(fig["x"])
    rects = [s for s in fig["shapes"] if s.get("type") == "rect"]
    assert rects, "FD-3 has zones in its range"
    for s in rects:
        assert lo - 1e-6 <= s["x0"] <= s["x1"] <= hi + 1e-6
    labels = [a for a in fig["annotations"] if a["text"].startswith("severity zone")]
    lines = {
        round(s["y0"], 6) for s in fig["shapes"] if s.get("type") == "line" and s["y0"] == s["y1"]
    }
    assert len(labels) == 3
    for a in labels:
        value = float(a["text"].split()[3])
        # on a log axis an annotation's y is log10 of the value: the label sits on its line
        assert math.isclose(a["y"], math.log10(value), rel_tol=1e-9)
        assert round(value, 6) in lines
        # the line, and so its label, lies inside the visible y range: not clipped
        assert fig["range"][0] < a["y"] < fig["range"][1]
    # the Campbell legend grouped by body
    groups = page.evaluate(
        "() => document.getElementById('op-campbell').data.map(t => t.legendgroup)"
    )
    assert all(groups)
    assert any(g.startswith("body ") for g in groups) and "orders" in groups
    seen: list[str] = []
    for g in groups:  # each group's traces together
        if not seen or seen[-1] != g:
            assert g not in seen, groups
            seen.append(g)
    snap(page, "charts")


def test_condition_verdicts_report_wear_where_there_is_and_not_where_there_is_not(
    page, server, machine, api
):
    mid = machine["id"]
    made = {}
    for label, cond in (("as new", {}), ("worn isolators", WORN)):
        r = api.post(
            f"{server}/api/machines/{mid}/snapshots", json={"label": label, "condition": cond}
        )
        assert r.status_code == 201
        made[label] = r.json()
    open_view(page, "condition")
    wait_chart(page, "trend-chart")
    # no change: said so, nothing to do
    page.select_option("#cmp-a", "")
    page.select_option("#cmp-b", str(made["as new"]["id"]))
    page.click("#cmp-run")
    expect(page.locator("#cmp-verdict-text")).to_contain_text("The modes have not changed")
    expect(page.locator("#cmp-verdict-action")).to_contain_text("No action needed")
    # worn isolators: the change is reported
    page.select_option("#cmp-b", str(made["worn isolators"]["id"]))
    page.click("#cmp-run")
    expect(page.locator("#cmp-verdict-text")).to_contain_text("changed by 2 % or more")
    expect(page.locator("#cmp-verdict-action")).to_contain_text("run Identify")
    wait_chart(page, "mac-chart")
    freqs = [m["natural_frequency_hz"] for m in made["worn isolators"]["results"]["damped_modes"]]
    page.select_option("#id-snapshot", str(made["worn isolators"]["id"]))
    page.fill("#id-csv", "frequency_hz\n" + "\n".join(f"{f:.4f}" for f in freqs))
    page.click("#id-run")
    text = page.locator("#id-verdict-text")
    expect(text).to_contain_text("The four isolators have lost about 30 % of their stiffness")
    expect(page.locator("#id-verdict-action")).to_contain_text("Inspect the rubber mounts")
    expect(text).not_to_contain_text("bearings have lost")
    details = page.locator("#id-verdict-numbers")
    details.locator("summary").click()
    expect(details.locator("table")).to_contain_text("isolator: stiffness 70")
    snap(page, "condition")


def test_glossary_terms_explain_on_hover_and_keyboard_focus(page):
    _open_operating(page)
    whirl = page.locator('#view-operating .term[data-term="whirl"]')
    whirl.hover()
    tip = page.locator(f"#{whirl.get_attribute('aria-describedby')}")
    expect(tip).to_be_visible()
    expect(tip).to_contain_text("forward whirl turns with the rotation")
    assert tip.get_attribute("role") == "tooltip"
    page.mouse.move(0, 0)
    expect(tip).to_be_hidden()
    # keyboard: focus shows it, Escape hides it
    zeta = page.locator('#op-zones .term[data-term="ζ"]')
    zeta.focus()
    ztip = page.locator(f"#{zeta.get_attribute('aria-describedby')}")
    expect(ztip).to_be_visible()
    expect(ztip).to_contain_text("Damping ratio")
    snap(page, "glossary")
    page.keyboard.press("Escape")
    expect(ztip).to_be_hidden()
    # one glossary, with every term of the issue
    names = page.evaluate(
        "async () => Object.keys((await import('/static/js/glossary.js')).GLOSSARY)"
    )
    assert set(TERMS) <= set(names)
    expect(page.locator('#op-zones-verdict .term[data-term="half-power band"]')).to_have_count(1)
    expect(page.locator('#view-operating .term[data-term="severity zone"]')).to_have_count(1)
    open_view(page, "modes")
    expect(page.locator('#modes-table .term[data-term="rigid-body mode"]').first).to_be_attached()


def test_verdicts_and_tooltips_pass_axe(browser, server, admin_key, machine, api):
    mid = machine["id"]
    r = api.post(
        f"{server}/api/machines/{mid}/snapshots", json={"label": "worn", "condition": WORN}
    )
    assert r.status_code == 201
    context = signed_in_context(
        browser, server, admin_key, viewport={"width": 1280, "height": 900}, bypass_csp=True
    )
    pg = context.new_page()
    pg.goto(f"{server}/?machine={mid}&view=operating")
    try:
        pg.wait_for_selector("#view-operating[data-state=ready]", timeout=60_000)
        wait_chart(pg, "op-unbalance")
        pg.locator("#op-zones-verdict-numbers summary").click()
        pg.locator('#view-operating .term[data-term="whirl"]').focus()
        pg.add_script_tag(path=str(AXE))
        found = []
        for view in ("operating", "condition"):
            if view == "condition":
                pg.click("#tab-condition")
                wait_ready(pg, "condition")
                pg.select_option("#cmp-a", "")
                pg.click("#cmp-run")
                pg.wait_for_selector("#cmp-verdict")
                pg.locator('#cmp-table .term[data-term="MAC"]').focus()
            found += pg.evaluate(
                """async () => (await axe.run(document, {resultTypes: ['violations']}))
                   .violations.filter(v => ['serious', 'critical'].includes(v.impact))
                   .map(v => `${v.id}: ${v.nodes.slice(0, 3).map(n => n.target).join(' | ')}`)"""
            )
        snap(pg, "axe")
    finally:
        context.close()
    assert found == []


def test_operating_view_judges_severity_by_the_chosen_standard(page, server, api, machine):
    """The Operating view offers the API's severity standards, its default chosen; another
    standard judges the severity again: the API's answer for that standard, in the table."""
    _open_operating(page)
    served = api.get(f"{server}/api/standards").json()
    options = page.locator("#op-standard option").evaluate_all(
        "els => els.map(e => [e.value, e.textContent])"
    )
    assert options == [[s["key"], s["label"]] for s in served]
    expect(page.locator("#op-standard")).to_have_value(served[0]["key"])
    other = served[-1]
    page.select_option("#op-standard", other["key"])
    numbers = page.locator("#op-severity-verdict-numbers")
    expect(numbers).to_contain_text(other["key"], timeout=60_000)
    want = api.post(
        f"{server}/api/machines/{machine['id']}/unbalance",
        json={"speeds": 200, "standard": other["key"]},
    ).json()
    for k, v in want["zone_limits_mm_s"].items():
        expect(numbers).to_contain_text(f"limit {k}{v:g} mm/s")
    zones = [f"zone {p['nominal_zone']}" for p in want["points"]]
    assert all(z in numbers.text_content() for z in zones)
