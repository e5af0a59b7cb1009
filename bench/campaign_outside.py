"""The campaign's figures on what touches the outside, measured again against real servers:
job quotas, a full disk, Redis down and PostgreSQL down under load.

Each part starts its own uvicorn (and its own redis-server or PostgreSQL cluster) on
loopback and counts the answers by status: the goal everywhere is 0 × 5xx other than the
documented 503 and 507, 0 dropped connections, and working requests again once the
dependency is back, without a restart. Used by ``bench/bench_campaign.py`` (``--outside``,
alone with ``--outside-only``).
"""

from __future__ import annotations

import asyncio
import collections
import shutil
import subprocess
import time
from pathlib import Path
from typing import Any

import httpx

from app.dynamics import preset_dict
from tests.live_server import create_key, live_server

PREFER = {"Prefer": "respond-async"}
FD3 = preset_dict("fd3")
#: a job that takes long enough that the submits all arrive while it is queued or running
CAMPBELL = {"speeds": 300}


def bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def tally(answers: list[httpx.Response | BaseException]) -> str:
    """``201 × 3, 507 × 2, dropped × 0`` for a list of answers (an exception: dropped)."""
    counts: collections.Counter[str] = collections.Counter()
    for a in answers:
        counts["dropped" if isinstance(a, BaseException) else str(a.status_code)] += 1
    return ", ".join(f"{k} × {v}" for k, v in sorted(counts.items()))


async def burst(
    base: str, headers: dict[str, str], n: int, first: int = 0
) -> list[httpx.Response | BaseException]:
    """``n`` job submits at once (Campbell diagrams, Prefer: respond-async), each with its
    own number of speeds from ``first`` on: none is answered from the cache."""
    async with httpx.AsyncClient(base_url=base, timeout=60, headers=headers | PREFER) as http:
        sends = [
            http.post("/api/machines/1/campbell", json={"speeds": 200 + first + k})
            for k in range(n)
        ]
        return list(await asyncio.gather(*sends, return_exceptions=True))


def quotas(tmp: Path) -> list[str]:
    """A viewer submits 60 jobs at once (before: all 60 queued); then six more viewers
    submit 12 each at once, past the total cap."""
    db = tmp / "quotas.db"
    first, *viewers = [create_key(db, "viewer", f"viewer-{k}") for k in range(7)]
    with live_server(db) as srv:
        base = srv.base
        one = asyncio.run(burst(base, bearer(first), 60))
        refused = next(a for a in one if isinstance(a, httpx.Response) and a.status_code == 429)
        wait_done(base, bearer(first), one)

        async def many() -> list[list[httpx.Response | BaseException]]:
            bursts = (burst(base, bearer(key), 12, 100 + 12 * k) for k, key in enumerate(viewers))
            return list(await asyncio.gather(*bursts))

        total = [a for answers in asyncio.run(many()) for a in answers]
        caps = collections.Counter(
            "per key" if "JOB_MAX_PER_KEY" in a.text else "total"
            for a in total
            if isinstance(a, httpx.Response) and a.status_code == 429
        )
    return [
        "## Job quotas (JOB_MAX_PER_KEY 10, JOB_MAX_TOTAL 50; local pool, 2 workers)",
        f"one viewer, 60 submits at once: {tally(one)}",
        f"  429 answer: Retry-After {refused.headers.get('Retry-After')}, "
        f'"{refused.json()["message"]}"',
        f"six viewers, 12 submits each at once: {tally(total)}; 429 by cap: {dict(caps) or 'none'}",
    ]


def wait_done(base: str, headers: dict[str, str], answers: list[Any], timeout: float = 300) -> None:
    """Until every job of the 202 ``answers`` has finished."""
    jobs = [a.headers["Location"] for a in answers if getattr(a, "status_code", 0) == 202]
    deadline = time.monotonic() + timeout
    for job in jobs:
        while httpx.get(f"{base}{job}", headers=headers, timeout=30).json()["state"] in (
            "queued",
            "running",
        ):
            if time.monotonic() > deadline:
                raise TimeoutError("the jobs did not finish")
            time.sleep(0.2)  # polling interval


