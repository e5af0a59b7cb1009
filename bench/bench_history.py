"""A machine's long history: the time to store a snapshot as the history grows.

FD-3 on a temporary SQLite file, the app in this process (the tests' ``make_client``); snapshots of
worn isolators (as the trend of 200 weekly snapshots in the browser tests) are posted one
after another. The median time of a ``POST /api/machines/{id}/snapshots`` among the
first snapshots (the baseline, same run) and among the last ones is printed with their
ratio: a store whose cost grows with the history shows it there. Then the median of 5
reads of the machine's snapshot list (``GET …/snapshots``, summaries) at that length.
Run: `.venv/bin/python bench/bench_history.py [snapshots]` (default 200).
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: how many posts each median is over (the first WINDOW after a warm-up, the last WINDOW)
WINDOW = 20


def main(total: int = 200) -> int:
    from tests.conftest import make_client

    with tempfile.TemporaryDirectory() as tmp, make_client(Path(tmp)) as client:
        mid = client.get("/api/machines").json()[0]["id"]
        times = []
        for k in range(total + 1):
            factor = 1.0 - 0.3 * k / total
            body = {
                "label": f"week {k}",
                "condition": {f"isolator-{i}": {"stiffness": factor} for i in range(1, 5)},
            }
            t = time.perf_counter()
            r = client.post(f"/api/machines/{mid}/snapshots", json=body)
            times.append(time.perf_counter() - t)
            assert r.status_code == 201, r.text
        lists = []
        for _ in range(5):
            t = time.perf_counter()
            r = client.get(f"/api/machines/{mid}/snapshots")
            lists.append(time.perf_counter() - t)
            assert r.status_code == 200 and len(r.json()) == total + 1
    first = statistics.median(times[1 : 1 + WINDOW])  # times[0]: the warm-up
    last = statistics.median(times[-WINDOW:])
    print(f"## Storing a snapshot as the history grows (FD-3, {total} snapshots, in-process)")
    print(f"snapshots 1-{WINDOW}:        median {first * 1e3:7.1f} ms")
    print(f"snapshots {total - WINDOW + 1}-{total}:    median {last * 1e3:7.1f} ms")
    print(f"ratio last / first:     {last / first:7.2f} x")
    print(f"GET the list of {total + 1}:   median {statistics.median(lists) * 1e3:7.1f} ms of 5")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("ANALYSIS_WORKERS", "1")
    raise SystemExit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 200))
