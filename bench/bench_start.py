"""The first start of a real server on a fresh database, with and without the demo history.

Each run starts uvicorn (``tests/live_server.py``) on a new temporary SQLite file and
times it until ``/api/health`` answers and the data are readable: signed in with the
first-start link the server prints, ``GET /api/fleet`` lists FD-3 and, with the demo
history, FD-3's four snapshots each list their FRFs and running records and the fleet
shows the latest severity. Runs alternate (with, without, with, …) so that the machine's
load drifts alike over both; the medians and their ratio are printed.
Run: `.venv/bin/python bench/bench_start.py [repeats]` (default 5).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.services.demo import HISTORY
from tests.live_server import (
    SIGNIN_URL,
    healthy,
    link_sign_in,
    poll,
    server_output,
    start_server,
    stop_server,
)

TIMEOUT_S = 600.0


def _signed_in(proc: object, base: str) -> httpx.Client:
    """A client signed in with the first-start link of the server's output."""
    match = poll(lambda: SIGNIN_URL.search(server_output(proc)), "the sign-in link")  # type: ignore[arg-type]
    first = link_sign_in(match.group(0))  # the sign-in page's POST
    assert first.status_code == 303, first.text
    return httpx.Client(base_url=base, cookies=first.cookies, timeout=60)


def _readable(client: httpx.Client, demo: bool) -> None:
    """The fleet lists FD-3; with ``demo``, its history is there and measured."""
    fleet = client.get("/api/fleet").json()
    rows = fleet["machines"] if isinstance(fleet, dict) else fleet
    fd3 = next(r for r in rows if r["name"] == "FD-3")
    snaps = client.get(f"/api/machines/{fd3['id']}/snapshots").json()
    if not demo:
        assert snaps == [], snaps
        return
    assert [s["label"] for s in snaps] == [h[1] for h in HISTORY]
    for s in snaps:
        kinds = [m["kind"] for m in client.get(f"/api/snapshots/{s['id']}/measurements").json()]
        assert kinds == ["frf", "running"], kinds
    assert fd3["last_measurement_at"] is not None and fd3["worst_zone"] is not None


def start_once(demo: bool) -> tuple[float, float]:
    """Seconds from starting the server (fresh database) to ``/api/health`` answering, and
    to its data being readable."""
    with tempfile.TemporaryDirectory() as tmp:
        env = {"SEED_DEMO_HISTORY": "true" if demo else "false"}
        t0 = time.perf_counter()
        proc, base = start_server(Path(tmp) / "start.db", env=env)
        try:
            poll(lambda: healthy(base), "/api/health answered", TIMEOUT_S, proc)
            health = time.perf_counter() - t0
            with _signed_in(proc, base) as client:
                _readable(client, demo)
            elapsed = time.perf_counter() - t0
        finally:
            stop_server(proc)
    return health, elapsed


def _line(what: str, times: list[float]) -> str:
    runs = ", ".join(f"{t:.2f}" for t in times)
    return f"{what:<44}{statistics.median(times):6.2f} s   ({runs})"


def main(repeats: int = 5) -> None:
    start_once(False)  # warm-up: the interpreter's files in the page cache
    runs: dict[bool, list[tuple[float, float]]] = {True: [], False: []}
    for _ in range(repeats):
        for demo in (True, False):
            runs[demo].append(start_once(demo))
    print(f"## First start of a server on a fresh SQLite database, median of {repeats}")
    medians = {}
    for phase, name in ((0, "/api/health answers"), (1, "the data are readable")):
        for demo, label in ((False, "without"), (True, "with")):
            times = [r[phase] for r in runs[demo]]
            medians[phase, demo] = statistics.median(times)
            print(_line(f"{name}, {label} the demo:", times))
        ratio = medians[phase, True] / medians[phase, False]
        print(f"{'  ratio (goal <= 1.3x):':<44}{ratio:6.2f} x")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
