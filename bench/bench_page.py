"""Cold page load: bytes transferred (run: `.venv/bin/python bench/bench_page.py`).

Loads the page in a fresh Chromium context (empty cache) against a live server on a
temporary database and waits for the editor to render. From the browser's resource timing:
the bytes transferred (encoded bodies plus headers) against the decoded size of the same
resources (what an uncompressed transfer would cost: the baseline of the same run). Then a
second, warm load of the same context: what the versioned, immutable URLs save. Medians of
repeats. Goal: a cold load ≤ 1.7 MB transferred.
"""

from __future__ import annotations

import argparse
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
  const sum = (k) => entries.reduce((a, e) => a + (e[k] || 0), 0);
  return {transfer: sum('transferSize'), decoded: sum('decodedBodySize'), n: entries.length};
}"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    cold, warm, decoded = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        db = Path(tmp) / "bench.db"
        key = create_key(db, "viewer", "bench")
        with live_server(db) as server, sync_playwright() as p:
            measure(p, server.base, key, args.repeats, cold, warm, decoded)
    c, d, w = (statistics.median(x) / 1e6 for x in (cold, decoded, warm))
    print("Cold page load (fresh context), medians of", args.repeats)
    print(f"  transferred {c:.2f} MB (decoded size {d:.2f} MB: {d / c:.1f}x less on the wire)")
    print(f"  warm reload {w * 1e3:.0f} kB transferred (versioned assets from the cache)")
    print(f"  goal: cold <= 1.7 MB: {'met' if c <= 1.7 else 'NOT met'}")


def measure(
    p: Any,
    base: str,
    key: str,
    repeats: int,
    cold: list[float],
    warm: list[float],
    decoded: list[float],
) -> None:
    """Per repeat, a fresh context (empty cache) opens /login?key= and presses Sign in,
    which redirects to the page: that load is the cold one; then the page again, warm."""
    browser = p.chromium.launch(
        executable_path="/usr/bin/chromium", args=["--no-sandbox", "--disable-gpu"]
    )
    for _ in range(repeats):
        context = browser.new_context()
        page = context.new_page()
        page.goto(f"{base}/login?key={key}")
        with page.expect_navigation(url=f"{base}/"):
            page.get_by_role("button", name="Sign in").click()
        page.wait_for_load_state("networkidle")
        first = page.evaluate(TOTALS)
        page.goto(f"{base}/")
        page.wait_for_load_state("networkidle")
        second = page.evaluate(TOTALS)
        cold.append(first["transfer"])
        decoded.append(first["decoded"])
        warm.append(second["transfer"])
        context.close()
    browser.close()


if __name__ == "__main__":
    main()
