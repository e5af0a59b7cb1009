from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.dynamics import Machine, load_preset
from app.main import create_app
from app.services import auth

from .pg_server import TEMPLATE, PgServer, pg_server

#: The databases that the API and database tests run on (the ``database_url`` fixture).
DATABASES = ["sqlite", "postgresql"]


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
    settings.setdefault("database_url", f"sqlite:///{tmp_path}/test.db")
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
        yield f"sqlite:///{tmp_path}/test.db"
        return
    server: PgServer = request.getfixturevalue("pg")
    with server.database(template) as url:
        yield url


@pytest.fixture(params=DATABASES)
def database_url(request: pytest.FixtureRequest, tmp_path) -> Iterator[str]:
    """A fresh database, on each of DATABASES: a temporary SQLite file (the app migrates
    and seeds it at start), or a PostgreSQL database copied from the migrated, seeded
    template (dropped after the test)."""
    yield from _fresh_database(request, tmp_path, TEMPLATE)


@pytest.fixture(params=DATABASES)
def empty_database_url(request: pytest.FixtureRequest, tmp_path) -> Iterator[str]:
    """A fresh database with nothing in it, not even a schema, on each of DATABASES."""
    yield from _fresh_database(request, tmp_path, None)


@pytest.fixture
def client(tmp_path, database_url: str) -> Iterator[AdminClient]:
    """The app on a fresh database (migrated, FD-3 seeded as machine 1), on SQLite and on
    PostgreSQL, sending an admin key."""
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
