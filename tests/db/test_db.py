"""Alembic migrations against the models (on SQLite and PostgreSQL), and the SQLite
connection settings."""

from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect, text

from app.db.migrate import downgrade, upgrade
from app.db.models import Base
from app.db.session import make_engine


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
