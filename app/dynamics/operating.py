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
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.linalg as sla

from .assembly import assemble, point_operators
from .modal import undamped_modes
from .model import DOF_NAMES, FloatArray, Issue, Machine, ModelError, Rotor

ComplexArray = np.ndarray[Any, np.dtype[np.complex128]]
FrfKind = Literal["receptance", "mobility", "accelerance"]

#: Vibration severity zone boundaries, velocity RMS in mm/s (A/B, B/C, C/D).
#: ISO 10816-1:1995 annex B, class I (small machines up to 15 kW, e.g. the shaper);
#: ISO 10816-3:2009 / ISO 20816-3:2022 table A.1, groups 1 (300 kW–50 MW) and 2
#: (15–300 kW) on rigid or flexible supports.
SEVERITY_LIMITS: dict[str, tuple[float, float, float]] = {
    "iso10816-1-class-I": (0.71, 1.8, 4.5),
    "iso10816-3-group2-rigid": (1.4, 2.8, 4.5),
    "iso10816-3-group2-flexible": (2.3, 4.5, 7.1),
    "iso10816-3-group1-rigid": (2.3, 4.5, 7.1),
    "iso10816-3-group1-flexible": (3.5, 7.1, 11.0),
}


def severity_zone(v_rms_mm_s: float, standard: str = "iso10816-1-class-I") -> str:
    """Zone A (new machine), B (unrestricted operation), C (restricted), D (damaging)."""
    a, b, c = SEVERITY_LIMITS[standard]
    return "A" if v_rms_mm_s <= a else "B" if v_rms_mm_s <= b else "C" if v_rms_mm_s <= c else "D"


# ---------------------------------------------------------------------------- speeds


def drive(machine: Machine) -> Rotor:
    """The first rotor with its own speed range: analyses over speed sweep it."""
    for r in machine.rotors:
        if r.tied_to is None:
            return r
    raise ModelError.single("rotors", "needs at least one rotor with speed_rpm")


def rotor_speeds(machine: Machine, drive_rpm: float) -> dict[str, float]:
    """Speed of every rotor (rpm) with the drive at ``drive_rpm``; other independent rotors
    at their nominal speed, tied rotors at ratio × their driver."""
    d = drive(machine)
    own = {
        r.body: (drive_rpm if r is d else r.speed_rpm_nominal)
        for r in machine.rotors
        if r.tied_to is None
    }
    return {
        r.body: own[r.body] if r.tied_to is None else r.ratio * own[r.tied_to]
        for r in machine.rotors
    }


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
        omega, V, rigid = undamped_modes(mats)  # rigid = the nullity of C, from its factor
        lam = omega**2
        G1 = gyroscopic_matrix(machine, rotor_speeds(machine, 1.0)) if machine.rotors else None
        Vr = V[:, rigid]
        free = np.zeros((V.shape[0], 0))
        kept_r = Vr
        if Vr.shape[1]:
            stacked = mats.B @ Vr if G1 is None else np.vstack([mats.B @ Vr, G1 @ Vr])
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
        self.G1q = None if G1 is None else self.Q.T @ G1 @ self.Q

    def state_matrix(self, drive_rpm: float | None) -> FloatArray:
        m = self.Q.shape[1]
        A = np.zeros((2 * m, 2 * m))
        A[:m, m:] = np.eye(m)
        A[m:, :m] = -np.diag(self.K)
        D = self.Bq if not drive_rpm or self.G1q is None else self.Bq + drive_rpm * self.G1q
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


def natural_frequencies(
    machine: Machine,
    speeds_rpm: Mapping[str, float] | None = None,
    spin: SpinModel | None = None,
) -> tuple[FloatArray, FloatArray, ComplexArray]:
    """Damped natural frequencies |p|/2π (Hz), damping ratios and shapes (n × k) of the
    oscillatory roots at the given spin speeds, ascending; free rigid roots excluded."""
    spin = spin or SpinModel(machine)
    p, W = sla.eig(spin.state_matrix(_drive_rpm(machine, speeds_rpm)), check_finite=False)
    m = spin.Q.shape[1]
    keep = p.imag > 1e-9 * np.maximum(np.abs(p), 1.0)
    p, W = p[keep], W[:m, keep]
    order = np.argsort(np.abs(p))
    p = p[order]
    return np.abs(p) / (2 * np.pi), -p.real / np.abs(p), spin.Q @ W[:, order]


