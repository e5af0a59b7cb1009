"""The New measurement wizard in the Condition view: a new snapshot (label, date, note) and
its UFF file in one step, the modal estimate as a job whose stages the page shows in words
with Cancel, the stabilisation chart for review, identification and the verdict; a step's
button disabled while the step before it runs; busy indicators over no control; the
downloads (UFF 58, CSV, JSON); and no serious axe-core violation in the wizard."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import expect

from app.dynamics import apply_condition, load_preset
from app.dynamics.measurement import FD3_REFERENCES
from app.dynamics.simulate import ImpactSettings, impact_test_frfs
from app.dynamics.uff_io import frf_datasets, read_measurement, write_uff
from tests import fd3_impact

from .conftest import ARTIFACTS, open_view, sign_in, wait_chart, wait_ready, watch_errors

AXE = Path(__file__).resolve().parents[2] / "node_modules" / "axe-core" / "axe.min.js"
SLOW_MS = 300_000  # EMA and identification on a loaded 2-core machine: tens of seconds
WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
#: a modest impact test (0.125 Hz lines to 150 Hz, one hit per reference): a quick estimate
QUICK = ImpactSettings(fs=320, oversample=2, duration_s=8, averages=1, noise=1e-4, seed=5)


def _uff(path: Path, settings: ImpactSettings, f_max: float) -> Path:
    worn = apply_condition(load_preset("fd3"), WORN)
    write_uff(path, frf_datasets(impact_test_frfs(worn, FD3_REFERENCES, settings, f_max), True))
    return path


@pytest.fixture(scope="module")
def quick_file(tmp_path_factory) -> Path:
    return _uff(tmp_path_factory.mktemp("wizard") / "fd3 impact.uff", QUICK, 150.0)


@contextmanager
def axe_ready_page(browser, server: str, key: str, machine_id: int, name: str) -> Iterator[Any]:
    """A signed-in page on a machine that may inject axe-core (CSP bypassed for this
    context only); a screenshot at the end, and console errors fail the test."""
    context = browser.new_context(viewport={"width": 1400, "height": 1000}, bypass_csp=True)
    # a page on a loaded 2-core machine (plotly.js is 4.8 MB) may take past the 30 s default
    context.set_default_navigation_timeout(120_000)
    pg = context.new_page()
    errors = watch_errors(pg)
    sign_in(pg, server, key)
    pg.goto(f"{server}/?machine={machine_id}")
    wait_ready(pg, "editor")
    try:
        yield pg
    finally:
        ARTIFACTS.mkdir(exist_ok=True)
        pg.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)
        context.close()
    assert errors == []


@pytest.fixture
def axe_page(browser, server, admin_key, machine, request) -> Iterator[Any]:
    with axe_ready_page(browser, server, admin_key, machine["id"], request.node.name) as pg:
        yield pg


def axe_violations(pg) -> list[str]:
    """The serious and critical axe-core violations of the page as it is now."""
    assert AXE.exists(), "axe-core missing: run `make test` (npm ci installs it)"
    pg.add_script_tag(path=str(AXE))
    found: list[str] = pg.evaluate(
        """async () => (await axe.run(document, {resultTypes: ['violations']}))
           .violations.filter(v => ['serious', 'critical'].includes(v.impact))
           .map(v => `${v.id}: ${v.nodes.slice(0, 3).map(n => n.target).join(' | ')}`)"""
    )
    return found


def uncovered(pg, selectors: list[str]) -> list[str]:
    """Those of ``selectors`` whose visible element is covered at its centre by another
    element (a busy indicator over a control): each must be the topmost there."""
    covered: list[str] = pg.evaluate(
        """(sels) => sels.filter((s) => {
             const el = document.querySelector(s);
             if (!el || !el.offsetParent) return false;
             el.scrollIntoView({ block: "center" });
             const r = el.getBoundingClientRect();
             const top = document.elementFromPoint(r.x + r.width / 2, r.y + r.height / 2);
             return !(top && (top === el || el.contains(top)));
           })""",
        selectors,
    )
    return covered


def store_new(pg, label: str, note: str, file: Path, day: str | None = None) -> int:
    """Step 1 of the wizard: a new snapshot with its file; its id once the list shows it."""
    pg.select_option("#id-snapshot", "new")
    pg.fill("#id-new-label", label)
    if day:
        pg.fill("#id-measured-at", day)
    pg.fill("#id-note", note)
    pg.set_input_files("#ms-files", str(file))
    pg.click("#ms-upload")
    expect(pg.locator("#ms-list a", has_text="UFF").first).to_be_visible(timeout=SLOW_MS)
    return int(pg.locator("#id-snapshot").input_value())


OCTETS = "application/octet-stream"
CONTROLS = ["#sign-out", "#machine-select", "#ms-upload", "#ms-estimate", "#ms-cancel", "#id-run"]


def _steps_disabled(pg) -> None:
    """While the estimate runs: the other steps' buttons and the snapshot are disabled."""
    for sel in ("#id-run", "#ms-upload", "#ms-estimate", "#id-snapshot"):
        expect(pg.locator(sel)).to_be_disabled()
    expect(pg.locator("#ms-cancel")).to_be_enabled()