def disk_full(tmp: Path) -> list[str]:
    """SQLite on an 24 MB tmpfs, filled by a file until a write no longer fits: 60 creates
    (before: 56 × 500), then the filler removed and one more create."""
    mount = tmp / "small-disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", str(mount)],
                          capture_output=True, text=True)  # fmt: skip
    if done.returncode != 0:
        return [f"## A full disk: not measured (cannot mount a tmpfs: {done.stderr.strip()})"]
    try:
        db = mount / "full.db"
        key = create_key(db, "admin", "disk")
        with live_server(db) as srv:
            base = srv.base
            headers = bearer(key)
            free = shutil.disk_usage(mount).free
            filler = mount / "filler"
            filler.write_bytes(b"\0" * max(0, free - 200_000))
            answers: list[httpx.Response | BaseException] = []
            for k in range(60):
                try:
                    body = FD3 | {"name": f"copy {k}"}
                    answers.append(httpx.post(f"{base}/api/machines", json=body, headers=headers))
                except httpx.HTTPError as err:
                    answers.append(err)
            full = next((a for a in answers if getattr(a, "status_code", 0) == 507), None)
            health = httpx.get(f"{base}/api/health").json()
            filler.unlink()
            after = httpx.post(
                f"{base}/api/machines", json=FD3 | {"name": "after"}, headers=headers
            )
            message = "none refused" if full is None else f'"{full.json()["message"]}"'
            return [
                "## A full disk (SQLite on a 24 MB tmpfs, filled to 0.2 MB free)",
                f"60 creates of a copy of FD-3: {tally(answers)}",
                f"  507 answer: {message}",
                f"  /api/health while full: {health}",
                f"space freed, one more create: {after.status_code} (no restart)",
            ]
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def redis_down(tmp: Path) -> list[str]:
    """A job queued on Redis; Redis stopped: 20 submits and 20 job reads (before: 500);
    Redis started again: the queued job is still there."""
    from tests.redis_server import RedisProcess, free_port

    if shutil.which("redis-server") is None:
        return ["## Redis down: not measured (redis-server is not installed)"]
    folder = tmp / "redis"
    folder.mkdir()
    redis = RedisProcess(str(folder), free_port(), appendonly=True)
    redis.start()
    try:
        db = tmp / "redis.db"
        headers = bearer(create_key(db, "admin", "redis"))
        with live_server(db, env={"REDIS_URL": redis.url}) as srv:
            base = srv.base
            job = httpx.post(f"{base}/api/machines/1/campbell", json=CAMPBELL,
                             headers=headers | PREFER, timeout=60).headers["Location"]  # fmt: skip
            redis.stop()
            down = asyncio.run(outage_requests(base, headers, job))
            health = httpx.get(f"{base}/api/health").json()
            sample = next(a for a in down if isinstance(a, httpx.Response))
            redis.start()
            state = httpx.get(f"{base}{job}", headers=headers).json()["state"]
            health_after = httpx.get(f"{base}/api/health").json()["status"]
    finally:
        redis.stop()
    return [
        "## Redis down (the RQ backend, append-only file on)",
        f"20 job submits and 20 job reads while it is down: {tally(down)}",
        f'  answer: Retry-After {sample.headers.get("Retry-After")}, "{sample.json()["message"]}"',
        f"  /api/health while down: {health}",
        f"Redis started again: the queued job is {state}, health {health_after} (no restart)",
    ]


async def outage_requests(
    base: str, headers: dict[str, str], job: str
) -> list[httpx.Response | BaseException]:
    async with httpx.AsyncClient(base_url=base, timeout=60, headers=headers) as http:
        sends: list[Any] = [
            http.post("/api/machines/1/campbell", json=CAMPBELL, headers=PREFER) for _ in range(20)
        ]
        sends += [http.get(job) for _ in range(20)]
        return list(await asyncio.gather(*sends, return_exceptions=True))


