"""No lost update: 8 GET → edit → PUT clients on 2 uvicorn workers (real server)."""

from __future__ import annotations

import pytest

from tests.edit_campaign import run_edits, verify
from tests.live_server import live_server, seeded_with_key


@pytest.mark.slow  # a campaign of edits on a two-worker server (about two minutes under load)
def test_eight_editors_on_two_workers_lose_no_update(tmp_path):
    db = tmp_path / "edits.db"
    auth = {"Authorization": f"Bearer {seeded_with_key(db, 'engineer', 'editors')}"}
    with live_server(db, workers=2) as server:
        # bounded: 10 s, or 25 accepted edits per client
        run = run_edits(server.base, 1, clients=8, seconds=10.0, max_edits=25, headers=auth)
        verdict = verify(server.base, 1, run, headers=auth)
    assert run.server_errors == 0 and run.transport_errors == 0, run.statuses
    assert set(run.statuses) <= {200, 412}, run.statuses
    # real contention happened: edits were accepted and others refused as stale
    assert verdict.accepted >= 8 and run.statuses[412] > 0, run.statuses
    assert verdict.lost == 0
    assert verdict.wrong_revision == 0  # each acknowledged revision holds its own edit last
    assert verdict.not_linear == 0
    assert verdict.torn_reads == 0  # every GET: ETag, revision and definition agree
