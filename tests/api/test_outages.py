"""A dependency that goes away: a full disk, Redis and PostgreSQL down. Each answers in the
error format with Retry-After and a message that names it (507 or 503, never a 500),
writes nothing, shows in /api/health, and the service recovers without a restart."""

from __future__ import annotations

import pytest
from sqlalchemy import event, text

from app.dynamics import preset_dict
from tests.conftest import make_client
from tests.live_server import poll
from tests.pg_server import pg_server
from tests.redis_server import redis_process
from tests.services.test_jobs import rq_workers

PREFER = {"Prefer": "respond-async"}


def new_machine(client, name: str):
    return client.post("/api/machines", json=preset_dict("fd3") | {"name": name})


def machine_names(client) -> list[str]:
    r = client.get("/api/machines")
    assert r.status_code == 200, r.text
    return sorted(m["name"] for m in r.json())


def test_a_full_disk_is_507_writes_nothing_and_writes_resume(tmp_path):
    """SQLite's max_page_count stops the file growing: SQLite then answers SQLITE_FULL,
    "database or disk is full", as it does on a full disk."""
    with make_client(tmp_path) as c:
        engine = c.app.state.engine
        with engine.connect() as conn:
            conn.exec_driver_sql("VACUUM")  # no free pages left inside the file
            pages = conn.execute(text("PRAGMA page_count")).scalar_one()
        before = machine_names(c)

        def full(dbapi_connection, _record) -> None:
            dbapi_connection.execute(f"PRAGMA max_page_count = {pages}")

        event.listen(engine, "connect", full)
        engine.dispose()  # new connections, each with the cap
        r = new_machine(c, "big")
        assert r.status_code == 507, r.text
        assert r.json()["error"] == "insufficient_storage"
        message = r.json()["message"]
        assert "disk is full" in message and "nothing was written" in message
        assert int(r.headers["Retry-After"]) > 0
        assert machine_names(c) == before  # reads still work; nothing half-written
        health = c.get("/api/health")  # the full disk shows: reads work, writes do not
        assert health.status_code == 200
        assert health.json() == {"status": "degraded", "database": "full", "jobs": "ok"}
        # space freed: the next write works, no restart
        event.remove(engine, "connect", full)
        engine.dispose()
        assert new_machine(c, "big").status_code == 201
        assert machine_names(c) == sorted([*before, "big"])


@pytest.mark.slow
def test_redis_down_is_503_naming_it_and_queued_jobs_survive_its_restart(tmp_path):
    with redis_process(appendonly=True) as redis, make_client(tmp_path, redis_url=redis.url) as c:
        r = c.post("/api/machines/1/campbell", json={"speeds": 100}, headers=PREFER)
        assert r.status_code == 202, r.text
        job = r.headers["Location"]
        assert c.get(job).json()["state"] == "queued"  # no worker yet
        assert c.get("/api/health").json() == {"status": "ok", "database": "ok", "jobs": "ok"}
        redis.stop()
        for answer in (
            c.post("/api/machines/1/campbell", json={"speeds": 100}, headers=PREFER),
            c.get(job),
        ):
            assert answer.status_code == 503, answer.text
            assert "Redis" in answer.json()["message"]
            assert int(answer.headers["Retry-After"]) > 0
        health = c.get("/api/health")
        assert health.status_code == 200  # analyses that need no job still answer
        assert health.json() == {"status": "degraded", "database": "ok", "jobs": "error"}
        assert c.post("/api/machines/1/modal", json={}).status_code == 200
        redis.start()  # its append-only file holds the queued job
        assert c.get(job).json()["state"] == "queued"
        with rq_workers(1, f"sqlite:///{tmp_path}/test.db", redis.url, tmp_path):
            poll(lambda: c.get(job).json()["state"] == "done", "the job to run", 240)
        assert c.get("/api/health").json()["status"] == "ok"


@pytest.mark.slow
@pytest.mark.postgres
def test_postgresql_down_is_503_naming_it_and_the_service_recovers(tmp_path):
    with pg_server() as server:
        server.template()
        with (
            server.database(server.template("outage")) as url,
            make_client(tmp_path, database_url=url) as c,
        ):
            before = machine_names(c)
            # the throw-away cluster runs with synchronous_commit off: an immediate stop could
            # lose the last commits (the test's key among them), which a real server keeps
            server.execute("CHECKPOINT")
            server.stop()
            for answer in (c.get("/api/machines"), new_machine(c, "during")):
                assert answer.status_code == 503, answer.text
                assert answer.json()["error"] == "database_unavailable"
                assert "database is unavailable" in answer.json()["message"]
                assert int(answer.headers["Retry-After"]) > 0
            health = c.get("/api/health")
            assert health.status_code == 503 and health.json()["database"] == "error"
            server.start()
            # recovered without a restart: the first request after the outage works
            assert machine_names(c) == before
            assert new_machine(c, "after").status_code == 201
            assert c.get("/api/health").json()["status"] == "ok"
