"""The editor covers the whole definition and edits it in place (real Chromium, real server)."""

from __future__ import annotations

import copy
import math
import time

import pytest
from playwright.sync_api import expect

from app.dynamics import preset_dict

from .conftest import open_view, wait_ready

#: the admin-keyed HTTP client of the module's tests (set by the autouse fixture below)
_API = {}


@pytest.fixture(autouse=True)
def _client(api):
    _API["client"] = api


def _stored(server, mid) -> dict:
    return _API["client"].get(f"{server}/api/machines/{mid}").json()


def _save(page, revision: int) -> None:
    page.click("#save")
    expect(page.locator("#message")).to_contain_text(f"Saved revision {revision}")


def test_one_field_changed_every_other_field_unchanged(page, server, machine):
    before = _stored(server, machine["id"])["definition"]
    assert before["rotors"]  # FD-3 with its rotors: the defect was losing them
    page.get_by_label("body 1 mass, kg").fill("400")
    _save(page, 2)
    after = _stored(server, machine["id"])["definition"]
    expected = copy.deepcopy(before)
    expected["bodies"][0]["mass"] = 400.0
    assert after == expected  # deep-equal: rotors, description, every other field kept


def test_a_field_the_editor_does_not_show_survives(page, server, machine):
    # an element to the ground without point_b (left out: the core's default) stays so
    url = f"{server}/api/machines/{machine['id']}"
    api = _API["client"]
    current = api.get(url)
    d = current.json()["definition"]
    del d["elements"][0]["point_b"]
    del d["rotors"][0]["axis"]
    r = api.put(url, json=d, headers={"If-Match": current.headers["etag"]})
    assert r.status_code == 200
    page.reload()
    wait_ready(page, "editor")
    page.get_by_label("element 2 damping x, N·s/m").fill("1000")
    _save(page, 3)
    after = _stored(server, machine["id"])["definition"]
    d["elements"][1]["damping"][0] = 1000.0
    assert after == d and "point_b" not in after["elements"][0]


@pytest.fixture
def bare(server, api) -> dict:
    """FD-3 without its rotors."""
    d = preset_dict("fd3")
    del d["rotors"]
    r = api.post(f"{server}/api/machines", json=d | {"name": f"FD-3 bare {time.monotonic_ns()}"})
    assert r.status_code == 201
    return r.json()


def test_add_a_rotor_tie_another_and_the_operating_view_uses_them(page, server, bare):
    page.goto(f"{server}/?machine={bare['id']}")
    wait_ready(page, "editor")
    open_view(page, "operating")
    expect(page.locator("#op-none")).to_be_visible()
    open_view(page, "editor")
    # the motor's rotor with its own speed range; unbalance from balance grade G6.3
    page.click("#add-rotor")
    page.get_by_label("rotor 1 body", exact=True).select_option("rotor")
    page.get_by_label("rotor 1 speed min, rpm").fill("0")
    page.get_by_label("rotor 1 speed nominal, rpm").fill("2850")
    page.get_by_label("rotor 1 speed max, rpm").fill("3000")
    page.get_by_label("rotor 1 unbalance from balance grade").click()
    page.fill("#dlg-grade", "6.3")
    page.click("#dialog-ok")
    unbalance = page.get_by_label("rotor 1 unbalance, kg·m")
    expect(unbalance).not_to_have_value("0")
    # the spindle tied to it by the belt, a 4-knife cutter 0.15 m above its centre
    page.click("#add-rotor")
    page.get_by_label("rotor 2 body", exact=True).select_option("spindle")
    expect(page.get_by_label("rotor 2 speed", exact=True)).to_have_value("tied_to")
    expect(page.get_by_label("rotor 2 tied to body")).to_have_value("rotor")
    page.get_by_label("rotor 2 tied to ratio").fill("2.105")
    page.get_by_label("rotor 2 orders, × speed").fill("1, 4")
    page.get_by_label("rotor 2 unbalance point z, m").fill("0.15")
    page.get_by_label("rotor 2 unbalance from balance grade").click()
    page.fill("#dlg-grade", "6.3")
    page.click("#dialog-ok")
    _save(page, 2)
    rotors = _stored(server, bare["id"])["definition"]["rotors"]
    masses = {b["name"]: b["mass"] for b in preset_dict("fd3")["bodies"]}
    omega = 2 * math.pi * 2850 / 60
    # U = G·m/Ω (G in m/s): the helper's value to rounding (1e-12), and the preset's
    # stated G6.3 unbalances (3 significant digits) within 0.5 %
    assert rotors[0]["unbalance_kg_m"] == pytest.approx(6.3e-3 * masses["rotor"] / omega, rel=1e-12)
    assert rotors[1]["unbalance_kg_m"] == pytest.approx(
        6.3e-3 * masses["spindle"] / (2.105 * omega), rel=1e-12
    )
    fd3_rotors = preset_dict("fd3")["rotors"]
    for ours, preset in zip(rotors, fd3_rotors, strict=True):
        assert ours["unbalance_kg_m"] == pytest.approx(preset["unbalance_kg_m"], rel=5e-3)
    assert rotors[0]["speed_rpm"] == {"min": 0, "nominal": 2850, "max": 3000}
    assert rotors[1]["tied_to"] == {"body": "rotor", "ratio": 2.105}
    assert rotors[1]["orders"] == [1, 4] and rotors[1]["unbalance_point"] == [0, 0, 0.15]
    # the Operating speeds view analyses them: the spindle's orders give zones
    page.click("nav [data-view=operating]")
    page.wait_for_selector("#view-operating[data-state=ready]", timeout=60_000)
    expect(page.locator("#op-nominal-value")).to_have_text("2850")
    zones = page.locator("#op-zones tbody tr")
    expect(zones.first).to_be_visible()
    assert any("spindle" in row for row in zones.all_inner_texts())
    expect(page.locator("#op-zones-verdict-text")).to_contain_text("rpm")


