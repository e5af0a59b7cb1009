"""Helpers for the API tests: a view of an app's tables, and the check that every 2xx JSON
body a test receives is what its route declares (:func:`check_body`)."""

from __future__ import annotations

import re
from functools import cache
from typing import Any

import httpx
from fastapi.routing import APIRoute, iter_route_contexts
from fastapi.testclient import TestClient
from pydantic import TypeAdapter, ValidationError
from sqlalchemy import text
from starlette.routing import compile_path

TABLES = ("machines", "machine_revisions", "snapshots", "analysis_cache", "measurements")


def db_state(client: TestClient) -> dict[str, list[tuple[Any, ...]]]:
    """Every row of every table, to show that a failed request wrote nothing."""
    engine = client.app.state.engine  # type: ignore[attr-defined]
    with engine.connect() as conn:
        return {t: [tuple(r) for r in conn.execute(text(f"SELECT * FROM {t} ORDER BY 1"))]
                for t in TABLES}  # fmt: skip


def count(client: TestClient, table: str) -> int:
    return len(db_state(client)[table])


class UndeclaredBody(AssertionError):
    """A 2xx JSON body that its route's declared response model does not validate."""


def declared_model(app: Any, method: str, path: str, status: int) -> Any:
    """The model the route serving ``method path`` declares for ``status``: its
    ``response_model`` for its own status code, a ``responses`` entry's model for another
    (202 Accepted), None when it declares none (or no route serves it). The routes are
    taken as the OpenAPI document takes them (FastAPI's iter_route_contexts), in order."""
    for route in iter_route_contexts(getattr(app, "routes", ())):
        if not isinstance(route.original_route, APIRoute) or method not in (route.methods or ()):
            continue
        if not _path_regex(route.path).match(path):
            continue
        if status == (route.status_code or 200):
            return route.response_model
        extra = route.responses.get(status) or route.responses.get(str(status)) or {}
        return extra.get("model")
    return None


@cache
def _path_regex(template: str) -> re.Pattern[str]:
    return compile_path(template)[0]


@cache
def _adapter(model: Any) -> TypeAdapter[Any]:
    return TypeAdapter(model)


def check_body(app: Any, response: httpx.Response) -> None:
    """Raise :class:`UndeclaredBody` unless a 2xx JSON ``response`` validates against the
    model its route declares (extra keys are refused where the model forbids them): the
    routes answer cached JSON text, which FastAPI never checks against response_model."""
    ctype = response.headers.get("content-type", "")
    if not 200 <= response.status_code < 300 or not ctype.startswith("application/json"):
        return
    request = response.request
    if request.method == "HEAD":  # no body to check
        return
    model = declared_model(app, request.method, request.url.path, response.status_code)
    if model is None:
        return
    try:
        _adapter(model).validate_json(response.content)
    except ValidationError as err:
        raise UndeclaredBody(
            f"{request.method} {request.url.path} {response.status_code}: the body is not "
            f"the declared {getattr(model, '__name__', model)}: {err}"
        ) from None


def checked_request(self: TestClient, method: str, url: Any, *args: Any, **kwargs: Any) -> Any:
    """``TestClient.request``, then :func:`check_body` on the answer (tests/conftest.py puts
    it in place for every TestClient of the session)."""
    response = _plain_request(self, method, url, *args, **kwargs)
    check_body(self.app, response)
    return response


_plain_request = TestClient.request


def estimate_and_identify(
    api: Any, base: str, machine_id: int, snapshot_id: int, file: tuple[str, bytes, str],
    shapes: bool,
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:  # fmt: skip
    """An impact test ``file`` (name, bytes, content type) uploaded to a snapshot, its modal
    estimate (with or without shapes) and the identification from it (stiffness only),
    through ``api`` (a TestClient with ``base`` "", or an httpx client and the server's
    URL): (the stored measurement, the estimate, the identification), each as answered."""
    up = api.post(f"{base}/api/snapshots/{snapshot_id}/measurements", files=[("files", file)])
    assert up.status_code == 201, up.text
    est = api.post(f"{base}/api/snapshots/{snapshot_id}/modal-estimate", json={"shapes": shapes})
    assert est.status_code == 200, est.text
    ident = api.post(
        f"{base}/api/machines/{machine_id}/identify",
        json={"snapshot": snapshot_id, "damping": False},
    )
    assert ident.status_code == 200, ident.text
    return up.json()[0], est.json(), ident.json()
