"""Alembic migrations against the models (on SQLite and PostgreSQL), and the SQLite
connection settings."""

from datetime import UTC, datetime, timedelta

import pytest
import sqlalchemy as sa
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect, text
from sqlalchemy.orm import Session

from app.db.migrate import downgrade, upgrade
from app.db.models import Base, MeasurementRow
from app.db.session import make_engine
from app.errors import NotFound
from app.store import measurements as store


def test_upgrade_head_and_downgrade_base(empty_database_url):
    url = empty_database_url
    upgrade(url)
    engine = make_engine(url)
    tables = set(inspect(engine).get_table_names())
    assert {"machines", "machine_revisions", "snapshots", "analysis_cache"} <= tables
    downgrade(url, "base")
    assert set(inspect(engine).get_table_names()) <= {"alembic_version"}
    upgrade(url)  # and up again
    assert "snapshots" in inspect(engine).get_table_names()
    engine.dispose()


def test_models_and_migrations_agree(empty_database_url):
    url = empty_database_url
    upgrade(url)
    engine = make_engine(url)
    with engine.connect() as conn:
        ctx = MigrationContext.configure(conn, opts={"compare_type": True})
        assert compare_metadata(ctx, Base.metadata) == []
    engine.dispose()


def test_sqlite_pragmas_on_every_connection(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path}/p.db")
    for _ in range(2):
        with engine.connect() as conn:
            assert conn.execute(text("PRAGMA journal_mode")).scalar() == "wal"
            assert conn.execute(text("PRAGMA foreign_keys")).scalar() == 1
            assert conn.execute(text("PRAGMA busy_timeout")).scalar() == 5000
        engine.dispose()  # a new connection next time


def test_app_start_migrates_and_seeds_once(tmp_path, empty_database_url):
    from tests.conftest import make_client

    for _ in range(2):  # a restart on the same database neither re-migrates nor re-seeds
        with make_client(tmp_path, database_url=empty_database_url) as client:
            assert [m["name"] for m in client.get("/api/machines").json()] == ["FD-3"]


def test_migration_0010_keeps_one_local_key_of_several(empty_database_url):
    """A database where racing first starts made several local keys: the oldest active one
    stays (a revoked older one goes), and the others' sessions and tokens move to it."""
    url = empty_database_url
    upgrade(url, "0009_alarms")
    engine = make_engine(url)
    at = "2026-12-01 00:00:00+00:00"
    try:
        with engine.begin() as db:
            for id_, revoked in ((1, at), (2, None), (3, None)):
                db.execute(
                    text(
                        "INSERT INTO api_keys (id, name, role, key_hash, prefix, local,"
                        " created_at, revoked_at) VALUES (:id, 'local user', 'admin', :h,"
                        " '(local)', :local, :at, :revoked)"
                    ),
                    {"id": id_, "h": f"h{id_}", "local": True, "at": at, "revoked": revoked},
                )
            db.execute(
                text(
                    "INSERT INTO api_keys (id, name, role, key_hash, prefix, local, created_at)"
                    " VALUES (4, 'ann', 'engineer', 'h4', 'mvk_x', :local, :at)"
                ),
                {"local": False, "at": at},
            )
            db.execute(
                text(
                    "INSERT INTO browser_sessions (token_hash, key_id, csrf_token, created_at,"
                    " expires_at) VALUES ('s3', 3, 'c', :at, :at), ('s4', 4, 'c', :at, :at)"
                ),
                {"at": at},
            )
            db.execute(
                text(
                    "INSERT INTO signin_tokens (token_hash, key_id, created_at)"
                    " VALUES ('t2', 2, :at), ('t3', 3, :at)"
                ),
                {"at": at},
            )
        upgrade(url)
        with engine.connect() as db:
            keys = db.execute(text("SELECT id, local FROM api_keys ORDER BY id")).all()
            sessions = db.execute(
                text("SELECT token_hash, key_id FROM browser_sessions ORDER BY token_hash")
            ).all()
            tokens = db.execute(
                text("SELECT token_hash, key_id FROM signin_tokens ORDER BY token_hash")
            ).all()
        assert [(k, bool(local)) for k, local in keys] == [(2, True), (4, False)]
        assert [tuple(r) for r in sessions] == [("s3", 2), ("s4", 4)]
        assert [tuple(r) for r in tokens] == [("t2", 2), ("t3", 2)]
        downgrade(url, "0009_alarms")  # and the index goes again
        indexes = {i["name"] for i in inspect(engine).get_indexes("api_keys")}
        assert "uq_api_keys_local" not in indexes
    finally:
        engine.dispose()