@pytest.mark.slow
def test_the_wizard_from_a_uff_file_to_a_verdict(axe_page, api, server, machine, quick_file):
    pg = axe_page
    mid = machine["id"]
    open_view(pg, "condition")
    # one place: the snapshot list offers a new snapshot, and there is no second flow
    expect(pg.locator("#id-snapshot option[value=new]")).to_have_text(
        "new snapshot (label, date and note below)"
    )
    expect(pg.locator("#view-condition h2", has_text="Identify the technical state")).to_have_count(
        0
    )
    store_new(pg, "June impact test", "isolators look flattened", quick_file, "2026-06-02")
    expect(pg.locator("#ms-list li").first).to_contain_text(
        "27 responses × 7 references", timeout=SLOW_MS
    )
    snaps = api.get(f"{server}/api/machines/{mid}/snapshots").json()
    made = next(s for s in snaps if s["label"] == "June impact test")
    assert made["taken_at"].startswith("2026-06-02") and made["notes"] == "isolators look flattened"
    sid = made["id"]
    expect(pg.locator("#id-snapshot")).to_have_value(str(sid))
    # the stored file downloads as UFF 58, read back with its 27 × 7 FRFs
    with pg.expect_download() as dl:
        pg.click("#ms-list a:has-text('UFF')")
    assert dl.value.suggested_filename == "fd3-impact.uff"
    _, frfs, _ = read_measurement(Path(dl.value.path()).read_bytes())
    assert frfs is not None and frfs.H.shape[:2] == (27, 7)

    pg.click("#ms-estimate")
    # the next step waits for this one (its stages in words: the cancel test, whose
    # estimate lasts long enough to be seen running; this one may end within a second)
    _steps_disabled(pg)
    pg.wait_for_selector("#ms-modes tbody tr", timeout=SLOW_MS)
    wait_chart(pg, "ms-chart", 2)  # the stabilisation chart: stable and not stable poles
    expect(pg.locator("#ms-progress")).to_be_hidden()
    expect(pg.locator("#id-run")).to_be_enabled()
    expect(pg.locator("#id-run")).to_have_text("Identify from the estimate")
    est = api.get(f"{server}/api/snapshots/{sid}/modal-estimate").json()
    assert pg.locator("#ms-modes tbody tr").count() == len(est["modes"]) >= 6
    with pg.expect_download() as dl:
        pg.click("#ms-result a:has-text('CSV')")
    assert dl.value.suggested_filename == f"modal-estimate-snapshot-{sid}.csv"
    lines = Path(dl.value.path()).read_text().splitlines()
    assert lines[0].startswith("mode,frequency_hz,damping_ratio")
    loose = [line for line in lines[1:] if line.startswith("not matched,")]
    assert len(loose) == len(est["not_matched"])  # the modes, then the not-matched poles
    assert len(lines) == 1 + len(est["modes"]) + len(loose)
    assert axe_violations(pg) == []  # the wizard with the estimate for review

    pg.click("#id-run")
    verdict = pg.locator("#id-verdicts li:has-text('isolator: stiffness')")
    verdict.wait_for(timeout=SLOW_MS)
    report = api.get(f"{server}/api/snapshots/{sid}").json()["identification"]
    iso = next(g for g in report["groups"] if g["group"] == "isolator")
    assert verdict.first.text_content() == iso["verdict"]  # the stored report's sentence
    with pg.expect_download() as dl:
        pg.click("#id-downloads a:has-text('JSON')")
    assert json.loads(Path(dl.value.path()).read_text())["groups"] == report["groups"]
    assert axe_violations(pg) == []  # the wizard with the verdict


