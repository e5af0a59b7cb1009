"""The limits policy: every analysis endpoint, stored and inline, refused just over its
budget with a 422 naming the budget and the request's cost, before any work starts; the
size caps (validation errors, list lengths, response bytes, cache bytes)."""

import json

import pytest

from app.dynamics import preset_dict
from app.dynamics.examples import chain
from app.services import compute, workers
from app.store import cache
from tests.api_helpers import count, db_state
from tests.conftest import make_client
from tests.live_server import poll

NOSE = {"body": "spindle", "point": [0.0, 0.0, 0.15], "direction": "x"}
FRF = {"input": NOSE, "outputs": [NOSE], "f_min_hz": 2.0, "f_max_hz": 150.0, "points": 400}
HARMONIC = {
    "frequency_hz": 50.0,
    "loads": [{"body": "spindle", "point": [0, 0, 0.15], "force": [100.0, 0, 0]}],
    "outputs": [{"body": "frame", "point": [0.3, 0.3, 0.3]}],
}
GROUPS = {"iso": ["isolator-1", "isolator-2", "isolator-3", "isolator-4"],
          "spindle": ["spindle-bearing-1", "spindle-bearing-2"]}  # fmt: skip
MEASURED = {"frequencies_hz": [4.5, 4.52, 10.9, 12.7, 20.2, 20.6]}

# FD-3: 3 bodies → n = 18 DOF; its rotors have orders [1] and [1, 4] → 3 orders. The costs
# below are the formulas of app/services/limits.py written out with these numbers.
N, ORDERS = 18, 3
FD3 = preset_dict("fd3")

# (method, url, body or None, budget setting, cost, the formula as the message shows it)
CASES = [
    ("POST", "/api/machines/1/modal", {"modes": 10}, "max_cost_modal", N**2 * 10, "18² × 10"),
    ("POST", "/api/analysis/modal", {"machine": FD3}, "max_cost_modal", N**3, "18² × 18"),
    ("POST", "/api/machines/1/response", {"t_end": 1.0, "samples": 500},
     "max_cost_response", N**2 * (N + 500), "18² × (18 + 500)"),
    ("POST", "/api/analysis/response", {"machine": FD3, "t_end": 1.0, "samples": 500},
     "max_cost_response", N**2 * (N + 500), "18² × (18 + 500)"),
    ("POST", "/api/machines/1/harmonic", HARMONIC, "max_cost_harmonic", N**3, "18³ × 1"),
    ("POST", "/api/analysis/harmonic", HARMONIC | {"machine": FD3}, "max_cost_harmonic", N**3,
     "18³ × 1"),
    ("POST", "/api/machines/1/frf", FRF, "max_cost_frf", N**2 * (N + 400), "18² × (18 + 400)"),
    ("POST", "/api/analysis/frf", FRF | {"machine": FD3}, "max_cost_frf", N**2 * (N + 400),
     "18² × (18 + 400)"),
    ("POST", "/api/machines/1/unbalance", {"speeds": 50}, "max_cost_sweep", N**3 * 50 * ORDERS,
     "18³ × 50 × 3"),
    ("POST", "/api/analysis/unbalance", {"speeds": 50, "machine": FD3}, "max_cost_sweep",
     N**3 * 50 * ORDERS, "18³ × 50 × 3"),
    ("POST", "/api/machines/1/resonance-zones", {"speeds": 100}, "max_cost_sweep",
     N**3 * 100 * ORDERS, "18³ × 100 × 3"),
    ("POST", "/api/analysis/resonance-zones", {"speeds": 100, "machine": FD3}, "max_cost_sweep",
     N**3 * 100 * ORDERS, "18³ × 100 × 3"),
    ("POST", "/api/machines/1/campbell", {"speeds": 20}, "max_cost_sweep", N**3 * 20 * ORDERS,
     "18³ × 20 × 3"),
    ("POST", "/api/analysis/campbell", {"speeds": 20, "machine": FD3}, "max_cost_sweep",
     N**3 * 20 * ORDERS, "18³ × 20 × 3"),
    ("POST", "/api/machines/1/identify", {"measured": MEASURED, "groups": GROUPS},
     "max_cost_identify", 2 * 3 * N**3, "2 × 3 × 18³"),
    ("POST", "/api/machines/1/snapshots", {"label": "s"}, "max_cost_modal", N**3, "18² × 18"),
    ("GET", "/api/machines/1/snapshots/compare?a=1", None, "max_cost_condition", N**3 * 2,
     "18³ × (1 + 1)"),
    ("GET", "/api/machines/1/trend", None, "max_cost_condition", N**3 * 2, "18³ × (1 + 1)"),
    ("GET", "/api/machines/1/charts/frequencies", None, "max_cost_modal", N**3, "18² × 18"),
    ("GET", "/api/machines/1/charts/response?t_end=1&samples=500", None, "max_cost_response",
     N**2 * (N + 500), "18² × (18 + 500)"),
    ("GET", "/api/machines/1/charts/compare?a=1", None, "max_cost_condition", N**3 * 2,
     "18³ × (1 + 1)"),
    ("GET", "/api/machines/1/charts/trend", None, "max_cost_condition", N**3 * 2,
     "18³ × (1 + 1)"),
    ("POST", "/api/machines/1/charts/frf", FRF, "max_cost_frf", N**2 * (N + 400),
     "18² × (18 + 400)"),
    ("POST", "/api/machines/1/charts/unbalance", {"speeds": 50}, "max_cost_sweep",
     N**3 * 50 * ORDERS, "18³ × 50 × 3"),
    ("POST", "/api/machines/1/charts/campbell", {"speeds": 20}, "max_cost_sweep",
     N**3 * 20 * ORDERS, "18³ × 20 × 3"),
]  # fmt: skip