async def load_through(
    base: str, headers: dict[str, str], seconds: float, c: int
) -> list[tuple[float, httpx.Response | BaseException]]:
    """``c`` clients sending a read, a cached analysis and a write in turn for
    ``seconds``: each answer with its time from the start, s."""
    answers: list[tuple[float, httpx.Response | BaseException]] = []
    t0 = time.monotonic()

    async def client(http: httpx.AsyncClient, k: int) -> None:
        while (now := time.monotonic() - t0) < seconds:
            method, path, body = [
                ("GET", "/api/machines", None),
                ("POST", "/api/machines/1/modal", {}),
                ("POST", "/api/machines", FD3 | {"name": f"under load {k}"}),
            ][k % 3]
            k += c
            try:
                answers.append((now, await http.request(method, path, json=body)))
            except httpx.HTTPError as err:
                answers.append((now, err))

    limits = httpx.Limits(max_connections=c, max_keepalive_connections=c)
    async with httpx.AsyncClient(base_url=base, timeout=60, headers=headers, limits=limits) as http:
        await asyncio.gather(*(client(http, k) for k in range(c)))
    return answers


def postgres_down(tmp: Path, seconds_down: float = 10.0) -> list[str]:
    """16 clients for 4 + ``seconds_down`` + 6 s; PostgreSQL stopped (immediate: the
    connections cut) after 4 s and started again ``seconds_down`` later (before: 24 × 500
    and 45 connections dropped)."""
    from tests.pg_server import find_bin, pg_server

    try:
        find_bin("pg_ctl")
    except (FileNotFoundError, RuntimeError) as err:
        return [f"## PostgreSQL down: not measured ({err})"]
    with pg_server() as pg:
        url = pg.url(pg.template("outage"))
        db = tmp / "pg.db"
        headers = bearer(create_key(db, "admin", "pg", url=url))
        with live_server(db, env={"DATABASE_URL": url}) as srv:
            base = srv.base
            httpx.post(f"{base}/api/machines/1/modal", json={}, headers=headers, timeout=60)
            outage: dict[str, float] = {}

            def flip() -> None:
                time.sleep(4.0)  # the load's first seconds against a healthy database
                pg.execute("CHECKPOINT")  # the cluster's synchronous_commit is off
                outage["stop"] = time.monotonic()
                pg.stop()
                time.sleep(seconds_down)
                outage["start"] = time.monotonic()
                pg.start()

            async def run() -> list[tuple[float, httpx.Response | BaseException]]:
                flipper = asyncio.get_running_loop().run_in_executor(None, flip)
                answers = await load_through(base, headers, 4.0 + seconds_down + 6.0, 16)
                await flipper
                return answers

            t0 = time.monotonic()
            answers = asyncio.run(run())
            stop, start = outage["stop"] - t0, outage["start"] - t0
            health = httpx.get(f"{base}/api/health").json()
    during = [a for t, a in answers if stop <= t < start + 1.0]
    after = [a for t, a in answers if t >= start + 1.0]
    first_ok = min(
        (t for t, a in answers if t >= start and isinstance(a, httpx.Response) and a.is_success),
        default=float("nan"),
    )
    sample = next(
        (a for a in during if isinstance(a, httpx.Response) and a.status_code == 503), None
    )
    every = [a for _, a in answers]
    return [
        f"## PostgreSQL down for {seconds_down:.0f} s under load (16 clients: list, cached "
        "modal, create)",
        f"all {len(every)} answers: {tally(every)}",
        f"  from the stop to 1 s after the start: {tally(during)}",
        f"  later: {tally(after)}; first success {first_ok - start:.2f} s after the start",
        "  503 answer: " + ("none" if sample is None else f'"{sample.json()["message"]}"'),
        f"  /api/health at the end: {health} (no restart)",
    ]
