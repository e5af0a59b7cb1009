"""Capacity of one instance: throughput and latency of a plant's read traffic at growing
machine counts and clients, in one run.

One uvicorn process (ANALYSIS_WORKERS=2) on a temporary SQLite file holds N stored
machines (copies of FD-3, each analysed once, so reads are cache hits as in steady
operation); c clients in flight each send a mix for random machines: GET the machine,
its cached modal analysis (POST /modal) and its cached frequency chart. Reported per
(N, c): requests/s, median and p95 latency, errors. The first row (N = 1, c = 1) is the
baseline of the same run.
Run: `.venv/bin/python bench/bench_capacity.py [--machines 1,100,400] [--clients 1,16,64]`.
"""

from __future__ import annotations

import argparse
import asyncio
import random
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.dynamics import preset_dict  # noqa: E402
from bench.bench_service import server  # noqa: E402

FD3 = preset_dict("fd3")


def mix(ids: list[int], n: int, rng: random.Random) -> list[tuple[str, str, Any]]:
    out: list[tuple[str, str, Any]] = []
    for _ in range(n):
        m = rng.choice(ids)
        out.append(
            rng.choice(
                [
                    ("GET", f"/api/machines/{m}", None),
                    ("POST", f"/api/machines/{m}/modal", {}),
                    ("GET", f"/api/machines/{m}/charts/frequencies", None),
                ]
            )
        )
    return out


async def load(
    base: str, auth: dict[str, str], requests: list[tuple[str, str, Any]], c: int
) -> tuple[float, list[float], int]:
    """(requests/s, latencies ms, errors) with ``c`` requests in flight."""
    queue = iter(requests)
    ms: list[float] = []
    errors = 0

    async def worker(http: httpx.AsyncClient) -> None:
        nonlocal errors
        for method, path, body in queue:
            t0 = time.perf_counter()
            r = await http.request(method, path, json=body)
            ms.append((time.perf_counter() - t0) * 1e3)
            errors += not r.is_success

    limits = httpx.Limits(max_connections=c, max_keepalive_connections=c)
    async with httpx.AsyncClient(base_url=base, timeout=120, limits=limits, headers=auth) as http:
        t0 = time.perf_counter()
        await asyncio.gather(*(worker(http) for _ in range(c)))
        return len(requests) / (time.perf_counter() - t0), ms, errors


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--machines", default="1,100,400")
    ap.add_argument("--clients", default="1,16,64")
    ap.add_argument("--requests", type=int, default=600)
    args = ap.parse_args()
    counts = [int(x) for x in args.machines.split(",")]
    clients = [int(x) for x in args.clients.split(",")]
    rng = random.Random(12)
    rows = []
    with (
        server({"ANALYSIS_WORKERS": "2"}) as (base, auth),
        httpx.Client(base_url=base, timeout=120, headers=auth) as client,
    ):
        ids = [1]
        for n in counts:
            while len(ids) < n:  # stored and analysed once: reads are cache hits
                r = client.post("/api/machines", json=FD3 | {"name": f"FD-3 #{len(ids)}"})
                mid = r.json()["id"]
                client.post(f"/api/machines/{mid}/modal", json={})
                client.get(f"/api/machines/{mid}/charts/frequencies")
                ids.append(mid)
            client.post("/api/machines/1/modal", json={})
            client.get("/api/machines/1/charts/frequencies")
            for c in clients:
                reqs = mix(ids, max(args.requests, 4 * c), rng)
                rate, ms, errors = asyncio.run(load(base, auth, reqs, c))
                p95 = statistics.quantiles(ms, n=20)[-1]
                rows.append((n, c, rate, statistics.median(ms), p95, errors, len(reqs)))
    print("## Capacity: one instance (uvicorn, 1 process, SQLite), cached reads of N machines")
    print("| machines | clients | req/s | median ms | p95 ms | errors |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n, c, rate, med, p95, errors, total in rows:
        print(f"| {n} | {c} | {rate:.0f} | {med:.1f} | {p95:.1f} | {errors} / {total} |")


if __name__ == "__main__":
    main()
