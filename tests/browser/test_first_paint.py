"""First paint: the page paints without waiting for plotly.js (4.8 MB), which loads when
the first chart is drawn; the fleet view is complete before it; the first contentful paint
is within 1.5x that of a static page of the same content."""

from __future__ import annotations

import re
import statistics

import pytest
from playwright.sync_api import expect

from .conftest import signed_in_context, wait_ready

pytestmark = pytest.mark.browser

PLOTLY_REQUESTED = """() => performance.getEntriesByType('resource')
    .some(e => e.name.endsWith('/plotly.min.js'))"""
FCP = """() => new Promise(resolve => {
  const seen = performance.getEntriesByName('first-contentful-paint');
  if (seen.length) return resolve(seen[0].startTime);
  new PerformanceObserver(list => resolve(list.getEntries()[0].startTime))
    .observe({type: 'paint', buffered: true});
})"""
#: the page both are loaded as (answered by the test's route)
PAGE = "/"
REPEATS = 7
DROPPED = {"content-encoding", "content-length", "transfer-encoding"}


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


def _static_twin(html: str) -> str:
    """The rendered page with its scripts removed: the same content and stylesheet, painted
    with no JavaScript at all (the floor for a first paint)."""
    return re.sub(r"<script\b[^>]*>.*?</script>", "", html, flags=re.S)


def _fcp(browser, server: str, key: str, page: dict[str, object]) -> float:
    """The first contentful paint (ms) of ``page`` (a response's body and headers) in a
    fresh context (empty cache): the test's route answers the page itself, so the app and
    its static twin are delivered alike; their stylesheets, scripts and API calls go to
    the server."""
    context = signed_in_context(browser, server, key)
    try:
        context.route(f"{server}{PAGE}", lambda route: route.fulfill(**page))
        pg = context.new_page()
        pg.goto(f"{server}{PAGE}")
        return float(pg.evaluate(FCP))
    finally:
        context.close()


def test_first_contentful_paint_is_within_one_and_a_half_times_a_static_page(
    browser, server, admin_key
):
    """Medians of REPEATS cold loads of each, interleaved in one run, so that load on the
    machine falls on both alike. The ratio is of the same page painted with and without
    its scripts: before lazy loading, plotly.js in the head held the paint for seconds."""
    context = signed_in_context(browser, server, admin_key)
    served = context.request.get(f"{server}/")
    # the body as decoded: its encoding and length headers are not the fulfilled body's
    headers = {k: v for k, v in served.headers.items() if k not in DROPPED}
    app_page = {"status": 200, "headers": headers, "body": served.body()}
    pg = context.new_page()
    pg.goto(f"{server}/")
    wait_ready(pg, "fleet")
    twin = {**app_page, "body": _static_twin(pg.content()).encode()}
    context.close()
    app, static = [], []
    for _ in range(REPEATS):
        app.append(_fcp(browser, server, admin_key, app_page))
        static.append(_fcp(browser, server, admin_key, twin))
    ratio = statistics.median(app) / statistics.median(static)
    print(f"first contentful paint: app {statistics.median(app):.0f} ms, static page "
          f"{statistics.median(static):.0f} ms: {ratio:.2f}x")  # fmt: skip
    assert ratio <= 1.5, (app, static)
