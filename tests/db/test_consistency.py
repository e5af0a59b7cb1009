"""Consistent reads and ids that are never reused (AUTOINCREMENT, migration 0003)."""

from __future__ import annotations

import sqlite3
import threading

import pytest
from sqlalchemy import event

from app.db.migrate import upgrade
from app.dynamics import preset_dict
from tests.api_helpers import db_state


@pytest.fixture
def client(db_client):
    """``db_client``: what one statement reads and which ids come back depend on the database."""
    return db_client


def _copy(name: str) -> dict:
    return preset_dict("fd3") | {"name": name}


def test_get_reads_machine_and_definition_in_one_statement(client):
    """One SELECT gives the ETag's revision and the body: no second read can see a later
    commit (the lost-update campaign of tests/db/test_concurrency.py checks it under load)."""
    statements: list[str] = []
    engine = client.app.state.engine

    def listener(*args: object) -> None:
        # the app's own loops (the webhook outbox "webhook-N", the jobs' "job-…") read
        # the same engine on their own threads, at any moment: not the request's reads
        if not threading.current_thread().name.startswith(("webhook-", "job-")):
            statements.append(str(args[2]))

    event.listen(engine, "before_cursor_execute", listener)
    try:
        r = client.get("/api/machines/1")
    finally:
        event.remove(engine, "before_cursor_execute", listener)
    assert r.status_code == 200 and r.headers["etag"] == f'"1.{r.json()["revision"]}"'
    # the key's look-up (authentication) reads api_keys only; the answer is one statement
    selects = [
        s
        for s in statements
        if s.lstrip().upper().startswith("SELECT") and "FROM api_keys" not in s
    ]
    assert len(selects) == 1 and "machine_revisions" in selects[0], statements


def test_ids_are_not_reused_after_a_delete(client):
    """Delete the newest machine and create another: it gets a new id, so the deleted
    machine's stale ETag finds nothing to overwrite (404, nothing written)."""
    old = client.post("/api/machines", json=_copy("doomed"))
    old_id, old_etag = old.json()["id"], old.headers["etag"]
    snap = client.post(f"/api/machines/{old_id}/snapshots", json={"label": "s"}).json()["id"]
    assert client.delete(f"/api/machines/{old_id}").status_code == 204
    new = client.post("/api/machines", json=_copy("newcomer")).json()
    assert new["id"] > old_id
    before = db_state(client)
    stale = client.put(f"/api/machines/{old_id}", json=_copy("x"), headers={"If-Match": old_etag})
    assert stale.status_code == 404 and db_state(client) == before
    new_snap = client.post(f"/api/machines/{new['id']}/snapshots", json={"label": "t"})
    assert new_snap.json()["id"] > snap
    assert client.get(f"/api/snapshots/{snap}").status_code == 404


def test_migration_0003_keeps_rows_and_continues_ids(tmp_path):
    """Upgrading a 0002 database recreates the tables with AUTOINCREMENT without losing a
    row (foreign keys off during the copy: a DROP with them on would cascade), and new ids
    continue after the largest one kept."""
    db = tmp_path / "old.db"
    url = f"sqlite:///{db}"
    upgrade(url, "0002")
    with sqlite3.connect(db) as conn:
        conn.execute("PRAGMA foreign_keys=ON")
        t = "'2026-01-01 00:00:00'"
        conn.execute(f"INSERT INTO machines VALUES (1,'a',1,{t},{t}), (5,'b',1,{t},{t})")
        conn.execute(
            f"INSERT INTO machine_revisions VALUES (1,1,1,'{{}}','h',{t}), (7,5,1,'{{}}','h',{t})"
        )
        conn.execute(
            "INSERT INTO snapshots (id, machine_id, revision_id, label, taken_at, condition,"
            f" notes, results, created_at) VALUES (3,5,7,'l',{t},'{{}}','','{{}}',{t})"
        )
    conn.close()
    upgrade(url)
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT id FROM machines ORDER BY id").fetchall() == [(1,), (5,)]
        assert conn.execute("SELECT id, machine_id FROM machine_revisions").fetchall() == [
            (1, 1),
            (7, 5),
        ]
        assert conn.execute("SELECT id, revision_id FROM snapshots").fetchall() == [(3, 7)]
        assert dict(conn.execute("SELECT name, seq FROM sqlite_sequence")) == {
            "machines": 5,
            "machine_revisions": 7,
            "snapshots": 3,
        }
        assert conn.execute("PRAGMA foreign_key_check").fetchall() == []
        conn.execute("PRAGMA foreign_keys=ON")
        conn.execute("DELETE FROM machines WHERE id = 5")  # cascades as before
        assert conn.execute("SELECT count(*) FROM snapshots").fetchone() == (0,)
        conn.execute(
            f"INSERT INTO machines (name, revision, created_at, updated_at) VALUES ('c',1,{t},{t})"
        )
        assert conn.execute("SELECT max(id) FROM machines").fetchone() == (6,)
    conn.close()