class Computed(Exception):
    """Raised by the patched worker entry: the request got past the limits."""


@pytest.fixture
def limited(tmp_path, monkeypatch):
    """FD-3 with one snapshot (id 1, a worn condition, so that the baseline's modal result
    is not in the cache), then the worker entry patched to fail if it is ever reached."""
    with make_client(tmp_path) as client:
        worn = {"isolator-1": {"stiffness": 0.8}}
        r = client.post("/api/machines/1/snapshots", json={"label": "worn", "condition": worn})
        assert r.status_code == 201, r.text[:500]
        calls: list[str] = []

        def never(kind, *args, **kwargs):
            calls.append(kind)
            raise Computed(kind)

        monkeypatch.setattr(workers, "_in_worker", never)
        monkeypatch.setattr(compute, "run", never)
        yield client, calls


def _with(client, **limits):
    client.app.state.settings = client.app.state.settings.model_copy(update=limits)


@pytest.mark.parametrize(("method", "url", "body", "budget", "cost", "formula"), CASES,
                         ids=[f"{c[0]} {c[1]}" for c in CASES])  # fmt: skip
def test_just_over_budget_is_refused_before_any_work(
    limited, method, url, body, budget, cost, formula
):
    client, calls = limited
    _with(client, **{budget: cost - 1})  # one unit under the request's cost
    before = db_state(client)
    r = client.request(method, url, json=body)
    assert r.status_code == 422, r.text[:500]
    message = r.json()["message"]
    assert f"({budget.upper()})" in message, message
    assert f"costs {cost:.3g} (" in message and formula in message, message
    assert calls == []  # nothing was computed
    assert db_state(client) == before  # nor stored


@pytest.mark.parametrize(("method", "url", "body", "budget", "cost", "formula"), CASES,
                         ids=[f"{c[0]} {c[1]}" for c in CASES])  # fmt: skip
def test_at_budget_the_work_starts(limited, method, url, body, budget, cost, formula):
    """The counterpart: with the budget equal to the cost the request passes the limits and
    reaches the worker (the patched entry raises, so the request fails there)."""
    client, calls = limited
    _with(client, **{budget: cost})
    with pytest.raises(Computed):
        client.request(method, url, json=body)
    assert calls


def test_orders_and_dofs_are_bounded(client):
    """10⁵ orders and a dofs query repeated 3000 times: 422 naming the field, at once."""
    fd3 = preset_dict("fd3")
    fd3["rotors"][1]["orders"] = [1.0] * 100_000
    r = client.post("/api/analysis/campbell", json={"machine": fd3, "speeds": 10})
    assert r.status_code in (413, 422), r.text[:500]  # the body alone is over MAX_REQUEST_BYTES
    fd3["rotors"][1]["orders"] = [1.0] * 33
    r = client.post("/api/analysis/campbell", json={"machine": fd3, "speeds": 10})
    assert r.status_code == 422 and "machine.rotors[1].orders" in r.json()["message"]
    query = "&".join(["dofs=frame.x"] * 3000)
    r = client.get(f"/api/machines/1/charts/response?{query}")
    assert r.status_code == 422, r.text[:500]
    assert r.json()["detail"][0]["path"] == "dofs"


def test_validation_errors_are_capped(client):
    """600 bad bodies (within the list cap): the first 50 errors and a count of the rest."""
    bodies = [{"name": f"b{i}", "mass": "heavy", "inertia": [[1, 0, 0]] * 3} for i in range(600)]
    r = client.post("/api/machines", json={"name": "x", "bodies": bodies})
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert len(detail) == 51
    # one error per body (its mass): 600 errors, of which 550 are counted, not listed
    assert detail[-1]["rule"] == "… and 550 more errors (MAX_VALIDATION_ERRORS = 50)"
    assert len(r.content) < 20_000