def frf_band(
    f_min: float, f_max: float, points: int, resonances: Sequence[tuple[float, float]]
) -> FloatArray:
    """Log-spaced frequencies (Hz), refined with 21 points across ±3 half-power bandwidths of
    each resonance (f_n, ζ) in the band, so that no peak is missed."""
    base = np.geomspace(f_min, f_max, points)
    extra = [
        fn * (1 + zeta * np.linspace(-3, 3, 21)) for fn, zeta in resonances if f_min <= fn <= f_max
    ]
    allf = np.concatenate([base, *extra]) if extra else base
    return np.unique(allf[(allf >= f_min) & (allf <= f_max)])


def frf(
    machine: Machine,
    inp: Mapping[str, Any],
    outputs: Sequence[Mapping[str, Any]],
    f_min: float,
    f_max: float,
    points: int,
    kind: FrfKind = "receptance",
    speed_rpm: float | None = None,
) -> dict[str, Any]:
    """FRF from a unit force at ``inp`` (body, point, direction) to each output point and
    direction over [f_min, f_max] Hz; magnitude and phase (deg). Units: receptance m/N,
    mobility m/(N·s), accelerance m/(N·s²)."""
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
    unit = {"receptance": "m/N", "mobility": "m/(N·s)", "accelerance": "m/(N·s²)"}[kind]
    return {
        "kind": kind,
        "unit": unit,
        "frequency_hz": f.tolist(),
        "outputs": [
            {
                "label": lab,
                "magnitude": np.abs(h).tolist(),
                "phase_deg": np.degrees(np.angle(h)).tolist(),
            }
            for lab, h in zip(labels, H, strict=True)
        ],
        "natural_frequencies_hz": [x for x in fn.tolist() if f_min <= x <= f_max],
        "speed_rpm": speed_rpm,
    }


def harmonic(
    machine: Machine,
    frequency_hz: float,
    loads: Sequence[Mapping[str, Any]],
    outputs: Sequence[Mapping[str, Any]],
    speed_rpm: float | None = None,
) -> dict[str, Any]:
    """Steady-state amplitudes (m) and phases (deg) at output points for harmonic forces
    (N) and moments (N·m) at body points, all at ``frequency_hz`` (phase in the complex
    amplitude: give "phase_deg" per load)."""
    f = np.zeros(machine.n_dof, dtype=complex)
    for j, load in enumerate(loads):
        b, pt, _ = check_point(machine, load, f"loads[{j}]", False)
        ph = np.exp(1j * math.radians(float(load.get("phase_deg", 0.0))))
        force = np.asarray(load.get("force", [0, 0, 0]), float) * ph
        moment = np.asarray(load.get("moment", [0, 0, 0]), float) * ph
        f += generalized_force(machine, b, pt, force, moment)
    speeds = rotor_speeds(machine, speed_rpm) if speed_rpm is not None and machine.rotors else None
    X = direct_receptance(machine, 2 * math.pi * frequency_hz, f, speeds)
    out = []
    for j, spec in enumerate(outputs):
        b, pt, d = check_point(machine, spec, f"outputs[{j}]", False)
        u = point_row(machine, b, pt, d) @ X
        dirs = ["along"] if d is not None else list(DOF_NAMES[:3])
        out.append(
            {
                "body": b,
                "point": pt.tolist(),
                "amplitude_m": dict(zip(dirs, np.abs(u).tolist(), strict=True)),
                "phase_deg": dict(zip(dirs, np.degrees(np.angle(u)).tolist(), strict=True)),
            }
        )
    return {
        "frequency_hz": frequency_hz,
        "outputs": out,
        "q_amplitude": np.abs(X).tolist(),
        "q_phase_deg": np.degrees(np.angle(X)).tolist(),
    }


def speed_grid(machine: Machine, points: int, from_zero: bool = False) -> FloatArray:
    d = drive(machine)
    lo = 0.0 if from_zero else d.speed_rpm_min
    return np.linspace(lo, d.speed_rpm_max, points)


def default_points(machine: Machine) -> list[dict[str, Any]]:
    return [
        {"body": b.name, "point": [0.0, 0.0, 0.0], "label": f"{b.name} centre"}
        for b in machine.bodies
    ]


