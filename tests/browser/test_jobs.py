"""A long analysis in the browser: a job's progress bar, its result, and its Cancel button.

The server of these tests sets JOB_SYNC_MAX_COST between FD-3's unbalance response
(18³ × 200 speeds × 3 orders ≈ 3.5e6, synchronous) and its resonance zones (18³ × 400 × 3
≈ 7e6, a job): the Operating speeds view then runs its zones as a job, as a large
machine's would be."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from ..live_server import create_key, live_server
from .conftest import sign_in, wait_ready, watch_errors

#: a job may queue behind another and a worker's start-up on a loaded machine, ms
SLOW_MS = 180_000
#: the resonance-zones job's bar (the view's unbalance response runs as a job beside it)
ZONES_JOB = '#jobs .job[aria-label^="resonance-zones"]'


@pytest.fixture(scope="module")
def job_server(tmp_path_factory) -> Iterator[tuple[str, str]]:
    """A server whose analyses above a cost of 5e6 answer 202 (FD-3's zones, 7e6; not its
    unbalance response, 3.5e6), and an admin key."""
    db: Path = tmp_path_factory.mktemp("ui-jobs") / "jobs.db"
    key = create_key(db, "admin", "browser job tests")
    with live_server(db, env={"JOB_SYNC_MAX_COST": "5e6"}) as srv:
        yield srv.base, key


@pytest.fixture
def job_page(browser, job_server, request):
    """A signed-in page on a fresh FD-3 copy (its zones not cached yet)."""
    base, key = job_server
    auth = {"Authorization": f"Bearer {key}"}
    fd3 = httpx.get(f"{base}/api/presets/fd3", headers=auth).json()
    name = f"FD-3 job {time.monotonic_ns()}"
    fd3["bodies"][0]["mass"] *= 1 + (time.monotonic_ns() % 1000) * 1e-6  # its own cache key
    r = httpx.post(f"{base}/api/machines", json=fd3 | {"name": name}, headers=auth)
    assert r.status_code == 201, r.text
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    pg = context.new_page()
    errors = watch_errors(pg)
    sign_in(pg, base, key)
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
    # the bar is a fraction 0..1 (the values it moves through are checked at the API, in
    # tests/test_jobs.py: on a loaded machine this page may see the job only at 0 and done)
    assert pg.get_attribute(f"{ZONES_JOB} progress", "max") == "1"
    pg.wait_for_selector("#view-operating[data-state=ready]", timeout=SLOW_MS)  # with the result …
    assert pg.locator("#op-zones tbody tr").count() >= 1  # … the zones table filled
    assert "resonance zone" in pg.text_content("#op-verdict")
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
