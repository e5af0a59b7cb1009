"""Cold page load: bytes transferred and first paint (run: `.venv/bin/python bench/bench_page.py`).

Loads the page in a fresh Chromium context (empty cache) against a live server on a
temporary database and opens FD-3's modes view (its chart loads plotly.js). From the
browser's resource timing: the bytes transferred (encoded bodies plus headers) against
the decoded size of the same resources (what an uncompressed transfer would cost: the
baseline of the same run). Then a second, warm load of the same context: what the
versioned, immutable URLs save. Medians of repeats. Goal: a cold load ≤ 1.7 MB
transferred.

First contentful paint: the page against its static twin (the fleet as rendered, its
scripts removed: the same content and stylesheet painted with no JavaScript, the floor for
a first paint), cold loads interleaved, medians of ``--paints`` each. Goal: ≤ 1.5×.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.live_server import create_key, live_server

TOTALS = """() => {
  const entries = [...performance.getEntriesByType('navigation'),
                   ...performance.getEntriesByType('resource')];
  const api = (e) => new URL(e.name).pathname.startsWith('/api/');
  const sum = (k, keep) => entries.filter(keep).reduce((a, e) => a + (e[k] || 0), 0);
  return {transfer: sum('transferSize', (e) => !api(e)),
          decoded: sum('decodedBodySize', (e) => !api(e)),
          data: sum('transferSize', api), n: entries.length};
}"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--paints", type=int, default=7, help="cold loads of each for the paint")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    cold: list[float] = []
    warm: list[float] = []
    decoded: list[float] = []
    data: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        db = Path(tmp) / "bench.db"
        key = create_key(db, "viewer", "bench")
        with live_server(db) as server, sync_playwright() as p:
            measure(p, server.base, key, args.repeats, (cold, warm, decoded, data))
            app, static = first_paint(p, server.base, key, args.paints)
    c, d, w, api = (statistics.median(x) / 1e6 for x in (cold, decoded, warm, data))
    print("Cold page load (fresh context), medians of", args.repeats)
    print(f"  page and assets transferred {c:.2f} MB (decoded size {d:.2f} MB: {d / c:.1f}x "
          "less on the wire)")  # fmt: skip
    print(f"  the API's data beside them (/api/…): {api * 1e3:.0f} kB")
    print(f"  warm reload of the assets: {w * 1e3:.0f} kB transferred (versioned URLs, cached)")
    print(f"  goal: cold <= 1.7 MB: {'met' if c <= 1.7 else 'NOT met'}")
    a, b = statistics.median(app), statistics.median(static)
    print(f"First contentful paint, medians of {args.paints} cold loads each, interleaved")
    print(f"  the page {a:.0f} ms, its static twin {b:.0f} ms: {a / b:.2f}x")
    print(f"  goal: <= 1.5x: {'met' if a <= 1.5 * b else 'NOT met'}")


def measure(p: Any, base: str, key: str, repeats: int, out: tuple[list[float], ...]) -> None:
    """Per repeat, a fresh context (empty cache) opens /login?key= and presses Sign in,
    which redirects to the fleet; then FD-3's modes view, whose chart loads plotly.js: that
    load is the cold one; then the same view again, warm (``out``: the page and its assets
    cold, warm, decoded, and the API's data cold, bytes)."""
    browser = p.chromium.launch(
        executable_path="/usr/bin/chromium", args=["--no-sandbox", "--disable-gpu"]
    )
    for _ in range(repeats):
        context = browser.new_context()
        page = context.new_page()
        page.goto(f"{base}/login?key={key}")
        with page.expect_navigation(url=f"{base}/"):
            page.get_by_role("button", name="Sign in").click()
        first = _modes_view(page, base)
        second = _modes_view(page, base)
        cold, warm, decoded, data = out
        cold.append(first["transfer"])
        decoded.append(first["decoded"])
        warm.append(second["transfer"])
        data.append(first["data"])
        context.close()
    browser.close()


def _modes_view(page: Any, base: str) -> dict[str, float]:
    """The resource totals of a load of FD-3's editor with its modes chart drawn."""
    page.goto(f"{base}/?machine=1")
    page.wait_for_selector("#view-editor[data-state=ready]")
    page.click("#tab-modes")
    page.wait_for_selector("#view-modes .js-plotly-plot", timeout=60_000)
    page.wait_for_load_state("networkidle")
    return dict(page.evaluate(TOTALS))


FCP = """() => new Promise(resolve => {
  const seen = performance.getEntriesByName('first-contentful-paint');
  if (seen.length) return resolve(seen[0].startTime);
  new PerformanceObserver(list => resolve(list.getEntries()[0].startTime))
    .observe({type: 'paint', buffered: true});
})"""
#: headers of the served page that do not describe the decoded body it is fulfilled with
DROPPED = {"content-encoding", "content-length", "transfer-encoding"}


def first_paint(p: Any, base: str, key: str, repeats: int) -> tuple[list[float], list[float]]:
    """First contentful paints (ms) of the page and of its static twin, each in a fresh,
    signed-in context (empty cache), interleaved. A route answers the page itself, so both
    are delivered alike; their stylesheets, scripts and API calls go to the server."""
    browser = p.chromium.launch(
        executable_path="/usr/bin/chromium", args=["--no-sandbox", "--disable-gpu"]
    )
    context = _signed_in(browser, base, key)
    served = context.request.get(f"{base}/")
    headers = {k: v for k, v in served.headers.items() if k not in DROPPED}
    page = {"status": 200, "headers": headers, "body": served.body()}
    pg = context.new_page()
    pg.goto(f"{base}/")
    pg.wait_for_selector("#view-fleet[data-state=ready]")
    twin = {**page, "body": re.sub(r"<script\b[^>]*>.*?</script>", "", pg.content(), flags=re.S)}
    context.close()
    app: list[float] = []
    static: list[float] = []
    for _ in range(repeats):
        for out, body in ((app, page), (static, twin)):
            ctx = _signed_in(browser, base, key)
            ctx.route(f"{base}/", _answer(body))
            view = ctx.new_page()
            view.goto(f"{base}/")
            out.append(float(view.evaluate(FCP)))
            ctx.close()
    browser.close()
    return app, static


def _answer(body: dict[str, Any]) -> Any:
    """A route handler that answers with ``body`` (status, headers, body)."""
    return lambda route: route.fulfill(**body)


def _signed_in(browser: Any, base: str, key: str) -> Any:
    """A new context with a session: the sign-in page's POST, with the Origin a browser
    sends from that page."""
    context = browser.new_context()
    r = context.request.post(
        f"{base}/login", form={"key": key}, headers={"Origin": base}, max_redirects=0
    )
    if r.status != 303:
        raise RuntimeError(f"sign-in failed: {r.status} {r.text()}")
    return context


if __name__ == "__main__":
    main()
