"""The campaign's figures, measured again (`make bench`): load held, health latency while
analyses saturate the workers, lost updates, kills survived.

Everything runs on loopback against uvicorn in subprocesses on temporary SQLite files
(`--workers 2`, as in the campaign), with an httpx/asyncio load generator, bounded in
requests and time:

- load: throughput and errors of a cached analysis (repeated FD-3 modal), an uncached one
  (the first modal analysis of a freshly stored copy of FD-3) and an inline one (FD-3
  given in the request) at c = 1, 16, 64; median of repeats;
- health: GET /api/health and a cached modal while inline Campbell diagrams at c = 64 keep
  the workers busy, p50/p99 against the same requests idle (baseline of the same run);
- lost updates: 8 GET → edit → PUT clients on one machine (tests/edit_campaign.py);
- kills: kill -9 at a random moment of a first start (after the start-up lock is taken),
  then a start on the same file must come up with FD-3 once and an intact file; and kill -9
  of a server under concurrent creates, then every acknowledged create must be there;
- uploads (``--uploads``, alone with ``--uploads-only``): 4 concurrent 60 MB CSV uploads to
  ``POST /api/snapshots/{id}/measurements`` (3 of valid time records, 1 of bad lines)
  while GET /api/health is polled: the worst health latency and the server's largest
  resident memory (the uvicorn process and its worker processes, from /proc) against the
  goals (0.5 s, 1.5 GB), and each upload's status and time;
- outside (``--outside``, alone with ``--outside-only``): job quotas (one viewer's 60
  submits at once, then six viewers past the total cap), a full disk (SQLite on a small
  tmpfs), Redis down and PostgreSQL down for 10 s under load, counted by status
  (:mod:`bench.campaign_outside`).
"""

from __future__ import annotations

import argparse
import asyncio
import random
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.dynamics import preset_dict  # noqa: E402
from bench import campaign_outside  # noqa: E402
from tests.edit_campaign import run_edits, verify  # noqa: E402
from tests.live_server import (  # noqa: E402
    create_key,
    database_state,
    healthy,
    live_server,
    start_server,
    startup_steps,
    stop_server,
    wait_until,
)

LEVELS = (1, 16, 64)
FD3 = preset_dict("fd3")
Request = tuple[str, str, dict[str, Any] | None]  # method, path, JSON body


@dataclass(frozen=True)
class Load:
    requests: int
    seconds: float
    errors: int

    @property
    def rate(self) -> float:
        return self.requests / self.seconds


#: The benchmark's admin key for the load server (set in main(); see docs/security.md).
AUTH: dict[str, str] = {}


def auth_for(db: Path) -> dict[str, str]:
    """Headers with a new admin key on ``db`` (the CLI migrates the file first)."""
    return {"Authorization": f"Bearer {create_key(db, 'admin', 'bench')}"}


async def drive(base: str, requests: Iterable[Request], concurrency: int) -> Load:
    """Send ``requests`` with ``concurrency`` in flight; an error is anything but 2xx."""
    queue = iter(requests)
    sent = errors = 0

    async def worker(http: httpx.AsyncClient) -> None:
        nonlocal sent, errors
        for method, path, body in queue:
            sent += 1
            try:
                r = await http.request(method, path, json=body)
                errors += not r.is_success
            except httpx.HTTPError:
                errors += 1

    limits = httpx.Limits(max_connections=concurrency, max_keepalive_connections=concurrency)
    async with httpx.AsyncClient(base_url=base, timeout=120, limits=limits, headers=AUTH) as http:
        t0 = time.perf_counter()
        await asyncio.gather(*(worker(http) for _ in range(concurrency)))
        return Load(sent, time.perf_counter() - t0, errors)


def count(kind: str, c: int) -> int:
    """Requests of one run: enough to keep c in flight for a while, bounded."""
    return max(64, 8 * c) if kind == "cached" else max(16, 3 * c)


