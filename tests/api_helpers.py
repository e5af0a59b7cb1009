"""Helpers for the API tests: an app on a temporary SQLite file and a view of its tables."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy import text

TABLES = ("machines", "machine_revisions", "snapshots", "analysis_cache", "measurements")


def db_state(client: TestClient) -> dict[str, list[tuple[Any, ...]]]:
    """Every row of every table, to show that a failed request wrote nothing."""
    engine = client.app.state.engine  # type: ignore[attr-defined]
    with engine.connect() as conn:
        return {t: [tuple(r) for r in conn.execute(text(f"SELECT * FROM {t} ORDER BY 1"))]
                for t in TABLES}  # fmt: skip


def count(client: TestClient, table: str) -> int:
    return len(db_state(client)[table])