def test_a_rotor_error_appears_at_its_field(page, server, machine):
    page.get_by_label("rotor 1 speed nominal, rpm").fill("5000")  # above max 3000
    page.click("#save")
    error = page.locator("#rotors .field-error")
    expect(error).to_have_text("needs min <= nominal <= max and max > 0")
    expect(page.get_by_label("rotor 1 speed max, rpm")).to_have_attribute("aria-invalid", "true")
    assert _stored(server, machine["id"])["revision"] == 1


def test_bulk_scale_the_isolators_to_70_percent(page, server, machine):
    before = _stored(server, machine["id"])["definition"]
    for i in range(1, 5):
        page.get_by_label(f"select element {i}", exact=True).check()
    page.fill("#bulk-percent", "70")
    page.click("#bulk-apply")
    expect(page.get_by_label("element 1 stiffness z, N/m")).to_have_value("560000")
    _save(page, 2)
    after = _stored(server, machine["id"])["definition"]
    for i, (old, new) in enumerate(zip(before["elements"], after["elements"], strict=True)):
        factor = 0.7 if i < 4 else 1.0
        # the editor keeps 12 significant digits of a scaled value: rel 1e-12
        assert new["stiffness"] == pytest.approx([k * factor for k in old["stiffness"]], rel=1e-12)
        assert new["damping"] == old["damping"]  # damping was not ticked
    rest = lambda d: {**d, "elements": [{**e, "stiffness": None} for e in d["elements"]]}  # noqa: E731
    assert rest(after) == rest(before)


def test_copy_and_reorder_rows(page, server, machine):
    page.get_by_label("copy element 1").click()
    expect(page.get_by_label("element 2 name")).to_have_value("isolator-1 copy")
    page.get_by_label("move element 2 down").click()
    expect(page.get_by_label("element 3 name")).to_have_value("isolator-1 copy")
    page.get_by_label("move body 3 up").click()
    _save(page, 2)
    after = _stored(server, machine["id"])["definition"]
    names = [e["name"] for e in after["elements"]]
    assert names[:4] == ["isolator-1", "isolator-2", "isolator-1 copy", "isolator-3"]
    assert after["elements"][2] == after["elements"][0] | {"name": "isolator-1 copy"}
    assert [b["name"] for b in after["bodies"]] == ["frame", "rotor", "spindle"]


