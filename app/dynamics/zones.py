"""Resonance zones over speed (where an order of a rotor excites a mode within its band)
and the verdict at the nominal speed. Frequencies in Hz, speeds in rpm."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import ClassVar, Literal

import numpy as np

from .model import Machine, ModelError
from .progress import Progress, report
from .results import DAMPING_RATIO, NATURAL_FREQUENCY, NUMBER, Result, about
from .spin import (
    ExcitationLine,
    at_nominal,
    drive,
    excitation_lines,
    natural_hz,
    rotor_speeds,
    speed_grid,
    track_modes,
)
from .tracking import Curve, Track, Tracker
from .verdicts import Context, distance_rpm, resonance_action

#: what bounds a zone's end: the excitation crosses a band edge there ('band'), the speed
#: range ends ('range'), the root stops being oscillatory ('mode')
Edge = Literal["band", "range", "mode"]


@dataclass(frozen=True)
class Zone(Result):
    """A resonance zone of mode ``number`` excited by an order of a rotor."""

    ALIASES: ClassVar[Mapping[str, str]] = {"mode": "number"}

    rotor: str = field(metadata=about("the rotor (its body) whose order excites"))
    order: float = field(metadata=about("excitation multiple of that rotor's speed"))
    number: int = field(
        metadata=about(
            f"{NUMBER}; the mode is followed along speed by its shape (MAC) and numbered by "
            "its shape at the lowest speed analysed"
        )
    )
    frequency_hz: float = field(metadata=about(f"{NATURAL_FREQUENCY}, Hz, at at_drive_rpm"))
    damping_ratio: float = field(metadata=about(f"{DAMPING_RATIO}, at at_drive_rpm"))
    at_drive_rpm: float = field(
        metadata=about(
            "drive speed where the order line meets f_n inside the zone (its middle when it "
            "does not), rpm"
        )
    )
    drive_rpm: list[float] = field(
        metadata=about(
            "the zone [from, to] in drive rpm: excitation within f_n(1 ± ζ) (or "
            "f_n(1 ± margin)); each edge found by root finding to 1e-4 rpm"
        )
    )
    rotor_rpm: list[float] = field(metadata=about("the same zone in the exciting rotor's own rpm"))
    edges: list[Edge] = field(
        metadata=about(
            "what bounds each end: 'band' the excitation crosses a band edge there, 'range' "
            "the speed range ends (the zone goes on beyond it), 'mode' the root stops being "
            "oscillatory (located to 0.05 rpm)"
        )
    )
    index: int = field(default=-1, metadata=about("position in zones"))
    distance_rpm: float = field(
        default=0.0,
        metadata=about(
            "how far the nominal speed is from the zone, drive rpm (0: inside it); rank the "
            "zones by it"
        ),
    )


@dataclass(frozen=True)
class Nominal(Result):
    """The nominal speed, whether zones hold it, and which."""

    drive_rpm: float = field(metadata=about("the drive's nominal speed, rpm"))
    rotor_rpm: dict[str, float] = field(metadata=about("every rotor's own speed there, rpm"))
    inside: bool = field(metadata=about("the nominal speed is inside a resonance zone"))
    zones: list[int] = field(
        metadata=about(
            "indices of the zones that hold it, the one whose band holds it nearest its f_n first"
        )
    )


@dataclass(frozen=True)
class ZonesResult(Result):
    """Resonance zones over the drive's speed range and the verdict at nominal speed."""

    zones: list[Zone]
    nominal_rpm: float
    nominal: Nominal = field(metadata=about("judged at exactly the nominal speed"))
    verdict: str = field(metadata=about("in plain words, in the drive's rpm and each rotor's own"))
    criterion: str
    speed_range_rpm: list[float]
    #: made by :mod:`.verdicts`
    action: str = field(default="", metadata=about("what to do about it, in plain words"))


