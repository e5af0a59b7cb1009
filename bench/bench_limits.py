"""Health and cached-read latency while the analysis pool is saturated, against the same
latencies idle, measured in one run; and how the excess load is refused.

The server is uvicorn in a subprocess (2 worker processes, queue of 8) on a temporary
SQLite file. Saturation: 16 concurrent uncached analyses of a 900-DOF chain (each well over
10 s of one core), so 2 run, 8 wait and 6 are refused with 503 at once. Latency is the
client's wall time of GET /api/health and of a cached POST /api/machines/1/modal. Of the
analyses that run, those past ANALYSIS_TIMEOUT_S end 503 (worker killed) and those that
finish end 422: their ~70 MB answer is over MAX_RESPONSE_BYTES.
Run: `.venv/bin/python bench/bench_limits.py`.
"""

from __future__ import annotations

import statistics
import sys
import threading
import time
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.dynamics.examples import chain  # noqa: E402
from bench.bench_service import server  # noqa: E402

HEAVY: dict[str, Any] = {"machine": chain(150).to_dict()}


def latency_ms(client: httpx.Client, method: str, url: str, n: int, **kw: Any) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        r = client.request(method, url, **kw)
        out.append((time.perf_counter() - t0) * 1e3)
        assert r.status_code == 200, r.text[:300]
    return out


def summary(times: list[float]) -> str:
    p95 = statistics.quantiles(times, n=20)[-1]
    return f"median {statistics.median(times):7.2f} ms, p95 {p95:7.2f} ms, max {max(times):7.2f} ms"


def main(samples: int = 40) -> None:
    settings = {
        "ANALYSIS_WORKERS": "2",
        "ANALYSIS_QUEUE": "8",
        "ANALYSIS_TIMEOUT_S": "20",
        "ANALYSIS_QUEUE_WAIT_S": "60",
        "MAX_BODIES": "150",
        "MAX_COST_MODAL": "1e9",
    }
    with (
        server(settings) as (base, auth),
        httpx.Client(base_url=base, timeout=120, headers=auth) as client,
    ):
        client.post("/api/machines/1/modal", json={})  # cached from now on
        idle_health = latency_ms(client, "GET", "/api/health", samples)
        idle_read = latency_ms(client, "POST", "/api/machines/1/modal", samples, json={})
        statuses: list[int] = []

        def heavy() -> None:
            with httpx.Client(base_url=base, timeout=120, headers=auth) as c:
                statuses.append(c.post("/api/analysis/modal", json=HEAVY).status_code)

        threads = [threading.Thread(target=heavy) for _ in range(16)]
        for t in threads:
            t.start()
        while len(statuses) < 6:  # the 6 beyond workers + queue are refused at once
            time.sleep(0.05)
        busy_health = latency_ms(client, "GET", "/api/health", samples)
        busy_read = latency_ms(client, "POST", "/api/machines/1/modal", samples, json={})
        refused_while_measuring = statuses.count(503)
        for t in threads:
            t.join()
    print("health, idle      :", summary(idle_health))
    print("health, saturated :", summary(busy_health))
    print("cached read, idle :", summary(idle_read))
    print("cached read, sat. :", summary(busy_read))
    ratio = statistics.median(busy_health) / statistics.median(idle_health)
    print(f"saturated/idle health median: {ratio:.2f}×")
    print(f"16 heavy analyses: {refused_while_measuring} refused (503) at once; final statuses",
          {s: statuses.count(s) for s in sorted(set(statuses))})  # fmt: skip


if __name__ == "__main__":
    main()
