from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.dynamics import Machine, load_preset
from app.main import create_app


@pytest.fixture(scope="session")
def fd3() -> Machine:
    return load_preset("fd3")


def make_client(tmp_path, **settings) -> TestClient:
    return TestClient(
        create_app(Settings(database_url=f"sqlite:///{tmp_path}/test.db", **settings))
    )


@pytest.fixture
def client(tmp_path) -> Iterator[TestClient]:
    """The app on a fresh temporary SQLite file (migrated, FD-3 seeded as machine 1)."""
    with make_client(tmp_path) as c:
        yield c
