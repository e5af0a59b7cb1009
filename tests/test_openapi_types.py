"""Every 2xx response of the API declares a typed schema (the core's typed results)."""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel

from app.main import create_app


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
