"""Statics in the browser: each element's static sag beside its stiffness in the editor,
flagged against its limit only when over it; the forces into the floor in the Operating
view (real Chromium, real server)."""

from __future__ import annotations

from playwright.sync_api import expect

from .conftest import open_view, wait_chart


def _sag_cell(page, i: int):
    return page.locator(f"#elements td[data-sag-for='{i}']")


def test_editor_shows_each_sag_beside_its_stiffness_and_flags_it_over_the_limit(
    page, server, machine, api
):
    mid = machine["id"]
    static = api.post(f"{server}/api/machines/{mid}/static").json()
    iso1 = static["elements"][0]
    # the header cell right after "stiffness z"
    headers = page.locator("#elements thead th").all_inner_texts()
    at = headers.index("static sag, mm")
    assert headers[at - 1] == "stiffness z, N/m"
    expect(_sag_cell(page, 0)).to_have_text(f"{iso1['sag_m'] * 1e3:.3g}")
    expect(_sag_cell(page, 0)).not_to_have_class("sag nowrap over")
    expect(page.locator("#static-note")).to_contain_text("within its limit")
    # a limit below the sag: flagged once saved (the sag is the saved revision's)
    page.get_by_label("element 1 max sag, m").fill(str(iso1["sag_m"] / 2))
    # a bushing's rotational stiffness is a column of the editor like any other
    page.get_by_label("element 1 rot. stiffness x, N·m/rad").fill("2500")
    page.click("#save")
    expect(page.locator("#message")).to_contain_text("Saved revision 2")
    expect(_sag_cell(page, 0)).to_have_text(f"{iso1['sag_m'] * 1e3:.3g} ⚠")
    expect(_sag_cell(page, 0)).to_have_class("sag nowrap over")
    expect(page.locator("#static-note")).to_contain_text("1 of 8 elements sag beyond")
    expect(_sag_cell(page, 1)).to_have_text(f"{static['elements'][1]['sag_m'] * 1e3:.3g}")
    saved = api.get(f"{server}/api/machines/{mid}").json()["definition"]["elements"][0]
    assert saved["max_static_deflection_m"] == iso1["sag_m"] / 2
    assert saved["rotational_stiffness"] == [2500.0, 0.0, 0.0]


def test_editor_names_the_free_motion_when_there_is_no_equilibrium(page, server, machine, api):
    url = f"{server}/api/machines/{machine['id']}"
    current = api.get(url)
    d = current.json()["definition"]
    for e in d["elements"][:4]:
        e["stiffness"][2] = 0.0  # no isolator carries the weight
    r = api.put(url, json=d, headers={"If-Match": current.headers["etag"]})
    assert r.status_code == 200, r.text
    page.reload()
    page.wait_for_selector("#view-editor[data-state=ready]")
    expect(page.locator("#static-note")).to_contain_text("free motion of body")
    expect(_sag_cell(page, 0)).to_have_text("—")
    page.errors.clear()  # the 422 of the refused static analysis is the expected answer


def test_operating_view_charts_the_forces_into_the_floor(page, server, machine, api):
    open_view(page, "operating")
    wait_chart(page, "op-transmitted", 2)
    doc = api.post(
        f"{server}/api/machines/{machine['id']}/transmitted", json={"speeds": 200}
    ).json()
    expect(page.locator("#op-floor-summary")).to_contain_text("At the nominal 2850 rpm")
    expect(page.locator("#op-floor")).to_contain_text(f"{doc['nominal_transmissibility']:.3g}")
    names = page.evaluate("document.getElementById('op-transmitted').data.map(t => t.name)")
    assert "transmissibility" in names and "floor x, N" in names
    rects = page.evaluate(
        "document.getElementById('op-transmitted').layout.shapes"
        ".filter(s => s.type === 'rect').length"
    )
    assert rects >= 1  # the resonance zones shaded
    page.fill("#op-nominal", "1000")
    page.dispatch_event("#op-nominal", "input")
    marks = page.evaluate(
        "document.getElementById('op-transmitted').layout.shapes"
        ".filter(s => s.name === 'nominal').map(s => s.x0)"
    )
    assert marks == [1000]
