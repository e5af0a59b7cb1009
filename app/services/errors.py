"""The service errors, defined in :mod:`app.errors` (the stores raise them too)."""

from app.errors import (
    Busy,
    Cancelled,
    Conflict,
    LimitExceeded,
    NotFound,
    PreconditionFailed,
    PreconditionRequired,
    ServiceError,
    TimedOut,
    TooLarge,
    Unavailable,
)

__all__ = [
    "Busy",
    "Cancelled",
    "Conflict",
    "LimitExceeded",
    "NotFound",
    "PreconditionFailed",
    "PreconditionRequired",
    "ServiceError",
    "TimedOut",
    "TooLarge",
    "Unavailable",
]
