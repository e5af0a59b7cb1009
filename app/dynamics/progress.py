"""Progress reports of long core routines.

A routine that takes ``progress`` calls it with (fraction done 0…1, what it is doing).
The callback may raise (to cancel): the exception ends the routine and propagates.
"""

from __future__ import annotations

from collections.abc import Callable

#: progress(fraction 0…1, message)
Progress = Callable[[float, str], None]


def report(progress: Progress | None, fraction: float, message: str) -> None:
    """Call ``progress`` (when given) with ``fraction`` clipped to 0…1."""
    if progress is not None:
        progress(min(1.0, max(0.0, fraction)), message)


def scaled(progress: Progress | None, start: float, end: float) -> Progress | None:
    """A callback mapping 0…1 of a stage onto ``start``…``end`` of ``progress``."""
    if progress is None:
        return None
    outer = progress

    def inner(fraction: float, message: str) -> None:
        outer(start + (end - start) * fraction, message)

    return inner
