"""Long analyses as jobs: submit, read the state and progress, fetch the result, cancel.

Two backends, one interface (:class:`Backend`):

- :class:`LocalBackend` (the default): job threads inside the app run the spec with the
  task runner they are handed at wiring time (:func:`app.services.jobtasks.run`), their
  analyses in the app's worker-process pool
  (:mod:`app.services.workers`); the jobs table holds state, progress and result, so every
  app instance sharing the database reads the same job. A cancel (from any instance) sets
  the row's flag; the instance running the job kills its worker process. Each instance
  writes a heartbeat for its jobs: a job whose instance stopped reads ``failed``.
- :class:`RedisBackend` (``REDIS_URL`` set): jobs go to an RQ queue, run by
  ``python -m app.worker`` on any host. RQ forks a work-horse per job: a cancel stops it
  (``send_stop_job_command`` kills the horse), and a horse that dies is seen by its worker,
  which fails the job.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import queue
import threading
import time
import uuid
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from typing import Any, TypeVar

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import JobRow
from app.db.session import SessionFactory
from app.dynamics import ModelError
from app.dynamics.progress import Progress
from app.errors import Cancelled, NotFound, ServiceError, TooManyJobs, Unavailable
from app.store import jobs as store

from . import workers
from .offer import Backend, JobStatus, State

log = logging.getLogger("app.jobs")

#: What a job does with its spec: (spec, session factory, settings) → its result's JSON
#: text (:func:`app.services.jobtasks.run`, handed over where the app is wired).
TaskRunner = Callable[[dict[str, Any], SessionFactory, Settings], str]
FINAL: frozenset[str] = frozenset({"done", "failed", "cancelled"})

#: How often an instance writes its jobs' progress and heartbeat and reads cancel flags, s.
MONITOR_S = 0.25
#: RQ queue name.
QUEUE = "analyses"


def failure_text(err: BaseException) -> str:
    """A failed job's error: the service's or the core's message."""
    if isinstance(err, ModelError):
        return "; ".join(f"{i.path}: {i.rule}" if i.path else i.rule for i in err.issues)
    if isinstance(err, ServiceError):
        return err.message
    return f"internal error ({type(err).__name__})"


#: Retry-After of a refusal by a job cap, s
QUOTA_RETRY_S = 10


def check_quota(mine: int, total: int, settings: Settings) -> None:
    """TooManyJobs (429) when a new job would pass a cap: ``mine`` and ``total`` are the
    jobs queued or running, of the caller's key and in all."""
    if total >= settings.job_max_total:
        raise TooManyJobs(
            f"the service has {total} jobs queued or running, its cap (JOB_MAX_TOTAL = "
            f"{settings.job_max_total}): retry when one has ended",
            retry_after=QUOTA_RETRY_S,
        )
    if mine >= settings.job_max_per_key:
        raise TooManyJobs(
            f"your key has {mine} jobs queued or running, the cap per key (JOB_MAX_PER_KEY "
            f"= {settings.job_max_per_key}): wait for one to end, or cancel one",
            retry_after=QUOTA_RETRY_S,
        )


def _not_found(job_id: str) -> NotFound:
    return NotFound(f"job {job_id} not found (or expired)", "id")


# --------------------------------------------------------------------- the local backend


