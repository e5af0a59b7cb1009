"""The front end in a real Chromium (Playwright), against the real server."""

from __future__ import annotations

import re

import pytest
from playwright.sync_api import expect

from app.dynamics.golden import fd3_paper

from .conftest import ARTIFACTS, STIFFNESS_70, open_view, wait_chart, wait_ready, wait_title


def _modes(page) -> None:
    open_view(page, "modes")


def _elastic_frequencies(page) -> list[float]:
    cells = page.locator("#modes-table tbody tr:not(.rigid) td:nth-child(2)").all_inner_texts()
    return [float(c) for c in cells]


def test_fd3_is_listed_and_the_modal_analysis_shows_its_modes(page, machine):
    options = page.locator("#machine-select option").all_inner_texts()
    assert "FD-3" in options and machine["name"] in options
    _modes(page)
    freqs = _elastic_frequencies(page)
    assert len(freqs) == 16
    # the paper's first elastic frequency, printed to 0.01 Hz
    assert freqs[0] == pytest.approx(fd3_paper()["natural_frequencies_hz"][0], abs=0.005)
    assert page.locator("#modes-table tbody tr.rigid").count() == 2
    # each rigid-body mode says why it is free (the rotors spin on their bearings)
    expect(page.locator("#modes-table tbody tr.rigid").first).to_contain_text(
        "free motion: rotor.rz: no element resists rotation about z"
    )
    expect(page.locator("#modes-summary")).to_contain_text("2 rigid-body")
    # the frequency chart is drawn, with the paper's method one click away
    wait_chart(page, "frequency-chart", 2)
    page.select_option("#method", "paper")
    wait_title(page, "frequency-chart", "paper")


def test_editing_kz_saves_a_revision_and_changes_the_frequencies(page, server, machine, api):
    # the editor says what an element is: a translational spring unless rotational stiffness
    expect(page.locator("#elements-note")).to_contain_text("translational spring-damper")
    _modes(page)
    before = _elastic_frequencies(page)
    open_view(page, "editor")
    kz = page.get_by_label("element 1 stiffness z, N/m")
    kz.fill("400000")
    page.click("#save")
    expect(page.locator("#message")).to_contain_text("Saved revision 2")
    expect(page.locator("#machine-meta")).to_have_text("revision 2")
    _modes(page)
    expect(page.locator("#view-modes")).to_have_attribute("data-for", f"{machine['id']}:2")
    after = _elastic_frequencies(page)
    assert after != before and min(after) <= min(before)
    page.reload()
    wait_ready(page, "modes")  # the URL kept the view
    open_view(page, "editor")
    expect(page.get_by_label("element 1 stiffness z, N/m")).to_have_value("400000")
    assert api.get(f"{server}/api/machines/{machine['id']}").json()["revision"] == 2


def test_a_negative_mass_is_refused_at_its_field(page, server, machine, api):
    mass = page.get_by_label("body 2 mass, kg")
    mass.fill("-3")
    page.click("#save")
    error = page.locator("#bodies .field-error")
    expect(error).to_have_text("must be > 0")
    expect(mass).to_have_attribute("aria-invalid", "true")
    expect(page.locator("#editor-errors p")).to_have_text(
        "Not saved: 1 problem(s) — see the marked fields."
    )
    # and listed by row, as the table numbers them, with the server's hint
    expect(page.locator("#editor-problems li")).to_have_text(
        "Bodies, row 2, mass: must be > 0 — a rigid body needs a positive mass, in kg"
    )
    stored = api.get(f"{server}/api/machines/{machine['id']}").json()
    assert stored["revision"] == 1 and stored["definition"]["bodies"][1]["mass"] == 11.123


def test_a_second_editor_in_between_gives_the_conflict(page, server, machine, api):
    url = f"{server}/api/machines/{machine['id']}"
    current = api.get(url)
    theirs = current.json()["definition"]
    theirs["bodies"][0]["mass"] = 400.0
    r = api.put(url, json=theirs, headers={"If-Match": current.headers["etag"]})
    assert r.status_code == 200  # someone else saved revision 2
    page.get_by_label("element 2 stiffness x, N/m").fill("300000")
    page.click("#save")
    expect(page.locator("#editor-conflict")).to_contain_text("Conflict: revision 2")
    assert api.get(url).json()["revision"] == 2  # nothing of ours was saved
    page.click("#conflict-overwrite")  # knowingly
    expect(page.locator("#message")).to_contain_text("Saved revision 3")
    saved = api.get(url).json()["definition"]
    # overwrite: our whole form wins, their mass edit is replaced knowingly
    assert saved["elements"][1]["stiffness"][0] == 300000 and saved["bodies"][0]["mass"] == 391.52


