"""The base of the core's typed results: frozen dataclasses whose fields document their
shapes and units, with one conversion to the JSON document the API serves and one back."""

from __future__ import annotations

import types
from collections.abc import Mapping
from dataclasses import fields
from typing import Any, ClassVar, Self, Union, get_args, get_origin, get_type_hints

#: what a mode number is, in every result that carries one
NUMBER = (
    "the mode number: the modal analysis numbers the undamped modes of the machine at rest "
    "1, 2, … by ascending frequency, rigid-body modes included (first, marked rigid_body); "
    "every other result carries the number of the mode of the same shape (MAC), so one "
    "physical mode has one number in every table and chart"
)
#: what "natural frequency" means in every operating result
NATURAL_FREQUENCY = (
    "natural frequency f_n = |p|/2π of the damped root p (not the damped frequency Im p/2π)"
)
DAMPING_RATIO = "damping ratio ζ = −Re p/|p| of the damped root"


def about(description: str) -> dict[str, str]:
    """A result field's metadata (``dataclasses.field(metadata=...)``): what it is, with its
    unit, as the API's documents describe it."""
    return {"description": description}


_SCALARS = {float, int, str, bool, type(None)}


def plain(value: Any) -> Any:
    """A result's value as JSON-ready data: nested results by their own ``to_dict``."""
    kind = type(value)
    if kind in _SCALARS:
        return value
    if isinstance(value, Result):
        return value.to_dict()
    # a list or dict of numbers (a shape, a spectrum, energies by DOF): one item type each
    if kind is list and (not value or type(value[0]) in _SCALARS):
        return list(value)
    if kind is dict and (not value or type(next(iter(value.values()))) in _SCALARS):
        return dict(value)
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


_NAMES: dict[type, tuple[str, ...]] = {}


def _names(cls: type) -> tuple[str, ...]:
    """The field names of a result class (looked up once a class)."""
    names = _NAMES.get(cls)
    if names is None:
        names = _NAMES[cls] = tuple(f.name for f in fields(cls))
    return names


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
    """Mixin of a frozen result dataclass: ``to_dict`` gives its fields (and its
    :attr:`ALIASES`) as the JSON document, ``from_dict`` reads that document back.

    The dataclass is the document's one definition: the API's response models are made from
    its fields, their types and their ``metadata`` (:func:`about`) and its docstring."""

    #: keys the document also carries, each the value of a field: {key: field name}
    ALIASES: ClassVar[Mapping[str, str]] = {}
    #: the fields the document may leave out (a class's ``to_dict`` drops them); it has
    #: every other field, defaulted or not
    OPTIONAL_KEYS: ClassVar[tuple[str, ...]] = ()

    def to_dict(self) -> dict[str, Any]:
        out = {name: plain(getattr(self, name)) for name in _names(type(self))}
        out.update({key: out[name] for key, name in self.ALIASES.items()})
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
