"""Concurrent GET → edit → PUT (If-Match) clients against a live server, and the check
that no acknowledged edit was lost (used by tests/db/test_concurrency.py and by
bench/bench_campaign.py).

Each edit appends a unique token to the definition's ``description``. Edits only ever
append, so an acknowledged edit is lost exactly when the final definition lacks its token.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import pairwise

import httpx

from app.store.cache import content_hash


@dataclass
class EditRun:
    """What the clients saw: accepted edits as (revision, token), GETs as (ETag, body
    revision, definition hash), and the count of each status."""

    accepted: list[tuple[int, str]] = field(default_factory=list)
    gets: list[tuple[str, int, str]] = field(default_factory=list)
    statuses: Counter[int] = field(default_factory=Counter)
    transport_errors: int = 0

    @property
    def server_errors(self) -> int:
        return sum(n for code, n in self.statuses.items() if code >= 500)


@dataclass(frozen=True)
class EditVerdict:
    accepted: int
    lost: int  # acknowledged edits missing from the final definition
    wrong_revision: int  # acknowledged revisions whose stored content lacks their edit
    torn_reads: int  # GETs whose ETag, body revision and definition disagree
    not_linear: int  # revisions that do not extend their predecessor's description


def _edit_loop(
    http: httpx.Client, url: str, index: int, deadline: float, max_edits: int, run: EditRun,
    lock: threading.Lock,
) -> None:  # fmt: skip
    edits = 0
    while edits < max_edits and time.monotonic() < deadline:
        try:
            got = http.get(url)
            if got.status_code != 200:
                with lock:
                    run.statuses[got.status_code] += 1
                continue
            body = got.json()
            read = (got.headers["etag"], int(body["revision"]), content_hash(body["definition"]))
            definition = body["definition"]
            token = f"c{index}e{edits}"
            definition["description"] = f"{definition['description']} {token}".strip()
            put = http.put(url, json=definition, headers={"If-Match": got.headers["etag"]})
        except httpx.TransportError:
            with lock:
                run.transport_errors += 1
            continue
        with lock:
            run.gets.append(read)
            run.statuses[200] += 1
            run.statuses[put.status_code] += 1
            if put.status_code == 200:
                run.accepted.append((int(put.json()["revision"]), token))
        if put.status_code == 200:
            edits += 1


def run_edits(
    base: str | Sequence[str],
    machine_id: int,
    clients: int = 8,
    seconds: float = 10.0,
    max_edits: int = 40,
    headers: dict[str, str] | None = None,
) -> EditRun:
    """``clients`` threads editing one machine until ``seconds`` pass or each has had
    ``max_edits`` edits accepted; with several ``base`` URLs (instances of the app on one
    database), client i talks to base i mod their number."""
    run, lock = EditRun(), threading.Lock()
    deadline = time.monotonic() + seconds
    bases = [base] if isinstance(base, str) else list(base)

    def client(index: int) -> None:
        url = f"{bases[index % len(bases)]}/api/machines/{machine_id}"
        with httpx.Client(timeout=30, headers=headers or {}) as http:
            _edit_loop(http, url, index, deadline, max_edits, run, lock)

    threads = [threading.Thread(target=client, args=(i,)) for i in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return run


def verify(
    base: str, machine_id: int, run: EditRun, headers: dict[str, str] | None = None
) -> EditVerdict:
    """Check the stored history against what the clients were told."""
    with httpx.Client(base_url=base, timeout=30, headers=headers or {}) as http:
        history = http.get(f"/api/machines/{machine_id}/revisions").json()
        descriptions = {
            r["revision"]: http.get(f"/api/machines/{machine_id}/revisions/{r['revision']}")
            .json()["definition"]["description"]
            .split()
            for r in history
        }
    hashes = {r["revision"]: r["content_hash"] for r in history}
    final = set(descriptions[max(descriptions)])
    numbers = sorted(descriptions)
    return EditVerdict(
        accepted=len(run.accepted),
        lost=sum(token not in final for _, token in run.accepted),
        wrong_revision=sum(
            descriptions.get(rev, [None])[-1] != token for rev, token in run.accepted
        ),
        torn_reads=sum(
            etag != f'"{machine_id}.{rev}"' or hashes.get(rev) != digest
            for etag, rev, digest in run.gets
        ),
        not_linear=sum(
            descriptions[b][: len(descriptions[a])] != descriptions[a] for a, b in pairwise(numbers)
        ),
    )
