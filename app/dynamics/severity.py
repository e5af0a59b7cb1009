"""Vibration severity standards (ISO 10816 / ISO 20816) and their zones A–D: zone
boundaries as velocity RMS, mm/s."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class SeverityStandard:
    """A vibration severity standard: its key (the API's ``standard``), the label shown to
    people and its zone boundaries, velocity RMS in mm/s (A/B, B/C, C/D)."""

    key: str
    label: str
    limits_mm_s: tuple[float, float, float]


#: The one list of severity standards, the default first (the API serves it at
#: GET /api/standards; the front end and the request schemas take it from here).
#: ISO 10816-1:1995 annex B, class I (small machines up to 15 kW, e.g. the shaper);
#: ISO 10816-3:2009 / ISO 20816-3:2022 table A.1, groups 1 (300 kW–50 MW) and 2
#: (15–300 kW) on rigid or flexible supports.
SEVERITY_STANDARDS: tuple[SeverityStandard, ...] = (
    SeverityStandard(
        "iso10816-1-class-I", "ISO 10816-1 class I (small machines)", (0.71, 1.8, 4.5)
    ),
    SeverityStandard(
        "iso10816-3-group2-rigid", "ISO 10816-3 group 2, rigid foundation", (1.4, 2.8, 4.5)
    ),
    SeverityStandard(
        "iso10816-3-group2-flexible", "ISO 10816-3 group 2, flexible foundation", (2.3, 4.5, 7.1)
    ),
    SeverityStandard(
        "iso10816-3-group1-rigid", "ISO 10816-3 group 1, rigid foundation", (2.3, 4.5, 7.1)
    ),
    SeverityStandard(
        "iso10816-3-group1-flexible", "ISO 10816-3 group 1, flexible foundation", (3.5, 7.1, 11.0)
    ),
)


#: The default severity standard's key (the first of SEVERITY_STANDARDS).
DEFAULT_STANDARD: str = SEVERITY_STANDARDS[0].key


#: Zone boundaries by standard key, velocity RMS in mm/s (A/B, B/C, C/D), in the order of
#: SEVERITY_STANDARDS (derived from it: not a second list).
SEVERITY_LIMITS: dict[str, tuple[float, float, float]] = {
    s.key: s.limits_mm_s for s in SEVERITY_STANDARDS
}


#: a severity zone: A (new machine), B (unrestricted operation), C (restricted), D (damaging)
SeverityZone = Literal["A", "B", "C", "D"]


def severity_zone(v_rms_mm_s: float, standard: str = DEFAULT_STANDARD) -> SeverityZone:
    """Zone A (new machine), B (unrestricted operation), C (restricted), D (damaging)."""
    a, b, c = SEVERITY_LIMITS[standard]
    return "A" if v_rms_mm_s <= a else "B" if v_rms_mm_s <= b else "C" if v_rms_mm_s <= c else "D"
