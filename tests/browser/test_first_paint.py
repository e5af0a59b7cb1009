"""First paint: the page paints without waiting for plotly.js (4.8 MB), which loads when
the first chart is drawn; the fleet view is complete before it. How soon it paints (its
first contentful paint against a static page of the same content) is measured by
bench/bench_page.py, not asserted here."""

from __future__ import annotations

import pytest
from playwright.sync_api import expect

from .conftest import signed_in_context, wait_ready

pytestmark = pytest.mark.browser

PLOTLY_REQUESTED = """() => performance.getEntriesByType('resource')
    .some(e => e.name.endsWith('/plotly.min.js'))"""


def test_the_fleet_paints_before_the_chart_library_loads(browser, server, admin_key, machine):
    context = signed_in_context(browser, server, admin_key)
    try:
        pg = context.new_page()
        pg.goto(f"{server}/")
        wait_ready(pg, "fleet")  # the landing page, complete: rows and tiles
        expect(pg.locator(f"#fleet tr[data-machine='{machine['id']}']")).to_be_visible()
        assert pg.evaluate("() => typeof window.Plotly") == "undefined"
        assert not pg.evaluate(PLOTLY_REQUESTED)
        # the first chart loads it, once
        pg.click("#tab-modes")
        pg.wait_for_selector("#view-modes[data-state=ready]", timeout=60_000)
        pg.wait_for_selector("#view-modes .js-plotly-plot")
        assert pg.evaluate(PLOTLY_REQUESTED)
        loads = pg.evaluate("""() => performance.getEntriesByType('resource')
            .filter(e => e.name.endsWith('/plotly.min.js')).length""")
        assert loads == 1
    finally:
        context.close()
