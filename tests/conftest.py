import atexit
import shutil
import sqlite3
import tempfile
from collections.abc import Iterator
from functools import cache
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app import main as app_main
from app.assets import Assets
from app.config import Settings
from app.db.migrate import migrate
from app.dynamics import Machine, load_preset
from app.main import create_app
from app.services import auth
from app.services.machines import seed_presets

from .api_helpers import checked_request
from .pg_server import TEMPLATE, PgServer, pg_server

#: The databases that the database tests run on (``database_url``, ``db_client``).
DATABASES = ["sqlite", "postgresql"]
#: Settings that change what start-up seeds: an app given one starts on an empty file.
SEED_SETTINGS = ("seed_presets", "seed_demo_history")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark each test that runs on PostgreSQL ``postgres`` (by its parameter id, or by the
    ``pg`` fixture) and each test under tests/browser ``browser``. The browser tests spread
    over the xdist workers like any other: each worker starts its own server and Chromium
    (session fixtures), and each test makes its own copy of FD-3."""
    for item in items:
        callspec = getattr(item, "callspec", None)
        on_pg = callspec is not None and "postgresql" in callspec.id.split("-")
        if on_pg or "pg" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.postgres)
        if "browser" in item.path.parts:
            item.add_marker(pytest.mark.browser)


@pytest.fixture(scope="session", autouse=True)
def shared_assets() -> Iterator[Assets]:
    """One :class:`app.assets.Assets` for every app of the session: each app would read and
    gzip the static files and plotly.js again (level 9, about 1.5 s, most of an app's
    start-up). The files do not change during a run; ``Assets(folder, vendor)`` with
    arguments (test_assets.py) still loads anew."""
    assets = Assets()
    original = app_main.Assets

    def shared(*args: Any, **kwargs: Any) -> Assets:
        return original(*args, **kwargs) if args or kwargs else assets

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(app_main, "Assets", shared)
        yield assets


@pytest.fixture(scope="session", autouse=True)
def declared_bodies() -> Iterator[None]:
    """Every 2xx JSON body any TestClient of the session receives is validated against the
    response model its route declares (tests.api_helpers.check_body): the routes answer
    cached JSON text, which FastAPI does not check, so a result that drifts from its
    documented model fails the test that asked for it."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(TestClient, "request", checked_request)
        yield


@cache
def sqlite_template() -> Path:
    """A SQLite file migrated to head with FD-3 seeded, made once per process (each xdist
    worker has its own): what the app's start-up makes of an empty file, which per-test
    databases copy. Deleted at exit."""
    folder = Path(tempfile.mkdtemp(prefix="sqlite-template-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    path = folder / "template.db"
    migrate(f"sqlite:///{path}", seed=seed_presets)
    conn = sqlite3.connect(path)  # the WAL into the main file: the copy is the file alone
    try:
        conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    finally:
        conn.close()
    return path


def copy_template(path: Path) -> Path:
    """``path``, a fresh copy of :func:`sqlite_template` (the app's start-up then finds it
    migrated and seeded, and does nothing but check)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(sqlite_template(), path)
    return path


@pytest.fixture(scope="session")
def fd3() -> Machine:
    return load_preset("fd3")


def new_key(client: TestClient, role: auth.Role, name: str | None = None) -> str:
    """A fresh key of ``role`` in the client's database (the secret)."""
    session = client.app.state.session_factory()  # type: ignore[attr-defined]
    try:
        return auth.create_key(session, name or f"test {role}", role, "tests")[1]
    finally:
        session.close()


def bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


class AdminClient(TestClient):
    """A TestClient that, once started (``with``), sends an admin key with every request."""

    def __enter__(self) -> "AdminClient":
        super().__enter__()
        self.admin_key = new_key(self, "admin")
        self.headers.update(bearer(self.admin_key))
        return self


def make_client(tmp_path, **settings: Any) -> AdminClient:
    """The app (not started) on ``database_url``, else on ``tmp_path``/test.db: a copy of
    the migrated, seeded template unless the file exists (a second app on it) or the
    settings change what start-up seeds (then the app migrates and seeds it itself)."""
    if "database_url" not in settings:
        db = Path(tmp_path) / "test.db"
        if not db.exists() and not any(k in settings for k in SEED_SETTINGS):
            copy_template(db)
        settings["database_url"] = f"sqlite:///{db}"
    settings.setdefault("seed_demo_history", False)  # tests that want it say so
    return AdminClient(create_app(Settings(**settings)))


@pytest.fixture(scope="session")
def pg() -> Iterator[PgServer]:
    """One throw-away PostgreSQL server for the session (started on first use), with a
    template database migrated and seeded once. Missing binaries fail the tests that use
    it: CI installs them."""
    with pg_server() as server:
        server.template()
        yield server


def _fresh_database(
    request: pytest.FixtureRequest, tmp_path, template: str | None
) -> Iterator[str]:
    if request.param == "sqlite":
        db = Path(tmp_path) / "test.db"
        if template is not None:
            copy_template(db)
        yield f"sqlite:///{db}"
        return
    server: PgServer = request.getfixturevalue("pg")
    with server.database(template) as url:
        yield url


@pytest.fixture(params=DATABASES)
def database_url(request: pytest.FixtureRequest, tmp_path) -> Iterator[str]:
    """A fresh database, migrated and FD-3 seeded, on each of DATABASES: a temporary SQLite
    file copied from :func:`sqlite_template`, or a PostgreSQL database copied from the
    server's template (dropped after the test)."""
    yield from _fresh_database(request, tmp_path, TEMPLATE)


@pytest.fixture(params=DATABASES)
def empty_database_url(request: pytest.FixtureRequest, tmp_path) -> Iterator[str]:
    """A fresh database with nothing in it, not even a schema, on each of DATABASES."""
    yield from _fresh_database(request, tmp_path, None)


@pytest.fixture
def client(tmp_path) -> Iterator[AdminClient]:
    """The app on a fresh SQLite database (migrated, FD-3 seeded as machine 1), sending an
    admin key: for the API's validation, numbers and errors, where the database does not
    matter. Tests of what the database stores use ``db_client``."""
    with make_client(tmp_path) as c:
        yield c


@pytest.fixture
def db_client(tmp_path, database_url: str) -> Iterator[AdminClient]:
    """``client`` on each of DATABASES (SQLite and PostgreSQL): for tests whose outcome
    depends on the SQL (writes, transactions, constraints, ids, cascades)."""
    with make_client(tmp_path, database_url=database_url) as c:
        yield c


def _role_client(client: TestClient, role: auth.Role | None) -> TestClient:
    """Another client on the same app (already started) with a key of ``role``, or none."""
    return TestClient(client.app, headers=bearer(new_key(client, role)) if role else None)


@pytest.fixture
def viewer_client(client) -> TestClient:
    return _role_client(client, "viewer")


@pytest.fixture
def engineer_client(client) -> TestClient:
    return _role_client(client, "engineer")


@pytest.fixture
def anonymous_client(client) -> TestClient:
    return _role_client(client, None)
