"""The core's refusals: an :class:`Issue` per broken rule, raised together as a
:class:`ModelError` (the API answers 422 with each field path and rule)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Issue:
    """One broken rule: ``path`` locates the field (``bodies[1].inertia``), ``rule`` says what,
    ``hint`` (for the physical rules) what usually causes it and how to put it right."""

    path: str
    rule: str
    hint: str = ""

    def __str__(self) -> str:
        return f"{self.path}: {self.rule}" if self.path else self.rule


class ModelError(ValueError):
    """Invalid machine definition or analysis input; carries every :class:`Issue` found."""

    def __init__(self, issues: Sequence[Issue]) -> None:
        self.issues: tuple[Issue, ...] = tuple(issues)
        super().__init__("; ".join(str(i) for i in self.issues))

    @classmethod
    def single(cls, path: str, rule: str) -> ModelError:
        return cls([Issue(path, rule)])

    def prefixed(self, prefix: str) -> ModelError:
        """The same issues with ``prefix`` (e.g. ``"machine."``) before each path."""
        if not prefix:
            return self
        return ModelError(
            [
                Issue(f"{prefix}{i.path}" if i.path else prefix.rstrip("."), i.rule, i.hint)
                for i in self.issues
            ]
        )
