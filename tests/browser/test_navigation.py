"""Navigation and layout in a real Chromium: deep links, Back, the ARIA tabs pattern, the skip
link, narrow screens and an axe-core accessibility check of every view."""

from __future__ import annotations

from pathlib import Path
from urllib.parse import parse_qs, urlparse

import pytest
from playwright.sync_api import expect

from .conftest import ARTIFACTS, open_view, signed_in_context, wait_ready

AXE = Path(__file__).resolve().parents[2] / "node_modules" / "axe-core" / "axe.min.js"
VIEWS = ["fleet", "editor", "modes", "response", "operating", "snapshots", "condition", "history"]


def _query(page) -> dict[str, str]:
    return {k: v[0] for k, v in parse_qs(urlparse(page.url).query).items()}


def _selected(page) -> str:
    return page.locator("nav [role=tab][aria-selected=true]").get_attribute("data-view")


def test_the_url_holds_machine_and_view_and_back_returns(page, server, machine):
    mid = str(machine["id"])
    assert _query(page) == {"machine": mid, "view": "editor"}
    open_view(page, "modes")
    assert _query(page) == {"machine": mid, "view": "modes"}
    open_view(page, "history")
    assert _query(page)["view"] == "history"
    page.go_back()
    page.wait_for_url(lambda url: "view=modes" in url)
    wait_ready(page, "modes")
    assert _selected(page) == "modes"
    expect(page.locator("#view-history")).to_be_hidden()
    page.reload()
    wait_ready(page, "modes")
    assert _selected(page) == "modes" and _query(page) == {"machine": mid, "view": "modes"}
    # a shared link opens the same place in a fresh page
    other = page.context.new_page()
    other.goto(f"{server}/?machine={mid}&view=history")
    wait_ready(other, "history")
    expect(other.locator("#machine-select")).to_have_value(mid)
    other.close()


def test_after_copy_the_url_shows_the_new_machine(page, machine):
    page.click("#copy-machine")
    page.fill("#dlg-name", f"{machine['name']} linked copy")
    page.click("#dialog-ok")
    expect(page.locator("#message")).to_contain_text("Copied to")
    new_id = page.locator("#machine-select").input_value()
    assert new_id != str(machine["id"])
    assert _query(page)["machine"] == new_id
    page.go_back()
    page.wait_for_url(lambda url: f"machine={machine['id']}&" in url)
    expect(page.locator("#machine-select")).to_have_value(str(machine["id"]))


def test_tabs_follow_the_aria_pattern_with_arrow_keys(page):
    tabs = page.locator("nav [role=tab]")
    assert tabs.count() == len(VIEWS)
    for i, view in enumerate(VIEWS):
        tab = tabs.nth(i)
        assert tab.get_attribute("aria-controls") == f"view-{view}"
        panel = page.locator(f"#view-{view}")
        assert panel.get_attribute("role") == "tabpanel"
        assert panel.get_attribute("aria-labelledby") == tab.get_attribute("id")
    page.locator("#tab-editor").focus()
    page.keyboard.press("ArrowRight")
    expect(page.locator("#tab-modes")).to_be_focused()
    wait_ready(page, "modes")
    assert _selected(page) == "modes"
    # roving tabindex: only the selected tab is in the tab order
    assert [tabs.nth(i).get_attribute("tabindex") for i in range(len(VIEWS))] == [
        "0" if v == "modes" else "-1" for v in VIEWS
    ]
    page.keyboard.press("End")
    expect(page.locator("#tab-history")).to_be_focused()
    page.keyboard.press("ArrowRight")  # wraps around
    expect(page.locator("#tab-fleet")).to_be_focused()
    page.keyboard.press("ArrowLeft")
    expect(page.locator("#tab-history")).to_be_focused()
    page.keyboard.press("Home")
    expect(page.locator("#tab-fleet")).to_be_focused()
    assert _selected(page) == "fleet"
    page.keyboard.press("Tab")  # out of the tab list, into the open panel
    expect(page.locator("#view-fleet")).to_be_focused()


def test_the_skip_link_is_first_and_jumps_to_the_content(page):
    page.locator("body").focus()
    page.keyboard.press("Tab")
    skip = page.locator(".skip-link")
    expect(skip).to_be_focused()
    expect(skip).to_be_in_viewport()
    page.keyboard.press("Enter")
    expect(page.locator("#content")).to_be_focused()