class LocalBackend:
    """Jobs in this app's threads and worker processes, their state in the database."""

    def __init__(
        self, session_factory: SessionFactory, settings: Settings, tasks: TaskRunner
    ) -> None:
        self.factory, self.settings, self.tasks = session_factory, settings, tasks
        self._queue: queue.Queue[tuple[str, dict[str, Any]]] = queue.Queue()
        self._active: dict[str, workers.JobContext] = {}
        self._latest: dict[str, tuple[float, str]] = {}
        self._lock = threading.Lock()
        self._quota = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    def _start(self) -> None:
        """The job threads (ANALYSIS_WORKERS of them) and the monitor, on the first job."""
        with self._lock:
            if self._threads:
                return
            self._threads = [
                threading.Thread(target=self._work, name=f"job-{i}", daemon=True)
                for i in range(max(1, self.settings.analysis_workers))
            ]
            self._threads.append(
                threading.Thread(target=self._monitor, name="job-monitor", daemon=True)
            )
            for t in self._threads:
                t.start()

    def submit(self, spec: dict[str, Any], kind: str, role: str, actor: str, key_id: int) -> str:
        self._start()
        job_id = uuid.uuid4().hex
        # the count and the insert under one lock: this instance never passes a cap
        with self._quota, self.factory() as session, session.begin():
            check_quota(*store.count_active(session, key_id), self.settings)
            store.add_job(
                session,
                JobRow(
                    id=job_id,
                    kind=kind,
                    state="queued",
                    progress=0.0,
                    message="queued",
                    role=role,
                    created_by=actor,
                    cancel_requested=False,
                ),
            )
        with self._lock:
            self._active[job_id] = workers.JobContext(
                self._reporter(job_id), timeout_s=self.settings.job_timeout_s
            )
        self._queue.put((job_id, spec))
        return job_id

    def _reporter(self, job_id: str) -> Progress:
        def progress(fraction: float, message: str) -> None:
            self._latest[job_id] = (fraction, message)  # the monitor writes it

        return progress

    def _set(self, session: Session, job_id: str, only: tuple[str, ...], **values: Any) -> bool:
        """Update the job when its state is one of ``only``; whether it was."""
        return store.set_job(session, job_id, only, **values)

    def _work(self) -> None:
        while not self._stop.is_set():
            try:
                job_id, spec = self._queue.get(timeout=0.5)
            except queue.Empty:
                continue
            self._run(job_id, spec)

    def _run(self, job_id: str, spec: dict[str, Any]) -> None:
        job = self._active.get(job_id)
        if job is None:
            return
        try:
            with self.factory() as session, session.begin():
                started = self._set(
                    session, job_id, ("queued",), state="running", message="started"
                )
            if not started:  # cancelled while queued
                return
            token = workers.JOB.set(job)
            try:
                text = self.tasks(spec, self.factory, self.settings)
            finally:
                workers.JOB.reset(token)
        except Cancelled:
            final: dict[str, Any] = {"state": "cancelled", "message": "cancelled"}
        except Exception as err:
            if not isinstance(err, (ServiceError, ModelError)):
                log.exception("job %s failed", job_id)
            final = {"state": "failed", "message": "failed", "error": failure_text(err)}
        else:
            final = {"state": "done", "progress": 1.0, "message": "done", "result": text}
        finally:
            with self._lock:
                self._active.pop(job_id, None)
                self._latest.pop(job_id, None)
        with self.factory() as session, session.begin():
            self._set(session, job_id, ("running",), pid=job.pid, heartbeat_at=_now(), **final)

    def _monitor(self) -> None:
        """Progress and heartbeats of this instance's jobs out, cancel flags in."""
        while not self._stop.wait(MONITOR_S):
            with self._lock:
                active = dict(self._active)
            if not active:
                continue
            try:
                self._tick(active)
            except Exception:  # the database may be briefly unavailable: retry next tick
                log.exception("job monitor")

    def _tick(self, active: dict[str, workers.JobContext]) -> None:
        now = _now()
        with self.factory() as session, session.begin():
            for job_id, job in active.items():
                values: dict[str, Any] = {"heartbeat_at": now, "pid": job.pid}
                if job_id in self._latest:
                    fraction, message = self._latest[job_id]
                    values |= {"progress": fraction, "message": message}
                self._set(session, job_id, ("queued", "running"), **values)
            for job_id in store.cancel_flagged(session, active):
                active[job_id].cancel.set()

    def _row(self, session: Session, job_id: str) -> JobRow:
        return store.get_job(session, job_id)

    def status(self, job_id: str) -> JobStatus:
        with self.factory() as session, session.begin():
            row = self._row(session, job_id)
            stale = row.state not in FINAL and row.heartbeat_at < _now() - timedelta(
                seconds=self.settings.job_heartbeat_timeout_s
            )
            if stale:  # its instance stopped: say so, once and for every reader
                self._set(
                    session,
                    job_id,
                    ("queued", "running"),
                    state="failed",
                    message="failed",
                    error="the app instance running this job stopped "
                    f"(no heartbeat for {self.settings.job_heartbeat_timeout_s} s)",
                )
                session.flush()
                session.refresh(row)
            return JobStatus(
                row.id,
                row.kind,
                row.state,  # type: ignore[arg-type]
                row.progress,
                row.message,
                row.error,
                row.role,
                row.pid,
            )

    def result(self, job_id: str) -> str | None:
        with self.factory() as session, session.begin():
            return self._row(session, job_id).result

    def cancel(self, job_id: str) -> JobStatus:
        with self.factory() as session, session.begin():
            self._row(session, job_id)
            self._set(
                session,
                job_id,
                ("queued", "running"),
                state="cancelled",
                message="cancelled",
                cancel_requested=True,
            )
        job = self._active.get(job_id)
        if job is not None:  # here: stop at once (elsewhere: that instance's monitor)
            job.cancel.set()
        return self.status(job_id)

    def close(self) -> None:
        """Stop taking jobs; the running ones are cancelled (their rows: failed)."""
        self._stop.set()
        with self._lock:
            active = dict(self._active)
        for job in active.values():
            job.cancel.set()
        if active:
            with self.factory() as session, session.begin():
                for job_id in active:
                    self._set(
                        session,
                        job_id,
                        ("queued", "running"),
                        state="failed",
                        message="failed",
                        error="the app instance stopped",
                    )

    def ping(self) -> None:
        """The local pool lives in this process, its state in the database: nothing more
        to reach."""


