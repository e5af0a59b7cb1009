"""A machine's modes over time: each condition snapshot's elastic modes tracked by MAC
against the baseline revision's (:func:`~app.dynamics.identify.compare_modal`).
Frequencies in Hz, shifts in %."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from .identify import ModalComparison, damped_partners
from .results import NUMBER, Result, about


@dataclass(frozen=True)
class TrendMode(Result):
    """A snapshot's mode paired with a baseline mode: its f (Hz), ζ, MAC and shift (%)."""

    baseline_mode: int = field(metadata=about(f"{NUMBER}; the baseline's number of this mode"))
    frequency_hz: float
    damping_ratio: float | None
    mac: float = field(metadata=about("MAC with the baseline mode"))
    shift_percent: float


@dataclass(frozen=True)
class TrendSnapshot(Result):
    """One snapshot's tracked modes (none, with a note, when it cannot be tracked)."""

    OPTIONAL_KEYS: ClassVar[tuple[str, ...]] = ("note",)

    id: int
    label: str
    taken_at: str = field(metadata=about("ISO 8601"))
    revision: int
    modes: list[TrendMode]
    note: str | None = field(default=None, metadata=about("why the snapshot has no tracked modes"))

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        if self.note is None:
            del out["note"]
        return out


@dataclass(frozen=True)
class BaselineMode(Result):
    """An elastic mode of the baseline: f (Hz), ζ of its own damped root (None: none)."""

    mode: int = field(metadata=about(NUMBER))
    frequency_hz: float
    damping_ratio: float | None
    dominant_dof: str


@dataclass(frozen=True)
class TrendBaseline(Result):
    """The baseline revision and its elastic modes."""

    revision: int
    modes: list[BaselineMode]


@dataclass(frozen=True)
class Trend(Result):
    """Each snapshot's modes, tracked by MAC against the current revision's baseline."""

    baseline: TrendBaseline
    snapshots: list[TrendSnapshot]


def tracked_modes(comparison: ModalComparison) -> list[TrendMode]:
    """The modes of b in a comparison of the baseline (a) with a snapshot (b)."""
    return [
        TrendMode(
            baseline_mode=p.number,
            frequency_hz=p.frequency_b_hz,
            damping_ratio=p.damping_ratio_b,
            mac=p.mac,
            shift_percent=p.shift_percent,
        )
        for p in comparison.pairs
    ]


def baseline_modes(modal: Mapping[str, Any], M: np.ndarray[Any, Any]) -> list[BaselineMode]:
    """The elastic modes of a modal document, each with the damping ratio of its own damped
    root (:func:`~app.dynamics.identify.damped_partners`, not the list position)."""
    elastic = [m for m in modal["modes"] if not m["rigid_body"]]
    damped = modal["damped_modes"]
    return [
        BaselineMode(
            mode=m["index"],
            frequency_hz=m["frequency_hz"],
            damping_ratio=damped[j]["damping_ratio"] if j >= 0 else None,
            dominant_dof=m["dominant_dof"],
        )
        for m, j in zip(elastic, damped_partners(modal, M), strict=True)
    ]