def test_unsaved_edits_warn_before_switching_machine_and_survive_tabs(page, server, machine):
    mass = page.get_by_label("body 1 mass, kg")
    mass.fill("999")
    open_view(page, "modes")
    open_view(page, "editor")
    expect(mass).to_have_value("999")  # switching tabs keeps them
    dialogs = []

    def dismiss(d):
        dialogs.append((d.type, d.message))
        d.dismiss()

    page.once("dialog", dismiss)
    page.select_option("#machine-select", label="FD-3")
    page.wait_for_function(
        "() => document.getElementById('machine-select').selectedOptions[0].text !== 'FD-3'"
    )
    assert dialogs and dialogs[0][0] == "confirm" and "unsaved edits" in dialogs[0][1]
    expect(mass).to_have_value("999")  # stayed, edits kept
    page.once("dialog", lambda d: d.accept())
    page.select_option("#machine-select", label="FD-3")
    expect(page.locator("#machine-name")).to_have_value("FD-3")
    expect(page.get_by_label("body 1 mass, kg")).to_have_value("391.52")


def test_revision_comment_and_diff_view(page, server, machine):
    page.get_by_label("element 1 stiffness z, N/m").fill("560000")
    page.fill("#revision-comment", "replaced isolators after inspection")
    _save(page, 2)
    revisions = _API["client"].get(f"{server}/api/machines/{machine['id']}/revisions").json()
    assert revisions[-1]["comment"] == "replaced isolators after inspection"
    open_view(page, "history")
    expect(page.locator("#revisions tbody tr").first.locator("td.comment")).to_have_text(
        "replaced isolators after inspection"
    )
    page.click("#diff-run")
    expect(page.locator("#diff-changes li")).to_have_text(
        ["element 'isolator-1' stiffness z: 800000 → 560000 N/m"]
    )
    expect(page.locator("#diff-shift tbody tr")).to_have_count(16)
    # restore stays possible
    page.locator("#revisions tbody tr").nth(1).get_by_role("button", name="Restore").click()
    expect(page.locator("#message")).to_contain_text("Restored revision 1 as revision 3")
    assert _stored(server, machine["id"])["definition"]["elements"][0]["stiffness"][2] == 800000


def test_reloading_with_unsaved_edits_asks_first(page, server, machine):
    page.get_by_label("body 1 mass, kg").fill("999")
    dialogs = []

    def accept(d):
        dialogs.append(d.type)
        d.accept()

    page.once("dialog", accept)
    page.reload()
    wait_ready(page, "editor")
    assert dialogs == ["beforeunload"]
    expect(page.get_by_label("body 1 mass, kg")).to_have_value("391.52")  # left: edits gone
    # without edits, no question
    page.reload()
    wait_ready(page, "editor")
    assert dialogs == ["beforeunload"]


@pytest.mark.parametrize("grade", ["2.5", "16", "1e2"])
def test_balance_grades_and_engineering_numbers_are_accepted(page, server, machine, grade):
    """The grade dialog takes any real G (standard grades G2.5 and G16, not steps of 1 from
    6.3) and a stiffness field takes the engineering form 1e8; both are saved as typed."""
    page.get_by_label("rotor 1 unbalance from balance grade").click()
    page.fill("#dlg-grade", grade)
    page.click("#dialog-ok")
    expect(page.locator("#dialog")).not_to_be_visible()
    page.get_by_label("element 1 stiffness z, N/m").fill("1e8")
    _save(page, 2)
    d = _stored(server, machine["id"])["definition"]
    rotor = d["rotors"][0]
    mass = next(b["mass"] for b in d["bodies"] if b["name"] == rotor["body"])
    omega = 2 * math.pi * rotor["speed_rpm"]["nominal"] / 60
    # U = G·m/Ω with G in m/s, to rounding
    assert rotor["unbalance_kg_m"] == pytest.approx(float(grade) * 1e-3 * mass / omega, rel=1e-12)
    assert d["elements"][0]["stiffness"][2] == 1e8
    # shown in engineering form, the field wide enough for its whole value
    page.reload()
    field = page.get_by_label("element 1 stiffness z, N/m")
    expect(field).to_have_value("1e8")
    # the value's text, in the field's font, fits its width (a 20-digit value, too)
    fits = """(el) => { const c = document.createElement("canvas").getContext("2d");
        c.font = getComputedStyle(el).font;
        return c.measureText(el.value).width < el.clientWidth; }"""
    assert field.evaluate(fits)
    field.fill("12345678901234567890")
    assert field.evaluate(fits)
    unbalance = page.get_by_label("rotor 1 unbalance, kg·m")
    assert float(unbalance.input_value()) == rotor["unbalance_kg_m"]  # exactly, no digit lost