def test_list_length_checked_before_the_items(client):
    """66,000 empty bodies: one error for the list, not one per item."""
    r = client.post("/api/machines", json={"name": "x", "bodies": [{}] * 66_000})
    assert r.status_code == 422
    assert r.json()["detail"] == [
        {
            "path": "bodies",
            "rule": "66000 is over the limit of 20000 (MAX_BODIES cannot be set higher)",
        }
    ]


def test_response_bytes_are_capped(tmp_path):
    with make_client(tmp_path, max_response_bytes=20_000) as client:
        before = db_state(client)
        r = client.post("/api/machines/1/response", json={"t_end": 1.0, "samples": 500})
        assert r.status_code == 422
        assert "exceeds the limit of 20000 bytes (MAX_RESPONSE_BYTES)" in r.json()["message"]
        assert count(client, "machines") == len(before["machines"])
        assert client.get("/api/health").status_code == 200  # small answers still go out


def test_oversized_results_are_not_cached(tmp_path):
    with make_client(tmp_path, cache_max_entry_bytes=10_000) as client:
        r = client.post("/api/machines/1/modal", json={})
        assert r.status_code == 200 and len(r.content) > 10_000
        assert count(client, "analysis_cache") == 0
        small = client.post("/api/machines/1/modal", json={"modes": 3})
        assert small.status_code == 200 and len(small.content) < 10_000
        assert count(client, "analysis_cache") == 1


def test_cache_pruned_to_its_byte_budget(client):
    """Rows of 1000 bytes with a budget of 3500 bytes: the three newest are kept."""
    session = client.app.state.session_factory()
    settings = client.app.state.settings
    for i in range(6):
        cache.store(session, f"d{i}", "r", "modal", "x" * 1000, settings)
    with session.begin():
        cache.prune(session, max_entries=100, max_bytes=3500)
    rows = db_state(client)["analysis_cache"]
    assert sorted(r[0] for r in rows) == ["d3", "d4", "d5"]
    session.close()


def test_identify_cost_counts_default_groups(limited):
    """Without groups: FD-3's default groups by name stem (3) → 3 × 4 × 18³."""
    client, calls = limited
    _with(client, max_cost_identify=3 * 4 * N**3 - 1)
    r = client.post("/api/machines/1/identify", json={"measured": MEASURED})
    assert r.status_code == 422 and "3 × 4 × 18³" in r.json()["message"], r.text
    assert calls == []
    json.dumps(r.json())


# ------------------------------------------------------------------ worker processes


#: 1200 DOF (examples.chain of 200 bodies): all undamped and exact damped modes, an SVD of
#: 3600 × 1200 and an eigenproblem of order 2400, take well over 10 s on one core (a chain
#: of 150 bodies finished in 9.6 s once the undamped modes came from the factor's SVD).
HEAVY = {"machine": chain(200).to_dict()}


def _gate_inside(client) -> int:
    return workers.gate(client.app.state.settings)._inside


def _wait_until(condition, timeout=60.0):
    """Poll ``condition`` (a cheap read of the gate) until it holds: waiting on a state,
    not on a time."""
    poll(condition, "the gate's state", timeout)


@pytest.mark.slow
def test_saturated_pool_leaves_health_and_cached_reads_fast(tmp_path):
    """Two analyses keep both workers busy (and are killed at ANALYSIS_TIMEOUT_S); a third
    is refused at once with 503 and Retry-After (no queue). Meanwhile /api/health and a
    cached read answer: the event loop and the thread pool stay free because the work is
    in other processes. Checked by order, not by a time: the answers come while both
    analyses still hold the gate and before either has answered; a blocked loop would
    hold them until the analyses were killed. How fast they answer while saturated is
    bench/bench_limits.py's figure (docs/benchmarks.md)."""
    import threading

    # JOB_SYNC_MAX_COST above HEAVY's cost: this is about synchronous requests (a job
    # would answer 202 and wait in the job queue instead; see tests/browser/test_jobs.py)
    with make_client(tmp_path, analysis_workers=2, analysis_queue=0, analysis_timeout_s=10.0,
                     max_cost_modal=1e10, max_bodies=200,
                     job_sync_max_cost=1e12) as client:  # fmt: skip
        cached = client.post("/api/machines/1/modal", json={})
        assert cached.status_code == 200
        answers: list = []
        heavy = [
            threading.Thread(
                target=lambda: answers.append(client.post("/api/analysis/modal", json=HEAVY))
            )
            for _ in range(2)
        ]
        for t in heavy:
            t.start()
        _wait_until(lambda: _gate_inside(client) == 2)
        busy = client.post("/api/analysis/modal", json=HEAVY)
        assert busy.status_code == 503 and busy.headers["Retry-After"]
        assert "ANALYSIS_QUEUE" in busy.json()["message"]

        for _ in range(5):
            assert client.get("/api/health").status_code == 200
            assert client.post("/api/machines/1/modal", json={}).status_code == 200
        assert _gate_inside(client) == 2 and not answers  # still saturated, none answered
        for t in heavy:
            t.join()
        assert [a.status_code for a in answers] == [503, 503]
        assert all("ANALYSIS_TIMEOUT_S" in a.json()["message"] for a in answers)
        # the killed workers were replaced: the pool computes again
        again = client.post("/api/machines/1/resonance-zones", json={"speeds": 20})
        assert again.status_code == 200


