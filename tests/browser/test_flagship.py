"""The flagship in the browser: the chain of the API's end-to-end test on an impact test
from the independent generator (tests/fd3_impact.py, not app.dynamics.simulate): FD-3
with the isolators at 75 % and the spindle bearings at 85 %: its long test (three
references, 2 % relative noise, 18 177 lines from 0.5 Hz, several seconds of estimate, so
the page is seen showing the stages), written as UFF58 by pyuff's own writer. Through the New
measurement wizard: snapshot and file in one step, the estimate as a job whose stages
the page shows, the stabilisation chart, identification, and the verdict; plus the
editor's measurement points and the mode view's drawing of them."""

import re

import pytest
from playwright.sync_api import expect

from tests import fd3_impact

from .conftest import LONG_CONDITION, open_view, wait_chart
from .test_wizard import axe_ready_page, axe_violations, store_new

SLOW_MS = 600_000  # the estimate of 3 × 27 FRFs on 18 177 lines on a loaded 2-core machine
TRUTH = {"rotor-bearing": 1.0} | LONG_CONDITION
#: how a group's sentence words each stiffness status (app/dynamics/identify.py)
STATED = {
    "identifiable": r"stiffness \d+(\.\d+)?%",
    "not identifiable": r"stiffness not identifiable",
    "not determined": r"stiffness not determined",
    "at bound": r"stiffness at the search bound",
}


@pytest.fixture
def axe_page(browser, server, admin_key, machine, request):
    with axe_ready_page(browser, server, admin_key, machine["id"], request.node.name) as pg:
        yield pg


@pytest.mark.slow
def test_impact_test_to_a_verdict_in_the_browser(axe_page, api, server, machine, long_impact_file):
    pg = axe_page
    open_view(pg, "condition")
    note = "three hammer references, 5+X, 11+Y and 1+Z"
    sid = store_new(pg, "impact test, isolators suspect", note, long_impact_file)
    expect(pg.locator("#ms-list li").first).to_contain_text("27 responses × 3 references")
    pg.fill("#ms-f-min", "0.5")
    pg.fill("#ms-order", str(fd3_impact.LONG_ORDER))
    pg.click("#ms-estimate")
    # the estimate's progress, in words, while identification waits for it
    stage = pg.locator("#ms-stage")
    expect(stage).to_contain_text(re.compile(r"band \d+ of \d+, model order \d+"), timeout=SLOW_MS)
    expect(pg.locator("#id-run")).to_be_disabled()
    expect(pg.locator("#ms-cancel")).to_be_enabled()
    progress = float(pg.locator("#ms-bar").evaluate("(el) => el.value"))
    assert 0 <= progress < 1
    pg.wait_for_selector("#ms-modes tbody tr", timeout=SLOW_MS)
    wait_chart(pg, "ms-chart", 2)  # stable and not stable poles, for review
    est = api.get(f"{server}/api/snapshots/{sid}/modal-estimate").json()
    assert est["band_hz"][0] == 0.5
    assert pg.locator("#ms-modes tbody tr").count() == len(est["modes"])
    # poles whose shape pairs with no model mode are shown apart, never as modes
    assert pg.locator("#ms-not-matched tbody tr").count() == len(est["not_matched"])
    assert axe_violations(pg) == []

    pg.click("#id-run")
    pg.wait_for_selector("#id-verdicts li", timeout=SLOW_MS)
    report = api.get(f"{server}/api/snapshots/{sid}").json()["identification"]
    shown = pg.locator("#id-verdicts li").all_text_contents()
    # the page shows the stored report's sentences, each agreeing with its status
    assert shown == [g["verdict"] for g in report["groups"]]
    groups = {g["group"]: g for g in report["groups"]}
    # no group confidently wrong: a confident factor's 95 % interval holds the truth
    wrong = [
        n
        for n, g in groups.items()
        if g["stiffness_status"] == "identifiable"
        and not g["stiffness_interval"][0] <= TRUTH[n] <= g["stiffness_interval"][1]
    ]
    assert wrong == [], report["groups"]
    # and each sentence states its group's stiffness status
    disagree = [
        g for g in groups.values() if not re.search(STATED[g["stiffness_status"]], g["verdict"])
    ]
    assert disagree == []
    # the bound on the isolators: 75 % ± 5 % (fitted, whether or not the χ² test
    # lets it be a confident answer), and the sentence gives that figure
    iso = groups["isolator"]
    assert iso["stiffness_factor"] == pytest.approx(0.75, abs=0.05)
    shown_pct = [float(n) for n in re.findall(r"(\d+(?:\.\d+)?)%", iso["verdict"])]
    assert any(abs(n - 100 * iso["stiffness_factor"]) <= 0.5 + 1e-9 for n in shown_pct), iso

    assert axe_violations(pg) == []


def test_editor_edits_measurement_points_with_errors_at_the_field(page, api, server, machine):
    """A duplicate node is refused at its field and nothing is saved; a new point with a
    changed coordinate is saved as typed."""
    page.get_by_label("measurement point 2 node").fill("1")
    page.click("#save")
    error = page.locator("#measurement_points .field-error")
    expect(error).to_contain_text("duplicate node 1")
    expect(page.get_by_label("measurement point 2 node")).to_have_attribute("aria-invalid", "true")
    page.get_by_label("measurement point 2 node").fill("2")
    page.click("#add-measurement-point")
    page.get_by_label("measurement point 10 point z, m").fill("0.125")
    page.get_by_label("measurement point 10 label").fill("motor foot")
    page.click("#save")
    expect(page.locator("#message")).to_contain_text("Saved revision 2")
    points = api.get(f"{server}/api/machines/{machine['id']}").json()["definition"]
    assert points["measurement_points"][9] == {
        "node": 23,
        "body": "frame",
        "point": [0.0, 0.0, 0.125],
        "label": "motor foot",
    }


def test_mode_view_draws_the_measurement_points(page):
    open_view(page, "modes")
    page.wait_for_function(
        "() => (document.getElementById('mode-chart')?.data || [])"
        ".some((t) => t.name === 'measurement points (node)' && t.text[5] === '11 spindle nose')"
    )
