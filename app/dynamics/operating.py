"""Operating conditions: gyroscopic coupling, harmonic and unbalance response, FRFs,
resonance zones over speed and the Campbell diagram. SI units; speeds in rpm.

With spinning rotors the equations are M q̈ + (B + G(Ω)) q̇ + C q = f, where a rotor of polar
moment J_p = aᵀ I a spinning at Ω about the unit axis a adds to its rotation block
G = −J_p Ω [a]× (skew-symmetric: it moves frequencies, splitting whirl pairs, without
dissipating energy).

FRFs use the modal state-space form once per spin speed: in the undamped modal basis the
free rigid-body modes (no stiffness, no damping, no gyroscopic coupling) decouple exactly
(their receptance is −1/ω²) and the rest is diagonalised, so a band of any length costs one
eigen-decomposition and a matrix product.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
import scipy.linalg as sla

from .assembly import assemble, point_operators
from .modal import undamped_modes
from .model import DOF_NAMES, FloatArray, Issue, Machine, ModelError, Rotor
from .pairing import mode_numbers
from .progress import Progress, report, scaled
from .results import Result
from .tracking import Curve, Track, Tracker, oscillatory_roots
from .verdicts import distance_rpm, resonance_action, severity

ComplexArray = np.ndarray[Any, np.dtype[np.complex128]]
FrfKind = Literal["receptance", "mobility", "accelerance"]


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


def severity_zone(v_rms_mm_s: float, standard: str = DEFAULT_STANDARD) -> str:
    """Zone A (new machine), B (unrestricted operation), C (restricted), D (damaging)."""
    a, b, c = SEVERITY_LIMITS[standard]
    return "A" if v_rms_mm_s <= a else "B" if v_rms_mm_s <= b else "C" if v_rms_mm_s <= c else "D"


# ---------------------------------------------------------------------------- results


@dataclass(frozen=True)
class HarmonicOutput(Result):
    """Response at one output point: amplitude (peak, m) and phase (°) by 'x', 'y', 'z'
    (or 'along' the given direction); point in the body frame, m."""

    body: str
    point: list[float]
    amplitude_m: dict[str, float]
    phase_deg: dict[str, float]


@dataclass(frozen=True)
class HarmonicResult(Result):
    """Steady state at frequency_hz (Hz): outputs, and the generalised amplitudes (n,) by
    DOF (m or rad) with their phases (°)."""

    frequency_hz: float
    outputs: list[HarmonicOutput]
    q_amplitude: list[float]
    q_phase_deg: list[float]


@dataclass(frozen=True)
class FrfOutput(Result):
    """|H| (in the result's unit) and arg H (°) at each of the result's frequencies (F,)."""

    label: str
    magnitude: list[float]
    phase_deg: list[float]


@dataclass(frozen=True)
class FrfResult(Result):
    """An FRF over frequency_hz (F,) Hz: unit m/N, m/(N·s) or m/(N·s²) by kind; the natural
    frequencies f_n = |p|/2π (Hz) in the band, the undamped ones (unbounded, not sampled),
    and the drive speed (rpm; None at rest)."""

    kind: str
    unit: str
    frequency_hz: list[float]
    outputs: list[FrfOutput]
    natural_frequencies_hz: list[float]
    unbounded_at_hz: list[float]
    speed_rpm: float | None


@dataclass(frozen=True)
class UnbalancePoint(Result):
    """At one measurement point (body frame, m), per drive speed (S,): displacement peak
    (m) and velocity RMS (mm/s) by axis 'x', 'y', 'z', the largest axis's RMS, and at
    exactly the nominal speed that RMS (None: unbounded there) and its severity zone."""

    label: str
    body: str
    point: list[float]
    displacement_peak_m: dict[str, list[float]]
    velocity_rms_mm_s: dict[str, list[float]]
    velocity_rms_max_mm_s: list[float]
    nominal_velocity_rms_mm_s: float | None
    nominal_zone: str


@dataclass(frozen=True)
class UnbalanceResult(Result):
    """Unbalance response at drive speeds speed_rpm (S,) rpm, the nominal speed among them
    unless unbounded; zone_limits_mm_s: A/B, B/C, C/D boundaries of the standard, mm/s."""

    speed_rpm: list[float]
    nominal_rpm: float
    nominal_rotor_rpm: dict[str, float]
    nominal_unbounded: bool
    unbounded_speeds_rpm: list[float]
    points: list[UnbalancePoint]
    standard: str
    zone_limits_mm_s: dict[str, float]
    #: the severity at the nominal speed in words, and what to do (:mod:`.verdicts`)
    verdict: str = ""
    action: str = ""


@dataclass(frozen=True)
class CampbellMode(Result):
    """One mode followed along speed (its mode number, :mod:`app.dynamics.pairing`): at the
    drive speeds speed_rpm (S,) rpm where it is oscillatory, f_n (Hz), ζ and whirl."""

    number: int
    speed_rpm: list[float]
    frequency_hz: list[float]
    damping_ratio: list[float]
    whirl: list[str]
    #: the body that moves most in the mode at standstill (the legend's group)
    body: str = ""

    def aliases(self) -> dict[str, Any]:
        return {"mode": self.number}


@dataclass(frozen=True)
class OrderLine(Result):
    """order × the rotor's speed / 60 (Hz) at the Campbell result's speeds."""

    rotor: str
    order: float
    frequency_hz: list[float]


@dataclass(frozen=True)
class CriticalSpeed(Result):
    """Where an order line meets mode ``number``'s f_n: drive and rotor rpm, f_n (Hz), ζ."""

    rotor: str
    order: float
    number: int
    drive_rpm: float
    rotor_rpm: float
    frequency_hz: float
    damping_ratio: float
    whirl: str

    def aliases(self) -> dict[str, Any]:
        return {"mode": self.number}


@dataclass(frozen=True)
class CampbellResult(Result):
    """Campbell diagram over drive speeds speed_rpm (rpm, 0 … max, nominal included)."""

    speed_rpm: list[float]
    nominal_rpm: float
    modes: list[CampbellMode]
    order_lines: list[OrderLine]
    critical_speeds: list[CriticalSpeed]


@dataclass(frozen=True)
class Zone(Result):
    """A resonance zone of mode ``number`` excited by an order of a rotor: [from, to] in
    drive rpm and the rotor's own rpm, what bounds each end ('band', 'range', 'mode'), and
    f_n (Hz) and ζ at at_drive_rpm (rpm); index: its position in the zones."""

    rotor: str
    order: float
    number: int
    frequency_hz: float
    damping_ratio: float
    at_drive_rpm: float
    drive_rpm: list[float]
    rotor_rpm: list[float]
    edges: list[str]
    index: int = -1
    #: how far the nominal speed is from the zone, drive rpm (0: inside)
    distance_rpm: float = 0.0

    def aliases(self) -> dict[str, Any]:
        return {"mode": self.number}


@dataclass(frozen=True)
class Nominal(Result):
    """The nominal speed (drive rpm; each rotor's rpm), whether zones hold it, and which
    (indices into the zones, the one whose band holds it nearest its f_n first)."""

    drive_rpm: float
    rotor_rpm: dict[str, float]
    inside: bool
    zones: list[int]


@dataclass(frozen=True)
class ZonesResult(Result):
    """Resonance zones over speed_range_rpm (rpm) and the verdict at the nominal speed."""

    zones: list[Zone]
    nominal_rpm: float
    nominal: Nominal
    verdict: str
    criterion: str
    speed_range_rpm: list[float]
    #: what to do about the nominal speed's place among the zones (:mod:`.verdicts`)
    action: str = ""


# ---------------------------------------------------------------------------- speeds


def drive(machine: Machine) -> Rotor:
    """The first rotor with its own speed range: analyses over speed sweep it."""
    for r in machine.rotors:
        if r.tied_to is None:
            return r
    raise ModelError.single("rotors", "needs at least one rotor with speed_rpm")


def speed_coefficients(machine: Machine) -> dict[str, tuple[float, float]]:
    """Each rotor's speed as a + b·Ω in the drive speed Ω: {body: (a, b)}, rpm. The drive
    has (0, 1); another independent rotor runs at its nominal speed (nominal, 0); a tied
    rotor follows its driver times its ratio."""
    d = drive(machine)
    own = {
        r.body: ((0.0, 1.0) if r is d else (r.speed_rpm_nominal, 0.0))
        for r in machine.rotors
        if r.tied_to is None
    }
    return {
        r.body: own[r.body]
        if r.tied_to is None
        else (r.ratio * own[r.tied_to][0], r.ratio * own[r.tied_to][1])
        for r in machine.rotors
    }


def rotor_speeds(machine: Machine, drive_rpm: float) -> dict[str, float]:
    """Speed of every rotor (rpm) with the drive at ``drive_rpm``; other independent rotors
    at their nominal speed, tied rotors at ratio × their driver."""
    return {b: a + k * drive_rpm for b, (a, k) in speed_coefficients(machine).items()}


def _unit(v: FloatArray) -> FloatArray:
    return np.asarray(v / np.linalg.norm(v))


def _plane(a: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Unit e1, e2 with e1 × e2 = a (a: unit vector)."""
    t = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = _unit(t - a * (t @ a))
    return e1, np.cross(a, e1)


def gyroscopic_matrix(machine: Machine, speeds_rpm: Mapping[str, float]) -> FloatArray:
    """G (n × n, N·m·s) of the rotors spinning at ``speeds_rpm`` {body: rpm}."""
    n = machine.n_dof
    G = np.zeros((n, n))
    for r in machine.rotors:
        rpm = speeds_rpm.get(r.body, 0.0)
        if rpm == 0.0:
            continue
        i = machine.body_index[r.body]
        body = machine.bodies[i]
        a = _unit(r.axis)
        jp = float(a @ body.inertia @ a)
        omega = 2 * math.pi * rpm / 60.0
        x, y, z = a
        skew = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        G[6 * i + 3 : 6 * i + 6, 6 * i + 3 : 6 * i + 6] += -jp * omega * skew
    return G


# ------------------------------------------------------------------------ point operators


def point_row(machine: Machine, body: str, point: Any, direction: Any = None) -> FloatArray:
    """(3 × n) displacement of a body point (body frame, m) from q, or (1 × n) along a
    direction (unit vector in reference axes)."""
    i = machine.body_index[body]
    T = np.zeros((3, machine.n_dof))
    T[:, 6 * i : 6 * i + 6] = point_operators(np.asarray([point], float))[0]
    if direction is None:
        return T
    return np.asarray(_unit(np.asarray(direction, float)) @ T)[None, :]


def check_point(
    machine: Machine, spec: Any, path: str, need_direction: bool
) -> tuple[str, FloatArray, FloatArray | None]:
    """Validate ``{"body", "point"?: [x,y,z], "direction"?: [dx,dy,dz] or "x"|"y"|"z"}``."""
    issues: list[Issue] = []
    if not isinstance(spec, Mapping):
        raise ModelError.single(path, "must be an object {body, point?, direction?}")
    body = spec.get("body")
    if body not in machine.body_index:
        issues.append(Issue(f"{path}.body", f"unknown body {body!r}"))
    point = np.asarray(spec.get("point", [0.0, 0.0, 0.0]), dtype=object)
    try:
        point = np.asarray(spec.get("point", [0.0, 0.0, 0.0]), float)
        if point.shape != (3,) or not np.isfinite(point).all():
            raise ValueError
    except (TypeError, ValueError):
        issues.append(Issue(f"{path}.point", "must be 3 finite numbers (body frame, m)"))
    direction = spec.get("direction")
    d: FloatArray | None = None
    if isinstance(direction, str):
        axes = {"x": [1.0, 0, 0], "y": [0, 1.0, 0], "z": [0, 0, 1.0]}
        if direction not in axes:
            issues.append(Issue(f"{path}.direction", "must be 'x', 'y', 'z' or a vector"))
        else:
            d = np.asarray(axes[direction])
    elif direction is not None:
        try:
            d = np.asarray(direction, float)
            if d.shape != (3,) or not np.isfinite(d).all() or np.linalg.norm(d) == 0:
                raise ValueError
        except (TypeError, ValueError):
            issues.append(Issue(f"{path}.direction", "must be 3 finite numbers, not all zero"))
    elif need_direction:
        issues.append(Issue(f"{path}.direction", "required"))
    unknown = set(spec) - {"body", "point", "direction", "force", "moment", "label", "phase_deg"}
    issues += [Issue(f"{path}.{k}", "unknown field") for k in sorted(unknown)]
    if issues:
        raise ModelError(issues)
    return str(body), point, d


# ------------------------------------------------------------------------ the FRF model


class SpinModel:
    """The speed-independent part, built once: the undamped modal basis split into free
    rigid modes (no stiffness, damping or gyroscopic coupling at any speed) and the kept
    basis Q, with B and the gyroscopic matrix per drive rpm projected on Q."""

    def __init__(self, machine: Machine) -> None:
        self.machine = machine
        mats = assemble(machine, sparse=False)
        self.M = mats.M
        omega, V, rigid = undamped_modes(mats)  # rigid = the nullity of C, from its factor
        self.modes = (omega, V, rigid, mats.M)  # the standstill modes that number all others
        lam = omega**2
        G0: FloatArray | None = None
        G1: FloatArray | None = None
        if machine.rotors:
            coef = speed_coefficients(machine)
            G0 = gyroscopic_matrix(machine, {b: a for b, (a, _) in coef.items()})
            G1 = gyroscopic_matrix(machine, {b: k for b, (_, k) in coef.items()})
        Vr = V[:, rigid]
        free = np.zeros((V.shape[0], 0))
        kept_r = Vr
        if Vr.shape[1]:
            stacked = (
                mats.B @ Vr
                if G0 is None or G1 is None
                else np.vstack([mats.B @ Vr, G0 @ Vr, G1 @ Vr])
            )
            _, sv, Vt = np.linalg.svd(stacked, full_matrices=True)
            s_full = np.concatenate([sv, np.zeros(Vr.shape[1] - len(sv))])
            scale = max(float(np.abs(mats.B).max()), 1e-300)
            null = s_full <= 1e-9 * scale
            free = Vr @ Vt[null].T
            kept_r = Vr @ Vt[~null].T
        self.V_free = free
        self.Q = np.hstack([V[:, ~rigid], kept_r])
        self.K = np.concatenate([lam[~rigid], np.zeros(kept_r.shape[1])])
        self.Bq = self.Q.T @ mats.B @ self.Q
        # G(Ω) = G0 + Ω G1 (other independent rotors at their nominal speed, the rest ∝ Ω)
        self.G0q = None if G0 is None else self.Q.T @ G0 @ self.Q
        self.G1q = None if G1 is None else self.Q.T @ G1 @ self.Q
        self.m = self.Q.shape[1]
        self._A = np.zeros((2 * self.m, 2 * self.m))
        self._A[: self.m, self.m :] = np.eye(self.m)
        self._A[self.m :, : self.m] = -np.diag(self.K)
        # purely imaginary roots need a mode that no damper moves: none when Bq > 0
        eig_b = np.linalg.eigvalsh(self.Bq) if self.m else np.zeros(0)
        self.fully_damped = bool(
            self.m and eig_b.min() > 1e-12 * max(float(np.abs(eig_b).max()), 1e-300)
        )

    def state_matrix(self, drive_rpm: float | None) -> FloatArray:
        """The (2m × 2m) modal state matrix with the drive at ``drive_rpm`` (None: at rest,
        every rotor still)."""
        m = self.m
        A = self._A.copy()
        D = self.Bq
        if drive_rpm is not None and self.G0q is not None and self.G1q is not None:
            D = D + self.G0q + drive_rpm * self.G1q
        A[m:, m:] = -D
        return A


def _drive_rpm(machine: Machine, speeds_rpm: Mapping[str, float] | None) -> float | None:
    """The drive speed behind a {body: rpm} mapping (G is linear in it)."""
    if not speeds_rpm or not machine.rotors:
        return None
    return float(speeds_rpm[drive(machine).body])


@dataclass(frozen=True, eq=False)
class FrequencyModel:
    """M, C, D = B + G(Ω) of a machine at fixed spin speeds, in diagonal modal state form."""

    n: int
    V_free: FloatArray  # free rigid modes (mass-normalised), n × f
    Q: FloatArray  # kept modal basis, n × m
    p: ComplexArray  # 2m roots
    W: ComplexArray  # 2m × 2m right eigenvectors
    W_inv: ComplexArray

    @classmethod
    def build(
        cls,
        machine: Machine,
        speeds_rpm: Mapping[str, float] | None = None,
        spin: SpinModel | None = None,
    ) -> FrequencyModel:
        spin = spin or SpinModel(machine)
        p, W = sla.eig(spin.state_matrix(_drive_rpm(machine, speeds_rpm)))
        m2 = W.shape[0]
        return cls(machine.n_dof, spin.V_free, spin.Q, p, W, np.linalg.solve(W, np.eye(m2)))

    def receptance(self, omega: FloatArray, force: FloatArray, outputs: FloatArray) -> ComplexArray:
        """outputs @ X(ω) for X = (C − ω²M + iωD)⁻¹ force, at each ω (rad/s > 0): (k × nω)."""
        m = self.Q.shape[1]
        b = np.concatenate([np.zeros(m), self.Q.T @ force])
        c = self.W_inv @ b
        iw = 1j * np.asarray(omega)[None, :]
        z = self.W[:m] @ (c[:, None] / (iw - self.p[:, None]))
        out = (outputs @ self.Q) @ z
        if self.V_free.shape[1]:
            free = (outputs @ self.V_free) @ (self.V_free.T @ force)
            out = out + free[:, None] / (-(np.asarray(omega)[None, :] ** 2))
        return np.asarray(out)


def direct_receptance(
    machine: Machine, omega: float, force: FloatArray, speeds_rpm: Mapping[str, float] | None = None
) -> ComplexArray:
    """X = (C − ω²M + iω(B + G))⁻¹ force by one dense solve (the reference)."""
    mats = assemble(machine, sparse=False)
    D = mats.B + (gyroscopic_matrix(machine, speeds_rpm) if speeds_rpm else 0.0)
    return np.asarray(np.linalg.solve(mats.C - omega**2 * mats.M + 1j * omega * D, force + 0j))


def generalized_force(
    machine: Machine,
    body: str,
    point: Any,
    force: Any,
    moment: Any = None,
) -> ComplexArray:
    """Generalised force (n) of a force (N) at a body point and a moment (N·m) on the body."""
    f = np.zeros(machine.n_dof, dtype=complex)
    i = machine.body_index[body]
    T = point_operators(np.asarray([point], float))[0]
    f[6 * i : 6 * i + 6] += T.T @ np.asarray(force, complex)
    if moment is not None:
        f[6 * i + 3 : 6 * i + 6] += np.asarray(moment, complex)
    return f


# ----------------------------------------------------------------------------- analyses

#: a root with ζ at most this is undamped: the eigen-solver's roots are exact to ~1e-15
#: relative, so a real damping ratio this small is indistinguishable from none
UNDAMPED = 1e-12
#: no FRF sample and no excitation within this relative distance of an undamped root: the
#: response is unbounded there (and dominated by round-off within it)
POLE_GAP = 1e-9


def natural_frequencies(
    machine: Machine,
    speeds_rpm: Mapping[str, float] | None = None,
    spin: SpinModel | None = None,
) -> tuple[FloatArray, FloatArray, ComplexArray]:
    """Natural frequencies |p|/2π (Hz) of the damped roots p, damping ratios −Re p/|p| and
    shapes (n × k) of the oscillatory roots at the given spin speeds, ascending; free rigid
    roots excluded."""
    spin = spin or SpinModel(machine)
    p, W = oscillatory_roots(spin.state_matrix(_drive_rpm(machine, speeds_rpm)))
    return np.abs(p) / (2 * np.pi), -p.real / np.abs(p), spin.Q @ W[: spin.m]


def _undamped_hz(fn: FloatArray, zeta: FloatArray) -> FloatArray:
    """The natural frequencies (Hz) of the undamped roots among (f_n, ζ)."""
    return np.asarray(fn[np.abs(zeta) <= UNDAMPED])


def frf_band(
    f_min: float,
    f_max: float,
    points: int,
    resonances: Sequence[tuple[float, float]],
) -> FloatArray:
    """Log-spaced frequencies (Hz), refined with 21 points across ±3 half-power bandwidths of
    each damped resonance (f_n, ζ) in the band, so that no peak is missed, and with points
    closing in on each undamped one geometrically (from 3 % to 10⁻⁸ of f_n away), never at
    it: a sample within POLE_GAP of an undamped natural frequency is dropped."""
    base = np.geomspace(f_min, f_max, points)
    extra = []
    undamped = []
    close = np.geomspace(3e-2, 1e-8, 14)
    for fn, zeta in resonances:
        if not f_min <= fn <= f_max:
            continue
        if abs(zeta) <= UNDAMPED:
            undamped.append(fn)
            extra.append(fn * np.concatenate([1 - close, 1 + close]))
        else:
            extra.append(fn * (1 + zeta * np.linspace(-3, 3, 21)))
    allf = np.concatenate([base, *extra]) if extra else base
    allf = np.unique(allf[(allf >= f_min) & (allf <= f_max)])
    for fn in undamped:
        allf = allf[np.abs(allf - fn) > POLE_GAP * fn]
    return allf


def _finite(values: Any, path: str) -> None:
    """Every number of a result is finite; a clear error naming the result field if not
    (the analyses avoid unbounded points by construction: this guards that promise)."""
    arr = np.asarray(values, dtype=float)
    if not np.isfinite(arr).all():
        raise ModelError.single(path, "the response is unbounded here (an undamped resonance)")


def frf(
    machine: Machine,
    inp: Mapping[str, Any],
    outputs: Sequence[Mapping[str, Any]],
    f_min: float,
    f_max: float,
    points: int,
    kind: FrfKind = "receptance",
    speed_rpm: float | None = None,
) -> FrfResult:
    """FRF from a unit force at ``inp`` (body, point, direction) to each output point and
    direction over [f_min, f_max] Hz; magnitude and phase (deg). Units: receptance m/N,
    mobility m/(N·s), accelerance m/(N·s²). Undamped natural frequencies in the band are
    listed in ``unbounded_at_hz`` and never sampled (the FRF is unbounded there)."""
    body, point, direction = check_point(machine, inp, "input", True)
    assert direction is not None
    rows = []
    labels = []
    for j, spec in enumerate(outputs):
        b, pt, d = check_point(machine, spec, f"outputs[{j}]", True)
        rows.append(point_row(machine, b, pt, d)[0])
        dd = _unit(d)  # type: ignore[arg-type]
        labels.append(
            spec.get("label")
            or f"{b} ({pt[0]:g}, {pt[1]:g}, {pt[2]:g}) m along ({dd[0]:g}, {dd[1]:g}, {dd[2]:g})"
        )
    speeds = rotor_speeds(machine, speed_rpm) if speed_rpm is not None and machine.rotors else None
    spin = SpinModel(machine)
    fm = FrequencyModel.build(machine, speeds, spin)
    fn, zeta, _ = natural_frequencies(machine, speeds, spin)
    f = frf_band(f_min, f_max, points, list(zip(fn.tolist(), zeta.tolist(), strict=True)))
    w = 2 * np.pi * f
    force = generalized_force(machine, body, point, _unit(direction)).real
    H = fm.receptance(w, force, np.array(rows))
    if kind == "mobility":
        H = H * (1j * w)[None, :]
    elif kind == "accelerance":
        H = H * (-(w**2))[None, :]
    _finite(np.abs(H), "outputs.magnitude")
    unit = {"receptance": "m/N", "mobility": "m/(N·s)", "accelerance": "m/(N·s²)"}[kind]
    return FrfResult(
        kind=kind,
        unit=unit,
        frequency_hz=f.tolist(),
        outputs=[
            FrfOutput(lab, np.abs(h).tolist(), np.degrees(np.angle(h)).tolist())
            for lab, h in zip(labels, H, strict=True)
        ],
        natural_frequencies_hz=[x for x in fn.tolist() if f_min <= x <= f_max],
        unbounded_at_hz=[x for x in _undamped_hz(fn, zeta).tolist() if f_min <= x <= f_max],
        speed_rpm=speed_rpm,
    )


def _check_bounded(
    machine: Machine, spin: SpinModel, drive_rpm: float | None, omegas: Sequence[float]
) -> float | None:
    """The undamped natural frequency (Hz) that one of the excitation frequencies
    ``omegas`` (rad/s) hits at this drive speed, or None (the response is bounded)."""
    if spin.fully_damped or spin.m == 0:
        return None
    p, _ = oscillatory_roots(spin.state_matrix(drive_rpm))
    for root in p[np.abs(p.real) <= UNDAMPED * np.abs(p)]:
        for w in omegas:
            if abs(w - root.imag) <= POLE_GAP * abs(root):
                return float(abs(root) / (2 * np.pi))
    return None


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
    hit = _check_bounded(machine, SpinModel(machine), _drive_rpm(machine, speeds), [w])
    if hit is not None:
        raise ModelError.single(
            "frequency_hz",
            f"is the undamped natural frequency {hit:.9g} Hz: the steady-state response is "
            "unbounded there",
        )
    X = direct_receptance(machine, w, f, speeds)
    _finite(np.abs(X), "q_amplitude")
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


def speed_grid(machine: Machine, points: int, from_zero: bool = False) -> FloatArray:
    """``points`` equally spaced drive speeds (rpm) over the drive's range (from 0 when
    ``from_zero``), and its nominal speed exactly as one of them (an equally spaced point
    within 10⁻⁹ of the range of it gives way)."""
    d = drive(machine)
    lo = 0.0 if from_zero else d.speed_rpm_min
    grid = np.linspace(lo, d.speed_rpm_max, points)
    nominal = d.speed_rpm_nominal
    near = np.abs(grid - nominal) <= 1e-9 * max(d.speed_rpm_max - lo, 1.0)
    keep = grid[~near | (grid == lo) | (grid == d.speed_rpm_max)]
    return np.unique(np.append(keep, nominal))


def default_points(machine: Machine) -> list[dict[str, Any]]:
    return [
        {"body": b.name, "point": [0.0, 0.0, 0.0], "label": f"{b.name} centre"}
        for b in machine.bodies
    ]


def _unbalance_at(
    machine: Machine, B: FloatArray, K: FloatArray, M: FloatArray, rows: FloatArray, rpm: float
) -> tuple[FloatArray, FloatArray]:
    """Displacement peak (m, summed over the rotors' frequencies) and mean-square velocity
    (m²/s², summed over the rotors) at the rows (x, y, z of each point) with the drive at
    ``rpm``: each rotor's unbalance force U ω² rotating in its plane at its own speed ω."""
    sp = rotor_speeds(machine, rpm)
    D = B + gyroscopic_matrix(machine, sp)
    disp = np.zeros(rows.shape[0])
    vel2 = np.zeros(rows.shape[0])
    for r in machine.rotors:
        if r.unbalance_kg_m == 0 or sp[r.body] == 0:
            continue
        w = 2 * math.pi * sp[r.body] / 60
        e1, e2 = _plane(_unit(r.axis))
        fvec = r.unbalance_kg_m * w**2 * (e1 - 1j * e2)
        f = generalized_force(machine, r.body, r.unbalance_point, fvec)
        u = rows @ np.linalg.solve(K - w**2 * M + 1j * w * D, f)
        disp += np.abs(u)
        vel2 += (w * np.abs(u)) ** 2 / 2  # the RMS² of a harmonic of peak w|u|
    return disp, vel2


def unbalance_response(
    machine: Machine,
    points: Sequence[Mapping[str, Any]] | None = None,
    speeds: int = 200,
    standard: str = DEFAULT_STANDARD,
    progress: Progress | None = None,
) -> UnbalanceResult:
    """Displacement peak (m, sum over the rotors' frequencies) and velocity RMS (mm/s) in
    x, y, z at measurement points over the drive's speed range (its nominal speed one of
    the speeds), from every rotor's unbalance (a rotating force U Ω² in its plane), with
    the severity zone at exactly the nominal speed, judged by the largest axis.

    Velocity RMS per axis: each rotor's harmonic contributes (peak velocity)/√2, summed in
    power over the rotors (their frequencies differ). Drive speeds where an unbalance
    excites an undamped mode at its natural frequency (the response is unbounded) are
    left out of ``speed_rpm`` and listed in ``unbounded_speeds_rpm``. ``progress`` is told
    each speed."""
    if standard not in SEVERITY_LIMITS:
        raise ModelError.single("standard", f"must be one of {', '.join(SEVERITY_LIMITS)}")
    pts = list(points) if points else default_points(machine)
    checked = [check_point(machine, p, f"points[{j}]", False) for j, p in enumerate(pts)]
    rows = np.vstack([point_row(machine, b, pt) for b, pt, _ in checked])  # (3P × n)
    spin = SpinModel(machine)
    mats = assemble(machine, sparse=False)
    nominal = drive(machine).speed_rpm_nominal
    kept, unbounded, disp_rows, vel_rows = [], [], [], []
    sweep = speed_grid(machine, speeds).tolist()
    for i, rpm in enumerate(sweep, start=1):
        report(progress, (i - 1) / len(sweep), f"speed {i} of {len(sweep)} ({rpm:.0f} rpm)")
        sp = rotor_speeds(machine, rpm)
        omegas = [
            2 * math.pi * sp[r.body] / 60
            for r in machine.rotors
            if r.unbalance_kg_m != 0 and sp[r.body] != 0
        ]
        if _check_bounded(machine, spin, rpm, omegas) is not None:
            unbounded.append(rpm)
            continue
        d, v2 = _unbalance_at(machine, mats.B, mats.C, mats.M, rows, rpm)
        kept.append(rpm)
        disp_rows.append(d)
        vel_rows.append(v2)
    grid = np.array(kept)
    disp = np.array(disp_rows).reshape(len(kept), rows.shape[0])
    vrms = np.sqrt(np.array(vel_rows).reshape(len(kept), rows.shape[0])) * 1e3
    _finite(disp, "points.displacement_peak_m")
    at_nominal = np.flatnonzero(grid == nominal)
    out = []
    for j, (b, pt, _) in enumerate(checked):
        sl = slice(3 * j, 3 * j + 3)
        worst = vrms[:, sl].max(axis=1)
        v_nom = float(worst[at_nominal[0]]) if at_nominal.size else None
        out.append(
            UnbalancePoint(
                label=pts[j].get("label") or f"{b} {pt.tolist()}",
                body=b,
                point=pt.tolist(),
                displacement_peak_m={d: disp[:, 3 * j + k].tolist() for k, d in enumerate("xyz")},
                velocity_rms_mm_s={d: vrms[:, 3 * j + k].tolist() for k, d in enumerate("xyz")},
                velocity_rms_max_mm_s=worst.tolist(),
                nominal_velocity_rms_mm_s=v_nom,
                # unbounded at nominal: beyond every limit
                nominal_zone="D" if v_nom is None else severity_zone(v_nom, standard),
            )
        )
    a, b_, c = SEVERITY_LIMITS[standard]
    result = UnbalanceResult(
        speed_rpm=grid.tolist(),
        nominal_rpm=nominal,
        nominal_rotor_rpm=rotor_speeds(machine, nominal),
        nominal_unbounded=not at_nominal.size,
        unbounded_speeds_rpm=unbounded,
        points=out,
        standard=standard,
        zone_limits_mm_s={"A/B": a, "B/C": b_, "C/D": c},
    )
    words = severity(result.to_dict(), drive(machine).body)
    return replace(result, verdict=words["verdict"], action=words["action"])


def _dominant_body(machine: Machine, M: FloatArray, shape: ComplexArray) -> str:
    """The body holding most of a mode's kinetic energy (Re ūᵢ(Mu)ᵢ summed over its DOFs)."""
    energy = np.real(np.conj(shape) * (M @ shape)).reshape(len(machine.bodies), 6).sum(axis=1)
    return machine.bodies[int(np.argmax(energy))].name


def _whirls(machine: Machine, shapes: ComplexArray) -> list[str]:
    """'forward', 'backward' or '' (no rotor tilts) for each complex mode shape (columns):
    judged at the rotor that tilts most; forward when the orbit turns with the spin."""
    best = np.zeros(shapes.shape[1])
    kind = np.full(shapes.shape[1], "", dtype=object)
    for r in machine.rotors:
        i = machine.body_index[r.body]
        e1, e2 = _plane(_unit(r.axis))
        theta = shapes[6 * i + 3 : 6 * i + 6]
        u1, u2 = e1 @ theta, e2 @ theta
        size = np.abs(u1) ** 2 + np.abs(u2) ** 2
        better = size > best
        best = np.where(better, size, best)
        turn = np.where((np.conj(u1) * u2).imag < 0, "forward", "backward")
        kind = np.where(better, turn, kind)
    total = np.real(np.einsum("ij,ij->j", np.conj(shapes), shapes))
    return [str(k) if b > 1e-6 * t else "" for k, b, t in zip(kind, best, total, strict=True)]


def _whirl(machine: Machine, shape: ComplexArray) -> str:
    """The whirl of one mode shape (see :func:`_whirls`)."""
    return _whirls(machine, shape[:, None])[0]


# ----------------------------------------------------- modes tracked over speed, crossings


def _natural(p: ComplexArray) -> FloatArray:
    """f_n = |p|/2π, Hz."""
    return np.asarray(np.abs(p) / (2 * np.pi))


def _band(side: float, margin: float | None) -> Curve:
    """The lower (side −1) or upper (+1) edge of the resonance band, Hz: f_n(1 ± ζ), the
    half-power band (ζ clipped at 0), or f_n(1 ± margin)."""
    if margin is not None:
        return lambda p: np.asarray(np.abs(p) * (1 + side * margin) / (2 * np.pi))
    return lambda p: np.asarray(
        (np.abs(p) + side * np.maximum(-p.real, 0.0)) / (2 * np.pi)  # −Re p = ζ|p|
    )


@dataclass(frozen=True)
class _Line:
    """An excitation frequency c·Ω + d (Hz) of one order of one rotor, Ω the drive rpm;
    the rotor turns at a + k·Ω rpm."""

    rotor: str
    order: float
    a: float
    k: float

    @property
    def c(self) -> float:
        return self.order * self.k / 60.0

    @property
    def d(self) -> float:
        return self.order * self.a / 60.0

    def rotor_rpm(self, drive_rpm: float) -> float:
        return self.a + self.k * drive_rpm


def _lines(machine: Machine) -> list[_Line]:
    coef = speed_coefficients(machine)
    return [_Line(r.body, o, *coef[r.body]) for r in machine.rotors for o in r.orders]


def _tracker(
    machine: Machine, grid: FloatArray, progress: Progress | None = None
) -> tuple[SpinModel, Tracker]:
    """The modes followed over ``grid`` (drive rpm), each numbered as the modal analysis
    numbers the mode it starts as (:func:`mode_numbers`: the undamped mode of the same
    shape), in number order."""
    spin = SpinModel(machine)
    tr = Tracker(spin.state_matrix, spin.m, grid, scaled(progress, 0.0, 0.9))
    if tr.tracks:
        U = spin.Q @ np.column_stack([t.W[: spin.m, 0] for t in tr.tracks])
        wn = np.array([abs(t.p[0]) for t in tr.tracks])
        omega, V, rigid, M = spin.modes
        numbers = mode_numbers(V, rigid, omega, M, U, wn)
        tr.tracks = sorted(
            (replace(t, number=n) for t, n in zip(tr.tracks, numbers, strict=True)),
            key=lambda t: t.number,
        )
    return spin, tr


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
    spin, tr = _tracker(machine, speed_grid(machine, speeds, from_zero=True), progress)
    report(progress, 0.9, "critical speeds")
    rpm = tr.rpm
    top = float(rpm[-1])
    lines: list[OrderLine] = []
    criticals: list[CriticalSpeed] = []
    for line in _lines(machine):
        lines.append(OrderLine(line.rotor, line.order, (line.c * rpm + line.d).tolist()))
        for track in tr.tracks:
            for x in tr.crossings(track, line.c, line.d, _natural, 0.0, top):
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
        f = _natural(track.p)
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


def at_nominal(machine: Machine, nominal_rpm: float | None, path: str = "nominal_rpm") -> Machine:
    """The machine with its drive's nominal speed moved to ``nominal_rpm`` (rpm, within the
    drive's range); the machine itself when None."""
    if nominal_rpm is None:
        return machine
    d = drive(machine)
    if not d.speed_rpm_min <= nominal_rpm <= d.speed_rpm_max:
        raise ModelError.single(
            path,
            f"must be within the {d.body}'s speed range {d.speed_rpm_min:g}–"
            f"{d.speed_rpm_max:g} rpm",
        )
    rotors = tuple(
        replace(r, speed_rpm_nominal=float(nominal_rpm)) if r is d else r for r in machine.rotors
    )
    return replace(machine, rotors=rotors)


def resonance_zones(
    machine: Machine,
    margin_percent: float | None = None,
    speeds: int = 400,
    nominal_rpm: float | None = None,
    progress: Progress | None = None,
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
    _, tr = _tracker(machine, grid, progress)
    report(progress, 0.9, "zone edges")
    low_edge, up_edge = _band(-1.0, margin), _band(1.0, margin)
    d = drive(machine)
    nominal = d.speed_rpm_nominal
    found: list[Zone] = []
    hits: list[tuple[_Line, Track]] = []
    depth: dict[tuple[str, float, int], float] = {}  # |f_e − f_n| / band half-width there
    for line in _lines(machine):
        for track in tr.tracks:
            t0, t1 = float(track.rpm[0]), float(track.rpm[-1])
            fe = line.c * track.rpm + line.d
            g_low, g_up = fe - low_edge(track.p), fe - up_edge(track.p)
            at = np.flatnonzero(track.rpm == nominal)
            if at.size and g_low[at[0]] >= 0 >= g_up[at[0]]:
                hits.append((line, track))
                fn = _natural(track.p[at])[0]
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
            [z.to_dict() for z in zones], [z.to_dict() for z in inside], nominal, d.body
        ),
        criterion=f"±{margin_percent} %"
        if margin_percent is not None
        else "half-power band ±ζ f_n",
        speed_range_rpm=[lo, hi],
    )


def _zone(
    tr: Tracker,
    track: Track,
    line: _Line,
    span: tuple[float, float],
    kinds: tuple[str, str],
    rng: tuple[float, float],
) -> Zone:
    """One zone: its edges (drive and rotor rpm) and kinds, and the mode at the speed where
    the excitation meets f_n in it (at its middle when it does not)."""
    a, b = span
    centre = tr.crossings(track, line.c, line.d, _natural, a, b)
    at = centre[0] if centre else 0.5 * (a + b)
    p, _ = tr.at(track, at)

    def kind(k: str, x: float) -> str:
        return k if k == "band" else "range" if x in rng else "mode"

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
    hits: list[tuple[_Line, Track]],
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