def test_reload_after_a_conflict_takes_their_revision(page, server, machine, api):
    url = f"{server}/api/machines/{machine['id']}"
    current = api.get(url)
    theirs = current.json()["definition"] | {"description": "theirs"}
    api.put(url, json=theirs, headers={"If-Match": current.headers["etag"]})
    page.get_by_label("body 1 mass, kg").fill("1000")
    page.click("#save")
    page.click("#conflict-reload")
    expect(page.locator("#machine-description")).to_have_value("theirs")
    expect(page.get_by_label("body 1 mass, kg")).to_have_value("391.52")


def test_mode_viewer_animates(page):
    _modes(page)
    frames = page.evaluate("document.getElementById('mode-chart')._transitionData._frames.length")
    assert frames == 24
    page.select_option("#mode-index", "6")
    wait_title(page, "mode-chart", "mode 6")
    x0 = page.evaluate("JSON.stringify(document.getElementById('mode-chart').data[2].x)")
    page.click("#mode-play")
    page.wait_for_function(
        f"() => JSON.stringify(document.getElementById('mode-chart').data[2].x) !== {x0!r}",
        timeout=10_000,
    )
    page.click("#mode-pause")
    expect(page.locator("#mode-chart")).to_have_attribute("data-playing", "false")
    energy = page.evaluate("document.getElementById('energy-chart').data[0].x")
    assert energy == ["frame", "spindle", "rotor"]
    page.fill("#mode-scale", "5")
    page.dispatch_event("#mode-scale", "change")
    wait_title(page, "mode-chart", "× 5")


def test_response_chart_draws_the_chosen_dofs(page):
    open_view(page, "response")
    page.fill("#samples", "501")
    page.click("#run-response")
    wait_chart(page, "response-chart")
    names = page.evaluate("document.getElementById('response-chart').data.map(t => t.name)")
    shown = [n for n in names if not n.endswith("envelope")]
    assert shown == [f"frame.{d}" for d in ("x", "y", "z", "rx", "ry", "rz")]
    assert sum(n.endswith("envelope") for n in names) == 6
    title = page.evaluate("document.getElementById('response-chart').layout.title.text")
    assert "envelope of the dominant mode" in title


def test_snapshots_compare(page):
    open_view(page, "snapshots")
    for label, pct in (("isolators 70 %", "70"), ("isolators 50 %", "50")):
        page.fill("#snap-label", label)
        for i in range(1, 5):
            page.get_by_label(f"isolator-{i} stiffness, %").fill(pct)
        page.click("#snap-create")
        expect(page.locator("#snap-list tbody")).to_contain_text(label)
    boxes = page.locator("#snap-list tbody input[type=checkbox]")
    boxes.nth(0).check()
    boxes.nth(1).check()
    page.click("#snap-compare")
    rows = page.locator("#shift-table tbody tr")
    expect(rows).to_have_count(16)
    first_shift = float(rows.nth(0).locator("td").nth(5).inner_text())
    assert first_shift < 0  # softer isolators: the lowest mode drops
    wait_chart(page, "compare-chart")
    page.locator("#snap-list tbody tr").first.get_by_role("button", name="Open").click()
    expect(page.locator("#snap-detail")).to_contain_text("Snapshot 'isolators")


