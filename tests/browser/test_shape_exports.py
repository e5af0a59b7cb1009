"""Issue 14 §4–§6 in the browser: the mode shape as solids that loop until paused, CSV and
chart exports, the printable report, the maintenance flow."""

from __future__ import annotations

from playwright.sync_api import expect

from .conftest import ARTIFACTS, open_view, wait_title

FRAMES = "() => Number(document.getElementById('mode-chart').dataset.frame || 0)"


def _animation_frames(page, n: int) -> None:
    """Let the browser paint ``n`` frames (a condition: n requestAnimationFrame callbacks)."""
    page.evaluate(
        "(n) => new Promise((done) => { let k = 0;"
        " const tick = () => (++k >= n ? done() : requestAnimationFrame(tick));"
        " requestAnimationFrame(tick); })",
        n,
    )


def test_mode_shape_is_solids_that_loop_until_paused(page):
    open_view(page, "modes")
    page.select_option("#mode-index", "15")  # the rotor's local tilt
    wait_title(page, "mode-chart", "mode 15")
    kinds = page.evaluate("() => document.getElementById('mode-chart').data.map((t) => t.type)")
    assert kinds[:3] == ["mesh3d", "scatter3d", "mesh3d"]  # bodies drawn as solids
    # the scene fills its panel
    box = page.locator("#mode-chart").bounding_box()
    scene = page.locator("#mode-chart .gl-container canvas").first.bounding_box()
    # the title's 60 px and nothing else taken off
    assert scene["width"] >= 0.95 * box["width"] and scene["height"] >= 0.85 * box["height"]
    page.click("#mode-play")
    expect(page.locator("#mode-chart")).to_have_attribute("data-playing", "true")
    # more frames than one period has (24): the animation has looped and keeps running
    page.wait_for_function(f"() => ({FRAMES})() > 24 + 6", timeout=60_000)
    page.screenshot(path=str(ARTIFACTS / "mode-shape-playing.png"))
    page.click("#mode-pause")
    expect(page.locator("#mode-chart")).to_have_attribute("data-playing", "false")
    _animation_frames(page, 2)  # a frame already under way may still be counted
    stopped = page.evaluate(FRAMES)
    _animation_frames(page, 30)  # half a second at 60 Hz: frames every 60 ms would show
    assert page.evaluate(FRAMES) == stopped
    # one set of controls: the chart has no buttons of its own
    assert page.locator("#mode-chart .updatemenu-button").count() == 0
