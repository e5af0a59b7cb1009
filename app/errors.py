"""Errors of the services and stores; the API maps each to its HTTP status (app/api/errors.py)."""

from __future__ import annotations


class ServiceError(Exception):
    """Base: ``code`` names the kind, ``path`` the field (or ''), ``message`` the rule."""

    status = 400
    code = "bad_request"
    headers: dict[str, str] | None = None  # sent with the answer

    def __init__(self, message: str, path: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.path = path


class NotFound(ServiceError):
    status = 404
    code = "not_found"


class Conflict(ServiceError):
    status = 409
    code = "conflict"


class PreconditionFailed(ServiceError):
    status = 412
    code = "precondition_failed"


class PreconditionRequired(ServiceError):
    status = 428
    code = "precondition_required"


class LimitExceeded(ServiceError):
    """A configured limit; the message names the setting (e.g. MAX_BODIES)."""

    status = 422
    code = "limit_exceeded"


class TooLarge(ServiceError):
    status = 413
    code = "too_large"


class QuotaFull(ServiceError):
    """Storing would take a quota past its setting (named in the message)."""

    status = 507
    code = "insufficient_storage"


class RetryLater(ServiceError):
    """A refusal for now: try again in ``retry_after`` s (the Retry-After header)."""

    def __init__(self, message: str, path: str = "", retry_after: int = 5) -> None:
        super().__init__(message, path)
        self.retry_after = retry_after
        self.headers = {"Retry-After": str(retry_after)}


class Unavailable(RetryLater):
    """The service cannot take the request now."""

    status = 503
    code = "unavailable"


class Busy(Unavailable):
    """Every analysis worker is taken and the queue is full (or the wait ran out)."""

    code = "busy"


class TimedOut(Unavailable):
    """An analysis ran past its wall-time limit; its worker was killed."""

    code = "timeout"


class TooManyJobs(RetryLater):
    """A cap on queued and running jobs (the message names it)."""

    status = 429
    code = "too_many_jobs"


class Cancelled(ServiceError):
    """The client went away: nobody reads the answer (499, as nginx logs it)."""

    status = 499
    code = "cancelled"
