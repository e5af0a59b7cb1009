"""The running analysis's JSON document (:func:`running_document`): one typed definition of
what is stored with a running measurement and answered, from which the API's response
model is made."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar, Literal

import numpy as np

from .measurement import MeasurementPoint
from .model import Machine
from .results import Result, about
from .severity import SEVERITY_LIMITS
from .spin import rotor_speeds
from .vibration import ChannelVibration, RunningAnalysis, SpeedSource, UnbalanceEstimate

Zone = Literal["A", "B", "C", "D"]


@dataclass(frozen=True)
class OrderPeakDoc(Result):
    """One order of one rotor at a channel."""

    rotor: str = field(metadata=about("the rotor's body"))
    order: float = field(metadata=about("× the rotor's speed (1 unbalance, z a z-knife cutter)"))
    frequency_hz: float = field(metadata=about("the order's frequency, Hz"))
    velocity_mm_s: float = field(metadata=about("velocity amplitude (peak), mm/s"))
    phase_deg: float | None = field(
        metadata=about(
            "phase against the same order at the reference channel, deg (None: no reference given)"
        )
    )


@dataclass(frozen=True)
class ChannelDoc(Result):
    """Severity and order peaks at one record of a channel."""

    channel: str = field(
        metadata=about(
            "node and UFF direction, e.g. 12+X; 12+X#2 for the 2nd record of a channel "
            "recorded more than once (each record is kept apart)"
        )
    )
    node: int = field(metadata=about("the measurement point's node"))
    direction: int = field(metadata=about("UFF direction code ±1..±3 (±X, ±Y, ±Z)"))
    body: str = field(metadata=about("the body the point is on"))
    point: list[float] = field(metadata=about("the point in the body frame, m"))
    label: str | None = field(metadata=about("the measurement point's label, if any"))
    velocity_rms_mm_s: float = field(metadata=about("overall RMS velocity in the band, mm/s"))
    zone: Zone = field(metadata=about("severity zone of velocity_rms_mm_s"))
    peaks: list[OrderPeakDoc] = field(metadata=about("the orders' peaks (none: speed unknown)"))


@dataclass(frozen=True)
class OneByOneDoc(Result):
    """A rotor's 1× at one channel, measured beside the model's."""

    channel: str = field(metadata=about("the record's label, as in channels[].channel"))
    measured_mm_s: float = field(metadata=about("measured 1× velocity amplitude, mm/s"))
    model_mm_s: float = field(
        metadata=about("the model's 1× from the definition's unbalance, mm/s")
    )
    measured_phase_deg: float = field(metadata=about("phase of the measured 1×, deg"))
    model_phase_deg: float = field(metadata=about("phase of the model's 1×, deg"))


@dataclass(frozen=True)
class UnbalanceDoc(Result):
    """A rotor's unbalance implied by its measured 1× (ISO 21940-11)."""

    rotor: str = field(metadata=about("the rotor's body"))
    frequency_hz: float = field(metadata=about("the rotor's 1×, Hz"))
    model_unbalance_kg_m: float = field(metadata=about("the definition's unbalance, kg·m"))
    ratio: float = field(metadata=about("measured 1× / the model's response to that unbalance"))
    unbalance_kg_m: float = field(metadata=about("estimated actual unbalance U, kg·m"))
    eccentricity_m: float = field(metadata=about("e = U / rotor mass, m"))
    g_mm_s: float = field(metadata=about("e Ω, mm/s (ISO 21940-11)"))
    grade: str = field(metadata=about("the smallest ISO 21940-11 grade holding it, e.g. G6.3"))
    fit: float = field(metadata=about("relative residual of the 1× ratio fit over the channels"))
    channels: list[OneByOneDoc] = field(
        metadata=about("measured 1× beside the model's, per channel")
    )


@dataclass(frozen=True)
class SpectrumDoc(Result):
    """The velocity spectrum of each record, up to the band's upper edge."""

    frequency_hz: list[float] = field(metadata=about("lines up to the band's upper edge, Hz"))
    velocity_rms_mm_s: dict[str, list[float]] = field(
        metadata=about("per channel, the RMS velocity of each line √(PSD·Δf), mm/s")
    )