@pytest.mark.parametrize(("width", "height"), [(360, 740), (768, 1024), (1280, 720)])
def test_every_view_fits_narrow_and_laptop_screens(
    browser, server, admin_key, machine, width, height
):
    context = signed_in_context(
        browser, server, admin_key, viewport={"width": width, "height": height}
    )
    pg = context.new_page()
    pg.goto(f"{server}/?machine={machine['id']}")
    wait_ready(pg, "editor")
    try:
        for view in VIEWS:
            tab = pg.locator(f"#tab-{view}")
            tab.scroll_into_view_if_needed()
            expect(tab).to_be_in_viewport()
            tab.click()
            pg.wait_for_selector(f"#view-{view}[data-state=ready]", timeout=60_000)
            # no page-wide horizontal scrolling: wide tables scroll in their own box
            overflow = pg.evaluate(
                "document.documentElement.scrollWidth - document.documentElement.clientWidth"
            )
            assert overflow <= 1, f"{view}: the page is {overflow} px wider than the screen"
            # every chart fits its panel
            too_wide = pg.evaluate(
                """() => [...document.querySelectorAll('.view:not([hidden]) .js-plotly-plot')]
                   .filter(c => c.getBoundingClientRect().right >
                                document.documentElement.clientWidth + 1).map(c => c.id)"""
            )
            assert too_wide == [], f"{view}: charts wider than the screen: {too_wide}"
            # chart titles stay inside their chart
            clipped = pg.evaluate(
                """() => [...document.querySelectorAll('.view:not([hidden]) .js-plotly-plot')]
                   .filter(c => [...c.querySelectorAll('.gtitle')].some(t =>
                       t.getBoundingClientRect().right > c.getBoundingClientRect().right + 1 ||
                       t.getBoundingClientRect().left < c.getBoundingClientRect().left - 1))
                   .map(c => c.id)"""
            )
            assert clipped == [], f"{view}: chart titles clipped: {clipped}"
            ARTIFACTS.mkdir(exist_ok=True)
            pg.screenshot(
                path=str(ARTIFACTS / f"layout-{width}x{height}-{view}.png"), full_page=True
            )
    finally:
        context.close()


def test_axe_finds_no_serious_or_critical_violation_in_any_view(
    browser, server, admin_key, machine
):
    assert AXE.exists(), "axe-core missing: run `make test` (npm ci installs it)"
    # CSP bypassed for this context only, so that the test can inject axe-core itself
    context = signed_in_context(
        browser, server, admin_key, viewport={"width": 1280, "height": 900}, bypass_csp=True
    )
    pg = context.new_page()
    pg.goto(f"{server}/?machine={machine['id']}")
    wait_ready(pg, "editor")
    pg.add_script_tag(path=str(AXE))
    found: dict[str, list[str]] = {}
    try:
        for view in VIEWS:
            pg.click(f"#tab-{view}")
            pg.wait_for_selector(f"#view-{view}[data-state=ready]", timeout=60_000)
            violations = serious_violations(pg)
            if violations:
                found[view] = violations
    finally:
        context.close()
    assert found == {}


SERIOUS = """async () => (await axe.run(document, {resultTypes: ['violations']}))
    .violations.filter(v => ['serious', 'critical'].includes(v.impact))
    .map(v => `${v.id}: ${v.nodes.slice(0, 3).map(n => n.target).join(' | ')}`)"""


def serious_violations(pg) -> list[str]:
    """axe-core's serious and critical violations on the page (axe already injected)."""
    return list(pg.evaluate(SERIOUS))


@pytest.mark.parametrize(
    ("page_path", "signed_in"),
    [
        ("/login", False),
        ("/login?key={key}", False),  # a sign-in link's page: whose key, and its button
        ("/machines/{machine}/report", True),
    ],
)
def test_axe_finds_no_serious_or_critical_violation_on_the_other_pages(
    browser, server, admin_key, machine, page_path, signed_in
):
    """The pages besides the app's views: the sign-in page and the printable report (its
    charts drawn). Not /docs and /redoc: they are Swagger UI's and ReDoc's own markup."""
    options = {"viewport": {"width": 1280, "height": 900}, "bypass_csp": True}
    context = (
        signed_in_context(browser, server, admin_key, **options)
        if signed_in
        else browser.new_context(**options)
    )
    try:
        pg = context.new_page()
        pg.goto(server + page_path.format(machine=machine["id"], key=admin_key))
        if signed_in:
            pg.wait_for_selector("body[data-state=ready]", timeout=60_000)
        else:
            expect(pg.get_by_role("button", name="Sign in")).to_be_visible()
        pg.add_script_tag(path=str(AXE))
        found = serious_violations(pg)
        assert found == [], "\n".join(found)
    finally:
        context.close()