def unbalance_response(
    machine: Machine,
    points: Sequence[Mapping[str, Any]] | None = None,
    speeds: int = 200,
    standard: str = "iso10816-1-class-I",
) -> dict[str, Any]:
    """Displacement peak (m, sum over the rotors' frequencies) and velocity RMS (mm/s) in
    x, y, z at measurement points over the drive's speed range, from every rotor's
    unbalance (a rotating force U Ω² in its plane), with the severity zone at nominal."""
    if standard not in SEVERITY_LIMITS:
        raise ModelError.single("standard", f"must be one of {', '.join(SEVERITY_LIMITS)}")
    pts = list(points) if points else default_points(machine)
    checked = [check_point(machine, p, f"points[{j}]", False) for j, p in enumerate(pts)]
    rows = np.vstack([point_row(machine, b, pt) for b, pt, _ in checked])  # (3P × n)
    grid = speed_grid(machine, speeds)
    mats = assemble(machine, sparse=False)
    disp = np.zeros((len(grid), rows.shape[0]))
    vel2 = np.zeros((len(grid), rows.shape[0]))
    for s, rpm in enumerate(grid):
        sp = rotor_speeds(machine, float(rpm))
        D = mats.B + gyroscopic_matrix(machine, sp)
        for r in machine.rotors:
            if r.unbalance_kg_m == 0 or sp[r.body] == 0:
                continue
            w = 2 * math.pi * sp[r.body] / 60
            e1, e2 = _plane(_unit(r.axis))
            fvec = r.unbalance_kg_m * w**2 * (e1 - 1j * e2)
            f = generalized_force(machine, r.body, r.unbalance_point, fvec)
            X = np.linalg.solve(mats.C - w**2 * mats.M + 1j * w * D, f)
            u = rows @ X
            disp[s] += np.abs(u)
            vel2[s] += (w * np.abs(u)) ** 2 / 2
    vrms = np.sqrt(vel2) * 1e3
    nominal = drive(machine).speed_rpm_nominal
    k_nom = int(np.argmin(np.abs(grid - nominal)))
    out = []
    for j, (b, pt, _) in enumerate(checked):
        sl = slice(3 * j, 3 * j + 3)
        worst = vrms[:, sl].max(axis=1)
        out.append(
            {
                "label": pts[j].get("label") or f"{b} {pt.tolist()}",
                "body": b,
                "point": pt.tolist(),
                "displacement_peak_m": {
                    d: disp[:, 3 * j + k].tolist() for k, d in enumerate("xyz")
                },
                "velocity_rms_mm_s": {d: vrms[:, 3 * j + k].tolist() for k, d in enumerate("xyz")},
                "velocity_rms_max_mm_s": worst.tolist(),
                "nominal_velocity_rms_mm_s": float(worst[k_nom]),
                "nominal_zone": severity_zone(float(worst[k_nom]), standard),
            }
        )
    a, b_, c = SEVERITY_LIMITS[standard]
    return {
        "speed_rpm": grid.tolist(),
        "nominal_rpm": nominal,
        "points": out,
        "standard": standard,
        "zone_limits_mm_s": {"A/B": a, "B/C": b_, "C/D": c},
    }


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


def campbell(
    machine: Machine, speeds: int = 60, max_frequency_hz: float | None = None
) -> dict[str, Any]:
    """Damped natural frequencies against the drive speed (0 … max) with gyroscopic
    coupling, whirl direction of each, order lines of every rotor and the critical speeds
    where they cross."""
    grid = speed_grid(machine, speeds, from_zero=True)
    spin = SpinModel(machine)
    freqs, whirls = [], []
    for rpm in grid:
        fn, _, shapes = natural_frequencies(machine, rotor_speeds(machine, float(rpm)), spin)
        freqs.append(fn)
        whirls.append(_whirls(machine, shapes))
    F = np.array(freqs)  # speeds × modes
    lines = []
    criticals = []
    for r in machine.rotors:
        ratio = rotor_speeds(machine, 1.0)[r.body]  # rotor rpm per drive rpm
        for order in r.orders:
            fe = order * ratio * grid / 60.0
            lines.append({"rotor": r.body, "order": order, "frequency_hz": fe.tolist()})
            for k in range(F.shape[1]):
                g = F[:, k] - fe
                for s in np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0):
                    t = g[s] / (g[s] - g[s + 1])
                    rpm = float(grid[s] + t * (grid[s + 1] - grid[s]))
                    criticals.append(
                        {
                            "rotor": r.body,
                            "order": order,
                            "mode": k + 1,
                            "drive_rpm": rpm,
                            "rotor_rpm": rpm * ratio,
                            "frequency_hz": float(F[s, k] + t * (F[s + 1, k] - F[s, k])),
                            "whirl": whirls[s][k],
                        }
                    )
    keep = slice(None)
    if max_frequency_hz is not None:
        keep = np.flatnonzero(F.max(axis=0) <= max_frequency_hz)  # type: ignore[assignment]
    return {
        "speed_rpm": grid.tolist(),
        "modes": [
            {"mode": int(k) + 1, "frequency_hz": F[:, k].tolist(), "whirl": [w[k] for w in whirls]}
            for k in np.arange(F.shape[1])[keep]
        ],
        "order_lines": lines,
        "critical_speeds": sorted(criticals, key=lambda c: c["drive_rpm"]),
    }


