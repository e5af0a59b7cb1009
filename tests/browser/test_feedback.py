"""Feedback where the user is looking: messages beside the button pressed and a
toast that stays, stale results marked, the conflict panel with the other save's changes,
errors in words, recovery after an outage, validation by row with a hint."""

from __future__ import annotations

import re

import httpx
from playwright.sync_api import expect

from ..live_server import healthy, seeded_with_key, start_server, stop_server, wait_until
from .conftest import ARTIFACTS, open_view, signed_in_context, wait_chart, wait_ready

STALE = re.compile(r"(^|\s)stale(\s|$)")


def snap(page, name: str) -> None:
    """A screenshot of the moment the test checks, in test-artifacts/."""
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"feedback-{name}.png"), full_page=True)


def test_save_is_confirmed_beside_the_button_and_in_a_toast_that_stays(page):
    page.get_by_label("element 1 stiffness z, N/m").fill("450000")
    page.click("#save")
    expect(page.locator("#save-feedback")).to_have_text("Saved revision 2.")
    toast = page.locator("#message")
    expect(toast).to_contain_text("Saved revision 2")
    # the toast is in view wherever the page is scrolled, until dismissed
    page.evaluate("() => window.scrollTo(0, 0)")
    expect(toast).to_be_in_viewport()
    assert toast.evaluate("(el) => getComputedStyle(el).position") == "fixed"
    snap(page, "saved")
    toast.get_by_role("button", name="Dismiss this message").click()
    expect(toast).to_be_hidden()


def test_a_bad_t_end_is_told_beside_run_and_the_old_chart_is_marked_stale(page):
    open_view(page, "response")
    page.click("#run-response")
    wait_chart(page, "response-chart")
    expect(page.locator("#run-response-feedback")).to_have_text("Chart updated.")
    chart = page.locator("#response-chart")
    expect(chart).not_to_have_class(STALE)
    page.fill("#t-end", "-1")
    page.click("#run-response")
    feedback = page.locator("#run-response-feedback")
    expect(feedback).to_contain_text("t_end")
    expect(feedback).to_have_attribute("role", "alert")
    expect(chart).to_have_class(STALE)
    assert "t_end" in chart.get_attribute("data-stale")
    expect(page.locator("#response-chart-stale")).to_contain_text("Out of date")
    assert float(chart.evaluate("(el) => getComputedStyle(el).opacity")) < 1
    snap(page, "stale-chart")
    # a good run again clears the marking
    page.fill("#t-end", "1")
    page.click("#run-response")
    expect(page.locator("#run-response-feedback")).to_have_text("Chart updated.")
    expect(chart).not_to_have_class(STALE)
    expect(page.locator("#response-chart-stale")).to_have_count(0)


def test_the_conflict_panel_says_what_the_other_save_changed(page, server, machine, api):
    url = f"{server}/api/machines/{machine['id']}"
    current = api.get(url)
    theirs = current.json()["definition"]
    theirs["bodies"][0]["mass"] = 400.0
    r = api.put(f"{url}?comment=weighed again", json=theirs,
                headers={"If-Match": current.headers["etag"]})  # fmt: skip
    assert r.status_code == 200
    page.get_by_label("element 2 stiffness x, N/m").fill("300000")
    page.click("#save")
    panel = page.locator("#editor-conflict")
    expect(panel).to_contain_text("Conflict: revision 2")
    change = page.locator("#conflict-changes li")
    expect(change).to_have_count(1)
    expect(change).to_contain_text("mass")
    expect(change).to_contain_text("391.52 → 400")
    assert change.get_attribute("data-path") == "bodies[0].mass"
    expect(panel).to_contain_text("weighed again")
    expect(page.locator("#save-feedback")).to_contain_text("Not saved")
    # the panel is beside the Save button, not at the top of the page
    save_box = page.locator("#save").bounding_box()
    panel_box = panel.bounding_box()
    assert 0 <= panel_box["y"] - save_box["y"] < 400
    snap(page, "conflict")


def test_validation_problems_are_numbered_by_row_with_a_hint(page, server, machine, api):
    page.get_by_label("body 2 Ixy, kg·m²").first.fill("1")
    page.get_by_label("body 3 mass, kg").fill("-2")
    page.click("#save")
    problems = page.locator("#editor-problems li")
    expect(problems).to_have_count(2)
    expect(problems.nth(0)).to_have_text(
        "Bodies, row 2, inertia: not positive definite — "
        "the products of inertia are too large for these moments"
    )
    expect(problems.nth(1)).to_contain_text("Bodies, row 3, mass: must be > 0 — ")
    expect(page.locator("#bodies .field-hint").first).to_have_text(
        "the products of inertia are too large for these moments"
    )
    # the API clients' path is kept, not shown
    assert problems.nth(0).get_attribute("data-path") == "bodies[1].inertia"
    assert "bodies[1]" not in page.locator("#editor-errors").inner_text()
    problems.nth(1).get_by_role("button").click()
    expect(page.get_by_label("body 3 mass, kg")).to_be_focused()
    snap(page, "validation-rows")
    assert api.get(f"{server}/api/machines/{machine['id']}").json()["revision"] == 1


def test_views_recover_after_an_outage_without_a_reload(browser, tmp_path):
    database = tmp_path / "outage.db"
    key = seeded_with_key(database, "admin", "outage test")
    proc, base = start_server(database)
    try:
        wait_until(lambda: healthy(base), proc, "the server answered")
        context = signed_in_context(browser, base, key, viewport={"width": 1280, "height": 900})
        page = context.new_page()
        page.goto(f"{base}/?machine=1")
        wait_ready(page, "editor")
        stop_server(proc)  # the server goes away while the page is open
        page.click("nav [data-view=modes]")
        toast = page.locator("#message")
        expect(toast).to_contain_text("The server cannot be reached; retrying…")
        assert "Failed to fetch" not in toast.inner_text()
        expect(page.locator("body")).to_have_attribute("data-connection", "offline")
        snap(page, "outage")
        port = int(base.rsplit(":", 1)[1])
        proc, again = start_server(database, port=port)  # same port, same database
        assert again == base
        wait_until(lambda: healthy(base), proc, "the server answered again")
        # the Modes view fills by itself: no reload, no click
        wait_ready(page, "modes")
        expect(page.locator("#modes-table tbody tr").first).to_be_visible()
        wait_chart(page, "frequency-chart")
        expect(toast).to_contain_text("The server is back.")
        snap(page, "recovered")
        assert httpx.get(f"{base}/api/health").status_code == 200
        context.close()
    finally:
        stop_server(proc)
