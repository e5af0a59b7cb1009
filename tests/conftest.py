import pytest

from app.dynamics import Machine, load_preset


@pytest.fixture(scope="session")
def fd3() -> Machine:
    return load_preset("fd3")
