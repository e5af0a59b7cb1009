"""Every 2xx response of the API declares a typed schema (the core's typed results), and
every 2xx JSON body the tests receive is what its route declares."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi import FastAPI
from fastapi.responses import JSONResponse, Response
from fastapi.testclient import TestClient
from pydantic import BaseModel, ConfigDict
from sqlalchemy import text

from app.main import create_app
from tests.api_helpers import UndeclaredBody


def _resolve(doc: dict[str, Any], schema: dict[str, Any]) -> dict[str, Any]:
    ref = schema.get("$ref")
    if not ref:
        return schema
    node: Any = doc
    for part in ref.removeprefix("#/").split("/"):
        node = node[part]
    return dict(node)


def _typed(doc: dict[str, Any], schema: dict[str, Any]) -> bool:
    """A schema says what the body holds: a model with properties, an array of typed items,
    a union of typed schemas, or a scalar type; not {} nor a bare free-form object."""
    schema = _resolve(doc, schema)
    if not schema:
        return False
    for key in ("anyOf", "oneOf", "allOf"):
        if key in schema:
            return all(_typed(doc, s) for s in schema[key] if s.get("type") != "null")
    kind = schema.get("type")
    if kind == "array":
        return _typed(doc, schema.get("items", {}))
    if kind == "object" or kind is None:
        return bool(schema.get("properties"))
    return True


def untyped_responses(doc: dict[str, Any]) -> list[str]:
    """'METHOD path code' of every 2xx response with a body but no typed schema (204 and
    other bodiless codes need none)."""
    out = []
    for path, item in doc["paths"].items():
        for method, op in item.items():
            for code, resp in op.get("responses", {}).items():
                if not code.startswith("2") or code in ("204", "205"):
                    continue
                content = resp.get("content") or {}
                schemas = [c.get("schema") or {} for c in content.values()]
                if not schemas or not all(_typed(doc, s) for s in schemas):
                    out.append(f"{method.upper()} {path} {code}")
    return out


def test_every_success_response_of_the_api_has_a_typed_schema() -> None:
    assert untyped_responses(create_app().openapi()) == []


def test_every_operation_that_may_answer_202_declares_the_prefer_header() -> None:
    """Generated clients can ask for a job: the operations with a 202 answer are exactly
    those that declare the Prefer header (and there are such operations)."""
    doc = create_app().openapi()
    jobs, prefer = set(), set()
    for path, item in doc["paths"].items():
        for method, op in item.items():
            name = f"{method.upper()} {path}"
            if "202" in op.get("responses", {}):
                jobs.add(name)
            headers = [p for p in op.get("parameters", []) if p["in"] == "header"]
            if any(p["name"].lower() == "prefer" for p in headers):
                prefer.add(name)
    assert "POST /api/machines/{machine_id}/modal" in jobs
    assert jobs == prefer


def test_prefer_respond_async_in_any_spelling_asks_for_a_job(client) -> None:
    # a request of its own each (the lowest k modes): a cached answer is 200 with any header
    spellings = ("respond-async", "RESPOND-ASYNC", "wait=5, respond-async", "respond-async; x")
    for k, header in enumerate(spellings, start=1):
        r = client.post("/api/machines/1/modal", json={"modes": k}, headers={"Prefer": header})
        assert r.status_code == 202, (header, r.text)
    r = client.post("/api/machines/1/modal", json={"modes": 9}, headers={"Prefer": "wait=5"})
    assert r.status_code == 200


class _Thing(BaseModel):
    name: str


def test_the_walker_reports_schema_less_and_free_form_routes() -> None:
    # the check must be able to fail: a tiny app with each kind of defect, and a good route
    app = FastAPI()

    @app.get("/raw")
    def raw() -> Response:
        return JSONResponse({"a": 1})

    @app.get("/free")
    def free() -> dict[str, Any]:
        return {"a": 1}

    @app.get("/free-list")
    def free_list() -> list[dict[str, Any]]:
        return [{"a": 1}]

    @app.get("/typed", response_model=_Thing)
    def typed() -> _Thing:
        return _Thing(name="x")

    @app.get("/typed-list", response_model=list[_Thing])
    def typed_list() -> list[_Thing]:
        return []

    @app.delete("/gone", status_code=204)
    def gone() -> None:
        return None

    assert sorted(untyped_responses(app.openapi())) == [
        "GET /free 200",
        "GET /free-list 200",
        "GET /raw 200",
    ]


# ---------------------------------------------------------------- the declared bodies


class _Point(BaseModel):
    model_config = ConfigDict(extra="forbid")

    x: float
    label: str


def _drifting_app() -> FastAPI:
    """Routes that answer JSON text (as the app's cached analyses do), each declaring a
    model: one body matches it, one lacks a field, one has an undocumented key, one 202
    answers its own declared model, one answers a body of the wrong model."""
    app = FastAPI()
    text = {
        "/good": '{"x": 1.5, "label": "a"}',
        "/missing": '{"x": 1.5}',
        "/extra": '{"x": 1.5, "label": "a", "unit": "m"}',
    }
    for path, body in text.items():
        app.get(path, response_model=_Point)(
            lambda body=body: Response(body, media_type="application/json")
        )
    accepted = {202: {"model": _Thing, "description": "a job"}}

    @app.get("/job", response_model=_Point, responses=accepted)
    def job() -> Response:
        return Response('{"name": "job 1"}', 202, media_type="application/json")

    @app.get("/job-wrong", response_model=_Point, responses=accepted)
    def job_wrong() -> Response:
        return Response('{"x": 1.5, "label": "a"}', 202, media_type="application/json")

    @app.get("/free")
    def free() -> Response:
        return Response('{"anything": 1}', media_type="application/json")

    return app


def test_a_body_its_declared_model_refuses_fails_the_test_that_asked_for_it() -> None:
    # the check must be able to fail: TestClient checks every 2xx JSON body (tests/conftest.py)
    client = TestClient(_drifting_app())
    for path in ("/good", "/job", "/free"):
        assert client.get(path).status_code in (200, 202), path
    for path, words in [
        ("/missing", "label"),
        ("/extra", "unit"),
        ("/job-wrong", "_Thing"),
    ]:
        with pytest.raises(UndeclaredBody, match=words):
            client.get(path)


def test_a_cached_document_that_drifted_fails_the_test(client) -> None:
    # the app's own routes are checked: a stored modal result whose cached JSON has lost a
    # field (as a document cached before a change of its result type would) is refused
    assert client.post("/api/machines/1/modal", json={}).status_code == 200
    engine = client.app.state.engine
    with engine.begin() as conn:
        changed = conn.execute(
            text(
                "UPDATE analysis_cache SET result = replace(result, '\"solver\":', "
                "'\"solver_name\":') WHERE kind = 'modal'"
            )
        ).rowcount
    assert changed >= 1
    with pytest.raises(UndeclaredBody, match="solver"):
        client.post("/api/machines/1/modal", json={})