# -------------------------------------------- 0011: running_measurements into measurements

AT = datetime(2026, 12, 1, 8, 30, tzinfo=UTC)
#: the running rows of the database before 0011, ids with gaps (3, 7, 8) above the
#: measurements' own (1, 2): the old ids must resolve, and no later id may meet them
OLD_RUNNING = [
    {
        "id": 3,
        "snapshot_id": 1,
        "machine_id": 1,
        "files": [{"name": "a.csv", "bytes": 20, "text": "time_s,acc(1+X)\n0,1\n"}],
        "points": [{"node": 1, "body": "frame", "point": [0.0, 0.0, 0.0], "label": "c"}],
        "result": {
            "standard": "ISO 10816-3 group 2",
            "worst_zone": "A",
            "speed_rpm": 1500.0,
            "speed_source": "given",
            "worst_channel": "1+X",
            "channels": [{"channel": "1+X", "velocity_rms_mm_s": 0.5}],
        },
        "created_at": AT,
        "created_by": "ann (key 2)",
    },
    {
        "id": 7,
        "snapshot_id": 2,
        "machine_id": 1,
        "files": [
            {"name": "b.uff", "bytes": 4096, "text": None},  # a binary universal file
            {"name": "c.uff", "bytes": 12, "text": "    -1\n   58\n"},
        ],
        "points": [],
        "result": {
            "standard": "ISO 10816-3 group 1",
            "worst_zone": "C",
            "speed_rpm": None,
            "speed_source": "unknown",
            "worst_channel": "2+Y",
            "channels": [{"channel": "2+Y", "velocity_rms_mm_s": 5.25}],
        },
        "created_at": AT + timedelta(days=1),
        "created_by": None,
    },
    {
        "id": 8,
        "snapshot_id": 3,
        "machine_id": 2,
        "files": [{"name": "d.csv", "bytes": 9, "text": "time_s,x\n"}],
        "points": [],
        "result": {
            "standard": "ISO 10816-3 group 2",
            "worst_zone": "B",
            "speed_rpm": 900.0,
            "speed_source": "tachometer",
            "worst_channel": "1+Z",
            "channels": [{"channel": "1+Z", "velocity_rms_mm_s": 2.0}],
        },
        "created_at": AT + timedelta(days=2),
        "created_by": "bob (key 3)",
    },
]
RUNNING_FIELDS = ("snapshot_id", "files", "points", "result", "created_by")


def _tables(engine) -> dict[str, sa.Table]:
    meta = sa.MetaData()
    meta.reflect(engine)
    return dict(meta.tables)


def _dump(engine, skip: tuple[str, ...] = ()) -> dict[str, list[dict]]:
    """Every row of every table but alembic_version and ``skip``, by primary key."""
    out = {}
    with engine.connect() as db:
        for name, table in _tables(engine).items():
            if name == "alembic_version" or name in skip:
                continue
            key = list(table.primary_key.columns) or list(table.columns)
            out[name] = [dict(r._mapping) for r in db.execute(sa.select(table).order_by(*key))]
    return out


