"""Steady-state response to harmonic forces and moments at one frequency, rotors spinning
(a direct solve with the gyroscopic matrix). SI units; speeds in rpm."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .assembly import assemble
from .model import DOF_NAMES, FloatArray, Machine, ModelError
from .points import check_point, generalized_force, point_row
from .results import Result, about
from .spin import (
    ComplexArray,
    SpinModel,
    check_bounded,
    check_finite,
    drive_rpm_of,
    gyroscopic_matrix,
    rotor_speeds,
)


@dataclass(frozen=True)
class HarmonicOutput(Result):
    """Response at one output point: amplitude (peak, m) and phase (°)."""

    body: str
    point: list[float] = field(metadata=about("body frame, m"))
    amplitude_m: dict[str, float] = field(
        metadata=about("amplitude (peak), m, by 'x', 'y', 'z' or 'along' the given direction")
    )
    phase_deg: dict[str, float] = field(metadata=about("phase of the complex amplitude, °"))


@dataclass(frozen=True)
class HarmonicResult(Result):
    """Steady-state response at one frequency (422 on frequency_hz when it is an undamped
    natural frequency: the response is unbounded there)."""

    frequency_hz: float
    outputs: list[HarmonicOutput]
    q_amplitude: list[float] = field(metadata=about("generalised amplitudes by DOF, m or rad"))
    q_phase_deg: list[float] = field(metadata=about("their phases, °"))


def direct_receptance(
    machine: Machine, omega: float, force: FloatArray, speeds_rpm: Mapping[str, float] | None = None
) -> ComplexArray:
    """X = (C − ω²M + iω(B + G))⁻¹ force by one dense solve (the reference)."""
    mats = assemble(machine, sparse=False)
    D = mats.B + (gyroscopic_matrix(machine, speeds_rpm) if speeds_rpm else 0.0)
    return np.asarray(np.linalg.solve(mats.C - omega**2 * mats.M + 1j * omega * D, force + 0j))


def harmonic(
    machine: Machine,
    frequency_hz: float,
    loads: Sequence[Mapping[str, Any]],
    outputs: Sequence[Mapping[str, Any]],
    speed_rpm: float | None = None,
) -> HarmonicResult:
    """Steady-state amplitudes (m) and phases (deg) at output points for harmonic forces
    (N) and moments (N·m) at body points, all at ``frequency_hz`` (phase in the complex
    amplitude: give "phase_deg" per load). At an undamped natural frequency the response
    is unbounded: a ModelError on ``frequency_hz``."""
    f = np.zeros(machine.n_dof, dtype=complex)
    for j, load in enumerate(loads):
        b, pt, _ = check_point(machine, load, f"loads[{j}]", False)
        ph = np.exp(1j * math.radians(float(load.get("phase_deg", 0.0))))
        force = np.asarray(load.get("force", [0, 0, 0]), float) * ph
        moment = np.asarray(load.get("moment", [0, 0, 0]), float) * ph
        f += generalized_force(machine, b, pt, force, moment)
    speeds = rotor_speeds(machine, speed_rpm) if speed_rpm is not None and machine.rotors else None
    w = 2 * math.pi * frequency_hz
    hit = check_bounded(machine, SpinModel(machine), drive_rpm_of(machine, speeds), [w])
    if hit is not None:
        raise ModelError.single(
            "frequency_hz",
            f"is the undamped natural frequency {hit:.9g} Hz: the steady-state response is "
            "unbounded there",
        )
    X = direct_receptance(machine, w, f, speeds)
    check_finite(np.abs(X), "q_amplitude")
    out = []
    for j, spec in enumerate(outputs):
        b, pt, d = check_point(machine, spec, f"outputs[{j}]", False)
        u = point_row(machine, b, pt, d) @ X
        dirs = ["along"] if d is not None else list(DOF_NAMES[:3])
        out.append(
            HarmonicOutput(
                body=b,
                point=pt.tolist(),
                amplitude_m=dict(zip(dirs, np.abs(u).tolist(), strict=True)),
                phase_deg=dict(zip(dirs, np.degrees(np.angle(u)).tolist(), strict=True)),
            )
        )
    return HarmonicResult(
        frequency_hz=frequency_hz,
        outputs=out,
        q_amplitude=np.abs(X).tolist(),
        q_phase_deg=np.degrees(np.angle(X)).tolist(),
    )