def _now() -> datetime:
    return datetime.now(UTC)


# --------------------------------------------------------------------- the Redis backend

_RQ_STATE: dict[str, State] = {
    "created": "queued",
    "queued": "queued",
    "deferred": "queued",
    "scheduled": "queued",
    "ready_to_enqueue": "queued",
    "rate_limited": "queued",
    "started": "running",
    "finished": "done",
    "failed": "failed",
    "stopped": "cancelled",
    "canceled": "cancelled",
}


#: Retry-After while Redis is unreachable, s
REDIS_RETRY_S = 5
_T = TypeVar("_T")


def _needs_redis(method: Callable[..., _T]) -> Callable[..., _T]:
    """Redis unreachable, or not answering in time, is a 503 that names it (Unavailable),
    not a 500; the client's next call reconnects."""

    @functools.wraps(method)
    def guarded(*args: Any, **kwargs: Any) -> _T:
        from redis.exceptions import ConnectionError as Refused
        from redis.exceptions import TimeoutError as Silent

        try:
            return method(*args, **kwargs)
        except (Refused, Silent) as err:
            log.warning("the job queue (Redis) is unavailable: %s", err)
            raise Unavailable(
                "the job queue (Redis) is unavailable: jobs cannot be queued or read now; "
                "retry shortly",
                retry_after=REDIS_RETRY_S,
            ) from None

    return guarded


def cancel_key(job_id: str) -> str:
    """The Redis key that marks a job cancelled. Not the job's meta: its work-horse writes
    the meta with each progress report, whole, and would erase a flag set meanwhile."""
    return f"mv:cancelled:{job_id}"