def resonance_zones(
    machine: Machine,
    margin_percent: float | None = None,
    speeds: int = 400,
    nominal_rpm: float | None = None,
    progress: Progress | None = None,
    context: Context = "service",
) -> ZonesResult:
    """Speed intervals (drive rpm, and each rotor's own rpm) where an order of a rotor
    excites a mode within its half-power band f_n(1 ± ζ) or within f_n(1 ± margin), f_n the
    natural frequency |p|/2π of the damped root; each edge found by brentq to 10⁻⁴ rpm, every
    mode followed by its shape along speed; and a verdict at exactly the nominal speed (the
    definition's, or ``nominal_rpm``: the one place the verdict's words are made).
    ``progress``: by speed."""
    if margin_percent is not None and not 0 < margin_percent < 100:
        raise ModelError.single("margin_percent", "must be between 0 and 100")
    machine = at_nominal(machine, nominal_rpm)
    margin = None if margin_percent is None else margin_percent / 100
    grid = speed_grid(machine, speeds)
    lo, hi = float(grid[0]), float(grid[-1])
    _, tr = track_modes(machine, grid, progress)
    report(progress, 0.9, "zone edges")
    low_edge, up_edge = zone_edge(-1.0, margin), zone_edge(1.0, margin)
    d = drive(machine)
    nominal = d.speed_rpm_nominal
    found: list[Zone] = []
    hits: list[tuple[ExcitationLine, Track]] = []
    depth: dict[tuple[str, float, int], float] = {}  # |f_e − f_n| / band half-width there
    for line in excitation_lines(machine):
        for track in tr.tracks:
            t0, t1 = float(track.rpm[0]), float(track.rpm[-1])
            fe = line.c * track.rpm + line.d
            g_low, g_up = fe - low_edge(track.p), fe - up_edge(track.p)
            at = np.flatnonzero(track.rpm == nominal)
            if at.size and g_low[at[0]] >= 0 >= g_up[at[0]]:
                hits.append((line, track))
                fn = natural_hz(track.p[at])[0]
                half = float(up_edge(track.p[at])[0]) - fn
                depth[(line.rotor, line.order, track.number)] = (
                    abs(fe[at[0]] - fn) / half if half > 0 else 0.0
                )
            start = (bool(g_low[0] >= 0), bool(g_up[0] > 0))
            lower = [x for x in tr.crossings(track, line.c, line.d, low_edge, t0, t1) if x > t0]
            upper = [x for x in tr.crossings(track, line.c, line.d, up_edge, t0, t1) if x > t0]
            for a, b, ka, kb in _intervals(lower, upper, start, (t0, t1)):
                found.append(_zone(tr, track, line, (a, b), (ka, kb), (lo, hi)))
    found.sort(key=lambda z: (z.drive_rpm[0], z.number))
    zones = [
        replace(z, index=i, distance_rpm=distance_rpm(z.to_dict(), nominal))
        for i, z in enumerate(found)
    ]
    inside = [
        min(
            (z for z in zones if (z.rotor, z.order, z.number) == key),
            key=lambda z: max(z.drive_rpm[0] - nominal, nominal - z.drive_rpm[1], 0.0),
        )
        for key in depth
    ]
    # deepest in its band first: the mode the nominal speed excites most nearly at f_n
    inside.sort(key=lambda z: (depth[(z.rotor, z.order, z.number)], z.index))
    speeds_nom = rotor_speeds(machine, nominal)
    return ZonesResult(
        zones=zones,
        nominal_rpm=nominal,
        nominal=Nominal(
            drive_rpm=nominal,
            rotor_rpm=speeds_nom,
            inside=bool(inside),
            zones=[z.index for z in inside],
        ),
        verdict=_verdict(machine, tr, zones, inside, hits, margin),
        action=resonance_action(
            [z.to_dict() for z in zones], [z.to_dict() for z in inside], nominal, d.body, context
        ),
        criterion=f"±{margin_percent} %"
        if margin_percent is not None
        else "half-power band ±ζ f_n",
        speed_range_rpm=[lo, hi],
    )


def zone_edge(side: float, margin: float | None) -> Curve:
    """The lower (side −1) or upper (+1) edge of the resonance band, Hz: f_n(1 ± ζ), the
    half-power band (ζ clipped at 0), or f_n(1 ± margin)."""
    if margin is not None:
        return lambda p: np.asarray(np.abs(p) * (1 + side * margin) / (2 * np.pi))
    return lambda p: np.asarray(
        (np.abs(p) + side * np.maximum(-p.real, 0.0)) / (2 * np.pi)  # −Re p = ζ|p|
    )


def _intervals(
    lower: list[float], upper: list[float], start: tuple[bool, bool], span: tuple[float, float]
) -> list[tuple[float, float, str, str]]:
    """Where L ∧ ¬U over span, given the states (L, U) at its start and the speeds where L
    (lower: the excitation passes the lower band edge) and U (upper) flip; with the kind of
    each end: 'band' (an edge crossed), 'end' (the span's end)."""
    events = sorted([(x, 0) for x in lower] + [(x, 1) for x in upper])
    low, up = start
    out = []
    begin: tuple[float, str] | None = (span[0], "end") if low and not up else None
    for x, which in events:
        if which == 0:
            low = not low
        else:
            up = not up
        inside = low and not up
        if inside and begin is None:
            begin = (x, "band")
        elif not inside and begin is not None:
            out.append((begin[0], x, begin[1], "band"))
            begin = None
    if begin is not None:
        out.append((begin[0], span[1], begin[1], "end"))
    return out


