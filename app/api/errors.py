"""Every error as ``{"error", "message", "detail": [{"path", "rule", "hint"?}]}``; never a
traceback."""

from __future__ import annotations

import errno
import logging
import time
from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

from app.dynamics import ModelError
from app.dynamics.definition import is_array_field, list_cap_rule
from app.dynamics.definition import loc_path as definition_path
from app.errors import ServiceError

log = logging.getLogger("app")

_STATUS_CODES = {
    400: "bad_request",
    404: "not_found",
    405: "method_not_allowed",
    413: "too_large",
    507: "insufficient_storage",
    415: "unsupported_media_type",
    422: "validation_error",
}
_SOURCES = {"body", "query", "path", "header", "cookie"}


#: One error item: (path, rule) or (path, rule, hint); a hint says how to put it right.
Item = tuple[str, str] | tuple[str, str, str]


def _detail(item: Item) -> dict[str, str]:
    out = {"path": item[0], "rule": item[1]}
    if len(item) == 3 and item[2]:
        out["hint"] = item[2]
    return out


def error_response(
    status: int, code: str, items: Sequence[Item], headers: dict[str, str] | None = None
) -> JSONResponse:
    message = "; ".join(f"{i[0]}: {i[1]}" if i[0] else i[1] for i in items)
    return JSONResponse(
        status_code=status,
        content={"error": code, "message": message, "detail": [_detail(i) for i in items]},
        headers=headers,
    )


def loc_path(loc: Sequence[Any]) -> str:
    """('body', 'bodies', 1, 'inertia') → 'bodies[1].inertia' (the request source dropped)."""
    parts = list(loc)
    if parts and parts[0] in _SOURCES:
        parts = parts[1:]
    return definition_path(parts)


def _rule(err: dict[str, Any]) -> str:
    if err.get("type") == "json_invalid":
        where = err["loc"][-1] if len(err["loc"]) > 1 else "?"
        return f"invalid JSON at character {where}: {err.get('ctx', {}).get('error', '')}"
    msg = str(err.get("msg", "invalid"))
    ctx = err.get("ctx") or {}
    loc = err.get("loc", ())
    if err.get("type") == "too_long" and "max_length" in ctx and not is_array_field(loc):
        return list_cap_rule(loc, ctx.get("actual_length"), ctx["max_length"])
    at_root = len(err.get("loc", ())) <= 1
    if at_root and err.get("type") == "missing":
        return "request body required (a JSON object)"
    if at_root and err.get("type") in ("model_attributes_type", "dict_type", "model_type"):
        return f"request body must be a JSON object ({msg})"
    return msg


def capped(items: list[Item], limit: int) -> list[Item]:
    """The first ``limit`` items, and one more saying how many were left out."""
    if len(items) <= limit:
        return items
    more = len(items) - limit
    return [*items[:limit], ("", f"… and {more} more errors (MAX_VALIDATION_ERRORS = {limit})")]


def _limit(request: Request) -> int:
    return int(request.app.state.settings.max_validation_errors)


_METHODS = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE")


def _allowed_methods(request: Request) -> str:
    """Every method that some route serves on the request's path (Starlette names only the
    first matching route's, and two routes can share a path: GET and POST /api/machines)."""
    routes = request.app.router.routes
    allowed = [
        method
        for method in _METHODS
        if any(r.matches({**request.scope, "method": method})[0] == Match.FULL for r in routes)
    ]
    return ", ".join(allowed)


#: What SQLite (SQLITE_FULL) and PostgreSQL say when the database's disk is full
DISK_FULL = ("database or disk is full", "no space left on device", "could not extend file")
#: Retry-After of a database outage and of a full disk, s
DATABASE_RETRY_S = 5
DISK_RETRY_S = 60


def disk_found_full(request: Request) -> None:
    """Remember when a write last found the disk full: ``/api/health`` reads it (database
    "full", for DISK_RETRY_S after it)."""
    request.app.state.disk_full_at = time.monotonic()


def disk_recently_full(state: object) -> bool:
    """Whether a write found the disk full within the last DISK_RETRY_S seconds."""
    at = getattr(state, "disk_full_at", None)
    return at is not None and time.monotonic() - at < DISK_RETRY_S