def load_table(base: str, repeats: int) -> list[tuple[str, int, float, int, int]]:
    """(kind, c, median req/s, errors over all repeats, requests over all repeats)."""
    modal: Request = ("POST", "/api/machines/1/modal", {})
    asyncio.run(drive(base, [modal] * 4, 1))  # the cached result exists from here on
    copies = sum(count("uncached", c) for c in LEVELS) * repeats
    creates: list[Request] = [
        ("POST", "/api/machines", FD3 | {"name": f"FD-3 copy {i}"}) for i in range(copies)
    ]
    asyncio.run(drive(base, creates, 16))
    listed = httpx.get(f"{base}/api/machines", timeout=30, headers=AUTH).json()
    ids = iter([m["id"] for m in listed if m["name"].startswith("FD-3 copy ")])
    make: dict[str, Callable[[], Request]] = {
        "cached": lambda: modal,
        "uncached": lambda: ("POST", f"/api/machines/{next(ids)}/modal", {}),
        "inline": lambda: ("POST", "/api/analysis/modal", {"machine": FD3}),
    }
    rows = []
    for kind, request in make.items():
        for c in LEVELS:
            runs = [
                asyncio.run(drive(base, [request() for _ in range(count(kind, c))], c))
                for _ in range(repeats)
            ]
            rows.append((kind, c, statistics.median(r.rate for r in runs),
                         sum(r.errors for r in runs), sum(r.requests for r in runs)))  # fmt: skip
    return rows


def percentiles(samples: list[float]) -> tuple[float, float]:
    q = statistics.quantiles(samples, n=100, method="inclusive")
    return statistics.median(samples), q[98]


async def probe_latency(base: str, seconds: float) -> dict[str, list[float]]:
    """Sequential GET /api/health and cached modal for ``seconds``: latencies, ms."""
    out: dict[str, list[float]] = {"health": [], "cached": [], "errors": []}
    async with httpx.AsyncClient(base_url=base, timeout=60, headers=AUTH) as http:
        deadline = time.perf_counter() + seconds
        while time.perf_counter() < deadline:
            for name, (method, path, body) in {
                "health": ("GET", "/api/health", None),
                "cached": ("POST", "/api/machines/1/modal", {}),
            }.items():
                t0 = time.perf_counter()
                r = await http.request(method, path, json=body)
                out[name].append((time.perf_counter() - t0) * 1e3)
                if not r.is_success:
                    out["errors"].append(float(r.status_code))
    return out


async def saturated(
    base: str, seconds: float, concurrency: int
) -> tuple[dict[str, list[float]], Load]:
    """Latencies while ``concurrency`` inline Campbell diagrams (300 speeds, ≈ 0.3 s each
    in process) are in flight."""
    heavy: Request = ("POST", "/api/analysis/campbell", {"machine": FD3, "speeds": 300})
    stop = asyncio.Event()
    busy = asyncio.create_task(drive(base, until(stop, heavy), concurrency))
    await asyncio.sleep(1.0)  # let the load build up before probing
    probes = await probe_latency(base, seconds)
    stop.set()
    return probes, await busy


def until(stop: asyncio.Event, request: Request) -> Iterator[Request]:
    """``request`` again and again until ``stop`` is set."""
    while not stop.is_set():
        yield request


def startup_window(tmp: Path) -> float:
    """Seconds from the start-up lock to the end of seeding on a fresh file (polled)."""
    marker = tmp / "window.marker"
    proc, _ = start_server(tmp / "window.db", env={"APP_STARTUP_MARKER": str(marker)})
    try:
        wait_until(lambda: "locked" in startup_steps(marker), proc, "the start-up lock")
        t0 = time.perf_counter()
        wait_until(lambda: "seeded" in startup_steps(marker), proc, "the seeding")
        return time.perf_counter() - t0
    finally:
        stop_server(proc)


def startup_kills(
    tmp: Path, trials: int, window: float, rng: random.Random
) -> tuple[int, int, int]:
    """(survived, killed before the commit, trials): kill -9 at a random delay within
    1.2 × the start-up transaction's duration after its lock, then a normal start on the
    same file."""
    survived = empty = 0
    for trial in range(trials):
        db, marker = tmp / f"kill{trial}.db", tmp / f"kill{trial}.marker"
        proc, _ = start_server(db, env={"APP_STARTUP_MARKER": str(marker)})
        try:
            wait_until(lambda m=marker: "locked" in startup_steps(m), proc, "the start-up lock")
            time.sleep(rng.uniform(0.0, 1.2 * window))  # the moment of the kill
        finally:
            stop_server(proc, kill=True)
        integrity, tables, machines = database_state(db)
        atomic = tables == set() or machines == ["FD-3"]
        empty += tables == set()
        proc, base = start_server(db)
        try:
            wait_until(lambda base=base: healthy(base), proc, "/api/health answered")
            auth = auth_for(db)  # after the start-up: a key made earlier would migrate first
            listed = httpx.get(f"{base}/api/machines", timeout=10, headers=auth).json()
            names = [m["name"] for m in listed]
        finally:
            stop_server(proc)
        after, _, _ = database_state(db)
        survived += integrity == "ok" and atomic and names == ["FD-3"] and after == "ok"
    return survived, empty, trials


