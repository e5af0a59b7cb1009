"""A design from a template and from scratch in the browser: the engineer picks the
motor-and-pump template in New machine…, sets the motor's mass and inertia with the body's
"shape…" helper and the pump's feet with "mounts…", saves, and the stored machine has the
template's bodies, the helper's inertia (against the closed form) and the new points; a
blank machine starts as the bundled one and takes a cylinder's inertia; the dialogs pass
axe (no serious or critical violation)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from playwright.sync_api import expect

from app.dynamics import preset_dict

from .conftest import ARTIFACTS, signed_in_context, wait_ready, watch_errors
from .test_navigation import AXE


def _axe_dialog(page) -> list[str]:
    """Serious and critical axe-core violations in the open dialog."""
    page.wait_for_selector("#dialog[open]")
    return page.evaluate(
        """async () => (await axe.run('#dialog', {resultTypes: ['violations']}))
           .violations.filter(v => ['serious', 'critical'].includes(v.impact))
           .map(v => `${v.id}: ${v.nodes.slice(0, 3).map(n => n.target).join(' | ')}`)"""
    )


@pytest.fixture
def axe_page(browser, server, admin_key, machine, request):
    """A signed-in page (CSP bypassed, for injecting axe-core) on a fresh FD-3."""
    context = signed_in_context(
        browser, server, admin_key, viewport={"width": 1400, "height": 1000}, bypass_csp=True
    )
    page = context.new_page()
    errors = watch_errors(page)
    page.goto(f"{server}/?machine={machine['id']}")
    wait_ready(page, "editor")
    page.add_script_tag(path=str(AXE))
    yield page
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{request.node.name}.png"), full_page=True)
    context.close()
    assert [e for e in errors if "422" not in e] == []  # the refused helper input below


def _create(page, preset: str, suggested: str, axe: bool = True) -> str:
    """New machine… from ``preset``, under a unique name; axe on its dialog (``axe``)."""
    page.click("#new-machine")
    page.wait_for_selector("#dialog[open]")
    found = _axe_dialog(page) if axe else []
    page.select_option("#dlg-preset", preset)
    expect(page.locator("#dlg-name")).to_have_value(suggested)  # the name follows the pick
    name = f"{suggested} {time.monotonic_ns()}"
    page.fill("#dlg-name", name)
    page.click("#dialog-ok")
    expect(page.locator("#message")).to_contain_text(f"Created '{name}'")
    expect(page.locator("#machine-name")).to_have_value(name)
    assert found == []
    return name


def _stored(api, server: str, name: str) -> dict:
    listed = {m["name"]: m["id"] for m in api.get(f"{server}/api/machines").json()}
    return api.get(f"{server}/api/machines/{listed[name]}").json()


@pytest.mark.slow  # five dialogs through axe-core: about 10 s on a loaded 2-core machine
def test_motor_pump_from_the_template_with_the_body_helpers(axe_page, api, server) -> None:
    page = axe_page
    name = _create(page, "motor-pump", "Motor and pump on a common frame (new)")
    template = preset_dict("motor-pump")
    expect(page.locator("#bodies tbody tr")).to_have_count(3)
    found = []

    # a refused input: a cylinder without its radius, named by the core, nothing changed
    page.click("[aria-label='body 2 mass and inertia from a shape…']")
    found += _axe_dialog(page)
    page.select_option("#dlg-shape", "cylinder")
    page.click("#dialog-ok")
    found += _axe_dialog(page)
    page.fill("#dlg-length", "0.7")
    page.click("#dialog-ok")
    expect(page.locator("#bodies .near-message.error")).to_contain_text("radius")
    expect(page.locator("[data-path='bodies[1].mass']")).to_have_value("230")

    # the motor as a 250 kg box of 0.8 x 0.45 x 0.45 m
    page.click("[aria-label='body 2 mass and inertia from a shape…']")
    page.fill("#dlg-mass", "250")
    page.click("#dialog-ok")
    for field, v in (("a", "0.8"), ("b", "0.45"), ("c", "0.45")):
        page.fill(f"#dlg-{field}", v)
    page.click("#dialog-ok")
    expect(page.locator("#message")).to_contain_text("Body 'motor': 250 kg")
    expect(page.locator("[data-path='bodies[1].mass']")).to_have_value("250")

    # the pump's feet 0.04 m in from the edges of its 0.6 x 0.45 x 0.5 m bottom face
    page.click("[aria-label='body 3 mounts…: attachment points from its size']")
    found += _axe_dialog(page)
    for field, v in (("a", "0.6"), ("b", "0.45"), ("c", "0.5"), ("inset", "0.04")):
        page.fill(f"#dlg-{field}", v)
    page.click("#dialog-ok")
    expect(page.locator("#message")).to_contain_text("pump-mount-1, pump-mount-2")
    assert found == []

    page.click("#save")
    expect(page.locator("#machine-meta")).to_have_text("revision 2")
    saved = _stored(api, server, name)["definition"]
    assert [b["name"] for b in saved["bodies"]] == [b["name"] for b in template["bodies"]]
    motor = saved["bodies"][1]
    m, a, b, c = 250.0, 0.8, 0.45, 0.45
    want = [m * (b**2 + c**2) / 12, m * (a**2 + c**2) / 12, m * (a**2 + b**2) / 12]
    assert motor["mass"] == m
    np.testing.assert_allclose(motor["inertia"], np.diag(want), rtol=1e-12, atol=0)
    assert (
        saved["bodies"][0] == template["bodies"][0] and saved["bodies"][2] == template["bodies"][2]
    )
    feet = [e for e in saved["elements"] if e["name"].startswith("pump-mount")]
    corners = [(0.26, 0.185), (0.26, -0.185), (-0.26, 0.185), (-0.26, -0.185)]
    for foot, (x, y) in zip(feet, corners, strict=True):
        assert foot["point_a"] == pytest.approx([x, y, -0.25], abs=1e-12)
    others = [e for e in saved["elements"] if not e["name"].startswith("pump-mount")]
    assert others == [e for e in template["elements"] if not e["name"].startswith("pump-mount")]


def test_a_blank_machine_is_started(page, api, server) -> None:
    name = _create(page, "blank", "Blank machine (new)", axe=False)  # axe: the test above
    expect(page.locator("#bodies tbody tr")).to_have_count(1)
    expect(page.locator("#elements tbody tr")).to_have_count(0)
    stored = _stored(api, server, name)
    assert stored["revision"] == 1
    assert stored["definition"] == preset_dict("blank") | {"name": name}
    # no element to place yet: the mount helper says so at the body and opens nothing
    page.click("[aria-label='body 1 mounts…: attachment points from its size']")
    expect(page.locator("#bodies .field-error")).to_contain_text("no element attaches")
    assert not page.locator("#dialog[open]").count()
    # the body as a 40 kg cylinder along y (radius 0.1 m, length 0.5 m), saved
    page.click("[aria-label='body 1 mass and inertia from a shape…']")
    page.select_option("#dlg-shape", "cylinder")
    page.fill("#dlg-mass", "40")
    page.click("#dialog-ok")
    page.fill("#dlg-radius", "0.1")
    page.fill("#dlg-length", "0.5")
    page.select_option("#dlg-axis", "y")
    page.click("#dialog-ok")
    expect(page.locator("#message")).to_contain_text("Body 'body': 40 kg")
    page.click("#save")
    expect(page.locator("#machine-meta")).to_have_text("revision 2")
    body = _stored(api, server, name)["definition"]["bodies"][0]
    across, along = 40 * (3 * 0.1**2 + 0.5**2) / 12, 40 * 0.1**2 / 2
    assert body["mass"] == 40
    np.testing.assert_allclose(body["inertia"], np.diag([across, along, across]), rtol=1e-12)
