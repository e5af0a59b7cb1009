"""The fleet overview: the landing page, one row per machine with its status and reasons,
sorting and filtering, one click to open a machine, and no serious axe violation."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from playwright.sync_api import expect

from app.dynamics.measurement import Channel
from app.dynamics.uff_io import TimeRecord, time_csv

from .conftest import sign_in, wait_ready

AXE = Path(__file__).resolve().parents[2] / "node_modules" / "axe-core" / "axe.min.js"


def _machine(server, api, name):
    fd3 = api.get(f"{server}/api/presets/fd3").json()
    r = api.post(f"{server}/api/machines", json=fd3 | {"name": name})
    assert r.status_code == 201, r.text
    return r.json()["id"]


def _running(server, api, mid, rms_mm_s):
    """A snapshot of the machine with a velocity sine at the frame's centre (1+X)."""
    sid = api.post(
        f"{server}/api/machines/{mid}/snapshots", json={"label": "run", "condition": {}}
    ).json()["id"]
    fs, n = 2560.0, 2560 * 2
    v = math.sqrt(2) * rms_mm_s * 1e-3 * np.sin(2 * math.pi * 50 * np.arange(n) / fs)
    text = time_csv([TimeRecord(Channel(1, 1), "velocity", 1 / fs, v)])
    r = api.post(
        f"{server}/api/snapshots/{sid}/running",
        files=[("files", ("run.csv", text.encode(), "text/csv"))],
        data={"speed_rpm": "2850"},
    )
    assert r.status_code == 201, r.text


def test_fleet_lists_sorts_filters_and_opens_a_machine(browser, server, admin_key, api):
    tag = f"fleet {time.monotonic_ns()}"
    bad = _machine(server, api, f"{tag} bad")
    good = _machine(server, api, f"{tag} good")
    _running(server, api, bad, 6.0)  # zone D: alarm
    _running(server, api, good, 1.0)  # zone B: ok
    context = browser.new_context(viewport={"width": 1280, "height": 900}, bypass_csp=True)
    pg = context.new_page()
    try:
        sign_in(pg, server, admin_key)
        wait_ready(pg, "fleet")  # the landing page
        expect(pg.locator("#tab-fleet")).to_have_attribute("aria-selected", "true")
        # tiles above the table: the count of each status over the whole fleet
        fleet = api.get(f"{server}/api/fleet").json()
        for s in ("alarm", "warning", "ok"):
            n = sum(r["status"] == s for r in fleet)
            expect(pg.locator(f"#fleet-tiles [data-status={s}]")).to_have_text(f"{n} {s}")
        assert sum(r["status"] == "alarm" for r in fleet) >= 1  # the bad machine
        pg.fill("#fleet-text", tag)
        rows = pg.locator("#fleet tbody tr")
        expect(rows).to_have_count(2)
        # worst first by default
        expect(rows.nth(0)).to_have_attribute("data-machine", str(bad))
        bad_row = pg.locator(f"#fleet tr[data-machine='{bad}']")
        expect(bad_row.locator(".status")).to_have_text("alarm")
        expect(bad_row).to_contain_text("6.00 mm/s RMS")
        expect(bad_row.locator("td").nth(3)).to_have_text("D")
        good_row = pg.locator(f"#fleet tr[data-machine='{good}']")
        expect(good_row.locator(".status")).to_have_text("ok")
        # measured but never identified: worn elements unknown, not "none found"
        expect(good_row.locator("td").nth(4)).to_have_text("not identified yet")
        # sort by name: ascending, bad before good; again: descending
        pg.click("button[data-sort=name]")
        expect(pg.locator("th:has(button[data-sort=name])")).to_have_attribute(
            "aria-sort", "ascending"
        )
        expect(rows.nth(0)).to_have_attribute("data-machine", str(bad))
        pg.click("button[data-sort=name]")
        expect(rows.nth(0)).to_have_attribute("data-machine", str(good))
        # filter by status
        pg.select_option("#fleet-status", "ok")
        expect(rows).to_have_count(1)
        expect(rows.nth(0)).to_have_attribute("data-machine", str(good))
        pg.select_option("#fleet-status", "alarm")
        expect(rows).to_have_count(1)
        expect(pg.locator("#fleet-count")).to_contain_text("1 of")
        # a tile filters by its status, and again shows all
        pg.click("#fleet-tiles [data-status=ok]")
        expect(pg.locator("#fleet-status")).to_have_value("ok")
        expect(rows).to_have_count(1)
        expect(rows.nth(0)).to_have_attribute("data-machine", str(good))
        pg.click("#fleet-tiles [data-status=ok]")
        expect(pg.locator("#fleet-status")).to_have_value("all")
        expect(rows).to_have_count(2)
        pg.select_option("#fleet-status", "alarm")
        # accessibility of the fleet view
        pg.add_script_tag(path=str(AXE))
        violations = pg.evaluate(
            """async () => (await axe.run(document, {resultTypes: ['violations']}))
               .violations.filter(v => ['serious', 'critical'].includes(v.impact))
               .map(v => `${v.id}: ${v.nodes.slice(0, 3).map(n => n.target).join(' | ')}`)"""
        )
        assert violations == []
        # one click opens the machine's condition view
        with pg.expect_navigation():
            pg.click(f"#fleet tr[data-machine='{bad}'] a")
        wait_ready(pg, "condition")
        expect(pg.locator("#machine-select")).to_have_value(str(bad))
        assert f"machine={bad}" in pg.url and "view=condition" in pg.url
    finally:
        context.close()
