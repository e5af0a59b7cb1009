"""Heavy work in worker processes: a bounded pool, a wall-time limit, cancellation.

Every analysis that is computed (a cache miss, or an inline machine) goes through
:func:`execute`, from a request's worker thread:

1. :mod:`app.services.limits` checks its cost before anything else;
2. it waits for one of ``ANALYSIS_WORKERS`` slots, at most ``ANALYSIS_QUEUE`` requests
   waiting and at most ``ANALYSIS_QUEUE_WAIT_S``: otherwise 503 with Retry-After;
3. it runs in a worker process (pebble's ProcessPool, spawned: the workers share no
   database connection or thread with the app) on plain data, the definition dict and
   the request, and the parent stores the result in the cache;
4. the worker is killed when it runs past ``ANALYSIS_TIMEOUT_S`` or when the client goes
   (the CancelOnDisconnect middleware sets the request's :data:`CANCEL` event). A thread
   cannot be stopped; a process can.

A job (:mod:`app.services.jobs`) runs the same :func:`execute` with a :data:`JOB` context:
no gate (the job queue is the wait), its own time limit, a cancel event, and the worker's
progress reports, which come back through one queue shared by the pool's workers.
"""

from __future__ import annotations

import atexit
import itertools
import logging
import multiprocessing
import os
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import CancelledError, wait
from concurrent.futures import TimeoutError as FutureTimeout
from contextlib import AbstractContextManager, contextmanager, nullcontext
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any, TypeVar

from pebble import ProcessExpired, ProcessPool

from app import blas
from app.config import Settings
from app.dynamics import Issue, ModelError
from app.dynamics.progress import Progress
from app.errors import Busy, Cancelled, TimedOut

from . import compute, limits

#: Set by the middleware when the request's client disconnects (None outside a request).
CANCEL: ContextVar[threading.Event | None] = ContextVar("analysis_cancel", default=None)

#: How often a waiting request looks at its cancel event, s.
POLL_S = 0.05

log = logging.getLogger("app.workers")
T = TypeVar("T")


@dataclass
class JobContext:
    """What :func:`execute` needs to run inside a job."""

    progress: Progress  # called in this process with (fraction, message)
    cancel: threading.Event = field(default_factory=threading.Event)
    timeout_s: float = 3600.0
    pid: int | None = None  # the process computing the job's current analysis


#: Set while a job runs its analyses (None for a request).
JOB: ContextVar[JobContext | None] = ContextVar("analysis_job", default=None)


class Gate:
    """``slots`` analyses at a time, at most ``queue`` more waiting, each at most
    ``wait_s``; beyond that :class:`Busy`."""

    def __init__(self, slots: int, queue: int, wait_s: float) -> None:
        self.slots, self.queue, self.wait_s = slots, queue, wait_s
        self._free = threading.BoundedSemaphore(slots)
        self._lock = threading.Lock()
        self._inside = 0  # running + waiting

    def _busy(self, why: str) -> Busy:
        return Busy(
            f"{why}: {self.slots} analyses run at a time (ANALYSIS_WORKERS) and "
            f"{self.queue} may wait (ANALYSIS_QUEUE); retry later",
            retry_after=max(1, round(self.wait_s)),
        )

    @contextmanager
    def slot(self, cancel: threading.Event | None) -> Iterator[None]:
        with self._lock:
            if self._inside >= self.slots + self.queue:
                raise self._busy("the analysis queue is full")
            self._inside += 1
        try:
            waited = 0.0
            while not self._free.acquire(timeout=POLL_S):
                waited += POLL_S
                if cancel is not None and cancel.is_set():
                    raise Cancelled("the client went away")
                if waited >= self.wait_s:
                    raise self._busy(
                        f"no analysis worker free within {self.wait_s} s (ANALYSIS_QUEUE_WAIT_S)"
                    )
            try:
                yield
            finally:
                self._free.release()
        finally:
            with self._lock:
                self._inside -= 1


_lock = threading.Lock()
_pools: dict[tuple[int, int], ProcessPool] = {}
_gates: dict[tuple[int, int, float], Gate] = {}
_reports: Any = None  # the workers' progress queue (multiprocessing, spawn context)
_listeners: dict[int, JobContext] = {}
_tokens = itertools.count(1)


def _drain(reports: Any) -> None:
    """Hand each worker's progress report to the job it belongs to (a daemon thread)."""
    while True:
        token, pid, fraction, message = reports.get()
        job = _listeners.get(token)
        if job is None:
            continue
        job.pid = pid
        try:
            job.progress(fraction, message)
        except Exception:  # a failing listener must not stop the reports of the others
            log.exception("progress listener failed")


def pool(workers: int, blas_threads: int = 1) -> ProcessPool:
    """The process pool of ``workers`` processes with ``blas_threads`` BLAS threads each
    (one pool per pair, started on first use and shared by every app in this process)."""
    global _reports
    key = (workers, blas_threads)
    with _lock:
        if key not in _pools:
            context = multiprocessing.get_context("spawn")
            if _reports is None:
                _reports = context.Queue()
                threading.Thread(
                    target=_drain, args=(_reports,), name="progress", daemon=True
                ).start()
            _pools[key] = ProcessPool(
                max_workers=workers,
                initializer=compute.warm_up,
                initargs=(_reports, blas_threads),
                context=context,
            )
        return _pools[key]


