"""Requests and responses of the static deflection and the forces into the floor."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from app.dynamics.static import GRAVITY_MAX, STANDARD_GRAVITY

from .machine import FiniteFloat, StrictInt

Acceleration = Annotated[FiniteFloat, Field(ge=-GRAVITY_MAX, le=GRAVITY_MAX)]
AXES_NOTE = "by axis 'x', 'y', 'z' of the reference frame"
PEAK = (
    "peak amplitude of each rotor's harmonic (the unbalance response's convention), the "
    "rotors' harmonics (different frequencies) summed in power: √(Σ |F|²)"
)


class StaticRequest(BaseModel):
    """Static deflection of a stored machine under gravity (its current revision, or
    revision)."""

    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"gravity_m_s2": list(STANDARD_GRAVITY)}]}
    )

    gravity_m_s2: Annotated[list[Acceleration], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: list(STANDARD_GRAVITY),
        description="gravity [gx, gy, gz] in reference axes, m/s² (default standard gravity "
        "down z)",
    )
    revision: StrictInt | None = Field(
        None, ge=1, le=2**62, description="revision number; default current"
    )


class _Out(BaseModel):
    model_config = ConfigDict(extra="forbid")


class StaticBodyOut(_Out):
    name: str
    displacement: list[float] = Field(
        description="[x, y, z, rx, ry, rz]: the centre of mass's displacement, m, and the "
        "rotation about the reference axes, rad"
    )


class StaticElementOut(_Out):
    name: str
    body_a: str
    body_b: str | None = Field(description="null: the element goes to the floor")
    deflection_m: list[float] = Field(
        description="[dx, dy, dz]: point a's displacement minus point b's (0 for the floor), "
        "reference axes, m (negative dz: compressed under a body)"
    )
    force_n: list[float] = Field(
        description="[fx, fy, fz] = stiffness ⊙ deflection, N: the force the element exerts on "
        "body b or the floor (body a takes its negative)"
    )
    rotation_rad: list[float] = Field(description="θ_a − θ_b about x, y, z, rad")
    moment_nm: list[float] = Field(
        description="rotational_stiffness ⊙ rotation, N·m (0 without rotational stiffness)"
    )
    sag_m: float = Field(description="|deflection|, m")
    limit_m: float = Field(
        description="the element's max_static_deflection_m, or the default 0.01 m, m"
    )
    over_limit: bool = Field(description="sag_m > limit_m")


class StaticResultOut(_Out):
    """Static equilibrium C q = f under the bodies' weights."""

    gravity_m_s2: list[float]
    bodies: list[StaticBodyOut]
    elements: list[StaticElementOut]
    floor_total_n: list[float] = Field(
        description="sum of the floor elements' force_n, N (the machine's weight)"
    )
    free_motions: int = Field(
        description="rigid-body modes (no stiffness) the load does not drive; they stay at 0"
    )
    max_sag_m: float = Field(description="the largest element sag, m")
    over_limit: list[str] = Field(description="the elements whose sag exceeds their limit")
    verdict: str = Field(description="the sags against their limits, in plain words")


class TransmittedElementOut(_Out):
    name: str = Field(description="a floor element (body_b null)")
    body: str = Field(description="the body it holds")
    force_n: dict[str, list[float]] = Field(
        description=f"force into the floor at each speed, N, {AXES_NOTE}: {PEAK}"
    )
    moment_nm: dict[str, list[float]] = Field(
        description=f"moment into the floor (rotational stiffness and damping), N·m, {AXES_NOTE}"
    )


class TransmittedResultOut(_Out):
    """Forces into the floor over the drive's speed range, from the rotors' unbalance."""

    speed_rpm: list[float] = Field(
        description="drive speeds, rpm: the unbalance response's (equally spaced, the nominal "
        "speed among them, undamped resonances left out)"
    )
    nominal_rpm: float = Field(description="the drive's nominal speed, rpm")
    unbounded_speeds_rpm: list[float] = Field(
        description="drive speeds where the response is unbounded (undamped resonance), rpm"
    )
    elements: list[TransmittedElementOut]
    floor_total_n: dict[str, list[float]] = Field(
        description=f"the sum of the floor elements' forces, N, {AXES_NOTE}: {PEAK}"
    )
    unbalance_force_n: dict[str, list[float]] = Field(
        description=f"the unbalance forces U ω², N, {AXES_NOTE}: {PEAK}"
    )
    transmissibility: list[float] = Field(
        description="floor total over unbalance force, each the root-sum-square over axes and "
        "rotors (1: the isolators pass the whole unbalance force on)"
    )
    nominal_floor_total_n: float | None = Field(
        description="root-sum-square of floor_total_n at exactly the nominal speed, N; null "
        "when unbounded there"
    )
    nominal_transmissibility: float | None = Field(
        description="transmissibility at exactly the nominal speed; null when unbounded there"
    )
