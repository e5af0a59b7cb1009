"""The isolator design in the browser: from the Operating view, "Suggest isolators" shows
before and after (zones, Campbell, severity, sag); "Save as a revision" saves the design
with its comment; the panel passes axe."""

from __future__ import annotations

from playwright.sync_api import expect

from .conftest import ARTIFACTS, signed_in_context, wait_chart, watch_errors
from .test_navigation import AXE

#: A search on FD-3's three groups and the exact checks take tens of seconds on a loaded box
SEARCH_MS = 240_000


def test_suggest_isolators_then_save_as_a_revision(
    browser, server, admin_key, machine, api
) -> None:
    # bypass_csp: axe is injected as an inline script (the app's CSP refuses those)
    context = signed_in_context(
        browser, server, admin_key, viewport={"width": 1400, "height": 1000}, bypass_csp=True
    )
    page = context.new_page()
    errors = watch_errors(page)
    try:
        _suggest_and_save(page, server, machine, api)
    finally:
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "design-saved.png"), full_page=True)
        context.close()
    assert errors == []


def _suggest_and_save(page, server, machine, api) -> None:
    page.goto(f"{server}/?machine={machine['id']}&view=operating")
    page.wait_for_selector("#view-operating[data-state=ready]", timeout=60_000)
    wait_chart(page, "op-campbell")
    page.select_option("#design-scope", "nominal")
    page.click("#design-run")
    page.wait_for_selector("#design-table", timeout=SEARCH_MS)
    wait_chart(page, "design-campbell", min_traces=2)
    verdict = page.locator("#design-verdict").inner_text()
    body = api.post(
        f"{server}/api/machines/{machine['id']}/isolator-design", json={"scope": "nominal"}
    ).json()  # the same request: a cache hit, the answer the page shows
    assert verdict == body["verdict"] and body["feasible"]
    cells = page.locator("#design-table tbody tr")
    groups = len(body["factors"])
    expect(cells).to_have_count(groups + 5)
    severity = cells.nth(groups + 2).locator("td")
    expect(severity.nth(0)).to_have_text(f"{body['severity_before_mm_s']:.2f}")
    expect(severity.nth(1)).to_have_text(f"{body['severity_after_mm_s']:.2f}")
    sag = cells.nth(groups + 4).locator("td")
    expect(sag.nth(1)).to_have_text(f"{1000 * body['static_deflection_max_m']:.2f}")
    titles = page.evaluate(
        "() => document.getElementById('design-campbell').data.map((t) => t.name)"
    )
    assert any(t.endswith("before") for t in titles) and any("mode" in t for t in titles)

    page.add_script_tag(path=str(AXE))
    found = page.evaluate(
        """async () => (await axe.run('#design', {resultTypes: ['violations']}))
           .violations.filter(v => ['serious', 'critical'].includes(v.impact))
           .map(v => `${v.id}: ${v.nodes.slice(0, 3).map(n => n.target).join(' | ')}`)"""
    )
    assert found == []

    page.fill("#design-comment", "isolators from the design panel")
    page.click("#design-save")
    expect(page.locator("#machine-meta")).to_have_text(
        f"revision {machine['revision'] + 1}", timeout=60_000
    )
    revisions = api.get(f"{server}/api/machines/{machine['id']}/revisions").json()
    assert revisions[-1]["comment"] == "isolators from the design panel"
    saved = api.get(f"{server}/api/machines/{machine['id']}").json()["definition"]
    assert saved["elements"] == body["definition"]["elements"]
    page.wait_for_selector("#view-operating[data-state=ready]", timeout=60_000)
