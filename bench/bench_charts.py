"""Charts: cached against drawn on each request, uncached against the analyses they draw,
and /api/health while charts are being drawn; every baseline measured in the same run.

The server is uvicorn in a subprocess (one app process, ANALYSIS_WORKERS=2) on a temporary
SQLite file (bench_service.server). Measured:

1. Throughput of a cached `GET charts/frequencies` at c = 16 over HTTP, driven by `wrk`
   (Debian package `wrk`: one C thread, keep-alive connections; a Python client on the
   same two cores costs more per request than the server and would be what is measured;
   without wrk the bench falls back to httpx and says so), against the behaviour before
   charts were cached: the same figure drawn on every request, measured by
   calling that path directly (the cached modal analysis read + `frequencies_figure` +
   `to_json`) from 16 threads of this process, no HTTP at all (so the baseline is, if
   anything, flattered). Also the mode chart (3D, animated) cached against a cache bypass
   over HTTP: a different `scale` on every request draws the figure anew from the cached
   modal analysis, as every request did before.
2. An uncached `POST charts/unbalance` and `charts/frf`, each on a freshly stored copy of
   FD-3, against the uncached analyses (the same requests' POST /unbalance (+ the
   resonance zones the chart shades) and POST /frf) on other fresh copies. Medians.
3. /api/health latency, idle and while 4 clients keep asking for uncached charts.

Run: `.venv/bin/python bench/bench_charts.py` (part of `make bench`).
"""

from __future__ import annotations

import argparse
import asyncio
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app import figures  # noqa: E402
from app.dynamics import preset_dict  # noqa: E402
from bench.bench_service import server, server_ms  # noqa: E402

FD3 = preset_dict("fd3")
NOSE = {"body": "spindle", "point": [0.0, 0.0, 0.15], "direction": "x"}
FRF = {"input": NOSE, "outputs": [NOSE], "f_min_hz": 2.0, "f_max_hz": 300.0, "points": 2000}
UNBALANCE: dict[str, Any] = {}  # the defaults: 200 speeds, ISO 10816-1 class I
Request = tuple[str, str, dict[str, Any] | None]


async def drive(
    base: str, auth: dict[str, str], requests: Iterable[Request], concurrency: int
) -> tuple[int, float, int]:
    """(requests, seconds, errors) with ``concurrency`` in flight."""
    queue = iter(requests)
    sent = errors = 0

    async def worker(http: httpx.AsyncClient) -> None:
        nonlocal sent, errors
        for method, path, body in queue:
            sent += 1
            try:
                r = await http.request(method, path, json=body)
                errors += not r.is_success
            except httpx.TransportError:  # a dropped keep-alive connection: counted
                errors += 1

    limits = httpx.Limits(max_connections=concurrency, max_keepalive_connections=concurrency)
    async with httpx.AsyncClient(base_url=base, timeout=120, limits=limits, headers=auth) as http:
        t0 = time.perf_counter()
        await asyncio.gather(*(worker(http) for _ in range(concurrency)))
        return sent, time.perf_counter() - t0, errors


def rate(base: str, auth: dict[str, str], requests: list[Request], c: int) -> float:
    sent, seconds, errors = asyncio.run(drive(base, auth, requests, c))
    if errors:
        print(f"  ({errors} of {sent} requests failed)")
    return (sent - errors) / seconds


WRK_SECONDS = 5


