"""What changed between two machine definitions, field by field, in words.

Bodies and elements are matched by name and rotors by body (so a reordering or an
insertion is one change, not a cascade); labels and units come from the definition's
fields (:mod:`app.dynamics.definition`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from pydantic import BaseModel

from .definition import (
    BodyDefinition,
    ElementDefinition,
    MachineDefinition,
    RotorDefinition,
    SpeedRange,
    TiedTo,
)
from .results import Result, about

AXES = ("x", "y", "z")
_LISTS: dict[str, tuple[str, str, type[BaseModel]]] = {
    # field: (key that identifies an item, what an item is called, its model)
    "bodies": ("name", "body", BodyDefinition),
    "elements": ("name", "element", ElementDefinition),
    "rotors": ("body", "rotor", RotorDefinition),
}
_NESTED: dict[str, type[BaseModel]] = {"speed_rpm": SpeedRange, "tied_to": TiedTo}


ChangeKind = Literal["changed", "added", "removed", "reordered"]


@dataclass(frozen=True)
class Change(Result):
    """One field changed between two revisions."""

    path: str = field(metadata=about("field path in the newer revision (the older for a removal)"))
    kind: ChangeKind
    old: Any = field(metadata=about("the old value (null: absent)"))
    new: Any = field(metadata=about("the new value (null: absent)"))
    text: str = field(
        metadata=about(
            "the change in words, e.g. \"element 'isolator-1' stiffness z: 800000 → 560000 N/m\""
        )
    )


def _meta(model: type[BaseModel], key: str) -> tuple[str, str]:
    """(label, unit) of a field of ``model``."""
    info = model.model_fields.get(key)
    extra = info.json_schema_extra if info is not None else None
    if not isinstance(extra, dict):
        return key, ""
    return str(extra.get("label", key)), str(extra.get("unit", ""))


def _component(key: str, index: tuple[int, ...]) -> str:
    if key == "inertia" and len(index) == 2:
        r, c = sorted(index)
        return f" I{AXES[r]}{AXES[c]}"
    if len(index) == 1 and key != "orders":
        return f" {AXES[index[0]]}" if index[0] < 3 else f"[{index[0]}]"
    return "".join(f"[{i}]" for i in index)


TEXT_MAX = 60  # characters of a string value quoted in a change's text


def _fmt(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, str):
        return f"'{value}'" if len(value) <= TEXT_MAX else f"'{value[: TEXT_MAX - 1]}…'"
    if isinstance(value, list) and all(isinstance(v, int | float) for v in value):
        return "[" + ", ".join(_fmt(float(v)) for v in value) + "]"
    if isinstance(value, list | dict):
        return "[…]" if isinstance(value, list) else "{…}"
    return str(value)


class _Differ:
    def __init__(self) -> None:
        self.changes: list[Change] = []

    def add(self, path: str, old: Any, new: Any, what: str, unit: str) -> None:
        kind: ChangeKind = "added" if old is None else "removed" if new is None else "changed"
        u = f" {unit}" if unit and not isinstance(old or new, str) else ""
        if isinstance(old, list | dict) or isinstance(new, list | dict):
            text = f"{what}: {kind}"
            if kind == "changed":
                text = f"{what}: {_fmt(old)} → {_fmt(new)}"
        else:
            text = f"{what}: {_fmt(old)} → {_fmt(new)}{u}"
        self.changes.append(Change(path, kind, old, new, text))

    def value(self, path: str, old: Any, new: Any, what: str, unit: str, key: str) -> None:
        """Leaves compared one by one; vectors and matrices component by component."""
        if old == new:
            return
        if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
            for i, (o, n) in enumerate(zip(old, new, strict=True)):
                self._element(f"{path}[{i}]", o, n, what, unit, key, (i,))
            return
        self.add(path, old, new, what, unit)

    def _element(
        self, path: str, old: Any, new: Any, what: str, unit: str, key: str, index: tuple[int, ...]
    ) -> None:
        if old == new:
            return
        if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
            for j, (o, n) in enumerate(zip(old, new, strict=True)):
                self._element(f"{path}[{j}]", o, n, what, unit, key, (*index, j))
            return
        if key == "inertia" and len(index) == 2 and index[0] > index[1]:
            return  # the symmetric entry says it once
        self.add(path, old, new, f"{what}{_component(key, index)}", unit)

    def fields(
        self, path: str, old: Mapping[str, Any], new: Mapping[str, Any], model: type[BaseModel],
        who: str,
    ) -> None:  # fmt: skip
        for key in [*old, *(k for k in new if k not in old)]:
            o, n = old.get(key), new.get(key)
            if o == n:
                continue
            label, unit = _meta(model, key)
            p = f"{path}.{key}" if path else key
            what = f"{who}{label}"
            sub = _NESTED.get(key)
            if sub is not None and isinstance(o, Mapping) and isinstance(n, Mapping):
                self.fields(p, o, n, sub, f"{what} ")
            elif key in _LISTS and isinstance(o, list) and isinstance(n, list):
                self.items(key, o, n)
            else:
                self.value(p, o, n, what, unit, key)

    def items(self, field: str, old: list[Any], new: list[Any]) -> None:
        ident, noun, model = _LISTS[field]
        old_by = {x.get(ident): (i, x) for i, x in enumerate(old) if isinstance(x, Mapping)}
        new_by = {x.get(ident): (i, x) for i, x in enumerate(new) if isinstance(x, Mapping)}
        for name, (i, x) in old_by.items():
            if name not in new_by:
                self.add(f"{field}[{i}]", x, None, f"{noun} '{name}'", "")
        for name, (j, x) in new_by.items():
            if name not in old_by:
                self.add(f"{field}[{j}]", None, x, f"{noun} '{name}'", "")
                continue
            i, o = old_by[name]
            self.fields(f"{field}[{j}]", o, x, model, f"{noun} '{name}' ")
        common = [n for n in old_by if n in new_by]
        if common != [n for n in new_by if n in old_by]:
            order = ", ".join(f"'{n}'" for n in new_by)
            self.changes.append(
                Change(field, "reordered", None, None, f"{field} reordered: {order}")
            )


def definition_changes(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[Change]:
    """The changes from definition ``old`` to ``new`` (both JSON-like), in field order."""
    d = _Differ()
    d.fields("", old, new, MachineDefinition, "")
    return d.changes
