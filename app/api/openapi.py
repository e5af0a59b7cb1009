"""The OpenAPI document as the service answers: every error in the project's format.

FastAPI documents its own 422 body (HTTPValidationError) on every operation with
parameters; the service answers ``ErrorBody`` instead. Every operation can also answer 422
when its answer would exceed MAX_RESPONSE_BYTES, and every operation with a body 413
(MAX_REQUEST_BYTES), so both are documented on all of them.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from .common import errors

_ERROR_REF = {"$ref": "#/components/schemas/ErrorBody"}
_AUTH_ERRORS = (
    ("401", "no key, or an unknown or revoked one"),
    ("403", "the role is too low, or the CSRF token is missing"),
)


def _error(description: str) -> dict[str, Any]:
    return {"description": description, "content": {"application/json": {"schema": _ERROR_REF}}}


def document(app: FastAPI) -> dict[str, Any]:
    """The OpenAPI document of ``app`` with the service's error answers."""
    doc = get_openapi(
        title=app.title, version=app.version, description=app.description, routes=app.routes
    )
    schemas = doc.setdefault("components", {}).setdefault("schemas", {})
    schemas.pop("HTTPValidationError", None)
    schemas.pop("ValidationError", None)
    text = {str(code): entry["description"] for code, entry in errors(413, 422).items()}
    for item in doc["paths"].values():
        for op in item.values():
            responses = op.setdefault("responses", {})
            responses["422"] = _error(text["422"])
            if "requestBody" in op:
                responses.setdefault("413", _error(text["413"]))
    return _document_roles(doc)


def _document_roles(schema: dict[str, Any]) -> dict[str, Any]:
    """Each secured operation states its role in its description and documents 401/403."""
    for operations in schema.get("paths", {}).values():
        for op in operations.values():
            security = op.get("security")
            if not security:
                continue
            role = next(iter(security[0].values()))[0]
            note = f"**Role:** {role} (or higher)."
            op["description"] = f"{op['description']}\n\n{note}" if op.get("description") else note
            responses = op.setdefault("responses", {})
            for code, text in _AUTH_ERRORS:
                responses.setdefault(code, _error(text))
    return schema


def install(app: FastAPI) -> None:
    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = document(app)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