def write_kills(tmp: Path, cycles: int, rng: random.Random) -> tuple[int, int, int, int]:
    """(cycles survived, cycles, acknowledged creates, lost ones): concurrent creates, kill
    -9 at a random moment, restart, every acknowledged machine must be stored."""
    db = tmp / "writes.db"
    auth = auth_for(db)
    acknowledged: list[str] = []
    survived = 0

    async def creates(base: str, cycle: int, stop: asyncio.Event) -> None:
        async def worker(http: httpx.AsyncClient, w: int) -> None:
            i = 0
            while not stop.is_set():
                name = f"c{cycle}w{w}n{i}"
                i += 1
                try:
                    r = await http.post("/api/machines", json=FD3 | {"name": name})
                except httpx.HTTPError:
                    return  # the server is gone
                if r.status_code == 201:
                    acknowledged.append(name)

        async with httpx.AsyncClient(base_url=base, timeout=30, headers=auth) as http:
            await asyncio.gather(*(worker(http, w) for w in range(8)))

    for cycle in range(cycles):
        proc, base = start_server(db)
        try:
            wait_until(lambda base=base: healthy(base), proc, "/api/health answered")

            async def run(base: str = base, cycle: int = cycle, proc: Any = proc) -> None:
                stop = asyncio.Event()
                task = asyncio.create_task(creates(base, cycle, stop))
                await asyncio.sleep(rng.uniform(0.5, 2.0))  # the moment of the kill
                stop_server(proc, kill=True)
                stop.set()
                await task

            asyncio.run(run())
        finally:
            stop_server(proc, kill=True)
        integrity, _, stored = database_state(db)
        survived += integrity == "ok" and set(acknowledged) <= set(stored)
    _, _, stored = database_state(db)
    return survived, cycles, len(acknowledged), len(set(acknowledged) - set(stored))


UPLOAD_MB = 60
GOALS = {"health_s": 0.5, "rss_bytes": 1.5e9}


