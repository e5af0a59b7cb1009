"""Start-up is atomic and serialised: workers starting together on a fresh database all
come up with one FD-3, and a kill -9 at any step of the first start leaves a database
that the next start completes (the test hook of app.db.migrate pauses at each step)."""

from __future__ import annotations

import sqlite3

import httpx
import pytest
from alembic.script import ScriptDirectory
from sqlalchemy import create_engine, func, select

from app.db.migrate import alembic_config
from app.db.models import MachineRow, MeasurementRow, SnapshotRow
from app.services.demo import HISTORY
from tests.live_server import (
    database_state,
    healthy,
    key_on,
    start_server,
    startup_steps,
    stop_server,
    wait_until,
)

SCRIPTS = ScriptDirectory.from_config(alembic_config("sqlite://"))
HEAD = SCRIPTS.get_current_head()
REVISIONS = [s.revision for s in reversed(list(SCRIPTS.walk_revisions()))]  # base first


def _key(db, url: str | None = None) -> dict[str, str]:
    """A viewer key made after the start-ups, on the database they migrated (made before,
    its migration would have done the first start's work itself)."""
    return {"Authorization": f"Bearer {key_on(url or f'sqlite:///{db}', 'viewer', 'startup')}"}


@pytest.mark.slow  # several server processes started at once (about two minutes under load)
def test_processes_starting_together_on_a_fresh_database(tmp_path, empty_database_url):
    """A single server and one with --workers 2, all at once, on a fresh SQLite file
    or PostgreSQL database: every process finishes its start-up transaction, all answer,
    and FD-3 is stored once, with its demo history once."""
    db, marker = tmp_path / "test.db", tmp_path / "marker"
    env = {"APP_STARTUP_MARKER": str(marker), "DATABASE_URL": empty_database_url}
    env["SEED_DEMO_HISTORY"] = "true"
    servers = [start_server(db, env=env), start_server(db, 2, env)]
    try:
        for proc, base in servers:
            wait_until(lambda base=base: healthy(base), proc, "/api/health answered")
        for proc, _ in servers:  # 3 processes, each through its locked transaction
            wait_until(lambda: startup_steps(marker).count("seeded") == 3, proc, "3 start-ups")
        auth = _key(db, empty_database_url)
        for _, base in servers:
            listed = httpx.get(f"{base}/api/machines", timeout=10, headers=auth).json()
            names = [m["name"] for m in listed]
            assert names == ["FD-3"]
        assert all(proc.poll() is None for proc, _ in servers)
    finally:
        for proc, _ in servers:
            stop_server(proc)
    # one "locked" before each "seeded": the transactions ran one after another
    assert startup_steps(marker) == ["locked", *REVISIONS, "seeded"] + ["locked", "seeded"] * 2
    engine = create_engine(empty_database_url)
    try:
        with engine.connect() as conn:
            assert list(conn.scalars(select(MachineRow.name))) == ["FD-3"]
            labels = list(conn.scalars(select(SnapshotRow.label).order_by(SnapshotRow.id)))
            assert labels == [h[1] for h in HISTORY]
            assert conn.scalar(select(func.count()).select_from(MeasurementRow)) == 8
    finally:
        engine.dispose()
    if empty_database_url.startswith("sqlite"):
        integrity, _, machines = database_state(db)
        assert integrity == "ok" and machines == ["FD-3"]


#: The migrations a first start is killed after: the first, one in the middle and the last
#: (each start costs a server process, ~4 s; every revision was 15 starts, a minute of the
#: suite, and the migrations run in one transaction alike)
KILLED_AFTER = [REVISIONS[0], REVISIONS[len(REVISIONS) // 2], REVISIONS[-1]]


# a study: a first start killed at its steps, then restarted (a minute under load)
@pytest.mark.slow
def test_kill_at_the_steps_of_the_first_start(tmp_path):
    """kill -9 after the lock, after the first, a middle and the last migration and after
    seeding (before the commit): each time nothing at all is left in the database (one
    transaction) and it is intact; then a start completes: schema at head, FD-3 once."""
    db, marker = tmp_path / "killed.db", tmp_path / "marker"
    kill_steps = ["locked", *KILLED_AFTER, "seeded"]
    assert len(set(kill_steps)) == 5  # the lock, three revisions, the seeding
    for step in kill_steps:
        marker.unlink(missing_ok=True)
        proc, _ = start_server(
            db, env={"APP_STARTUP_MARKER": str(marker), "APP_STARTUP_PAUSE_AT": step}
        )
        try:
            wait_until(lambda step=step: step in startup_steps(marker), proc, f"the step {step!r}")
        finally:
            stop_server(proc, kill=True)
        assert proc.returncode == -9
        integrity, tables, _ = database_state(db)
        assert integrity == "ok"
        assert tables == set(), f"killed at {step!r}, the database kept {tables}"
    proc, base = start_server(db)
    try:
        wait_until(lambda: healthy(base), proc, "/api/health answered")
        listed = httpx.get(f"{base}/api/machines", timeout=10, headers=_key(db)).json()
        assert [m["name"] for m in listed] == ["FD-3"]
    finally:
        stop_server(proc)
    integrity, tables, machines = database_state(db)
    assert integrity == "ok" and machines == ["FD-3"]
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT version_num FROM alembic_version").fetchall() == [(HEAD,)]
    conn.close()