def test_client_gone_kills_the_analysis(tmp_path):
    """The request's cancel event (set by CancelOnDisconnect) stops the wait and kills the
    worker: execute raises Cancelled long before the analysis could have finished."""
    import threading

    from app.config import Settings
    from app.errors import Cancelled

    settings = Settings(database_url=f"sqlite:///{tmp_path}/x.db", max_cost_modal=1e10,
                        max_bodies=200, analysis_queue=3)  # fmt: skip
    from app.dynamics import Machine

    definition = Machine.from_dict(HEAVY["machine"]).to_dict()
    cancel = threading.Event()
    outcome: list = []

    def run():
        token = workers.CANCEL.set(cancel)
        try:
            workers.execute("modal", definition, {"method": "exact", "modes": None}, settings)
        except Cancelled as err:
            outcome.append(err)
        finally:
            workers.CANCEL.reset(token)

    t = threading.Thread(target=run)
    t.start()
    _wait_until(lambda: workers.gate(settings)._inside == 1)
    cancel.set()
    t.join(timeout=30)
    assert not t.is_alive() and len(outcome) == 1


def test_disconnect_sets_the_cancel_event():
    """CancelOnDisconnect: the app reads its body, and the event is set when the client's
    http.disconnect arrives while the app still runs."""
    import asyncio
    import concurrent.futures

    from app.middleware import CancelOnDisconnect

    seen: dict = {}

    async def app(scope, receive, send):
        seen["body"] = (await receive())["body"]
        event = workers.CANCEL.get()
        for _ in range(200):
            if event.is_set():
                break
            await asyncio.sleep(0.005)
        seen["cancelled"] = event.is_set()

    messages = [{"type": "http.request", "body": b"{}", "more_body": False},
                {"type": "http.disconnect"}]  # fmt: skip

    async def receive():
        return messages.pop(0)

    async def send(message):
        pass

    # in a thread of its own: the browser tests' Playwright (sync API) keeps an event loop
    # running in the main thread for the whole session, and asyncio.run refuses to nest
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        pool.submit(asyncio.run, CancelOnDisconnect(app)({"type": "http"}, receive, send)).result()
    assert seen == {"body": b"{}", "cancelled": True}


def test_an_operator_can_raise_the_machine_size_limits(tmp_path):
    """Bodies over the default MAX_BODIES (500) are refused naming it; with MAX_BODIES,
    MAX_ELEMENTS, MAX_REQUEST_BYTES and MAX_COST_MODAL raised (a 20,000-body chain needs
    20000, 60001, ~16 MB and 2.9e11) the sparse analysis answers. 700 bodies here (4200
    DOF) keeps the test fast; bench/bench_core.py times the 20,000-body chain."""
    machine = chain(700).to_dict()
    body = {"machine": machine, "modes": 20}
    with make_client(tmp_path, job_sync_max_cost=1e12) as client:
        r = client.post("/api/analysis/modal", json=body)
        assert r.status_code == 422
        assert "700 bodies exceed the limit of 500 (MAX_BODIES)" in r.json()["message"]
    raised = {"max_bodies": 20_000, "max_elements": 100_000, "max_request_bytes": 20_000_000,
              "max_cost_modal": 3e11, "job_sync_max_cost": 1e12}  # fmt: skip
    with make_client(tmp_path / "raised", **raised) as client:
        r = client.post("/api/analysis/modal", json=body)
        assert r.status_code == 200, r.text
        doc = r.json()
        assert doc["solver"] == "sparse" and len(doc["modes"]) == 20


def test_the_size_limits_cannot_be_set_above_the_format_caps():
    from pydantic import ValidationError

    from app.config import Settings

    with pytest.raises(ValidationError):
        Settings(max_bodies=20_001)
    with pytest.raises(ValidationError):
        Settings(max_elements=100_001)
