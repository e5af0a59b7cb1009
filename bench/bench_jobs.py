"""Jobs per minute: RQ with 1 and with 2 workers, and the local pool with 1 and 2 worker
processes, measured in one run (the 2-worker figures as ratios to the 1-worker ones).

Each configuration is a uvicorn server (bench_service.server) on its own SQLite file; the RQ
ones share one redis-server (started here, as the tests do) and run ``python -m app.worker``
processes. A batch is ``JOBS`` inline Campbell diagrams of FD-3 (``SPEEDS`` speeds each,
asked for with ``Prefer: respond-async``) submitted at once; its rate is jobs / wall time
from the first submission to the last job done, polled every 50 ms. The figure is the median
of ``REPEATS`` batches after one warm-up job (worker start-up and imports not counted).
Run: `.venv/bin/python bench/bench_jobs.py`.
"""

from __future__ import annotations

import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.dynamics import preset_dict  # noqa: E402
from bench.bench_service import server  # noqa: E402
from tests.redis_server import redis_server  # noqa: E402

JOBS = 12
SPEEDS = 120
REPEATS = 3
BODY: dict[str, Any] = {"machine": preset_dict("fd3"), "speeds": SPEEDS}
PREFER = {"Prefer": "respond-async"}


@contextmanager
def rq_workers(n: int, env: dict[str, str]) -> Iterator[None]:
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "app.worker"],
            cwd=ROOT,
            env=os.environ | env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        for _ in range(n)
    ]
    try:
        yield
    finally:
        for p in procs:
            with suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)


def batch(client: httpx.Client, jobs: int) -> float:
    """Wall time, s, of ``jobs`` jobs submitted at once until all are done."""
    t0 = time.perf_counter()
    pending = []
    for _ in range(jobs):
        r = client.post("/api/analysis/campbell", json=BODY, headers=PREFER)
        assert r.status_code == 202, r.text[:300]
        pending.append(r.headers["Location"])
    while pending:
        state = client.get(pending[0]).json()
        if state["state"] == "done":
            pending.pop(0)
            continue
        assert state["state"] in ("queued", "running"), state
        time.sleep(0.05)
    return time.perf_counter() - t0


def rate(settings: dict[str, str], rq: int, label: str) -> float:
    """Median jobs per minute of one configuration (``rq`` RQ workers, 0: local pool)."""
    db = Path(tempfile.mkdtemp()) / "jobs.db"
    # the server's and the workers'; the job caps above one batch (this measures the rate,
    # not the quotas: bench_campaign.py does)
    settings = settings | {
        "DATABASE_URL": f"sqlite:///{db}",
        "JOB_MAX_PER_KEY": str(JOBS),
        "JOB_MAX_TOTAL": str(JOBS),
    }
    with (
        server(settings) as (base, auth),
        httpx.Client(base_url=base, headers=auth, timeout=60) as client,
        rq_workers(rq, settings),
    ):
        batch(client, 1)  # warm-up: workers started, core imported
        times = [batch(client, JOBS) for _ in range(REPEATS)]
    per_min = JOBS / statistics.median(times) * 60
    print(f"{label:<28} {per_min:7.1f} jobs/min  (median of {REPEATS} batches of {JOBS})")
    return per_min


def main() -> None:
    print(f"FD-3 Campbell, {SPEEDS} speeds, {JOBS} jobs a batch")
    with redis_server() as url:
        rq1 = rate({"REDIS_URL": url}, 1, "RQ, 1 worker")
        rq2 = rate({"REDIS_URL": url}, 2, "RQ, 2 workers")
    local1 = rate({"ANALYSIS_WORKERS": "1"}, 0, "local pool, 1 process")
    local2 = rate({"ANALYSIS_WORKERS": "2"}, 0, "local pool, 2 processes")
    print(f"RQ 2 workers / 1 worker: {rq2 / rq1:.2f}×; local 2 / 1: {local2 / local1:.2f}×")


if __name__ == "__main__":
    main()
