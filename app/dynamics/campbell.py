"""The Campbell diagram: natural frequencies against drive speed with gyroscopic coupling,
each mode's whirl, the order lines and the critical speeds. Frequencies in Hz, speeds in
rpm."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar, Literal, cast

import numpy as np

from .model import FloatArray, Machine
from .progress import Progress, report
from .results import DAMPING_RATIO, NATURAL_FREQUENCY, NUMBER, Result, about
from .spin import (
    ComplexArray,
    drive,
    excitation_lines,
    natural_hz,
    speed_grid,
    spin_plane,
    track_modes,
    unit_vector,
)

#: a mode's whirl, judged at the rotor that tilts most ('': no rotor tilts)
Whirl = Literal["forward", "backward", ""]
_TRACKED = f"{NUMBER}; the mode is followed along speed by its shape (MAC) and numbered by "


@dataclass(frozen=True)
class CampbellMode(Result):
    """One mode followed along speed (its mode number, :mod:`app.dynamics.pairing`): at the
    drive speeds speed_rpm (S,) rpm where it is oscillatory, f_n (Hz), ζ and whirl."""

    ALIASES: ClassVar[Mapping[str, str]] = {"mode": "number"}

    number: int = field(metadata=about(_TRACKED + "its shape at rest"))
    speed_rpm: list[float] = field(
        metadata=about("drive speeds where the mode is oscillatory, rpm")
    )
    frequency_hz: list[float] = field(metadata=about(f"{NATURAL_FREQUENCY}, Hz"))
    damping_ratio: list[float] = field(metadata=about(DAMPING_RATIO))
    whirl: list[Whirl] = field(
        metadata=about("judged at the rotor that tilts most ('' none tilts)")
    )
    body: str = field(
        default="",
        metadata=about("the body holding most of the mode's kinetic energy at rest"),
    )


@dataclass(frozen=True)
class OrderLine(Result):
    """order × the rotor's speed / 60 (Hz) at the Campbell result's speeds."""

    rotor: str
    order: float
    frequency_hz: list[float] = field(metadata=about("order × rotor speed / 60 at speed_rpm, Hz"))


@dataclass(frozen=True)
class CriticalSpeed(Result):
    """Where an order line meets mode ``number``'s f_n: drive and rotor rpm, f_n (Hz), ζ."""

    ALIASES: ClassVar[Mapping[str, str]] = {"mode": "number"}

    rotor: str
    order: float
    number: int = field(metadata=about(NUMBER))
    drive_rpm: float = field(
        metadata=about("where the order line meets f_n (root finding, 1e-4 rpm)")
    )
    rotor_rpm: float = field(metadata=about("the same in the rotor's own rpm"))
    frequency_hz: float = field(metadata=about(f"{NATURAL_FREQUENCY}, Hz"))
    damping_ratio: float = field(metadata=about(DAMPING_RATIO))
    whirl: Whirl


@dataclass(frozen=True)
class CampbellResult(Result):
    """Campbell diagram: natural frequencies against drive speed with gyroscopic coupling."""

    speed_rpm: list[float] = field(
        metadata=about(
            "drive speeds analysed, rpm: 0 … max with the nominal speed, refined where "
            "modes are hard to tell apart"
        )
    )
    nominal_rpm: float
    modes: list[CampbellMode]
    order_lines: list[OrderLine]
    critical_speeds: list[CriticalSpeed]


def campbell(
    machine: Machine,
    speeds: int = 60,
    max_frequency_hz: float | None = None,
    progress: Progress | None = None,
) -> CampbellResult:
    """Natural frequencies |p|/2π of the damped roots against the drive speed (0 … max,
    the nominal speed included, refined where modes are hard to tell apart) with
    gyroscopic coupling, each mode followed by its shape (MAC) rather than by sorted
    frequency; whirl direction, order lines of every rotor and the critical speeds where
    an order line meets a mode's curve (brentq, to 10⁻⁴ rpm). ``progress``: by speed."""
    spin, tr = track_modes(machine, speed_grid(machine, speeds, from_zero=True), progress)
    report(progress, 0.9, "critical speeds")
    rpm = tr.rpm
    top = float(rpm[-1])
    lines: list[OrderLine] = []
    criticals: list[CriticalSpeed] = []
    for line in excitation_lines(machine):
        lines.append(OrderLine(line.rotor, line.order, (line.c * rpm + line.d).tolist()))
        for track in tr.tracks:
            for x in tr.crossings(track, line.c, line.d, natural_hz, 0.0, top):
                p, w = tr.at(track, x)
                criticals.append(
                    CriticalSpeed(
                        rotor=line.rotor,
                        order=line.order,
                        number=track.number,
                        drive_rpm=x,
                        rotor_rpm=line.rotor_rpm(x),
                        frequency_hz=float(abs(p) / (2 * np.pi)),
                        damping_ratio=float(-p.real / abs(p)),
                        whirl=_whirl(machine, spin.Q @ w[: spin.m]),
                    )
                )
    modes: list[CampbellMode] = []
    for track in tr.tracks:
        f = natural_hz(track.p)
        if max_frequency_hz is not None and f.max() > max_frequency_hz:
            continue
        modes.append(
            CampbellMode(
                number=track.number,
                speed_rpm=track.rpm.tolist(),
                frequency_hz=f.tolist(),
                damping_ratio=(-track.p.real / np.abs(track.p)).tolist(),
                whirl=_whirls(machine, spin.Q @ track.W[: spin.m]),
                body=_dominant_body(machine, spin.M, spin.Q @ track.W[: spin.m, 0]),
            )
        )
    return CampbellResult(
        speed_rpm=rpm.tolist(),
        nominal_rpm=drive(machine).speed_rpm_nominal,
        modes=modes,
        order_lines=lines,
        critical_speeds=sorted(criticals, key=lambda c: (c.drive_rpm, c.number)),
    )


def _dominant_body(machine: Machine, M: FloatArray, shape: ComplexArray) -> str:
    """The body holding most of a mode's kinetic energy (Re ūᵢ(Mu)ᵢ summed over its DOFs)."""
    energy = np.real(np.conj(shape) * (M @ shape)).reshape(len(machine.bodies), 6).sum(axis=1)
    return machine.bodies[int(np.argmax(energy))].name


def _whirls(machine: Machine, shapes: ComplexArray) -> list[Whirl]:
    """'forward', 'backward' or '' (no rotor tilts) for each complex mode shape (columns):
    judged at the rotor that tilts most; forward when the orbit turns with the spin."""
    best = np.zeros(shapes.shape[1])
    kind = np.full(shapes.shape[1], "", dtype=object)
    for r in machine.rotors:
        i = machine.body_index[r.body]
        e1, e2 = spin_plane(unit_vector(r.axis))
        theta = shapes[6 * i + 3 : 6 * i + 6]
        u1, u2 = e1 @ theta, e2 @ theta
        size = np.abs(u1) ** 2 + np.abs(u2) ** 2
        better = size > best
        best = np.where(better, size, best)
        turn = np.where((np.conj(u1) * u2).imag < 0, "forward", "backward")
        kind = np.where(better, turn, kind)
    total = np.real(np.einsum("ij,ij->j", np.conj(shapes), shapes))
    return [
        cast(Whirl, str(k)) if b > 1e-6 * t else ""
        for k, b, t in zip(kind, best, total, strict=True)
    ]


def _whirl(machine: Machine, shape: ComplexArray) -> Whirl:
    """The whirl of one mode shape (see :func:`_whirls`)."""
    return _whirls(machine, shape[:, None])[0]
