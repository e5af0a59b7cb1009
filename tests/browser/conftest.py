"""Browser tests: the real server (uvicorn subprocess, temporary database) and the system
Chromium driven by Playwright (its own browser download does not work here).

Give ``wait_for_function`` a function (``"() => …"``), not a bare expression: Playwright
polls a bare expression with ``eval``, which the page's CSP (no 'unsafe-eval') refuses."""

from __future__ import annotations

import os
import re
import shutil
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from .. import fd3_impact
from ..live_server import live_server, seeded_with_key

#: The isolators' verdict at 70 %: the factor shown with the decimals its interval needs.
STIFFNESS_70 = re.compile(r"isolator: stiffness 70(\.\d+)?% ")

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


@pytest.fixture(scope="session")
def ui_database(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("ui") / "ui.db"


@pytest.fixture(scope="session")
def admin_key(ui_database) -> str:
    """An admin key on the server's database, made before the server starts (on a copy of
    the migrated, FD-3-seeded template)."""
    return seeded_with_key(ui_database, "admin", "browser tests")


@pytest.fixture(scope="session")
def server(ui_database, admin_key) -> Iterator[str]:
    # the wizard's long impact test (tests/fd3_impact.py) costs more than the default limit
    env = {"MAX_COST_EMA": str(fd3_impact.LONG_MAX_COST)}
    with live_server(ui_database, env=env) as srv:
        yield srv.base


#: The condition of the long impact test the browser's EMA tests upload.
LONG_CONDITION = {"isolator": 0.75, "spindle-bearing": 0.85}


@pytest.fixture(scope="session")
def long_impact_file(tmp_path_factory) -> Path:
    """The generator's long impact test of FD-3 under LONG_CONDITION, as UFF58: an
    estimate that lasts long enough to be seen running, and cancelled (made once per
    worker: 18 177 lines of direct solves take some seconds)."""
    path = tmp_path_factory.mktemp("long") / "fd3-impact-2pct.uff"
    return fd3_impact.write_long_test(path, LONG_CONDITION)


@pytest.fixture(scope="session")
def auth(admin_key) -> dict[str, str]:
    return {"Authorization": f"Bearer {admin_key}"}


ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
#: The viewport of the shared context's pages (a test may resize its own page).
VIEWPORT = {"width": 1400, "height": 1000}


@pytest.fixture(scope="session")
def playwright() -> Iterator[object]:
    if not Path(CHROMIUM).exists():
        message = "Chromium not found (apt-get install chromium): the browser tests need it"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        yield p


@pytest.fixture(scope="session")
def browser(playwright) -> Iterator[object]:
    """Chromium for the tests that make contexts of their own (another viewport, the CSP
    bypassed for axe-core, a sign-in of their own)."""
    b = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    yield b
    b.close()


@pytest.fixture(scope="session")
def shared_context(playwright, server, admin_key, tmp_path_factory) -> Iterator[object]:
    """One signed-in context on a profile folder, for the ``page`` fixture. Unlike a new
    (incognito) context, a profile keeps V8's code cache, so plotly.js (4.6 MB) is compiled
    once per run, not once per test (about 1.5 s a page). The app keeps nothing in the
    browser but the session cookie, the same for every test; each test gets its own page."""
    context = playwright.chromium.launch_persistent_context(
        str(tmp_path_factory.mktemp("profile")), executable_path=CHROMIUM, args=ARGS,
        viewport=VIEWPORT, accept_downloads=True,
    )  # fmt: skip
    post_sign_in(context, server, admin_key)
    yield context
    context.close()


@pytest.fixture
def machine(server, auth) -> dict:
    """A fresh copy of FD-3 for one test (tests do not see each other's edits)."""
    fd3 = httpx.get(f"{server}/api/presets/fd3", headers=auth).json()
    name = f"FD-3 ui {time.monotonic_ns()}"
    r = httpx.post(f"{server}/api/machines", json=fd3 | {"name": name}, headers=auth)
    assert r.status_code == 201, r.text
    return r.json()


def watch_errors(pg) -> list[str]:
    """Collect page errors and console errors (CSP violations among them) of a page."""
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    return errors


def sign_in(pg, server: str, key: str) -> None:
    """Sign the page's browser context in through a sign-in link, as a person would: the
    link's page names the key's holder, its Sign in button signs in."""
    pg.goto(f"{server}/login?key={key}")
    with pg.expect_navigation(url=f"{server}/"):
        pg.get_by_role("button", name="Sign in").click()


def post_sign_in(context, server: str, key: str) -> None:
    """The sign-in page's POST through the context's own request client (it shares the
    context's cookies), with the Origin a browser sends from that page."""
    r = context.request.post(
        f"{server}/login", form={"key": key}, headers={"Origin": server}, max_redirects=0
    )
    assert r.status == 303, r.text()


def signed_in_context(browser, server: str, key: str, **options):
    """A new browser context with a session (:func:`post_sign_in`), so no page renders
    for the sign-in alone. Tests of the sign-in itself use :func:`sign_in`."""
    context = browser.new_context(**options)
    post_sign_in(context, server, key)
    return context


@pytest.fixture
def page(shared_context, server, machine, request):
    """A signed-in page on the machine of the test; console errors fail the test. The pages
    the test opens besides are closed with it."""
    before = set(shared_context.pages)
    pg = shared_context.new_page()
    errors = watch_errors(pg)
    pg.goto(f"{server}/?machine={machine['id']}")
    wait_ready(pg, "editor")
    pg.errors = errors
    yield pg
    ARTIFACTS.mkdir(exist_ok=True)
    pg.screenshot(path=str(ARTIFACTS / f"{request.node.name}.png"), full_page=True)
    for other in set(shared_context.pages) - before:
        other.close()
    expected = [e for e in errors if "412" in e or "422" in e or "409" in e]
    assert [e for e in errors if e not in expected] == []


@pytest.fixture(scope="session")
def api(auth) -> Iterator[httpx.Client]:
    """An HTTP client with the admin key, for the tests' own calls to the API."""
    with httpx.Client(headers=auth, timeout=60) as c:
        yield c


def wait_ready(page, view: str) -> None:
    """Wait until the latest render of a view's panel has finished (main.js marks it)."""
    page.wait_for_selector(f"#view-{view}[data-state=ready]")


def open_view(page, view: str) -> None:
    """Click a view's tab and wait for its render. The click handler marks the panel
    'loading' synchronously, so a 'ready' seen afterwards is this render's."""
    page.click(f"nav [data-view={view}]")
    wait_ready(page, view)


def wait_chart(page, chart_id: str, min_traces: int = 1) -> None:
    """Wait until the Plotly chart ``chart_id`` exists and has at least ``min_traces`` traces
    (the element may not exist yet while its view renders)."""
    # a function, not a bare expression: Playwright evaluates those, which the CSP refuses
    page.wait_for_function(
        f"() => (document.getElementById({chart_id!r})?.data || []).length >= {min_traces}"
    )


def wait_title(page, chart_id: str, text: str) -> None:
    """Wait until the chart's title holds ``text`` (narrow charts break titles with <br>)."""
    page.wait_for_function(
        f"() => (document.getElementById({chart_id!r})?.layout?.title?.text || '')"
        f".replaceAll('<br>', ' ').includes({text!r})"
    )