def test_history_restore_and_machine_actions(page, server, machine, api):
    page.get_by_label("body 1 mass, kg").fill("395")
    page.click("#save")
    expect(page.locator("#machine-meta")).to_have_text("revision 2")
    open_view(page, "history")
    expect(page.locator("#revisions tbody tr")).to_have_count(2)
    page.locator("#revisions tbody tr").nth(1).get_by_role("button", name="Restore").click()
    expect(page.locator("#message")).to_contain_text("Restored revision 1 as revision 3")
    stored = api.get(f"{server}/api/machines/{machine['id']}").json()
    assert stored["definition"]["bodies"][0]["mass"] == 391.52
    # copy, rename, delete through the dialogs
    page.click("#copy-machine")
    page.fill("#dlg-name", f"{machine['name']} copy")
    page.click("#dialog-ok")
    expect(page.locator("#message")).to_contain_text("Copied to")
    page.click("#rename-machine")
    page.fill("#dlg-name", f"{machine['name']} renamed copy")
    page.click("#dialog-ok")
    expect(page.locator("#message")).to_contain_text("Renamed to")
    page.click("#delete-machine")
    page.click("#dialog-ok")
    expect(page.locator("#message")).to_contain_text("Deleted")
    names = [m["name"] for m in api.get(f"{server}/api/machines").json()]
    assert f"{machine['name']} renamed copy" not in names and machine["name"] in names


def test_new_machine_from_preset_and_keyboard_tabs(page):
    page.click("#new-machine")
    page.fill("#dlg-name", "FD-3 from the preset")
    page.keyboard.press("Enter")
    expect(page.locator("#message")).to_contain_text("Created 'FD-3 from the preset'")
    page.locator("nav [data-view=modes]").focus()
    page.keyboard.press("Enter")
    wait_ready(page, "modes")
    assert re.search(r"revision 1", page.inner_text("#machine-meta"))
    ARTIFACTS.mkdir(exist_ok=True)


def test_condition_view_compares_and_identifies(page, server, machine, api):
    mid = machine["id"]
    worn = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
    for label, cond in (("as new", {}), ("worn isolators", worn)):
        r = api.post(
            f"{server}/api/machines/{mid}/snapshots", json={"label": label, "condition": cond}
        )
        assert r.status_code == 201
    worn_snap = r.json()
    freqs = [m["natural_frequency_hz"] for m in worn_snap["results"]["damped_modes"]]
    open_view(page, "condition")
    wait_chart(page, "trend-chart")
    page.select_option("#cmp-a", "")  # the baseline
    page.select_option("#cmp-b", str(worn_snap["id"]))
    page.click("#cmp-run")
    rows = page.locator("#cmp-table tbody tr")
    expect(rows).to_have_count(16)
    assert float(rows.nth(0).locator("td").nth(5).inner_text()) < -10
    wait_chart(page, "mac-chart")
    # paste the measurement as CSV, identify, save the identified state
    page.select_option("#id-snapshot", str(worn_snap["id"]))
    page.fill("#id-csv", "frequency_hz\n" + "\n".join(f"{f:.4f}" for f in freqs))
    page.fill("#id-save", "identified state")
    page.click("#id-run")
    expect(page.locator("#id-verdicts li").first).to_contain_text(STIFFNESS_70)
    expect(page.locator("#id-residuals tbody tr")).to_have_count(16)
    wait_chart(page, "id-chart", 3)
    expect(page.locator("#message")).to_contain_text("saved as snapshot")
    snaps = api.get(f"{server}/api/machines/{mid}/snapshots").json()
    assert [s["label"] for s in snaps][-1] == "identified state"


def test_operating_speeds_view(page):
    page.click("nav [data-view=operating]")
    page.wait_for_selector("#view-operating[data-state=ready]", timeout=60_000)
    for chart in ("op-campbell", "op-frf", "op-unbalance"):
        wait_chart(page, chart)
    expect(page.locator("#op-zones tbody tr").first).to_be_visible()
    expect(page.locator("#op-zones-verdict-text")).to_contain_text("rpm")
    # move the nominal speed: the marker follows at once, the server's verdict on release
    page.fill("#op-nominal", "1000")
    page.dispatch_event("#op-nominal", "input")
    page.dispatch_event("#op-nominal", "change")
    # the server judges the new speed (a zones analysis: seconds on a loaded machine)
    expect(page.locator("#op-zones-verdict-text")).to_contain_text(
        "nominal 1000 rpm", timeout=60_000
    )
    shapes = page.evaluate(
        "document.getElementById('op-unbalance').layout.shapes"
        ".filter(s => s.name === 'nominal').map(s => s.x0)"
    )
    assert shapes == [1000]
    unb = page.evaluate("document.getElementById('op-unbalance').data.map(t => t.name)")
    assert any(n.startswith("spindle centre") for n in unb)
