"""Throughput of a cached ``POST /api/machines/{id}/modal`` (FD-3) against ``GET /api/health``.

A real uvicorn (one app process) on a temporary SQLite file; ``wrk`` (Debian package
``wrk``: one C thread, keep-alive connections) drives each path at c = 8 for
WRK_SECONDS, the two alternated, median of repeats. The modal answer (about 16 kB of
JSON) is in the analysis cache before the first run, so what is measured is the request
path around the cache: the key check, the dependencies, the body's parse and hash, the
cache read and the answer. Health answers a small JSON document after probing the
database and the job backend. Without wrk the bench says so and stops (a Python load
generator on the same two cores would measure itself).

Run: `.venv/bin/python bench/bench_throughput.py [repeats]` (part of `make bench`).
"""

from __future__ import annotations

import shutil
import statistics
import sys
import tempfile
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.bench_charts import WRK_SECONDS, wrk_rate
from bench.bench_service import server

CONNECTIONS = 8
#: the modal request of the front end's modal view
BODY = '{"method": "exact"}'


def main(repeats: int = 5) -> int:
    if shutil.which("wrk") is None:
        print("wrk is not installed (apt-get install wrk): nothing measured")
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "modal.lua"
        script.write_text(
            f"wrk.method = 'POST'\nwrk.body = '{BODY}'\n"
            "wrk.headers['Content-Type'] = 'application/json'\n"
        )
        with server({"ANALYSIS_WORKERS": "2"}) as (base, auth):
            path = "/api/machines/1/modal"
            headers = auth | {"content-type": "application/json"}
            first = httpx.post(base + path, content=BODY, headers=headers, timeout=120)
            assert first.status_code == 200, first.text
            again = httpx.post(base + path, content=BODY, headers=headers, timeout=120)
            assert again.text == first.text  # the cached answer
            wrk_rate(base, auth, "/api/health", CONNECTIONS)  # warm-up
            health, modal = [], []
            for _ in range(repeats):
                health.append(wrk_rate(base, auth, "/api/health", CONNECTIONS))
                modal.append(wrk_rate(base, auth, path, CONNECTIONS, script))
    h, m = statistics.median(health), statistics.median(modal)
    print(
        f"## Cached POST /modal (FD-3, {len(first.content) / 1e3:.1f} kB) against GET /api/health"
    )
    print(f"wrk -t1 -c{CONNECTIONS} -d{WRK_SECONDS}s, one uvicorn process, median of {repeats}")
    print(f"GET /api/health:       {h:8.1f} req/s   ({', '.join(f'{x:.0f}' for x in health)})")
    print(f"POST /modal (cached):  {m:8.1f} req/s   ({', '.join(f'{x:.0f}' for x in modal)})")
    print(f"ratio (goal >= 0.7x):  {m / h:8.2f} x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 5))