def _seed_0010(engine) -> None:
    """Two machines, three snapshots, two uploaded files, the three running rows, and a
    status, a limit, a cached result and a job that must come through untouched."""
    t = _tables(engine)
    rows = {
        "machines": [
            {"id": m, "name": f"m{m}", "revision": 1, "created_at": AT, "updated_at": AT}
            for m in (1, 2)
        ],
        "machine_revisions": [
            {
                "id": m,
                "machine_id": m,
                "number": 1,
                "definition": {"name": f"m{m}"},
                "content_hash": f"h{m}",
                "created_at": AT,
                "comment": "",
            }
            for m in (1, 2)
        ],
        "snapshots": [
            {
                "id": s,
                "machine_id": m,
                "revision_id": m,
                "label": f"s{s}",
                "taken_at": AT + timedelta(days=s),
                "condition": {},
                "notes": "",
                "results": {"modes": []},
                "created_at": AT,
            }
            for s, m in ((1, 1), (2, 1), (3, 2))
        ],
        "measurements": [
            {
                "id": 1,
                "snapshot_id": 1,
                "kind": "frf",
                "filename": "f.uff",
                "file_format": "uff",
                "summary": {"lines": 3},
                "data": b"\x00frf",
                "created_at": AT,
                "created_by": "ann (key 2)",
            },
            {
                "id": 2,
                "snapshot_id": 2,
                "kind": "running",
                "filename": "r.csv",
                "file_format": "csv",
                "summary": {"records": [], "speed_rpm": 1500.0},
                "data": b"\x01run",
                "created_at": AT,
                "created_by": None,
            },
        ],
        "running_measurements": OLD_RUNNING,
        "machine_status": [
            {
                "machine_id": 1,
                "status": "warning",
                "reasons": [{"kind": "severity"}],
                "updated_at": AT,
            }
        ],
        "alarm_limits": [
            {
                "id": 1,
                "machine_id": 1,
                "kind": "severity",
                "target": "*",
                "warning": 2.8,
                "alarm": 7.1,
                "created_at": AT,
            }
        ],
        "analysis_cache": [
            {
                "definition_hash": "d",
                "request_hash": "r",
                "kind": "modal",
                "result": "{}",
                "created_at": AT,
            }
        ],
        "jobs": [
            {
                "id": "j1",
                "kind": "identify",
                "state": "done",
                "progress": 1.0,
                "message": "",
                "result": "{}",
                "role": "engineer",
                "created_by": "ann",
                "cancel_requested": False,
                "created_at": AT,
                "heartbeat_at": AT,
            }
        ],
    }
    with engine.begin() as db:
        for name, values in rows.items():
            db.execute(t[name].insert(), values)
        if db.dialect.name == "postgresql":  # explicit ids: move the serials on, as use would
            for name in (
                "machines",
                "machine_revisions",
                "snapshots",
                "measurements",
                "running_measurements",
                "alarm_limits",
            ):
                db.execute(
                    text(
                        f"SELECT setval(pg_get_serial_sequence('{name}', 'id'), "
                        f"(SELECT max(id) FROM {name}))"
                    )
                )


def _check_store_reads(engine) -> int:
    """Every old id resolves through the store to its row; a new running measurement gets
    an id none of them has. Returns the new one's running id."""
    with Session(engine) as session, session.begin():
        for old in OLD_RUNNING:
            row, snap = store.get_running(session, old["id"])
            assert row.running_id == old["id"] and snap.machine_id == old["machine_id"]
            assert {f: getattr(row, f) for f in RUNNING_FIELDS} == {
                f: old[f] for f in RUNNING_FIELDS
            }
            assert row.created_at == old["created_at"]
        for measurement_id in (1, 2):  # files, not running measurements: not found
            with pytest.raises(NotFound):
                store.get_running(session, measurement_id)
        history = store.running_history(session, 1)
        assert [r.running_id for r, _ in history] == [3, 7]
        assert [r.running_id for r in store.running_of_snapshot(session, 3)] == [8]
        assert store.last_measurement(session, 2) == AT + timedelta(days=3)
        new = store.add_running(
            session,
            MeasurementRow(
                snapshot_id=3,
                kind="running",
                filename="e.csv",
                file_format="csv",
                summary={"records": []},
                data=b"",
                files=[],
                points=[],
                result={"worst_zone": "A"},
                created_by="new",
            ),
        )
        assert new.running_id > max(old["id"] for old in OLD_RUNNING)
        assert store.get_running(session, new.running_id)[0] is new
        return new.running_id


