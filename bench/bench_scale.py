"""Scaling out: throughput of a realistic request mix at c = 16 on 1 instance on SQLite
(the embedded default) and on 2 instances sharing one PostgreSQL (`make bench`).

Each setup is uvicorn processes (``--workers 1`` each, standing in for hosts) on a fresh
database holding FD-3 and 2 × c copies of it. The load generator (httpx/asyncio) keeps c
clients in flight, client i talking to instance i mod the number of instances (as a load
balancer spreading connections). Each client sends, at random with fixed seeds, the same
mix in both setups:

- 50 % GET /api/machines/{id} of any machine;
- 35 % POST /api/machines/{id}/modal of a machine nobody edits (cached: warmed first);
- 15 % PUT /api/machines/{id} with If-Match of the client's own machine (a new revision
  each time; on 412 it reads the ETag again and the retry counts as a request).

Throughput is requests per second over a run, the median of ``--repeats`` runs after a
warm-up run; any 5xx or transport error is counted and reported. The PostgreSQL server is
a throw-away cluster (tests/pg_server.py: Debian's ``postgresql`` package), with
durability off as in the tests; SQLite runs with its defaults (WAL, synchronous=NORMAL).
"""

from __future__ import annotations

import argparse
import asyncio
import random
import statistics
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.dynamics import preset_dict  # noqa: E402
from tests.live_server import create_key, live_server  # noqa: E402
from tests.pg_server import pg_server  # noqa: E402

FD3 = preset_dict("fd3")
CONCURRENCY = 16
#: (kind, share of the requests)
MIX = (("get", 0.50), ("modal", 0.35), ("put", 0.15))


@dataclass(frozen=True)
class Run:
    requests: int
    seconds: float
    statuses: Counter[int]
    kinds: Counter[str]
    errors: int  # 5xx and transport errors

    @property
    def rate(self) -> float:
        return self.requests / self.seconds


@dataclass
class Fleet:
    """The machines of a setup: those read and analysed, and one per client to edit."""

    read_only: list[int]
    owned: list[int]


async def prepare(bases: list[str], auth: dict[str, str], c: int) -> Fleet:
    """Store 2c copies of FD-3 (c read-only, c to edit) and warm the modal cache."""
    async with httpx.AsyncClient(base_url=bases[0], timeout=120, headers=auth) as http:
        ids = []
        for i in range(2 * c):
            r = await http.post("/api/machines", json=FD3 | {"name": f"FD-3 copy {i}"})
            r.raise_for_status()
            ids.append(int(r.json()["id"]))
        fleet = Fleet(read_only=[1, *ids[:c]], owned=ids[c:])
        for machine in fleet.read_only:
            (await http.post(f"/api/machines/{machine}/modal", json={})).raise_for_status()
    return fleet


async def client(
    http: httpx.AsyncClient, index: int, fleet: Fleet, ops: int, run_id: int, tally: Run
) -> None:
    """``ops`` operations of the mix, from its own seeded generator."""
    rng = random.Random(1000 * run_id + index)
    own = fleet.owned[index]
    every = fleet.read_only + fleet.owned
    got = await http.get(f"/api/machines/{own}")
    etag, definition = got.headers["etag"], got.json()["definition"]
    kinds, weights = zip(*MIX, strict=True)
    for n in range(ops):
        kind = rng.choices(kinds, weights)[0]
        try:
            if kind == "get":
                r = await http.get(f"/api/machines/{rng.choice(every)}")
            elif kind == "modal":
                r = await http.post(f"/api/machines/{rng.choice(fleet.read_only)}/modal", json={})
            else:
                definition["description"] = f"run {run_id} client {index} edit {n}"
                r = await http.put(
                    f"/api/machines/{own}", json=definition, headers={"If-Match": etag}
                )
                while r.status_code == 412:  # stale (not expected: the machine is its own)
                    tally.statuses[412] += 1
                    tally.kinds["put"] += 1
                    fresh = await http.get(f"/api/machines/{own}")
                    tally.statuses[fresh.status_code] += 1
                    tally.kinds["get"] += 1
                    etag = fresh.headers["etag"]
                    r = await http.put(
                        f"/api/machines/{own}", json=definition, headers={"If-Match": etag}
                    )
                if r.status_code == 200:
                    etag = r.headers["etag"]
        except httpx.TransportError:
            tally.statuses[0] += 1
            continue
        tally.statuses[r.status_code] += 1
        tally.kinds[kind] += 1


