"""The base of the core's typed results: frozen dataclasses whose fields document their
shapes and units, with one conversion to the JSON document the API serves."""

from __future__ import annotations

from dataclasses import fields
from typing import Any


def plain(value: Any) -> Any:
    """A result's value as JSON-ready data: nested results by their own ``to_dict``."""
    if isinstance(value, Result):
        return value.to_dict()
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


class Result:
    """Mixin of a frozen result dataclass: ``to_dict`` gives its fields (and any
    :meth:`aliases`) as the JSON document."""

    def aliases(self) -> dict[str, Any]:
        """Keys derived from the fields that the document also carries (none by default)."""
        return {}

    def to_dict(self) -> dict[str, Any]:
        out = {f.name: plain(getattr(self, f.name)) for f in fields(self)}  # type: ignore[arg-type]
        out.update(self.aliases())
        return out