def resonance_zones(
    machine: Machine, margin_percent: float | None = None, speeds: int = 400
) -> dict[str, Any]:
    """Speed intervals (drive rpm) where an order of a rotor excites a damped natural
    frequency within its half-power band (± ζ f_n) or within ± margin %; and a verdict on
    the nominal speed."""
    if margin_percent is not None and not 0 < margin_percent < 100:
        raise ModelError.single("margin_percent", "must be between 0 and 100")
    grid = speed_grid(machine, speeds)
    spin = SpinModel(machine)
    data = [
        natural_frequencies(machine, rotor_speeds(machine, float(rpm)), spin)[:2] for rpm in grid
    ]
    F = np.array([d[0] for d in data])
    Z = np.array([d[1] for d in data])
    zones: list[dict[str, Any]] = []
    for r in machine.rotors:
        ratio = rotor_speeds(machine, 1.0)[r.body]
        for order in r.orders:
            fe = order * ratio * grid / 60.0
            for k in range(F.shape[1]):
                half = F[:, k] * (margin_percent / 100 if margin_percent is not None else Z[:, k])
                inside = np.abs(fe - F[:, k]) <= half
                for lo, hi in _runs(inside):
                    zones.append(
                        {
                            "rotor": r.body,
                            "order": order,
                            "mode": k + 1,
                            "frequency_hz": float(F[(lo + hi) // 2, k]),
                            "damping_ratio": float(Z[(lo + hi) // 2, k]),
                            "drive_rpm": [float(grid[lo]), float(grid[hi])],
                            "rotor_rpm": [float(grid[lo] * ratio), float(grid[hi] * ratio)],
                        }
                    )
    zones.sort(key=lambda z: z["drive_rpm"][0])
    nominal = drive(machine).speed_rpm_nominal
    hit = [z for z in zones if z["drive_rpm"][0] <= nominal <= z["drive_rpm"][1]]
    if hit:
        z = hit[0]
        verdict = (
            f"nominal {nominal:.0f} rpm is inside a resonance zone: order {z['order']:g} of "
            f"the {z['rotor']} excites mode {z['mode']} ({z['frequency_hz']:.1f} Hz)"
        )
    elif zones:
        near = min(
            zones,
            key=lambda z: min(abs(nominal - z["drive_rpm"][0]), abs(nominal - z["drive_rpm"][1])),
        )
        edge = min(near["drive_rpm"], key=lambda v: abs(v - nominal))
        verdict = (
            f"nominal {nominal:.0f} rpm is clear; the nearest zone (order {near['order']:g} "
            f"of the {near['rotor']}, mode {near['mode']}) starts {abs(edge - nominal):.0f} rpm "
            f"away ({100 * abs(edge - nominal) / nominal:.1f} %)"
        )
    else:
        verdict = f"no resonance zone in the operating range; nominal {nominal:.0f} rpm is clear"
    return {
        "zones": zones,
        "nominal_rpm": nominal,
        "verdict": verdict,
        "criterion": f"±{margin_percent} %"
        if margin_percent is not None
        else "half-power band ±ζ f_n",
        "speed_range_rpm": [float(grid[0]), float(grid[-1])],
    }


def _runs(mask: np.ndarray[Any, Any]) -> list[tuple[int, int]]:
    out = []
    start = None
    for i, v in enumerate(mask):
        if v and start is None:
            start = i
        elif not v and start is not None:
            out.append((start, i - 1))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out