@dataclass(frozen=True)
class RunningDocument(Result):
    """Severity per record, order peaks and unbalance at the drive's speed, and the
    spectrum: what a running measurement stores and answers."""

    #: results stored before these existed lack them (their defaults: None)
    OPTIONAL_KEYS: ClassVar[tuple[str, ...]] = (
        "speed_uncertainty_rpm",
        "speed_peak_to_floor",
        "speed_message",
    )

    speed_rpm: float | None = field(
        metadata=about(
            "the drive's speed, rpm; null: unknown (see speed_message): severity only, "
            "no order peaks and no unbalance estimate"
        )
    )
    speed_estimated: bool = field(metadata=about("true: estimated from the 1× lines"))
    speed_source: SpeedSource = field(
        metadata=about(
            "given (speed_rpm sent: wins), tachometer (an rpm record: wins over an "
            "estimate), estimated (the rotors' 1× lines within ±10 % of the nominal speed) "
            "or unknown (no estimate stood)"
        )
    )
    rotor_speeds_rpm: dict[str, float] = field(metadata=about("each rotor's speed, rpm"))
    standard: str = field(metadata=about("the severity standard's key"))
    band_hz: list[float] = field(metadata=about("the severity band, [low, high] Hz"))
    zone_limits_mm_s: list[float] = field(metadata=about("A/B, B/C, C/D boundaries, mm/s RMS"))
    worst_zone: Zone = field(metadata=about("the worst channel's zone"))
    worst_channel: str = field(metadata=about("the channel of the largest RMS velocity"))
    channels: list[ChannelDoc] = field(metadata=about("severity and peaks per record"))
    unbalance: list[UnbalanceDoc] = field(metadata=about("per rotor, from its 1×"))
    spectrum: SpectrumDoc
    speed_uncertainty_rpm: float | None = field(
        default=None,
        metadata=about(
            "standard uncertainty of speed_rpm, rpm: the tachometer's standard deviation, "
            "or the estimate's Cramér–Rao bound; null for a given speed (exact)"
        ),
    )
    speed_peak_to_floor: float | None = field(
        default=None,
        metadata=about(
            "an estimate's peak of summed 1× power over the search window's median (it "
            "stands from 25 up); null when not estimated"
        ),
    )
    speed_message: str | None = field(
        default=None,
        metadata=about("why the speed is unknown ('speed unknown: give speed_rpm …')"),
    )


def _channel(c: ChannelVibration, p: MeasurementPoint) -> ChannelDoc:
    peaks = [
        OrderPeakDoc(k.rotor, k.order, k.frequency_hz, k.velocity_mm_s, k.phase_deg)
        for k in c.peaks
    ]
    zone: Zone = c.zone  # type: ignore[assignment]  # the severity module's zones A–D
    return ChannelDoc(
        channel=c.label or str(c.channel),
        node=c.channel.node,
        direction=c.channel.direction,
        body=p.body,
        point=list(p.point),
        label=p.label,
        velocity_rms_mm_s=c.velocity_rms_mm_s,
        zone=zone,
        peaks=peaks,
    )


def _unbalance(u: UnbalanceEstimate, names: Sequence[str]) -> UnbalanceDoc:
    """An unbalance estimate, its 1× per record (m/s, complex) by the record's label."""
    channels = [
        OneByOneDoc(
            channel=n,
            measured_mm_s=1e3 * abs(m),
            model_mm_s=1e3 * abs(o),
            measured_phase_deg=math.degrees(float(np.angle(m))),
            model_phase_deg=math.degrees(float(np.angle(o))),
        )
        for n, m, o in zip(names, u.measured, u.model, strict=True)
    ]
    return UnbalanceDoc(
        rotor=u.rotor,
        frequency_hz=u.frequency_hz,
        model_unbalance_kg_m=u.model_unbalance_kg_m,
        ratio=u.ratio,
        unbalance_kg_m=u.unbalance_kg_m,
        eccentricity_m=u.eccentricity_m,
        g_mm_s=u.g_mm_s,
        grade=u.grade,
        fit=u.fit,
        channels=channels,
    )


def running_document(
    analysis: RunningAnalysis, machine: Machine, points: Sequence[MeasurementPoint]
) -> RunningDocument:
    """The document of a running analysis of ``machine`` measured at ``points``: the
    spectra as RMS velocity per line, √(PSD·Δf) in mm/s, up to the band's upper edge."""
    by_node = {p.node: p for p in points}
    f = analysis.frequency_hz
    keep = f <= analysis.band_hz[1]
    df = float(f[1] - f[0])
    names = [c.label or str(c.channel) for c in analysis.channels]
    spectra = {
        n: (1e3 * np.sqrt(psd[keep] * df)).tolist()
        for n, psd in zip(names, analysis.velocity_psd, strict=True)
    }
    worst = max(analysis.channels, key=lambda c: c.velocity_rms_mm_s)
    speed = analysis.speed
    worst_zone: Zone = analysis.worst_zone  # type: ignore[assignment]
    return RunningDocument(
        speed_rpm=speed.rpm,
        speed_estimated=speed.source == "estimated",
        speed_source=speed.source,
        rotor_speeds_rpm={} if speed.rpm is None else rotor_speeds(machine, speed.rpm),
        standard=analysis.standard,
        band_hz=list(analysis.band_hz),
        zone_limits_mm_s=list(SEVERITY_LIMITS[analysis.standard]),
        worst_zone=worst_zone,
        worst_channel=worst.label or str(worst.channel),
        channels=[_channel(c, by_node[c.channel.node]) for c in analysis.channels],
        unbalance=[_unbalance(u, names) for u in analysis.unbalance],
        spectrum=SpectrumDoc(f[keep].tolist(), spectra),
        speed_uncertainty_rpm=speed.uncertainty_rpm,
        speed_peak_to_floor=speed.peak_to_floor,
        speed_message=speed.message,
    )
