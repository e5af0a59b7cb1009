"""Long analyses as jobs, on both backends: the local process pool and RQ on a real Redis
(redis-server started by tests/redis_server.py, ``python -m app.worker`` subprocesses)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from app.dynamics import apply_condition, load_preset, modal_analysis, preset_dict
from app.dynamics.campbell import campbell
from app.dynamics.identify import START_LEVELS, Measured, default_groups, identify
from app.dynamics.unbalance import unbalance_response
from app.dynamics.zones import resonance_zones
from tests.conftest import AdminClient, _role_client, make_client
from tests.live_server import ROOT, poll
from tests.redis_server import redis_url  # noqa: F401  (the session fixture)

#: The job backends: the local pool, and RQ on a real redis-server with worker processes
#: (each test starts its own: slow, so the inner loop runs the local pool's only)
BACKENDS = ["local", pytest.param("redis", marks=pytest.mark.slow)]
#: A sweep of the most speeds the default limits allow on FD-3 (MAX_SPEEDS): about a
#: second of work on an idle machine, a job that runs to its end (VERY_LONG outlasts a
#: cancel or a kill).
LONG = {"speeds": 2000}
PREFER = {"Prefer": "respond-async"}
#: Generous: the test machine is a shared, loaded 2-core box (a job of seconds may queue
#: behind a worker's start-up, which imports numpy and scipy).
TIMEOUT_S = 240.0


def wait_for(condition: Callable[[], Any], what: str, timeout: float = TIMEOUT_S) -> Any:
    """Poll ``condition`` until it returns a true value (returned); fail after ``timeout``."""
    return poll(condition, what, timeout)


def alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with suppress(FileNotFoundError):
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
        return state != "Z"
    return False


@contextmanager
def rq_workers(
    n: int, database_url: str, url: str, folder: Path, env_extra: dict[str, str] | None = None
) -> Iterator[list[Any]]:
    """``n`` ``python -m app.worker`` processes on ``url`` and the test database (with the
    app's settings ``env_extra``: a worker checks a job's limits again)."""
    env = os.environ | {"DATABASE_URL": database_url, "REDIS_URL": url} | (env_extra or {})
    procs = []
    try:
        for i in range(n):
            log = (folder / f"worker-{i}.log").open("wb")
            procs.append(
                subprocess.Popen(
                    [sys.executable, "-m", "app.worker", "--name", f"test-{uuid.uuid4().hex}"],
                    env=env,
                    cwd=ROOT,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                )
            )
        yield procs
    finally:
        for p in procs:  # each worker's group: the worker and its work-horse
            with suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)


def _client(
    request: pytest.FixtureRequest, tmp_path: Path, **settings: Any
) -> Iterator[AdminClient]:
    backend = request.param if hasattr(request, "param") else "local"
    if backend == "redis":
        from redis import Redis

        url = request.getfixturevalue("redis_url")
        Redis.from_url(url).flushdb()
        settings["redis_url"] = url
    with make_client(tmp_path, **settings) as c:
        if backend == "redis":
            extra = {k.upper(): str(v) for k, v in settings.items() if k != "redis_url"}
            with rq_workers(1, f"sqlite:///{tmp_path}/test.db", url, tmp_path, extra):
                yield c
        else:
            yield c


@pytest.fixture(params=BACKENDS)
def jobs_client(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[AdminClient]:
    """An admin client on a fresh database, its jobs on the backend of the parameter."""
    yield from _client(request, tmp_path)


@pytest.fixture(params=BACKENDS)
def low_threshold_client(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[AdminClient]:
    """As jobs_client, with JOB_SYNC_MAX_COST between FD-3's modal cost and its Campbell's."""
    yield from _client(request, tmp_path, job_sync_max_cost=1e5)


def submit(
    client: Any, path: str, body: dict[str, Any], headers: dict[str, str] | None = None
) -> str:
    r = client.post(path, json=body, headers=headers or PREFER)
    assert r.status_code == 202, r.text
    assert r.headers["Location"] == f"/api/jobs/{r.json()['id']}"
    return str(r.headers["Location"])


def status(client: Any, location: str) -> dict[str, Any]:
    r = client.get(location)
    assert r.status_code == 200, r.text
    body: dict[str, Any] = r.json()
    return body


def finished(client: Any, location: str) -> dict[str, Any]:
    return wait_for(
        lambda: (s := status(client, location))["state"] in ("done", "failed", "cancelled") and s,
        f"{location} to finish",
    )


def running_pid(client: Any, location: str) -> int:
    """The pid of the process computing the job, once it has reported progress."""
    job_id = location.rsplit("/", 1)[-1]
    backend = client.app.state.jobs

    def pid() -> int | None:
        s = backend.status(job_id)
        assert s.state in ("queued", "running"), s
        return s.pid if s.state == "running" and s.progress > 0 else None

    return int(wait_for(pid, "the job to run and report progress"))


# ---------------------------------------------------------------------------- the answers


def test_respond_async_in_any_of_several_prefer_headers_asks_for_a_job(tmp_path):
    """RFC 7240 allows several Prefer headers; the documented header is one string, and
    every one the request carries is read."""
    body = {"machine": preset_dict("fd3"), "speeds": 12}
    headers = [("Prefer", "handling=lenient"), ("Prefer", "wait=5, respond-async")]
    with make_client(tmp_path) as client:
        r = client.post("/api/analysis/campbell", json=body, headers=headers)
        assert r.status_code == 202, r.text
        single = client.post("/api/analysis/campbell", json=body, headers={"Prefer": "wait=5"})
        assert single.status_code == 200


def test_prefer_respond_async_gives_202_and_the_synchronous_body(jobs_client):
    fd3 = preset_dict("fd3")
    body = {"machine": fd3, "speeds": 120}
    r = jobs_client.post("/api/analysis/campbell", json=body, headers=PREFER)
    assert r.status_code == 202 and r.headers["Preference-Applied"] == "respond-async"
    location = r.headers["Location"]
    done = finished(jobs_client, location)
    assert done["state"] == "done" and done["progress"] == 1.0 and done["error"] is None
    assert done["result_url"] == f"{location}/result"
    result = jobs_client.get(done["result_url"])
    sync = jobs_client.post("/api/analysis/campbell", json=body)  # computed again, inline
    assert sync.status_code == 200 and result.status_code == 200
    assert result.text == sync.text  # byte for byte: the same core, the same encoder


def test_stored_analysis_job_fills_the_cache(jobs_client):
    location = submit(jobs_client, "/api/machines/1/unbalance", {"speeds": 150})
    assert finished(jobs_client, location)["state"] == "done"
    result = jobs_client.get(f"{location}/result").text
    again = jobs_client.post("/api/machines/1/unbalance", json={"speeds": 150})
    assert again.status_code == 200 and again.text == result
    # a cache hit: answered at once even when a job is preferred (nothing to wait for)
    hit = jobs_client.post("/api/machines/1/unbalance", json={"speeds": 150}, headers=PREFER)
    assert hit.status_code == 200 and hit.text == result


def test_cost_over_the_threshold_gives_202(low_threshold_client):
    c = low_threshold_client
    # FD-3 modal: 18² × 18 = 5832 ≤ 1e5: synchronous
    assert c.post("/api/machines/1/modal", json={}).status_code == 200
    # FD-3 Campbell, 60 speeds: 18³ × 60 × orders > 1e5: a job, not asked for
    r = c.post("/api/machines/1/campbell", json={"speeds": 60})
    assert r.status_code == 202 and "Preference-Applied" not in r.headers
    assert finished(c, r.headers["Location"])["state"] == "done"
    # over a budget stays a synchronous refusal, never a job
    r = c.post("/api/machines/1/campbell", json={"speeds": 5000}, headers=PREFER)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "speeds"


def test_costly_charts_and_identifications_become_jobs_by_their_cost(low_threshold_client):
    """With JOB_SYNC_MAX_COST at 1e5: FD-3's unbalance chart over 60 speeds (18³ × 60 × 3
    orders ≈ 1.0e6), its FRF chart over 1500 points (18² × 1518 ≈ 4.9e5) and an
    identification per element (8 groups: 8 × 9 × 18³ ≈ 4.2e5) answer 202 unasked; a
    cheap FRF chart (18² × 218 ≈ 7.1e4) is drawn at once. A job's result is the chart the
    route then answers from the cache."""
    c = low_threshold_client
    frf = {"input": {"body": "frame", "point": [0, 0, 0], "direction": "z"},
           "outputs": [{"body": "frame", "point": [0, 0, 0], "direction": "z"}]}  # fmt: skip
    for path, body in (
        ("/api/machines/1/charts/unbalance", {"speeds": 60}),
        ("/api/machines/1/charts/frf", frf | {"points": 1500}),
    ):
        r = c.post(path, json=body)
        assert r.status_code == 202 and "Preference-Applied" not in r.headers, r.text
        done = finished(c, r.headers["Location"])
        assert done["state"] == "done", done
        chart = c.get(done["result_url"]).json()
        assert chart["data"] and "layout" in chart  # a Plotly figure
        again = c.post(path, json=body)
        assert again.status_code == 200 and again.json() == chart
    assert c.post("/api/machines/1/charts/frf", json=frf | {"points": 200}).status_code == 200
    worn = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
    r = modal_analysis(apply_condition(load_preset("fd3"), worn))
    measured = {"measured": {"frequencies_hz": r.frequencies_hz[~r.rigid].tolist()}}
    # its 3 default groups cost 3 × 4 × 18³ ≈ 7.0e4: answered at once
    assert c.post("/api/machines/1/identify", json=measured).status_code == 200
    r = c.post("/api/machines/1/identify", json=measured | {"per_element": True})
    assert r.status_code == 202, r.text
    assert finished(c, r.headers["Location"])["state"] == "done"
    # a refusal stays synchronous: bad input is a 422 now, not a failed job
    bad = c.post("/api/machines/1/identify", json={"measured": {"frequencies_hz": [-1]}})
    assert bad.status_code == 422, bad.text


def test_progress_is_seen_increasing(long_client):
    # 10 000 speeds: about 3.5 s of sweep on an idle machine, so the monitor (every
    # MONITOR_S = 0.25 s) writes its progress many times before the end (900 speeds, a
    # third of a second, could end before a running state with progress was seen)
    jobs_client = long_client
    location = submit(jobs_client, "/api/machines/1/resonance-zones", {"speeds": 10_000})
    seen: list[float] = []

    def done() -> bool:
        s = status(jobs_client, location)
        if s["state"] == "running":
            seen.append(s["progress"])
        return s["state"] in ("done", "failed", "cancelled")

    wait_for(done, "the job to finish")
    assert status(jobs_client, location)["state"] == "done"
    inside = sorted(set(p for p in seen if 0 < p < 1))
    # reported while it runs (at least once between start and end: on a loaded machine the
    # monitor's writes, every MONITOR_S, can be fewer than the sweep's reports)
    assert len(inside) >= 1, seen
    assert seen == sorted(seen)  # never backwards


# ---------------------------------------------------------------------- cancel and kill


@pytest.fixture(params=BACKENDS)
def long_client(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[AdminClient]:
    """As jobs_client, allowing sweeps of VERY_LONG speeds (work that outlasts a cancel
    sent after its first progress report, even on a loaded machine)."""
    yield from _client(request, tmp_path, max_speeds=VERY_LONG["speeds"], max_cost_sweep=1e9)


VERY_LONG = {"speeds": 20000}


@pytest.fixture(params=BACKENDS)
def capped_client(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[AdminClient]:
    """As long_client, with at most 2 jobs per key and 3 in all, one worker."""
    yield from _client(
        request, tmp_path, max_speeds=VERY_LONG["speeds"], max_cost_sweep=1e9,
        job_max_per_key=2, job_max_total=3, analysis_workers=1,
    )  # fmt: skip


def refused(client: Any, cap: str) -> None:
    """A job asked for past ``cap``: 429 with Retry-After, the message naming the cap."""
    r = client.post("/api/machines/1/campbell", json=VERY_LONG, headers=PREFER)
    assert r.status_code == 429, r.text
    assert int(r.headers["Retry-After"]) > 0
    assert cap in r.json()["message"], r.json()


def test_jobs_are_capped_per_key_and_in_total(capped_client):
    admin = capped_client
    other = _role_client(admin, "engineer")
    mine = [submit(admin, "/api/machines/1/campbell", VERY_LONG) for _ in range(2)]
    refused(admin, "JOB_MAX_PER_KEY")  # a third of the same key's
    theirs = submit(other, "/api/machines/1/campbell", VERY_LONG)  # another key: 3 in all
    refused(other, "JOB_MAX_TOTAL")
    refused(admin, "JOB_MAX_TOTAL")  # the total is checked first: the cap that binds
    # a refusal queued nothing; a job that ends frees its place
    assert admin.delete(theirs).json()["state"] == "cancelled"
    wait_for(lambda: status(admin, theirs)["state"] == "cancelled", "the cancel")
    again = submit(other, "/api/machines/1/campbell", VERY_LONG)
    for loc in [*mine, again]:
        admin.delete(loc)
    for loc in [*mine, again]:
        assert finished(admin, loc)["state"] == "cancelled"


def test_cancel_stops_the_work(long_client):
    jobs_client = long_client
    location = submit(jobs_client, "/api/machines/1/campbell", VERY_LONG)
    pid = running_pid(jobs_client, location)
    assert alive(pid)
    r = jobs_client.delete(location)
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    wait_for(lambda: not alive(pid), "the computing process to end")
    s = status(jobs_client, location)
    assert s["state"] == "cancelled" and s["result_url"] is None
    r = jobs_client.get(f"{location}/result")
    assert r.status_code == 409 and r.json()["error"] == "conflict"
    job_id = location.rsplit("/", 1)[-1]
    assert jobs_client.app.state.jobs.result(job_id) is None  # nothing stored


def test_cancel_of_a_queued_job(long_client):
    # the backend runs one job at a time per worker here: the third waits (the first two
    # outlast the test: a LONG sweep may end before its cancel on an idle machine)
    jobs_client = long_client
    first = [submit(jobs_client, "/api/machines/1/campbell", VERY_LONG) for _ in range(2)]
    queued = submit(jobs_client, "/api/machines/1/resonance-zones", LONG)
    assert status(jobs_client, queued)["state"] == "queued"
    assert jobs_client.delete(queued).json()["state"] == "cancelled"
    for loc in first:
        jobs_client.delete(loc)
    for loc in [*first, queued]:
        assert finished(jobs_client, loc)["state"] == "cancelled"


def test_killed_worker_fails_the_job(long_client):
    jobs_client = long_client
    location = submit(jobs_client, "/api/machines/1/campbell", VERY_LONG)
    pid = running_pid(jobs_client, location)
    os.kill(pid, signal.SIGKILL)  # the pool's worker process, or RQ's work-horse
    s = finished(jobs_client, location)
    assert s["state"] == "failed" and s["error"], s
    assert "unexpectedly" in s["error"]  # "worker process ended …" / "Work-horse terminated …"
    # the backend goes on: the next job completes
    nxt = submit(jobs_client, "/api/machines/1/modal", {"method": "exact"})
    assert finished(jobs_client, nxt)["state"] == "done"


# ------------------------------------------------------------------- errors and roles


@pytest.mark.parametrize("method", ["get", "delete"])
def test_unknown_job_is_404_in_the_error_format(jobs_client, method):
    for path in ("/api/jobs/0123456789abcdef", "/api/jobs/0123456789abcdef/result"):
        if method == "delete" and path.endswith("result"):
            continue
        r = getattr(jobs_client, method)(path)
        assert r.status_code == 404, r.text
        body = r.json()
        assert body["error"] == "not_found" and "0123456789abcdef" in body["message"]
        assert body["detail"] == [{"path": "id", "rule": body["detail"][0]["rule"]}]
    r = jobs_client.get("/api/jobs/not%20an%20id")
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "job_id"


def test_roles(jobs_client):
    viewer = _role_client(jobs_client, "viewer")
    engineer = _role_client(jobs_client, "engineer")
    anonymous = _role_client(jobs_client, None)
    # a viewer runs analyses, so a viewer's analysis may become a job, readable by a viewer
    location = submit(viewer, "/api/machines/1/modal", {"method": "paper"})
    assert anonymous.get(location).status_code == 401
    assert finished(viewer, location)["state"] == "done"
    assert viewer.get(f"{location}/result").status_code == 200
    # the batch jobs write: engineer
    assert viewer.post("/api/batch/reanalyse").status_code == 403
    assert viewer.post("/api/machines/1/batch/reidentify").status_code == 403
    r = engineer.post("/api/batch/reanalyse")
    assert r.status_code == 202
    batch = r.headers["Location"]
    assert viewer.get(batch).status_code == 200  # readable by a viewer …
    assert viewer.delete(batch).status_code == 403  # … not cancelled by one
    assert finished(engineer, batch)["state"] == "done"


# ------------------------------------------------------------------------------ batches


def test_batch_reanalyse_every_machine(jobs_client):
    second = preset_dict("fd3") | {"name": "FD-3 copy"}
    second["bodies"] = [b | {"mass": b["mass"] * 1.1} for b in second["bodies"]]
    assert jobs_client.post("/api/machines", json=second).status_code == 201
    r = jobs_client.post("/api/batch/reanalyse")
    assert r.status_code == 202 and r.json()["kind"] == "reanalyse"
    s = finished(jobs_client, r.headers["Location"])
    assert s["state"] == "done", s
    report = jobs_client.get(s["result_url"]).json()
    assert report["done"] == 2 and report["failed"] == 0
    assert [i["machine"] for i in report["items"]] == [1, 2]
    assert all(i["modes"] == 18 for i in report["items"])  # 3 bodies × 6 DOF
    # the re-analysis is what the cache now holds: the modal answer equals a direct solve
    for item in report["items"]:
        modal = jobs_client.post(f"/api/machines/{item['machine']}/modal", json={}).json()
        assert len(modal["modes"]) == 18
    direct = modal_analysis(load_preset("fd3"))  # machine 1's frequencies, independently
    first = jobs_client.post("/api/machines/1/modal", json={}).json()
    got = [m["frequency_hz"] for m in first["modes"]]
    # same solver, same input: agreement to rounding (1e-9 relative)
    assert np.allclose(got, direct.frequencies_hz, rtol=1e-9, atol=1e-9)


def _snapshot(client: Any, label: str, measured: list[float] | None) -> int:
    r = client.post("/api/machines/1/snapshots", json={"label": label, "condition": {}})
    assert r.status_code == 201, r.text
    sid = int(r.json()["id"])
    if measured is not None:
        r = client.put(f"/api/snapshots/{sid}/measured", json={"frequencies_hz": measured})
        assert r.status_code == 200, r.text
    return sid


def test_batch_reidentify_every_measured_snapshot(jobs_client):
    worn = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
    r = modal_analysis(apply_condition(load_preset("fd3"), worn))
    exact = r.frequencies_hz[~r.rigid].tolist()  # noise-free: the fit must find 0.7
    a = _snapshot(jobs_client, "measured a", exact)
    _snapshot(jobs_client, "not measured", None)
    b = _snapshot(jobs_client, "measured b", exact)
    assert jobs_client.post("/api/machines/99/batch/reidentify").status_code == 404
    r = jobs_client.post("/api/machines/1/batch/reidentify")
    assert r.status_code == 202
    s = finished(jobs_client, r.headers["Location"])
    assert s["state"] == "done", s
    report = jobs_client.get(s["result_url"]).json()
    assert [i["snapshot"] for i in report["items"]] == [a, b] and report["failed"] == 0
    for sid in (a, b):
        stored = jobs_client.get(f"/api/snapshots/{sid}").json()["identification"]
        iso = stored["groups"][0]
        # noise-free data of the model itself: the least-squares fit recovers the factor
        # to the optimiser's tolerance (1e-3 relative is far above it, far below 0.7 vs 1)
        assert iso["group"] == "isolator"
        assert iso["stiffness_factor"] == pytest.approx(0.7, rel=1e-3)


# ------------------------------------------------------------ the core's progress reports


class Stop(Exception):
    pass


@pytest.mark.parametrize(
    "run",
    [
        lambda m, p: campbell(m, 40, progress=p),
        lambda m, p: resonance_zones(m, speeds=40, progress=p),
        lambda m, p: unbalance_response(m, speeds=40, progress=p),
        lambda m, p: modal_analysis(m, progress=p),
    ],
    ids=["campbell", "zones", "unbalance", "modal"],
)
def test_core_progress_rises_and_a_raise_stops_the_routine(fd3, run):
    seen: list[float] = []
    run(fd3, lambda f, _m: seen.append(f))
    assert len(seen) >= 3 and seen == sorted(seen) and seen[0] >= 0 and seen[-1] <= 1
    calls = []

    def stop(f: float, m: str) -> None:
        calls.append(f)
        if len(calls) == 2:
            raise Stop(m)

    with pytest.raises(Stop):
        run(fd3, stop)
    assert len(calls) == 2  # nothing ran on after the callback raised


def test_identification_reports_each_start(fd3):
    worn = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
    r = modal_analysis(apply_condition(fd3, worn))
    measured = Measured.from_dict({"frequencies_hz": r.frequencies_hz[~r.rigid].tolist()}, fd3)
    messages: list[str] = []
    identify(fd3, measured, None, progress=lambda _f, m: messages.append(m))
    n = 1 + len(default_groups(fd3)) * len(START_LEVELS)  # the baseline, each group alone
    starts = [m for m in messages if m.startswith("start ")]
    assert starts == [f"start {i} of {n}" for i in range(1, n + 1)]
    assert any(m.startswith("profile likelihood") for m in messages)


def test_local_jobs_are_shared_by_instances_on_one_database(tmp_path):
    """Two app instances on one database: a job taken by one is read, and cancelled, on
    the other; the instance running it stops the work (its cancel-flag poll)."""
    limits = {"max_speeds": VERY_LONG["speeds"], "max_cost_sweep": 1e9}
    with make_client(tmp_path, **limits) as a, make_client(tmp_path, **limits) as b:
        b.headers.update(a.headers)  # a's admin key: one database
        location = submit(a, "/api/machines/1/campbell", VERY_LONG)
        pid = running_pid(a, location)
        assert status(b, location)["state"] == "running"
        assert b.delete(location).json()["state"] == "cancelled"
        wait_for(lambda: not alive(pid), "the process on instance a to end")
        assert status(a, location)["state"] == "cancelled"
        assert a.get(f"{location}/result").status_code == 409


def test_identification_as_a_job_equals_the_synchronous_report(jobs_client):
    worn = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
    r = modal_analysis(apply_condition(load_preset("fd3"), worn))
    body = {"measured": {"frequencies_hz": r.frequencies_hz[~r.rigid].tolist()}}
    location = submit(jobs_client, "/api/machines/1/identify", body)
    assert finished(jobs_client, location)["state"] == "done"
    result = jobs_client.get(f"{location}/result")
    sync = jobs_client.post("/api/machines/1/identify", json=body)
    assert sync.status_code == 200 and result.text == sync.text
    viewer = _role_client(jobs_client, "viewer")
    assert viewer.post("/api/machines/1/identify", json=body, headers=PREFER).status_code == 403


def test_a_cancel_outlives_the_work_horses_progress_writes(request, tmp_path):
    """Before: the cancel was a flag in the job's meta, and the work-horse writes its meta
    whole with every progress report (from the copy it read at its start), so a cancel
    sent while it ran was erased and a job that then finished read "done". The flag now
    has a Redis key of its own, which no meta write touches."""
    from redis import Redis
    from rq.job import Job, JobStatus

    from app.config import Settings
    from app.services.jobs import RedisBackend

    url = request.getfixturevalue("redis_url")
    Redis.from_url(url).flushdb()
    backend = RedisBackend(url, Settings(database_url=f"sqlite:///{tmp_path}/t.db"))
    spec = {"task": "analysis", "kind": "campbell"}
    job_id = backend.submit(spec, "campbell", "viewer", "tests", key_id=1)
    horse = Job.fetch(job_id, connection=backend.redis)  # the copy a work-horse holds
    horse.set_status(JobStatus.STARTED)  # as a worker marks it (no worker runs here)
    assert backend.cancel(job_id).state == "cancelled"
    horse.meta.update({"progress": 0.5, "message": "speed 10 of 20"})
    horse.save_meta()  # the next progress report
    assert backend.status(job_id).state == "cancelled"
    horse.set_status(JobStatus.FINISHED)  # the stop came too late: the work ended
    assert backend.status(job_id).state == "cancelled"
    assert backend.result(job_id) is None  # and no result is offered
    backend.close()
