"""The flagship in the browser: an FD-3 impact test with the isolators at 70 % (a UFF
file) is uploaded in the Condition view, its modes estimated (stabilisation chart, MAC
table) and identified, and the verdict reads the isolators at 70 %."""

import pytest
from playwright.sync_api import expect

from app.dynamics import apply_condition, load_preset
from app.dynamics.measurement import FD3_REFERENCES
from app.dynamics.simulate import impact_test_frfs
from app.dynamics.uff_io import frf_datasets, write_uff

from ..api.test_flagship import ACQUISITION, F_MAX, WORN
from .conftest import open_view, wait_chart

SLOW_MS = 300_000  # EMA and identification on a loaded 2-core machine: tens of seconds


@pytest.fixture(scope="module")
def worn_file(tmp_path_factory):
    worn = apply_condition(load_preset("fd3"), WORN)
    path = tmp_path_factory.mktemp("flagship") / "fd3-impact-isolators-70.uff"
    write_uff(path, frf_datasets(impact_test_frfs(worn, FD3_REFERENCES, ACQUISITION, F_MAX), True))
    return path


def test_upload_estimate_identify_in_the_browser(page, api, server, machine, worn_file):
    r = api.post(
        f"{server}/api/machines/{machine['id']}/snapshots",
        json={"label": "impact test, isolators suspect", "condition": {}},
    )
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    open_view(page, "condition")
    page.select_option("#ms-snapshot", str(sid))
    page.wait_for_selector("#ms-list li:has-text('no measurements')")
    page.set_input_files("#ms-files", str(worn_file))
    page.click("#ms-upload")
    page.wait_for_selector("#ms-list li:has-text('27 responses × 7 references')", timeout=SLOW_MS)
    page.click("#ms-estimate")
    page.wait_for_selector("#ms-modes tbody tr", timeout=SLOW_MS)
    wait_chart(page, "ms-chart", 2)  # stable and not stable poles
    # the MAC table: one row per estimated mode, each paired with a model mode
    rows = page.locator("#ms-modes tbody tr")
    assert rows.count() >= 6
    page.click("#ms-identify")
    verdict = page.locator("#id-verdicts li:has-text('isolator: stiffness')")
    verdict.wait_for(timeout=SLOW_MS)
    text = verdict.first.text_content()
    report = api.get(f"{server}/api/snapshots/{sid}").json()["identification"]
    iso = next(g for g in report["groups"] if g["group"] == "isolator")
    # the sentence agrees with the stored status: the estimate's shapes with the default
    # errors of hand-typed data (0.005 MAC) can fail the χ² test, and then no factor is a
    # confident answer and the sentence says so, still giving the fitted value
    if iso["stiffness_status"] == "identifiable":
        assert report["goodness_of_fit"]["acceptable"], report["goodness_of_fit"]
        figure = text.split("stiffness ")[1]
    else:
        assert text.split("stiffness ")[1].startswith("not identifiable"), text
        figure = text.split("fitted ")[1]
    # 70 % ± 2 %: the verdict's whole-percent figure is 68–72
    pct = int(figure.split("%")[0])
    assert 68 <= pct <= 72, text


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