def upload_files() -> tuple[bytes, bytes]:
    """A CSV of FD-3's 27 triaxial channels (time records, ~UPLOAD_MB MB) and one of as
    many bytes of bad lines."""
    import numpy as np

    from app.dynamics.measurement import FD3_MEASUREMENT_POINTS, parse_points, triaxial
    from app.dynamics.uff_io import DIRECTION_NAMES

    fd3 = preset_dict("fd3")
    from app.dynamics import Machine

    chans = triaxial(parse_points(list(FD3_MEASUREMENT_POINTS), Machine.from_dict(fd3)))
    header = "time_s," + ",".join(f"acc({c.node}{DIRECTION_NAMES[c.direction]})" for c in chans)
    rng = np.random.default_rng(5)
    block = rng.normal(size=(2000, len(chans)))
    rows = [",".join(repr(float(v)) for v in row) for row in block]
    lines, size, k = [header], len(header), 0
    while size < UPLOAD_MB * 1e6:
        line = f"{k / 2560!r}," + rows[k % len(rows)]
        lines.append(line)
        size += len(line) + 1
        k += 1
    valid = ("\n".join(lines) + "\n").encode()
    bad_line = ",".join(["x"] * (len(chans) + 1))
    bad = (header + "\n" + (bad_line + "\n") * (len(valid) // (len(bad_line) + 1))).encode()
    return valid, bad


def tree_rss(pid: int) -> tuple[int, int]:
    """(resident bytes of ``pid``, of ``pid`` and all its descendants), from /proc."""
    parents: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            parents[int(stat.parent.name)] = int(fields[1])
        except (OSError, IndexError, ValueError):
            continue
    tree, frontier = {pid}, [pid]
    while frontier:
        p = frontier.pop()
        kids = [c for c, pp in parents.items() if pp == p and c not in tree]
        tree.update(kids)
        frontier += kids
    rss = {}
    for p in tree:
        try:
            text = Path(f"/proc/{p}/status").read_text()
        except OSError:
            continue
        kb = next((int(ln.split()[1]) for ln in text.splitlines() if ln.startswith("VmRSS:")), 0)
        rss[p] = kb * 1024
    return rss.get(pid, 0), sum(rss.values())


async def upload_campaign(base: str, pid: int, files: list[tuple[str, bytes]]) -> dict[str, Any]:
    """The uploads sent together while health and memory are polled; the maxima."""
    worst: dict[str, float] = {"health_s": 0.0, "rss_main": 0.0, "rss_tree": 0.0}
    latencies: list[tuple[float, float]] = []  # (s since the start, latency s)
    done = asyncio.Event()
    start = 0.0

    async def probe(http: httpx.AsyncClient) -> None:
        while not done.is_set():
            t0 = time.perf_counter()
            await http.get("/api/health")
            latencies.append((t0 - start, time.perf_counter() - t0))
            worst["health_s"] = max(worst["health_s"], latencies[-1][1])
            main_rss, all_rss = tree_rss(pid)
            worst["rss_main"] = max(worst["rss_main"], main_rss)
            worst["rss_tree"] = max(worst["rss_tree"], all_rss)
            await asyncio.sleep(0.05)  # polling interval

    async def send(http: httpx.AsyncClient, sid: int, name: str, data: bytes) -> tuple:
        r = await http.post(
            f"/api/snapshots/{sid}/measurements", files=[("files", (name, data, "text/csv"))]
        )
        detail = r.json().get("detail", []) if r.status_code >= 400 else []
        return name, r.status_code, time.perf_counter() - start, len(detail)

    async with httpx.AsyncClient(base_url=base, timeout=900, headers=AUTH) as http:
        sids = []
        for name, _ in files:
            r = await http.post("/api/machines/1/snapshots", json={"label": name})
            sids.append(r.json()["id"])
        start = time.perf_counter()
        prober = asyncio.create_task(probe(httpx.AsyncClient(base_url=base, timeout=60)))
        t0 = start
        results = await asyncio.gather(
            *(send(http, sid, n, d) for sid, (n, d) in zip(sids, files, strict=True))
        )
        wall = time.perf_counter() - t0
        done.set()
        await prober
    return {"worst": worst, "results": results, "wall": wall, "latencies": latencies}


def uploads(tmp: Path) -> None:
    """Run the upload campaign on a fresh server and print its figures."""
    valid, bad = upload_files()
    files = [(f"valid-{k}.csv", valid) for k in range(3)] + [("bad-lines.csv", bad)]
    db = tmp / "uploads.db"
    AUTH.clear()
    AUTH.update(auth_for(db))
    proc, base = start_server(db)
    try:
        wait_until(lambda: healthy(base), proc, "/api/health answered")
        idle_main, idle_tree = tree_rss(proc.pid)
        got = asyncio.run(upload_campaign(base, proc.pid, files))
    finally:
        stop_server(proc)
    w = got["worst"]
    print(f"## 4 concurrent uploads of {len(valid) / 1e6:.1f} MB (3 valid, 1 of bad lines), "
          f"one uvicorn process, ANALYSIS_WORKERS=2")  # fmt: skip
    for name, status, seconds, listed in got["results"]:
        print(f"  {name:14s} {status}  answered at {seconds:6.1f} s  {listed} errors listed")
    print(f"  all four answered in {got['wall']:.1f} s")
    lat = sorted(t for _, t in got["latencies"])
    p50, p99 = lat[len(lat) // 2], lat[min(len(lat) - 1, int(0.99 * len(lat)))]
    print(f"  /api/health worst latency {w['health_s']:.3f} s (goal < {GOALS['health_s']} s); "
          f"{len(lat)} probes, median {p50 * 1e3:.1f} ms, p99 {p99 * 1e3:.0f} ms")  # fmt: skip
    slow = [(at, t) for at, t in got["latencies"] if t > 0.2]
    print("  probes over 0.2 s (at s: latency s): "
          + (", ".join(f"{at:.1f}: {t:.2f}" for at, t in slow) or "none"))  # fmt: skip
    print(f"  resident memory, largest: server process {w['rss_main'] / 1e9:.2f} GB, with its "
          f"worker processes {w['rss_tree'] / 1e9:.2f} GB (goal < {GOALS['rss_bytes'] / 1e9} GB; "
          f"idle {idle_main / 1e9:.2f} / {idle_tree / 1e9:.2f} GB)")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=10.0, help="saturation and edit runs")
    ap.add_argument(
        "--kills", type=int, default=8, help="start-up kills (half as many write kills)"
    )
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--uploads", action="store_true", help="also the upload campaign")
    ap.add_argument("--uploads-only", action="store_true", help="the upload campaign alone")
    ap.add_argument(
        "--outside", action="store_true", help="also quotas, a full disk, Redis and PostgreSQL down"
    )
    ap.add_argument("--outside-only", action="store_true", help="those four alone")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    tmp = Path(tempfile.mkdtemp())
    if args.uploads_only or args.outside_only:
        if args.uploads_only:
            uploads(tmp)
        if args.outside_only:
            outside(tmp)
        return

    AUTH.update(auth_for(tmp / "load.db"))
    with live_server(tmp / "load.db", workers=2) as server:
        base = server.base
        loads = load_table(base, args.repeats)
        idle = asyncio.run(probe_latency(base, args.seconds / 2))
        busy, heavy = asyncio.run(saturated(base, args.seconds, 64))
        made = httpx.post(f"{base}/api/machines", json=FD3 | {"name": "edited"}, headers=AUTH)
        edit_id = made.json()["id"]
        edits = run_edits(
            base, edit_id, clients=8, seconds=args.seconds, max_edits=10**6, headers=AUTH
        )
        verdict = verify(base, edit_id, edits, headers=AUTH)
    window = startup_window(tmp)
    s_ok, s_empty, s_n = startup_kills(tmp, args.kills, window, rng)
    w_ok, w_n, w_acked, w_lost = write_kills(tmp, max(2, args.kills // 2), rng)

    print(f"## Campaign figures: uvicorn --workers 2 on SQLite, loopback, median of {args.repeats}")
    print("| load | c | req/s | errors / requests |")
    print("|---|---:|---:|---:|")
    for kind, c, rate, errors, n in loads:
        print(f"| {kind} | {c} | {rate:.1f} | {errors} / {n} |")
    print()
    print("| latency, ms | idle p50 | idle p99 | saturated p50 | saturated p99 | p99 ratio |")
    print("|---|---:|---:|---:|---:|---:|")
    for name in ("health", "cached"):
        i50, i99 = percentiles(idle[name])
        b50, b99 = percentiles(busy[name])
        print(f"| {name} | {i50:.1f} | {i99:.1f} | {b50:.1f} | {b99:.1f} | {b99 / i99:.0f} × |")
    print(f"saturating load: inline Campbell (300 speeds) at c=64, {heavy.rate:.1f} req/s, "
          f"{heavy.errors} errors / {heavy.requests}; probe errors "
          f"{len(idle['errors']) + len(busy['errors'])}")  # fmt: skip
    print()
    server_errors = edits.server_errors + edits.transport_errors
    print(f"lost updates: {verdict.lost} of {verdict.accepted} acknowledged edits "
          f"(8 clients, {args.seconds:.0f} s; {edits.statuses[412]} stale 412s, "
          f"{server_errors} 5xx or transport errors, {verdict.torn_reads} torn reads of "
          f"{len(edits.gets)} GETs)")  # fmt: skip
    print(f"start-up kills survived: {s_ok} / {s_n} (at random within 1.2 × the "
          f"{window * 1e3:.0f} ms start-up transaction; before its commit, nothing left: "
          f"{s_empty}; after it, complete: {s_n - s_empty})")  # fmt: skip
    print(f"write kills survived: {w_ok} / {w_n}; acknowledged creates lost: "
          f"{w_lost} of {w_acked}")  # fmt: skip
    if args.uploads:
        uploads(tmp)
    if args.outside:
        outside(tmp)


def outside(tmp: Path) -> None:
    """Job quotas, a full disk, Redis down, PostgreSQL down under load
    (:mod:`bench.campaign_outside`), each on servers of its own."""
    for part in (
        campaign_outside.quotas,
        campaign_outside.disk_full,
        campaign_outside.redis_down,
        campaign_outside.postgres_down,
    ):
        print()
        for line in part(tmp):
            print(line, flush=True)


if __name__ == "__main__":
    main()