def wrk_rate(
    base: str, auth: dict[str, str], path: str, c: int, script: Path | None = None
) -> float:
    """Successful requests per second of ``GET path`` (or what the Lua ``script`` sends)
    with ``c`` connections, by wrk over WRK_SECONDS (httpx GETs when wrk is not
    installed)."""
    if shutil.which("wrk") is None:
        return rate(base, auth, [("GET", path, None)] * 800, c)
    header = [arg for k, v in auth.items() for arg in ("-H", f"{k}: {v}")]
    lua = ["-s", str(script)] if script else []
    out = subprocess.run(
        ["wrk", "-t1", f"-c{c}", f"-d{WRK_SECONDS}s", *header, *lua, base + path],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    total = int(re.search(r"(\d+) requests in", out).group(1))  # type: ignore[union-attr]
    bad = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
    errors = re.search(r"Socket errors: connect (\d+), read (\d+), write (\d+), timeout (\d+)", out)
    failed = (int(bad.group(1)) if bad else 0) + (
        sum(int(g) for g in errors.groups()) if errors else 0
    )
    if failed:
        print(f"  ({failed} of {total} requests to {path} failed)")
    seconds = float(re.search(r"requests in ([\d.]+)s", out).group(1))  # type: ignore[union-attr]
    return (total - failed) / seconds


def threads_rate(fn: Callable[[], Any], n: int, c: int) -> float:
    """Calls per second of ``fn`` from ``c`` threads, ``n`` calls in all."""
    left = [n]
    lock = threading.Lock()

    def work() -> None:
        while True:
            with lock:
                if left[0] <= 0:
                    return
                left[0] -= 1
            fn()

    threads = [threading.Thread(target=work) for _ in range(c)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return n / (time.perf_counter() - t0)


def drawn_each_time(db_url: str) -> Callable[[], str]:
    """The chart path as it was before charts were cached: the cached modal analysis read
    from the server's database, the figure drawn and serialised."""
    from app.config import Settings
    from app.db.session import make_engine, make_session_factory
    from app.schemas import ModalRequest
    from app.services.analysis import machine_modal
    from app.services.machines import machine_with_definition

    settings = Settings(database_url=db_url, analysis_workers=0)
    factory = make_session_factory(make_engine(db_url))
    import orjson

    def draw() -> str:
        with factory() as session:
            _, rev = machine_with_definition(session, 1)
            modal = orjson.loads(machine_modal(session, settings, 1, ModalRequest()))
            return str(figures.frequencies_figure(modal, rev.definition["name"]).to_json())

    return draw


def timed_call(fn: Callable[[], Any]) -> float:
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) * 1e3


def fresh_copies(client: httpx.Client, n: int, tag: str) -> list[int]:
    return [
        client.post("/api/machines", json=FD3 | {"name": f"FD-3 {tag} {i}"}).json()["id"]
        for i in range(n)
    ]


def timed(client: httpx.Client, path: str, body: dict[str, Any]) -> float:
    t0 = time.perf_counter()
    r = client.post(path, json=body)
    assert r.status_code == 200, r.text[:300]
    return time.perf_counter() - t0


def median_ms(xs: list[float]) -> float:
    return 1e3 * statistics.median(xs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5, help="uncached charts per kind")
    args = ap.parse_args()
    db_url = f"sqlite:///{tempfile.mkdtemp()}/bench.db"
    settings = {"ANALYSIS_WORKERS": "2", "DATABASE_URL": db_url}
    with (
        server(settings) as (base, auth),
        httpx.Client(base_url=base, timeout=120, headers=auth) as client,
    ):
        # 1. cached chart throughput against drawing on every request
        freq = ("GET", "/api/machines/1/charts/frequencies", None)
        assert client.get(freq[1]).status_code == 200  # analysis and chart now cached
        cached = statistics.median(wrk_rate(base, auth, freq[1], 16) for _ in range(3))
        # per-request cost on the server (Server-Timing), sequential: what bounds one
        # worker's throughput whatever the client costs
        served = [server_ms(client.get(freq[1])) for _ in range(60)]
        draw = drawn_each_time(db_url)
        draw()
        drawn = [timed_call(draw) for _ in range(30)]
        rebuilt = statistics.median(threads_rate(draw, 120, 16) for _ in range(3))
        mode = "/api/machines/1/charts/mode?index=7"
        client.get(mode)
        mode_cached = statistics.median(wrk_rate(base, auth, mode, 16) for _ in range(3))
        bypass = [("GET", f"{mode}&scale={1 + i * 1e-3}", None) for i in range(3 * 60)]
        mode_rebuilt = statistics.median(
            rate(base, auth, bypass[k * 60 : (k + 1) * 60], 16) for k in range(3)
        )
        # 2. uncached charts against the analyses they draw, each on a fresh copy
        ids = fresh_copies(client, 4 * args.repeats, "uncached")
        groups = [ids[k * args.repeats : (k + 1) * args.repeats] for k in range(4)]
        unb_chart = [timed(client, f"/api/machines/{m}/charts/unbalance", UNBALANCE)
                     for m in groups[0]]  # fmt: skip
        unb_alone, zones_alone = [], []
        for m in groups[1]:
            unb_alone.append(timed(client, f"/api/machines/{m}/unbalance", UNBALANCE))
            zones_alone.append(timed(client, f"/api/machines/{m}/resonance-zones", {}))
        frf_chart = [timed(client, f"/api/machines/{m}/charts/frf", FRF) for m in groups[2]]
        frf_alone = [timed(client, f"/api/machines/{m}/frf", FRF) for m in groups[3]]
        # 3. health while charts are drawn
        idle = [health_ms(client) for _ in range(40)]
        busy = health_while_drawing(base, auth, client, 4)

    print("## Charts, one app process (uvicorn), ANALYSIS_WORKERS=2")
    client = "wrk" if shutil.which("wrk") else "httpx: client-bound, install wrk"
    print(f"cached GET charts/frequencies, c=16:      {cached:8.1f} req/s ({client})")
    print(f"drawn on every request (16 threads):      {rebuilt:8.1f} /s (in-process, no HTTP)")
    print(f"ratio (goal >= 20x):                      {cached / rebuilt:8.1f} x")
    sm, dm = statistics.median(served), statistics.median(drawn)
    print(f"per request: cached, server-side {sm:6.2f} ms; drawn {dm:6.2f} ms: {dm / sm:6.1f} x")
    print(f"cached GET charts/mode (animated), c=16:  {mode_cached:8.1f} req/s")
    print(f"  drawn each time (new scale), c=16:      {mode_rebuilt:8.1f} req/s")
    print(f"  ratio:                                  {mode_cached / mode_rebuilt:8.1f} x")
    u, a, z = median_ms(unb_chart), median_ms(unb_alone), median_ms(zones_alone)
    print(f"uncached POST charts/unbalance:           {u:8.1f} ms")
    print(
        f"  uncached unbalance analysis alone:      {a:8.1f} ms (+ zones {z:.1f} ms = {a + z:.1f})"
    )
    print(f"  ratio to the analyses it draws (goal <= 5x): {u / (a + z):5.2f} x "
          f"({u / a:.2f} x the unbalance alone)")  # fmt: skip
    f, fa = median_ms(frf_chart), median_ms(frf_alone)
    print(f"uncached POST charts/frf (2000 points):   {f:8.1f} ms")
    print(f"  uncached FRF analysis alone:            {fa:8.1f} ms")
    print(f"  ratio (goal <= 5x):                     {f / fa:8.2f} x")
    print(f"GET /api/health idle:                     {summary(idle)}")
    print(f"  while 4 clients draw uncached charts:   {summary(busy)}")


def health_ms(client: httpx.Client) -> float:
    t0 = time.perf_counter()
    assert client.get("/api/health").status_code == 200
    return (time.perf_counter() - t0) * 1e3


def summary(ms: list[float]) -> str:
    p95 = statistics.quantiles(ms, n=20)[-1]
    return f"median {statistics.median(ms):6.2f} ms, p95 {p95:6.2f}, max {max(ms):6.2f} ms"


def health_while_drawing(
    base: str, auth: dict[str, str], client: httpx.Client, clients: int
) -> list[float]:
    """Health latencies while ``clients`` threads each draw uncached charts (FRF and
    unbalance on fresh copies, alternating) until the probe has its samples."""
    ids = fresh_copies(client, 6 * clients, "busy")
    stop = threading.Event()
    started = threading.Barrier(clients + 1)

    def drawing(mine: list[int]) -> None:
        with httpx.Client(base_url=base, timeout=120, headers=auth) as c:
            started.wait()
            for j, m in enumerate(mine):
                if stop.is_set():
                    return
                kind, body = ("frf", FRF) if j % 2 else ("unbalance", UNBALANCE)
                assert c.post(f"/api/machines/{m}/charts/{kind}", json=body).is_success

    threads = [threading.Thread(target=drawing, args=(ids[k::clients],)) for k in range(clients)]
    for t in threads:
        t.start()
    started.wait()
    time.sleep(0.3)  # the first charts are being drawn
    ms = []
    t_end = time.perf_counter() + 6.0
    while time.perf_counter() < t_end:
        ms.append(health_ms(client))
        time.sleep(0.02)
    stop.set()
    for t in threads:
        t.join()
    return ms


if __name__ == "__main__":
    main()