@pytest.mark.slow
def test_cancel_stops_the_estimate_and_stores_nothing(page, api, server, machine, long_impact_file):
    r = api.post(
        f"{server}/api/machines/{machine['id']}/snapshots",
        json={"label": "impact test to cancel", "condition": {}},
    )
    sid = r.json()["id"]
    up = api.post(
        f"{server}/api/snapshots/{sid}/measurements",
        files=[
            (
                "files",
                (long_impact_file.name, long_impact_file.read_bytes(), "application/octet-stream"),
            )
        ],
    )
    assert up.status_code == 201, up.text
    open_view(page, "condition")
    page.select_option("#id-snapshot", str(sid))
    expect(page.locator("#ms-list li").first).to_contain_text("27 responses × 3 references")
    page.fill("#ms-order", str(fd3_impact.LONG_ORDER))
    page.click("#ms-estimate")
    _steps_disabled(page)
    # the estimate shows its stage in words, and no busy indicator covers a control
    expect(page.locator("#ms-stage")).to_contain_text("model order", timeout=SLOW_MS)
    expect(page.locator("#id-run")).to_be_disabled()
    assert uncovered(page, CONTROLS) == []
    page.click("#ms-cancel")
    expect(page.locator("#ms-estimate-feedback")).to_contain_text(
        "Cancelled: the estimate stopped", timeout=SLOW_MS
    )
    expect(page.locator("#ms-progress")).to_be_hidden()
    for sel in ("#id-run", "#ms-upload", "#ms-estimate"):
        expect(page.locator(sel)).to_be_enabled()
    expect(page.locator("#ms-cancel")).to_be_disabled()
    assert api.get(f"{server}/api/snapshots/{sid}/modal-estimate").status_code == 404
    assert api.get(f"{server}/api/snapshots/{sid}").json()["measured"] is None


def test_a_refused_file_of_a_new_snapshot_says_what_was_stored(
    page, api, server, machine, tmp_path
):
    bad = tmp_path / "not-a-measurement.csv"
    bad.write_text("speed,amplitude\n1,2\n")
    open_view(page, "condition")
    page.select_option("#id-snapshot", "new")
    page.fill("#id-new-label", "bad file")
    page.set_input_files("#ms-files", str(bad))
    page.click("#ms-upload")
    feedback = page.locator("#ms-upload-feedback")
    expect(feedback).to_contain_text("The snapshot was created, but its files were refused")
    expect(feedback).to_contain_text("frequency_hz")  # the API's rule, in words
    snaps = api.get(f"{server}/api/machines/{machine['id']}/snapshots").json()
    made = next(s for s in snaps if s["label"] == "bad file")
    # the created snapshot stays selected: corrected files go to it, not to a second one
    expect(page.locator("#id-snapshot")).to_have_value(str(made["id"]))
    assert api.get(f"{server}/api/snapshots/{made['id']}/measurements").json() == []
