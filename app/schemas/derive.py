"""Response models made from the core's typed results (:mod:`app.dynamics`): one pydantic
model per result dataclass, from its fields, their types, their descriptions (the field's
``metadata``, :func:`app.dynamics.results.about`), its docstring and the keys its document
repeats (``Result.ALIASES``). The dataclass is the one definition of a result's document;
nothing here restates a field."""

from __future__ import annotations

import dataclasses
import re
import types
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

from pydantic import BaseModel, ConfigDict, Field, create_model

#: the model made for each result class (the one its nesting results refer to)
_MODELS: dict[type, type[BaseModel]] = {}
#: a Sphinx cross-reference, :mod:`.verdicts` or :data:`NAME`: the name alone
_ROLE = re.compile(r":\w+:`~?\.?([^`]+)`")


class ResultOut(BaseModel):
    """A result's document: exactly its fields (an undocumented key is refused)."""

    model_config = ConfigDict(extra="forbid")


def _words(doc: str | None) -> str | None:
    """A docstring as one line of plain text (no Sphinx roles, no literal quotes)."""
    if not doc:
        return None
    return " ".join(_ROLE.sub(r"\1", doc).replace("``", "").split())


def _hint(hint: Any) -> Any:
    """A field's type with every result dataclass in it replaced by its model."""
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return response_model(hint)
    origin = get_origin(hint)
    if origin is None or origin is Literal:
        return hint
    args = tuple(_hint(a) for a in get_args(hint))
    if origin in (Union, types.UnionType):
        return Union[args]  # noqa: UP007 (a union of a tuple of types)
    return origin[args]


def _field(f: dataclasses.Field[Any], optional: bool) -> Any:
    """The field's FieldInfo: required unless the document may lack it."""
    description = f.metadata.get("description")
    if not optional:
        return Field(description=description)
    if f.default is not dataclasses.MISSING:
        return Field(f.default, description=description)
    if f.default_factory is not dataclasses.MISSING:
        return Field(default_factory=f.default_factory, description=description)
    return Field(description=description)


def response_model(
    cls: type, name: str | None = None, doc: str | None = None, **extra: Any
) -> type[BaseModel]:
    """The response model of the result dataclass ``cls`` (named ``name``, default the
    class's; described by ``doc``, default its docstring): a field per dataclass field
    (nested results as their own models; required unless in ``OPTIONAL_KEYS``: the document
    has it even where the dataclass has a default), a field per alias key (the type of the
    field it repeats), and ``extra`` fields (``name=(type, Field(...))``) that the API adds
    to the core's document. The first model made for a class without extra fields is the
    one other results nest."""
    if name is None and not extra and cls in _MODELS:
        return _MODELS[cls]
    hints = get_type_hints(cls)
    optional = set(getattr(cls, "OPTIONAL_KEYS", ()))
    fields: dict[str, Any] = {
        f.name: (_hint(hints[f.name]), _field(f, f.name in optional))
        for f in dataclasses.fields(cls)
    }
    for key, source in getattr(cls, "ALIASES", {}).items():
        fields[key] = (_hint(hints[source]), Field(description=f"the same as {source}"))
    fields.update(extra)
    model: type[BaseModel] = create_model(
        name or cls.__name__,
        __base__=ResultOut,
        __doc__=doc or _words(cls.__doc__),
        __module__=__name__,
        **fields,
    )
    if not extra:
        _MODELS.setdefault(cls, model)
    return model
