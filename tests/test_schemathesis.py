"""Property-based fuzzing of every operation of the OpenAPI document (schemathesis): no
5xx, every status documented, every body conforming to its documented schema.

Bounded to a few minutes: MAX_EXAMPLES examples per operation, positive and negative
(schema-violating) inputs. The app runs on a fresh SQLite file with FD-3 seeded; operations
that delete can remove FD-3 mid-run, after which the others answer 404 (documented).
"""

import tempfile
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

from app.config import Settings
from app.db.migrate import upgrade
from app.main import create_app
from app.services import auth
from app.services.machines import seed_presets

#: Examples per operation: 36 operations × 25 ≈ 900 requests, about three minutes on a
#: busy 2-core machine (the Plotly charts dominate).
MAX_EXAMPLES = 25

_DB = Path(tempfile.mkdtemp(prefix="schemathesis-")) / "fuzz.db"
_URL = f"sqlite:///{_DB}"
upgrade(_URL)
APP = create_app(Settings(database_url=_URL))
seed_presets(APP.state.session_factory())

schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


@pytest.fixture(scope="module")
def auth_headers() -> dict[str, str]:
    """Headers every request carries: an admin key, so every operation is reachable (the
    role checks themselves are tests/test_auth.py's)."""
    session = APP.state.session_factory()
    try:
        secret = auth.create_key(session, "schemathesis", "admin", "tests")[1]
    finally:
        session.close()
    return {"Authorization": f"Bearer {secret}"}


@schema.parametrize()
@settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)
def test_every_operation(case, auth_headers):
    # every default check (not_a_server_error, status_code_conformance,
    # response_schema_conformance, content_type_conformance, response_headers_conformance,
    # negative_data_rejection, unsupported_method, …) except positive_data_acceptance: a
    # schema-valid request may break a rule that a JSON schema cannot state (a DOF label
    # of this machine, a positive-definite inertia, f_max > f_min) and is rightly a 422.
    case.call_and_validate(headers=auth_headers, excluded_checks=[positive_data_acceptance])
