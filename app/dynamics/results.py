"""The base of the core's typed results: frozen dataclasses whose fields document their
shapes and units, with one conversion to the JSON document the API serves and one back."""

from __future__ import annotations

import types
from collections.abc import Mapping
from dataclasses import fields
from typing import Any, Self, Union, get_args, get_origin, get_type_hints


def plain(value: Any) -> Any:
    """A result's value as JSON-ready data: nested results by their own ``to_dict``."""
    if isinstance(value, Result):
        return value.to_dict()
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


def typed(hint: Any, value: Any) -> Any:
    """A JSON value read back as the field type ``hint`` says: nested results by their own
    ``from_dict``, through lists, dicts and optionals; anything else as it is."""
    origin = get_origin(hint)
    if value is None:
        return None
    if isinstance(hint, type) and issubclass(hint, Result):
        return hint.from_dict(value)
    if origin is list:
        return [typed(get_args(hint)[0], v) for v in value]
    if origin is dict:
        return {k: typed(get_args(hint)[1], v) for k, v in value.items()}
    if origin in (Union, types.UnionType):
        return typed(next(a for a in get_args(hint) if a is not type(None)), value)
    return value


class Result:
    """Mixin of a frozen result dataclass: ``to_dict`` gives its fields (and any
    :meth:`aliases`) as the JSON document, ``from_dict`` reads that document back."""

    def aliases(self) -> dict[str, Any]:
        """Keys derived from the fields that the document also carries (none by default)."""
        return {}

    def to_dict(self) -> dict[str, Any]:
        out = {f.name: plain(getattr(self, f.name)) for f in fields(self)}  # type: ignore[arg-type]
        out.update(self.aliases())
        return out

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> Self:
        """The result of a document that :meth:`to_dict` wrote (alias keys ignored, a field
        the document lacks takes its default), its numbers exactly as they are in it."""
        hints = get_type_hints(cls)
        values = {
            f.name: typed(hints[f.name], doc[f.name])
            for f in fields(cls)  # type: ignore[arg-type]
            if f.name in doc
        }
        return cls(**values)