def settings_pool(settings: Settings) -> ProcessPool:
    """The pool of ANALYSIS_WORKERS processes with ANALYSIS_BLAS_THREADS threads each."""
    return pool(settings.analysis_workers, settings.analysis_blas_threads)


def start(settings: Settings) -> None:
    """Limit this process's BLAS threads (analyses run here when ANALYSIS_WORKERS is 0);
    start the pool and let each worker import the core now (not on the first request:
    spawning and importing numpy and scipy takes seconds). Returns at once."""
    blas.limit(settings.analysis_blas_threads)
    if settings.analysis_workers > 0:
        p = settings_pool(settings)
        for _ in range(settings.analysis_workers):
            p.schedule(compute.warm_up, args=(None, settings.analysis_blas_threads))


def gate(settings: Settings) -> Gate:
    key = (
        max(1, settings.analysis_workers),
        settings.analysis_queue,
        settings.analysis_queue_wait_s,
    )
    with _lock:
        if key not in _gates:
            _gates[key] = Gate(*key)
        return _gates[key]


@atexit.register
def _stop_pools() -> None:
    for p in _pools.values():
        p.stop()  # type: ignore[no-untyped-call]
        p.join(timeout=5)


def _wait(
    future: Any, cancel: threading.Event | None, gone: str, what: str, limit: tuple[float, str]
) -> Any:
    """The result of a pool ``future``, polled so that ``cancel`` kills its worker; its
    time limit (``limit``: s and the setting) or its worker's death is TimedOut naming
    ``what``."""
    try:
        while True:
            done, _ = wait([future], timeout=POLL_S)
            if done:
                return future.result()
            if cancel is not None and cancel.is_set():
                future.cancel()  # pebble kills its worker
                raise Cancelled(gone)
    except FutureTimeout:
        raise TimedOut(
            f"{what} ran longer than {limit[0]} s ({limit[1]}) and was stopped",
            retry_after=max(1, round(limit[0])),
        ) from None
    except ProcessExpired as err:  # the worker died (killed, out of memory): the work fails
        raise TimedOut(f"{what}'s worker process ended unexpectedly ({err})") from None
    except CancelledError:
        raise Cancelled(gone) from None


def _in_worker(
    kind: str, definition: dict[str, Any], params: dict[str, Any], settings: Settings
) -> compute.Outcome:
    job = JOB.get()
    p = settings_pool(settings)
    token = 0
    if job is None:
        timeout, limit, gone = (
            settings.analysis_timeout_s,
            "ANALYSIS_TIMEOUT_S",
            "the client went away",
        )
        future = p.schedule(compute.run, args=(kind, definition, params), timeout=timeout)
        cancel = CANCEL.get()
    else:
        timeout, limit, gone = job.timeout_s, "JOB_TIMEOUT_S", "the job was cancelled"
        token = next(_tokens)
        _listeners[token] = job
        future = p.schedule(
            compute.run_reporting, args=(token, kind, definition, params), timeout=timeout
        )
        cancel = job.cancel
    try:
        outcome: compute.Outcome = _wait(
            future, cancel, gone, f"the {kind} analysis", (timeout, limit)
        )
        return outcome
    finally:
        _listeners.pop(token, None)


def call(what: str, fn: Callable[..., T], args: tuple[Any, ...], settings: Settings) -> T:
    """``fn(*args)`` in a worker process (a module-level function of plain data in and
    out, e.g. parsing an uploaded file), through the same gate, wall-time limit
    (ANALYSIS_TIMEOUT_S) and cancellation as an analysis; in this thread when
    ANALYSIS_WORKERS is 0. ``what`` names the work in errors."""
    with gate(settings).slot(CANCEL.get()):
        if settings.analysis_workers == 0:
            return fn(*args)
        timeout = settings.analysis_timeout_s
        future = settings_pool(settings).schedule(fn, args=args, timeout=timeout)
        limit = (timeout, "ANALYSIS_TIMEOUT_S")
        result: T = _wait(future, CANCEL.get(), "the client went away", what, limit)
        return result


def execute(
    kind: str, definition: dict[str, Any], params: dict[str, Any], settings: Settings
) -> str:
    """The JSON text of analysis ``kind`` (see :mod:`app.services.compute`), within the
    limits, in a worker process; ModelError when the core refuses the input."""
    limits.check(kind, definition, params, settings)
    job = JOB.get()
    slot: AbstractContextManager[None] = (
        gate(settings).slot(CANCEL.get()) if job is None else nullcontext()
    )
    with slot:
        if settings.analysis_workers == 0:
            if job is not None:
                job.pid = os.getpid()
            outcome = compute.run(kind, definition, params, job.progress if job else None)
        else:
            outcome = _in_worker(kind, definition, params, settings)
    status, value = outcome
    if status == "model_error":
        raise ModelError([Issue(*item) for item in value])
    if status == "value_error":
        raise ModelError.single("", f"the {kind} analysis is not defined for this input: {value}")
    text: str = value
    return text
