"""Several instances of the app (uvicorn processes standing in for hosts) on one PostgreSQL
database: no lost update across them, and one analysis cache for all."""

from __future__ import annotations

import httpx
from sqlalchemy import create_engine, func, select, update

from app.db.models import CacheRow
from tests.edit_campaign import run_edits, verify
from tests.live_server import key_on, live_server
from tests.pg_server import TEMPLATE


def test_two_instances_on_postgresql_lose_no_update(pg, tmp_path):
    with pg.database(TEMPLATE) as url:
        auth = {"Authorization": f"Bearer {key_on(url, 'engineer')}"}
        env = {"DATABASE_URL": url}
        with (
            live_server(tmp_path / "a.db", env=env) as a,
            live_server(tmp_path / "b.db", env=env) as b,
        ):
            # 2 × 8 GET → PUT If-Match clients, half on each instance; bounded: 15 s, or
            # 12 accepted edits per client
            run = run_edits([a.base, b.base], 1, clients=16, seconds=15.0, max_edits=12,
                            headers=auth)  # fmt: skip
            verdict = verify(b.base, 1, run, headers=auth)
            history = httpx.get(f"{a.base}/api/machines/1/revisions", headers=auth).json()
    assert run.server_errors == 0 and run.transport_errors == 0, run.statuses
    assert set(run.statuses) <= {200, 412}, run.statuses
    # real contention across the instances: edits accepted on both, others refused as stale
    # (a token is c<client>e<edit>; client i talks to instance i mod 2)
    instances = {int(token[1:].split("e")[0]) % 2 for _, token in run.accepted}
    assert instances == {0, 1} and run.statuses[412] > 0, run.statuses
    assert verdict.lost == 0
    assert verdict.wrong_revision == 0  # each acknowledged revision holds its own edit last
    assert verdict.not_linear == 0
    assert verdict.torn_reads == 0
    # one revision per accepted write, after the seeded revision 1
    assert len(history) == 1 + verdict.accepted
    assert sorted(rev for rev, _ in run.accepted) == list(range(2, 2 + verdict.accepted))


def test_an_analysis_computed_on_one_instance_is_a_hit_on_the_other(pg, tmp_path):
    with pg.database(TEMPLATE) as url:
        auth = {"Authorization": f"Bearer {key_on(url, 'viewer')}"}
        env = {"DATABASE_URL": url}
        engine = create_engine(url)
        try:
            with (
                live_server(tmp_path / "a.db", env=env) as a,
                live_server(tmp_path / "b.db", env=env) as b,
            ):
                count = select(func.count()).select_from(CacheRow)
                with engine.connect() as db:
                    assert db.scalar(count) == 0
                on_a = httpx.post(f"{a.base}/api/machines/1/modal", headers=auth, timeout=60)
                assert on_a.status_code == 200
                with engine.connect() as db:
                    assert db.scalar(count) == 1  # A stored its result
                on_b = httpx.post(f"{b.base}/api/machines/1/modal", headers=auth, timeout=60)
                assert on_b.status_code == 200 and on_b.content == on_a.content
                with engine.begin() as db:
                    assert db.scalar(count) == 1  # B stored nothing new
                    # mark the stored text (a trailing space keeps it valid JSON): an
                    # answer that carries the mark was read from the shared cache, not
                    # recomputed by B
                    db.execute(update(CacheRow).values(result=CacheRow.result + " "))
                again = httpx.post(f"{b.base}/api/machines/1/modal", headers=auth, timeout=60)
                assert again.status_code == 200 and again.content == on_a.content + b" "
        finally:
            engine.dispose()
