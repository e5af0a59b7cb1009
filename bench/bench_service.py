"""Server-side time of POST /api/machines/{id}/modal for FD-3, cold and cached, against the
core's in-process time, all measured in one run (`make bench`).

The server is uvicorn in a subprocess on a temporary SQLite file; its time is read from the
`Server-Timing` header the app sets (request in → response start), so the client's own
overhead is not counted. "Cold" requests are cache misses: each is the first analysis of a
freshly stored copy of FD-3.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.dynamics import Machine, modal_analysis, preset_dict  # noqa: E402
from app.services.compute import dumps  # noqa: E402

#: One body on one spring: the analysis costs next to nothing, so its uncached time is the
#: fixed overhead of a request (HTTP, look-ups, loading, validation, JSON, cache write).
TINY: dict[str, Any] = {
    "name": "tiny",
    "bodies": [{"name": "b", "mass": 1.0, "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}],
    "elements": [{"name": "k", "body_a": "b", "point_a": [0, 0, 0],
                  "stiffness": [1e3, 1e3, 1e3], "damping": [1, 1, 1]}],
}  # fmt: skip


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def server(settings: dict[str, str] | None = None) -> Iterator[tuple[str, dict[str, str]]]:
    """uvicorn in a subprocess on a temporary SQLite file with ``settings`` (environment
    variables); yields its base URL and the headers of an engineer key (made by the CLI
    before the start) once /api/health answers, then stops it."""
    db = Path(tempfile.mkdtemp()) / "bench.db"
    port = free_port()
    env = os.environ | {"DATABASE_URL": f"sqlite:///{db}"} | (settings or {})
    key = subprocess.run(
        [sys.executable, "-m", "app.admin", "create-key", "--name", "bench", "--role", "engineer"],
        cwd=ROOT, env=env, capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    proc = subprocess.Popen(
        [sys.executable, "-m", "uvicorn", "app.main:app", "--port", str(port),
         "--log-level", "warning", "--no-server-header"], cwd=ROOT, env=env,
    )  # fmt: skip
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(600):
            try:
                if httpx.get(f"{base}/api/health").status_code == 200:
                    break
            except httpx.TransportError:
                time.sleep(0.1)
        yield base, {"Authorization": f"Bearer {key}"}
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def server_ms(r: httpx.Response) -> float:
    assert r.status_code == 200, r.text
    return float(r.headers["server-timing"].split("dur=")[1])


def core_ms(repeats: int) -> dict[str, float]:
    """In-process medians, ms: the analysis itself, and the parts of a miss that are not."""
    data = preset_dict("fd3")
    machine = Machine.from_dict(data)
    result = modal_analysis(machine)
    parts = {
        "analysis": lambda: modal_analysis(machine),
        "parse_validate": lambda: Machine.from_dict(data),
        "to_json": lambda: dumps(result.to_dict()),
    }
    out = {}
    for name, fn in parts.items():
        times = []
        for i in range(repeats + 5):
            t0 = time.perf_counter()
            fn()
            if i >= 5:
                times.append((time.perf_counter() - t0) * 1e3)
        out[name] = statistics.median(times)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    with server() as (base, auth), httpx.Client(base_url=base, timeout=30, headers=auth) as client:
        # one stored copy per cold request: its first analysis misses the cache
        def stored(definition: dict[str, Any], count: int) -> list[int]:
            name = definition["name"]
            return [
                client.post("/api/machines", json=definition | {"name": f"{name} {i}"}).json()["id"]
                for i in range(count)
            ]

        def uncached(ids: list[int]) -> tuple[list[float], list[float]]:
            cold, hot = [], []
            for i, mid in enumerate(ids):
                c = server_ms(client.post(f"/api/machines/{mid}/modal", json={}))
                h = [server_ms(client.post(f"/api/machines/{mid}/modal", json={}))
                     for _ in range(3)]  # fmt: skip
                if i >= 10:
                    cold.append(c)
                    hot.extend(h)
            return cold, hot

        cold, cached = uncached(stored(preset_dict("fd3"), args.repeats + 10))
        tiny_cold, _ = uncached(stored(TINY, args.repeats + 10))
        health = [server_ms(client.get("/api/health")) for _ in range(args.repeats)]
    core = core_ms(args.repeats)
    # the core's in-process time for the endpoint's document: parse + analysis + to JSON
    core_doc = core["parse_validate"] + core["analysis"] + core["to_json"]
    tiny_core = statistics.median(
        [min(timeit.repeat(lambda: dumps(modal_analysis(Machine.from_dict(TINY)).to_dict()),
                           number=1, repeat=5)) for _ in range(20)]) * 1e3  # fmt: skip
    m_cold, m_cached = statistics.median(cold), statistics.median(cached)
    fixed = statistics.median(tiny_cold) - tiny_core
    print("## POST /api/machines/{id}/modal, FD-3, server-side (Server-Timing), medians")
    print(f"cached:                              {m_cached:8.3f} ms   (goal < 2 ms)")
    print(f"uncached (first analysis):           {m_cold:8.3f} ms")
    print(f"GET /api/health:                     {statistics.median(health):8.3f} ms")
    print(f"core in-process: modal_analysis      {core['analysis']:8.3f} ms")
    print(f"  + parse/validate, + to JSON        {core['parse_validate']:8.3f}, "
          f"{core['to_json']:.3f} ms = {core_doc:.3f} ms (the same document)")  # fmt: skip
    print(f"uncached / core document:            {m_cold / core_doc:8.2f} ×")
    print(f"fixed overhead F: uncached one-body machine {statistics.median(tiny_cold):.3f} ms "
          f"− its core {tiny_core:.3f} ms = {fixed:.3f} ms")  # fmt: skip
    bound = 1.5 * core_doc + fixed
    print(f"uncached ≤ 1.5 × core + F?           {m_cold:.3f} ≤ {bound:.3f}: "
          f"{'yes' if m_cold <= bound else 'no'}")  # fmt: skip


if __name__ == "__main__":
    main()