def database_error(exc: DBAPIError) -> JSONResponse | None:
    """The answer to a database failure that is not the request's fault: 507 when its disk
    is full, 503 when it is unreachable or busy (its transaction rolled back: nothing was
    written); None for other errors (a bug: 500)."""
    text = str(exc.orig).lower()
    if any(t in text for t in DISK_FULL):
        log.error("the database's disk is full: %s", exc.orig)
        message = "the database's disk is full: nothing was written; free space and retry"
        headers = {"Retry-After": str(DISK_RETRY_S)}
        return error_response(507, "insufficient_storage", [("", message)], headers)
    if isinstance(exc, OperationalError | InterfaceError) or exc.connection_invalidated:
        log.warning("the database is unavailable: %s", exc.orig)
        message = "the database is unavailable (unreachable or busy): nothing was written; retry"
        headers = {"Retry-After": str(DATABASE_RETRY_S)}
        return error_response(503, "database_unavailable", [("", message)], headers)
    return None


def install(app: FastAPI) -> None:
    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errs = exc.errors()
        limit = _limit(request)
        items: list[Item] = [(loc_path(e.get("loc", ())), _rule(e)) for e in errs[:limit]]
        items += [("", "")] * (len(errs) - len(items))  # counted, not formatted
        return error_response(422, "validation_error", capped(items, limit))

    @app.exception_handler(ModelError)
    async def _model(request: Request, exc: ModelError) -> JSONResponse:
        items: list[Item] = [(i.path, i.rule, i.hint) for i in exc.issues]
        # a file's "… and N more lines with errors" is a count, not one more error
        counts = sum(i.rule.startswith("… and ") for i in exc.issues)
        return error_response(422, "validation_error", capped(items, _limit(request) + counts))

    @app.exception_handler(ServiceError)
    async def _service(_: Request, exc: ServiceError) -> JSONResponse:
        # e.g. WWW-Authenticate on a 401, Retry-After on a 503
        return error_response(exc.status, exc.code, [(exc.path, exc.message)], exc.headers)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        if exc.status_code == 400:  # FastAPI: a body it could not decode (not UTF-8)
            return error_response(
                422, "validation_error", [("body", "invalid JSON: not UTF-8 JSON text")]
            )
        code = _STATUS_CODES.get(exc.status_code, "http_error")
        headers = getattr(exc, "headers", None)
        if exc.status_code == 405:
            headers = {"Allow": _allowed_methods(request)}
        return error_response(exc.status_code, code, [("", str(exc.detail))], headers=headers)

    @app.exception_handler(ValueError)
    async def _value(request: Request, exc: ValueError) -> JSONResponse:
        # the numerical core's refusal of a degenerate input (numpy/scipy raise ValueError
        # and LinAlgError): the request's fault, not the service's
        log.info("analysis refused: %s", exc)
        return error_response(
            422, "validation_error", [("", f"not defined for this input: {str(exc)[:300]}")]
        )

    @app.exception_handler(DBAPIError)
    async def _database(request: Request, exc: DBAPIError) -> JSONResponse:
        answer = database_error(exc)
        if answer is not None:
            if answer.status_code == 507:
                disk_found_full(request)
            return answer
        log.exception("unhandled database error", exc_info=exc)
        return error_response(500, "internal_error", [("", "internal error (logged)")])

    @app.exception_handler(OSError)
    async def _os(request: Request, exc: OSError) -> JSONResponse:
        if exc.errno == errno.ENOSPC:  # a spool or export file on a full disk
            log.error("disk full: %s", exc)
            disk_found_full(request)
            message = "the server's disk is full: nothing was written; free space and retry"
            headers = {"Retry-After": str(DISK_RETRY_S)}
            return error_response(507, "insufficient_storage", [("", message)], headers)
        log.exception("unhandled error", exc_info=exc)
        return error_response(500, "internal_error", [("", "internal error (logged)")])

    @app.exception_handler(Exception)
    async def _unexpected(_: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error", exc_info=exc)
        return error_response(500, "internal_error", [("", "internal error (logged)")])
