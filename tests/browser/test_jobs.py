"""A large machine's analysis in the browser: a job's progress bar moving, its result, and
its Cancel button.

The machine is FD-3 with six accessories bolted to its frame (9 bodies, 54 DOF, just under
the limits policy's MAX_COST_SWEEP for the zones: 54³ × 400 speeds × 3 orders = 1.9e8):
its resonance zones take about 3 s on an idle two-core machine (each speed a damped
eigenproblem), longer than the way a progress report travels to the page (the worker's
report at most every 0.25 s, the monitor's write every 0.25 s, the page's poll every
0.4 s), so the page must see the bar strictly between 0 and 1. The server sets
JOB_SYNC_MAX_COST to 5e6: both of the Operating view's analyses are jobs (FD-3's own
unbalance response, 3.5e6, would not be)."""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from ..live_server import live_server, seeded_with_key
from .conftest import signed_in_context, wait_ready, watch_errors

#: a job may queue behind another and a worker's start-up on a loaded machine, ms
SLOW_MS = 180_000
#: the resonance-zones job's bar (the view's unbalance response runs as a job beside it)
ZONES_JOB = '#jobs .job[aria-label^="resonance-zones"]'
#: accessories added to FD-3 (each on three mounts at non-collinear points: no free spin)
ACCESSORIES = 6


def with_accessories(fd3: dict[str, Any], count: int) -> dict[str, Any]:
    """FD-3 with ``count`` 15–22 kg accessories, each held to the frame by three mounts."""
    bodies, elements = list(fd3["bodies"]), list(fd3["elements"])
    mounts = [(0.0, 0.1, 0.0), (0.0, -0.05, 0.09), (0.05, -0.05, -0.09)]
    for i in range(count):
        name, at = f"accessory-{i + 1}", [0.5, -0.4 + 0.2 * i, 0.2]
        inertia = [[0.3, 0.0, 0.0], [0.0, 0.35, 0.0], [0.0, 0.0, 0.4]]
        bodies.append({"name": name, "mass": 15.0 + i, "inertia": inertia, "position": at})
        for j, offset in enumerate(mounts):
            point = [a + d for a, d in zip(at, offset, strict=True)]
            elements.append({
                "name": f"{name}-mount-{j + 1}", "body_a": name, "point_a": point,
                "body_b": "frame", "point_b": point,
                "stiffness": [2e6, 2e6, 3e6], "damping": [60.0, 60.0, 80.0],
            })  # fmt: skip
    return fd3 | {"bodies": bodies, "elements": elements}


@pytest.fixture(scope="module")
def job_server(tmp_path_factory) -> Iterator[tuple[str, str]]:
    """A server whose analyses above a cost of 5e6 answer 202 (FD-3's zones, 7e6; not its
    unbalance response, 3.5e6), and an admin key."""
    db: Path = tmp_path_factory.mktemp("ui-jobs") / "jobs.db"
    key = seeded_with_key(db, "admin", "browser job tests")
    with live_server(db, env={"JOB_SYNC_MAX_COST": "5e6"}) as srv:
        yield srv.base, key


@pytest.fixture
def job_page(browser, job_server, request):
    """A signed-in page on a fresh copy of the large machine (its zones not cached yet)."""
    base, key = job_server
    auth = {"Authorization": f"Bearer {key}"}
    fd3 = httpx.get(f"{base}/api/presets/fd3", headers=auth).json()
    name = f"FD-3 with accessories {time.monotonic_ns()}"
    fd3["bodies"][0]["mass"] *= 1 + (time.monotonic_ns() % 1000) * 1e-6  # its own cache key
    big = with_accessories(fd3, ACCESSORIES)
    r = httpx.post(f"{base}/api/machines", json=big | {"name": name}, headers=auth)
    assert r.status_code == 201, r.text
    context = signed_in_context(browser, base, key, viewport={"width": 1400, "height": 1000})
    pg = context.new_page()
    errors = watch_errors(pg)
    pg.goto(f"{base}/?machine={r.json()['id']}")
    wait_ready(pg, "editor")
    yield pg
    context.close()
    assert errors == []


def test_a_job_shows_progress_then_its_result(job_page):
    pg = job_page
    pg.click("nav [data-view=operating]")
    # the zones are a job on this server (the unbalance response, cheaper, is not)
    pg.wait_for_selector(f"{ZONES_JOB} progress.job-progress", timeout=SLOW_MS)
    assert pg.is_visible(f"{ZONES_JOB} .job-cancel")
    assert pg.get_attribute(f"{ZONES_JOB} progress", "max") == "1"
    # the bar moves: a value strictly inside (0, 1), with the sweep's message beside it
    seen = pg.wait_for_function(
        """job => {
            const bar = document.querySelector(`${job} progress`);
            const message = document.querySelector(`${job} .job-message`);
            return bar && bar.value > 0 && bar.value < 1
                && {value: bar.value, message: message.textContent};
        }""",
        arg=ZONES_JOB,
        timeout=SLOW_MS,
    ).json_value()
    assert 0 < seen["value"] < 1
    assert re.fullmatch(r"speed \d+ of \d+ \(\d+ rpm\)|zone edges", seen["message"]), seen
    pg.wait_for_selector("#view-operating[data-state=ready]", timeout=SLOW_MS)  # with the result …
    assert pg.locator("#op-zones tbody tr").count() >= 1  # … the zones table filled
    assert "resonance zone" in pg.text_content("#op-zones-verdict-text")
    assert pg.locator("#jobs .job").count() == 0  # and the bar is gone: no endless spinner


def test_cancel_stops_the_job_with_a_clear_message(job_page):
    pg = job_page
    pg.click("nav [data-view=operating]")
    pg.wait_for_selector(f"{ZONES_JOB} .job-cancel", timeout=SLOW_MS)
    pg.click(f"{ZONES_JOB} .job-cancel")
    pg.wait_for_selector("#message.error:has-text('cancelled')", timeout=SLOW_MS)
    assert "The resonance-zones analysis was cancelled." in pg.text_content("#message")
    pg.wait_for_function("() => !document.querySelector('#jobs .job')", timeout=SLOW_MS)
    assert pg.locator("#op-zones tbody tr").count() == 0