async def drive(bases: list[str], auth: dict[str, str], fleet: Fleet, ops: int, run_id: int) -> Run:
    """c clients at once, client i on instance i mod len(bases)."""
    tally = Run(0, 0.0, Counter(), Counter(), 0)
    limits = httpx.Limits(max_connections=4, max_keepalive_connections=4)
    https = [
        httpx.AsyncClient(base_url=bases[i % len(bases)], timeout=120, headers=auth, limits=limits)
        for i in range(CONCURRENCY)
    ]
    try:
        t0 = time.perf_counter()
        await asyncio.gather(
            *(client(h, i, fleet, ops, run_id, tally) for i, h in enumerate(https))
        )
        seconds = time.perf_counter() - t0
    finally:
        for h in https:
            await h.aclose()
    requests = sum(tally.kinds.values())
    errors = sum(n for code, n in tally.statuses.items() if code >= 500 or code == 0)
    return Run(requests, seconds, tally.statuses, tally.kinds, errors)


def measure(bases: list[str], auth: dict[str, str], ops: int, repeats: int) -> list[Run]:
    fleet = asyncio.run(prepare(bases, auth, CONCURRENCY))
    asyncio.run(drive(bases, auth, fleet, max(4, ops // 4), 0))  # warm-up
    return [asyncio.run(drive(bases, auth, fleet, ops, k + 1)) for k in range(repeats)]


@contextmanager
def instances(tmp: Path, url: str | None, count: int) -> Iterator[tuple[list[str], dict[str, str]]]:
    """``count`` servers on the database ``url`` (None: a SQLite file), and an admin key."""
    db = tmp / "scale.db"
    key = create_key(db, "admin", "bench", url=url)
    env = {"DATABASE_URL": url} if url else None
    with ExitStack() as stack:
        servers = [
            stack.enter_context(live_server(tmp / f"instance{i}.db" if url else db, env=env))
            for i in range(count)
        ]
        yield [s.base for s in servers], {"Authorization": f"Bearer {key}"}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ops", type=int, default=40, help="operations per client per run")
    args = parser.parse_args(argv)
    rows: list[tuple[str, list[Run]]] = []
    with tempfile.TemporaryDirectory() as tmp:
        lite = Path(tmp) / "sqlite"
        lite.mkdir()
        with instances(lite, None, 1) as (bases, auth):
            rows.append(("1 instance, SQLite", measure(bases, auth, args.ops, args.repeats)))
        with pg_server() as pg:
            name = pg.create_database()
            with instances(Path(tmp), pg.url(name), 2) as (bases, auth):
                rows.append(
                    ("2 instances, PostgreSQL", measure(bases, auth, args.ops, args.repeats))
                )
    base = statistics.median(r.rate for r in rows[0][1])
    print(f"Request mix at c = {CONCURRENCY} ({', '.join(f'{k} {w:.0%}' for k, w in MIX)}), "
          f"{args.ops} operations per client, median of {args.repeats} runs")  # fmt: skip
    print(f"{'setup':<26}{'req/s':>9}{'× 1 SQLite':>12}{'requests':>10}{'5xx/err':>9}{'412':>6}")
    for label, runs in rows:
        rate = statistics.median(r.rate for r in runs)
        total = sum(r.requests for r in runs)
        errors = sum(r.errors for r in runs)
        stale = sum(r.statuses[412] for r in runs)
        print(f"{label:<26}{rate:>9.1f}{rate / base:>12.2f}{total:>10}{errors:>9}{stale:>6}")


if __name__ == "__main__":
    main()