class RedisBackend:
    """Jobs in an RQ queue on Redis, run by ``python -m app.worker`` processes."""

    def __init__(self, url: str, settings: Settings) -> None:
        from redis import Redis
        from rq import Queue

        self.settings = settings
        # bounded waits: a Redis that hangs gives a 503, not a request that never ends
        self.redis = Redis.from_url(url, socket_connect_timeout=2, socket_timeout=10)
        self.queue = Queue(QUEUE, connection=self.redis)

    @_needs_redis
    def submit(self, spec: dict[str, Any], kind: str, role: str, actor: str, key_id: int) -> str:
        check_quota(*self._active(key_id), self.settings)
        ttl = self.settings.job_result_ttl_s
        job = self.queue.enqueue(
            "app.worker.perform",
            spec,
            job_timeout=int(self.settings.job_timeout_s),
            result_ttl=ttl,
            failure_ttl=ttl,
            ttl=ttl,  # at most this long in the queue
            meta={
                "kind": kind,
                "role": role,
                "created_by": actor,
                "key_id": key_id,
                "progress": 0.0,
                "message": "queued",
            },
        )
        return str(job.id)

    def _active(self, key_id: int) -> tuple[int, int]:
        """Queued and running jobs: (of the key, in all)."""
        from rq.job import Job
        from rq.registry import StartedJobRegistry

        ids = self.queue.get_job_ids() + StartedJobRegistry(queue=self.queue).get_job_ids()
        jobs = [j for j in Job.fetch_many(ids, connection=self.redis) if j is not None]
        mine = sum(j.meta.get("key_id") == key_id for j in jobs)
        return mine, len(jobs)

    def _job(self, job_id: str) -> Any:
        from rq.exceptions import NoSuchJobError
        from rq.job import Job

        try:
            return Job.fetch(job_id, connection=self.redis)
        except NoSuchJobError:
            raise _not_found(job_id) from None

    @_needs_redis
    def status(self, job_id: str) -> JobStatus:
        job = self._job(job_id)
        rq_state = str(job.get_status(refresh=True).value)
        if rq_state == "started":
            # a job whose worker host died (no heartbeat past its TTL) moves to failed
            # (AbandonedJobError) instead of reading running forever
            from rq.registry import StartedJobRegistry

            StartedJobRegistry(queue=self.queue).cleanup()
            rq_state = str(job.get_status(refresh=True).value)
        meta = job.get_meta(refresh=True)
        state = _RQ_STATE.get(rq_state, "queued")
        if self.redis.exists(cancel_key(job_id)):
            state = "cancelled"
        error = None
        if state == "failed":
            error = meta.get("error") or _last_line(job)
        progress = 1.0 if state == "done" else float(meta.get("progress", 0.0))
        message = {"done": "done", "failed": "failed", "cancelled": "cancelled"}.get(
            state, str(meta.get("message", ""))
        )
        return JobStatus(
            job_id,
            str(meta.get("kind", "")),
            state,
            progress,
            message,
            error,
            str(meta.get("role", "viewer")),
            meta.get("pid"),
        )

    @_needs_redis
    def result(self, job_id: str) -> str | None:
        job = self._job(job_id)
        if job.get_status(refresh=True).value != "finished":
            return None
        if self.redis.exists(cancel_key(job_id)):
            return None  # cancelled, though its work ended before the stop reached it
        value = job.return_value(refresh=True)
        return None if value is None else str(value)

    @_needs_redis
    def cancel(self, job_id: str) -> JobStatus:
        from rq.command import send_stop_job_command
        from rq.exceptions import InvalidJobOperation

        job = self._job(job_id)
        state = str(job.get_status(refresh=True).value)
        if _RQ_STATE.get(state, "queued") not in FINAL:
            self.redis.set(cancel_key(job_id), "1", ex=self.settings.job_result_ttl_s)
            # the worker kills the horse of a started job; a queued one leaves the queue. A
            # job that ended or started meanwhile refuses the one or the other
            # (InvalidJobOperation): the flag above still makes it read cancelled
            with contextlib.suppress(InvalidJobOperation):
                if state == "started":
                    send_stop_job_command(self.redis, job_id)
                else:
                    try:
                        job.cancel()
                    except InvalidJobOperation:  # it started meanwhile
                        send_stop_job_command(self.redis, job_id)
        return self.status(job_id)

    def close(self) -> None:
        self.redis.close()

    @_needs_redis
    def ping(self) -> None:
        """Raises Unavailable when Redis does not answer."""
        self.redis.ping()


def _last_line(job: Any) -> str:
    """The failure of an RQ job in one line (e.g. 'Work-horse terminated unexpectedly …')."""
    result = job.latest_result()
    text = str(getattr(result, "exc_string", "") or "").strip()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    return lines[-1][:500] if lines else "the job failed"


# ------------------------------------------------------------------------------ submitting


def backend(session_factory: SessionFactory, settings: Settings, tasks: TaskRunner) -> Backend:
    """The backend the settings choose (REDIS_URL: Redis, whose workers run ``tasks``
    themselves; otherwise local, running ``tasks``)."""
    if settings.redis_url:
        return RedisBackend(settings.redis_url, settings)
    return LocalBackend(session_factory, settings, tasks)


def progress_writer(write: Any, every_s: float = MONITOR_S) -> Progress:
    """A progress callback calling ``write(fraction, message)`` at most every ``every_s``."""
    last = [0.0]

    def progress(fraction: float, message: str) -> None:
        now = time.monotonic()
        if now - last[0] >= every_s:
            last[0] = now
            write(fraction, message)

    return progress
