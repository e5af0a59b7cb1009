"""Property-based fuzzing of every operation of the OpenAPI document (schemathesis): no
5xx, every status documented, every body conforming to its documented schema.

Bounded to about a minute of the suite: MAX_EXAMPLES examples per operation, positive and negative
(schema-violating) inputs. The app runs on a fresh SQLite file with FD-3 seeded; operations
that delete can remove FD-3 mid-run, after which the others answer 404 (documented).
"""

from collections.abc import Iterator

import pytest
import schemathesis
from fastapi import FastAPI
from hypothesis import HealthCheck, settings
from schemathesis.python.asgi import ASGIClient
from schemathesis.specs.openapi.checks import negative_data_rejection, positive_data_acceptance

from app.config import Settings
from app.main import create_app
from app.services import auth
from tests.conftest import copy_template

#: Examples per operation: about 80 operations × 10 ≈ 800 requests (the Plotly charts
#: dominate). 25 took 78 s of the suite's 12-minute budget, 15 took 50–110 s in the CI
#: runs of one day; the campaign's deeper fuzzing (10,342 cases) is a study, not a test.
MAX_EXAMPLES = 10


@pytest.fixture(scope="module")
def fuzz_app(tmp_path_factory) -> Iterator[FastAPI]:
    """The app on a fresh copy of the migrated, FD-3-seeded template. One job at a time:
    the fuzzing checks the 202 answers (and the 429 of a job over the cap), not the jobs'
    work, and some 300 cases ask for a job (the documented example of ``Prefer`` is
    respond-async); with ten at once their work took 20–30 s of CPU beside the suite's
    other tests. Its jobs are stopped when the module ends (the ASGI client runs no
    lifespan)."""
    db = copy_template(tmp_path_factory.mktemp("schemathesis") / "fuzz.db")
    settings = Settings(database_url=f"sqlite:///{db}", seed_demo_history=False, job_max_per_key=1)
    app = create_app(settings)
    yield app
    app.state.jobs.close()


@pytest.fixture(scope="module")
def api_schema(fuzz_app):
    """The app's OpenAPI document, loaded when the test runs (not at collection: building
    the app and reading its document took about 6 s of every collection)."""
    return schemathesis.openapi.from_asgi("/openapi.json", fuzz_app)


@pytest.fixture(scope="module")
def auth_headers(fuzz_app) -> dict[str, str]:
    """Headers every request carries: an admin key, so every operation is reachable (the
    role checks themselves are tests/api/test_auth.py's)."""
    session = fuzz_app.state.session_factory()
    try:
        secret = auth.create_key(session, "schemathesis", "admin", "tests")[1]
    finally:
        session.close()
    return {"Authorization": f"Bearer {secret}"}


@pytest.fixture(scope="module")
def asgi_session(fuzz_app) -> ASGIClient:
    """One in-process client for every case instead of a new one each (schemathesis's
    default), blind to proxy variables (requests read them from the environment on every
    call): the three tests' CPU went from 127 to 79 s, the cases unchanged."""
    session = ASGIClient(fuzz_app)
    session.trust_env = False
    return session


@pytest.fixture(autouse=True)
def node_id_for_schemathesis(request: pytest.FixtureRequest) -> None:
    """schemathesis 4's lazy loader reads and rewrites ``node._nodeid`` (to name each
    operation's subtest), an attribute pytest 9 no longer has: give it one. A plain
    attribute now, so pytest's own ``nodeid`` and its reports are untouched."""
    request.node._nodeid = request.node.nodeid


schema = schemathesis.pytest.from_fixture("api_schema")

#: The operations in three tests, so that the suite's two workers share them: the inline
#: analyses, a stored machine's operations, and every other (together: all of them).
INLINE, STORED = r"^/api/analysis/", r"^/api/machines/"

FUZZ = settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)


def check(case, auth_headers, session: ASGIClient) -> None:
    # every default check (not_a_server_error, status_code_conformance,
    # response_schema_conformance, content_type_conformance, response_headers_conformance,
    # negative_data_rejection, unsupported_method, …) except positive_data_acceptance: a
    # schema-valid request may break a rule that a JSON schema cannot state (a DOF label
    # of this machine, a positive-definite inertia, f_max > f_min) and is rightly a 422.
    # A 413 (a generated body over MAX_REQUEST_BYTES, refused before it is read) is a
    # rejection too, though not one of the statuses negative_data_rejection expects.
    session.cookies.clear()  # each case on its own, as with a fresh client
    response = case.call(headers=auth_headers, session=session)
    excluded = [positive_data_acceptance]
    if response.status_code == 413:
        excluded.append(negative_data_rejection)
    case.validate_response(response, excluded_checks=excluded, headers=auth_headers)


@pytest.mark.slow  # about 20 s each (MAX_EXAMPLES)
@schema.include(path_regex=INLINE).parametrize()
@FUZZ
def test_every_inline_analysis(case, auth_headers, asgi_session):
    check(case, auth_headers, asgi_session)


@pytest.mark.slow
@schema.include(path_regex=STORED).parametrize()
@FUZZ
def test_every_operation_of_a_stored_machine(case, auth_headers, asgi_session):
    check(case, auth_headers, asgi_session)


@pytest.mark.slow
@schema.exclude(path_regex=f"{INLINE}|{STORED}").parametrize()
@FUZZ
def test_every_other_operation(case, auth_headers, asgi_session):
    check(case, auth_headers, asgi_session)
