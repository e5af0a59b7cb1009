"""``python -m app.worker``: an RQ worker for the analysis jobs (REDIS_URL required).

Run any number of these, on any host that reaches the Redis server and the database
(DATABASE_URL): each takes one job at a time from the ``analyses`` queue and forks a
work-horse for it, so a job that is stopped (``DELETE /api/jobs/{id}``) or dies is one
process gone, seen and recorded by its worker. The core is imported here, before the fork,
so each horse starts at once; BLAS runs one thread per worker (processes are the
parallelism).
"""

from __future__ import annotations

import argparse
import os
from functools import lru_cache
from typing import Any

from app.config import Settings
from app.db.session import SessionFactory, make_engine, make_session_factory
from app.dynamics import ModelError
from app.errors import ServiceError
from app.services import compute, jobs, jobtasks, workers


@lru_cache
def _context() -> tuple[Settings, SessionFactory]:
    """This worker's settings (from the environment; analyses run in the work-horse
    itself) and a session factory on its database."""
    settings = Settings().model_copy(update={"analysis_workers": 0})
    return settings, make_session_factory(make_engine(settings.database_url))


class JobFailed(Exception):
    """A job's analysis was refused or failed; the message is the job's error."""


def perform(spec: dict[str, Any]) -> str:
    """The RQ entry point: run the job's spec in this work-horse, progress into the job's
    meta (at most every 0.25 s); a refusal fails the job with its message."""
    from rq import get_current_job

    job = get_current_job()
    settings, factory = _context()
    if job is not None and job.connection.exists(jobs.cancel_key(job.id)):
        raise JobFailed("cancelled before it started")  # a cancel that raced its start
    if job is not None:
        job.meta.update({"pid": os.getpid(), "message": "started"})
        job.save_meta()  # type: ignore[no-untyped-call]

    def write(fraction: float, message: str) -> None:
        if job is not None:
            job.meta.update({"progress": fraction, "message": message})
            job.save_meta()  # type: ignore[no-untyped-call]

    context = workers.JobContext(jobs.progress_writer(write), timeout_s=settings.job_timeout_s)
    context.pid = os.getpid()
    token = workers.JOB.set(context)
    try:
        return jobtasks.run(spec, factory, settings)
    except (ServiceError, ModelError) as err:
        if job is not None:
            job.meta["error"] = jobs.failure_text(err)
            job.save_meta()  # type: ignore[no-untyped-call]
        raise JobFailed(jobs.failure_text(err)) from None
    finally:
        workers.JOB.reset(token)


def main(argv: list[str] | None = None) -> None:
    from redis import Redis
    from rq import Queue, Worker

    parser = argparse.ArgumentParser(prog="python -m app.worker", description=__doc__)
    parser.add_argument("--name", help="worker name (default: host and pid)")
    parser.add_argument("--burst", action="store_true", help="quit when the queue is empty")
    args = parser.parse_args(argv)
    settings, _ = _context()
    if not settings.redis_url:
        parser.error("REDIS_URL is not set")
    compute.warm_up(None, settings.analysis_blas_threads)  # BLAS threads of the work-horses
    redis = Redis.from_url(settings.redis_url)
    worker = Worker([Queue(jobs.QUEUE, connection=redis)], connection=redis, name=args.name)
    worker.work(burst=args.burst, logging_level="WARNING")


if __name__ == "__main__":
    main()
