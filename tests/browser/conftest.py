"""Browser tests: the real server (uvicorn subprocess, temporary database) and the system
Chromium driven by Playwright (its own browser download does not work here).

Give ``wait_for_function`` a function (``"() => …"``), not a bare expression: Playwright
polls a bare expression with ``eval``, which the page's CSP (no 'unsafe-eval') refuses."""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from ..live_server import create_key, live_server

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


@pytest.fixture(scope="session")
def ui_database(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("ui") / "ui.db"


@pytest.fixture(scope="session")
def admin_key(ui_database) -> str:
    """An admin key made by the CLI before the server starts."""
    return create_key(ui_database, "admin", "browser tests")


@pytest.fixture(scope="session")
def server(ui_database, admin_key) -> Iterator[str]:
    with live_server(ui_database) as srv:
        yield srv.base


@pytest.fixture(scope="session")
def auth(admin_key) -> dict[str, str]:
    return {"Authorization": f"Bearer {admin_key}"}


@pytest.fixture(scope="session")
def browser() -> Iterator[object]:
    if not Path(CHROMIUM).exists():
        message = "Chromium not found (apt-get install chromium): the browser tests need it"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=CHROMIUM,
            args=["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync"],
        )  # fmt: skip
        yield b
        b.close()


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
    """Sign the page's browser context in through /login, as a person would."""
    with pg.expect_navigation(url=f"{server}/"):
        pg.goto(f"{server}/login?key={key}")


@pytest.fixture
def page(browser, server, admin_key, machine, request):
    """A signed-in page on the machine of the test; console errors fail the test."""
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    pg = context.new_page()
    errors = watch_errors(pg)
    sign_in(pg, server, admin_key)
    pg.goto(f"{server}/?machine={machine['id']}")
    wait_ready(pg, "editor")
    pg.errors = errors
    yield pg
    ARTIFACTS.mkdir(exist_ok=True)
    pg.screenshot(path=str(ARTIFACTS / f"{request.node.name}.png"), full_page=True)
    context.close()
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
