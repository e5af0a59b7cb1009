"""What the analysis services need of the jobs: a request's offer to become a job, and the
answer when it did (the job runner itself is in :mod:`app.services.jobs`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Protocol

from app.config import Settings

from . import limits

State = Literal["queued", "running", "done", "failed", "cancelled"]


@dataclass(frozen=True)
class JobStatus:
    """A job as the API shows it (``pid``: the process computing it, for operators)."""

    id: str
    kind: str
    state: State
    progress: float
    message: str
    error: str | None
    role: str
    pid: int | None


class Backend(Protocol):
    def submit(
        self, spec: dict[str, Any], kind: str, role: str, actor: str, key_id: int
    ) -> str: ...
    def status(self, job_id: str) -> JobStatus: ...
    def result(self, job_id: str) -> str | None: ...
    def cancel(self, job_id: str) -> JobStatus: ...
    def close(self) -> None: ...
    def ping(self) -> None: ...


@dataclass(frozen=True)
class Accepted:
    """An analysis taken as a job (the route answers 202)."""

    job: JobStatus
    prefer_async: bool


@dataclass(frozen=True)
class Offer:
    """A request's chance to become a job: by ``Prefer: respond-async`` or by its cost."""

    backend: Backend
    settings: Settings
    prefer_async: bool
    role: str
    actor: str
    key_id: int  # the caller's key: jobs are capped per key (JOB_MAX_PER_KEY)

    def submit(self, spec: dict[str, Any], kind: str) -> Accepted:
        """Queue the job (TooManyJobs past JOB_MAX_PER_KEY or JOB_MAX_TOTAL)."""
        job_id = self.backend.submit(spec, kind, self.role, self.actor, self.key_id)
        status = JobStatus(job_id, kind, "queued", 0.0, "queued", None, self.role, None)
        return Accepted(status, self.prefer_async)

    def take(
        self,
        kind: str,
        definition: dict[str, Any],
        params: dict[str, Any],
        digest: str | None = None,
    ) -> Accepted | None:
        """A job for this analysis when the client asked for one or its cost is over
        JOB_SYNC_MAX_COST (after every limit: a refusal stays a synchronous 4xx); else None."""
        c = limits.check(kind, definition, params, self.settings)
        if not self.prefer_async and c.value <= self.settings.job_sync_max_cost:
            return None
        spec = {
            "task": "analysis",
            "kind": kind,
            "definition": definition,
            "params": params,
            "digest": digest,
        }
        return self.submit(spec, kind)