def _zone(
    tr: Tracker,
    track: Track,
    line: ExcitationLine,
    span: tuple[float, float],
    kinds: tuple[str, str],
    rng: tuple[float, float],
) -> Zone:
    """One zone: its edges (drive and rotor rpm) and kinds, and the mode at the speed where
    the excitation meets f_n in it (at its middle when it does not)."""
    a, b = span
    centre = tr.crossings(track, line.c, line.d, natural_hz, a, b)
    at = centre[0] if centre else 0.5 * (a + b)
    p, _ = tr.at(track, at)

    def kind(k: str, x: float) -> Edge:
        return "band" if k == "band" else "range" if x in rng else "mode"

    return Zone(
        rotor=line.rotor,
        order=line.order,
        number=track.number,
        frequency_hz=float(abs(p) / (2 * np.pi)),
        damping_ratio=float(-p.real / abs(p)),
        at_drive_rpm=at,
        drive_rpm=[a, b],
        rotor_rpm=[line.rotor_rpm(a), line.rotor_rpm(b)],
        edges=[kind(kinds[0], a), kind(kinds[1], b)],
    )


def _verdict(
    machine: Machine,
    tr: Tracker,
    zones: list[Zone],
    inside: list[Zone],
    hits: list[tuple[ExcitationLine, Track]],
    margin: float | None,
) -> str:
    """The verdict at the nominal speed, in the drive's rpm and each rotor's own."""
    d = drive(machine)
    nominal = d.speed_rpm_nominal
    own = rotor_speeds(machine, nominal)
    others = ", ".join(f"{b} {v:.0f} rpm" for b, v in own.items() if b != d.body)
    head = f"nominal {nominal:.0f} rpm of the {d.body}" + (f" ({others})" if others else "")
    if inside:
        z = inside[0]
        line, track = next(
            (ln, t)
            for ln, t in hits
            if (ln.rotor, ln.order, t.number) == (z.rotor, z.order, z.number)
        )
        p, _ = tr.at(track, nominal)
        fe = line.c * nominal + line.d
        fn, zeta = abs(p) / (2 * np.pi), -p.real / abs(p)
        band = f"±{100 * margin:g} %" if margin is not None else f"ζ {100 * zeta:.1f} %"
        more = f"; {len(inside) - 1} more zone(s) hold it" if len(inside) > 1 else ""
        return (
            f"{head} is inside a resonance zone: order {line.order:g} of the {line.rotor} at "
            f"{line.rotor_rpm(nominal):.0f} rpm ({fe:.2f} Hz) excites mode {track.number} "
            f"({fn:.2f} Hz, {band}); the zone spans {z.drive_rpm[0]:.1f}–"
            f"{z.drive_rpm[1]:.1f} rpm of the {d.body}"
            + _own(line.rotor, d.body, z.rotor_rpm[0], z.rotor_rpm[1])
            + (", cut by the speed range" if "range" in z.edges else "")
            + more
        )
    if not zones:
        return f"no resonance zone in the operating range; {head} is clear"

    def gap(z: Zone) -> float:
        return float(min(abs(nominal - z.drive_rpm[0]), abs(nominal - z.drive_rpm[1])))

    near = min(zones, key=gap)
    edge = min(near.drive_rpm, key=lambda v: abs(v - nominal))
    rotor_edge = near.rotor_rpm[near.drive_rpm.index(edge)]
    return (
        f"{head} is clear; the nearest zone (order {near.order:g} of the {near.rotor}, "
        f"mode {near.number}) is {abs(edge - nominal):.1f} rpm away "
        f"({100 * abs(edge - nominal) / max(nominal, 1e-300):.1f} %), at {edge:.1f} rpm of "
        f"the {d.body}" + _own(near.rotor, d.body, rotor_edge)
    )


def _own(rotor: str, drive_body: str, *rpm: float) -> str:
    """' (a–b rpm of the spindle)': a rotor's own speeds, when it is not the drive."""
    if rotor == drive_body:
        return ""
    return f" ({'–'.join(f'{v:.1f}' for v in rpm)} rpm of the {rotor})"