def test_migration_0011_moves_running_records_into_measurements(empty_database_url):
    """running_measurements → measurements and back, on a database holding rows of both:
    every row keeps its content, every old running id resolves to its row, the other
    tables are untouched, and ids given later never meet an old one."""
    url = empty_database_url
    upgrade(url, "0010_one_local_key")
    engine = make_engine(url)
    try:
        _seed_0010(engine)
        before = _dump(engine)
        upgrade(url)
        assert "running_measurements" not in inspect(engine).get_table_names()
        after = _dump(engine)
        others = set(before) - {"measurements", "running_measurements"}
        assert {n: after[n] for n in others} == {n: before[n] for n in others}
        files, moved = after["measurements"][:2], after["measurements"][2:]
        new_columns = {"result": None, "files": None, "points": None, "legacy_id": None}
        assert files == [dict(m, **new_columns) for m in before["measurements"]]
        assert [m["legacy_id"] for m in moved] == [3, 7, 8]
        for m, old in zip(moved, before["running_measurements"], strict=True):
            assert {f: m[f] for f in (*RUNNING_FIELDS, "created_at")} == {
                f: old[f] for f in (*RUNNING_FIELDS, "created_at")
            }
            assert m["kind"] == "running" and m["id"] > 8
        assert [(m["filename"], m["file_format"]) for m in moved] == [
            ("a.csv", "csv"),
            ("b.uff, c.uff", "uff"),
            ("d.csv", "csv"),
        ]
        assert [m["summary"]["speed_rpm"] for m in moved] == [1500.0, None, None]
        new_id = _check_store_reads(engine)

        downgrade(url, "0010_one_local_key")
        down = _dump(engine)
        assert {n: down[n] for n in others} == {n: before[n] for n in others}
        assert down["measurements"] == before["measurements"]
        kept, added = down["running_measurements"][:3], down["running_measurements"][3:]
        assert kept == before["running_measurements"]
        assert [(r["id"], r["snapshot_id"], r["machine_id"]) for r in added] == [(new_id, 3, 2)]
        with engine.begin() as db:  # the old table's own counter is past every id it holds
            t = _tables(engine)["running_measurements"]
            values = {k: v for k, v in OLD_RUNNING[0].items() if k != "id"}
            got = db.execute(t.insert().values(values).returning(t.c.id)).scalar_one()
        assert got > new_id
    finally:
        engine.dispose()


def test_running_answers_survive_the_migration_round_trip(tmp_path, database_url):
    """Through the API: running uploads answered before a downgrade to 0010 and the
    upgrade back (at the next start) are answered the same after it, id for id (the ids
    the old table gave them, now legacy ids); a later upload gets an id none of them had."""
    from tests.api.test_running_api import sine_csv, snapshot, upload
    from tests.conftest import make_client

    def answers(c) -> dict[str, object]:
        paths = [f"/api/running/{i}" for i in ids] + [
            f"/api/running/{i}/charts/spectrum" for i in ids
        ]
        paths += [f"/api/snapshots/{s}/running" for s in sids] + ["/api/machines/1/running"]
        out = {}
        for p in paths:
            r = c.get(p)
            assert r.status_code == 200, (p, r.text)
            out[p] = r.json()
        return out

    with make_client(tmp_path, database_url=database_url) as c:
        sids = [snapshot(c, "one"), snapshot(c, "two")]
        ids = []
        for sid, amp in ((sids[0], 1e-3), (sids[1], 2e-3), (sids[1], 3e-3)):
            r = upload(c, sid, [("run.csv", sine_csv([amp]))], speed_rpm=2850)
            assert r.status_code == 201, r.text
            ids.append(r.json()["id"])
        before = answers(c)
    downgrade(database_url, "0010_one_local_key")
    with make_client(tmp_path, database_url=database_url) as c:  # start-up upgrades
        assert answers(c) == before
        r = upload(c, sids[0], [("run.csv", sine_csv([4e-3]))], speed_rpm=2850)
        assert r.status_code == 201, r.text
        assert r.json()["id"] > max(ids)
        assert c.get(f"/api/running/{r.json()['id']}").json() == r.json()


def test_json_columns_round_trip_as_the_standard_library_reads_them():
    """JSON columns are written by orjson and read back equal to what the standard
    library's text gives; what orjson refuses (integer keys, NaN written by an older
    serialiser, integers past 64 bits) falls back to the standard library."""
    import json

    from app.db.session import json_text, json_value

    value = {"a": [1, 2.5, -3e-300, 1e300], "b": {"c": None, "d": "µ—Hz"}, "e": True}
    assert json.loads(json_text(value)) == value
    assert json_value(json.dumps(value)) == value
    assert json_value(json_text({1: "x"})) == {"1": "x"}  # as the standard library writes it
    assert json_value(json_text(2**70)) == 2**70
    nan = json_value('{"x": NaN}')["x"]
    assert nan != nan
