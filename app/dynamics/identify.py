"""Technical state: mode pairing by MAC, snapshot comparison, and identification of element
stiffness (and damping) factors from measured natural frequencies (model updating).

The model is linear in the factors: C(θ) = C₀ + Σ_g (θ_g − 1) C_g with C_g the stiffness of
element group g (B likewise). The log-factors x = ln θ are fitted by bounded nonlinear least
squares (scipy.optimize.least_squares) on residuals scaled by the stated measurement errors,
with analytic sensitivities: ∂(ω_r²)/∂θ_g = v_rᵀ C_g v_r (mass-normalised v_r); for a damped
root p with shape u, ∂p = −uᵀ(p ∂B + ∂C)u / uᵀ(2pM + B)u; for shapes, the modal expansion
of ∂v_r. Near the optimum (JᵀJ)⁻¹ is the covariance (σ is stated only where the fit is
linear and every factor the data move is identifiable); globally, each factor gets a
profile-likelihood interval (the others re-fitted over the whole search range), and the final
χ² is tested against its distribution for the stated errors. A factor whose interval reaches
a bound, whose profile has a second basin, that the data do not move, or that sits at a
bound is never reported as a confident answer.

Measured poles are paired with the model's damped roots (on |p| and ζ, and the MAC where
shapes are measured), re-paired at every evaluation. Which model mode a pole is, is a
degree of freedom too: a factor whose interval spans a change of that pairing, or whose
value differs in another pairing that fits (:func:`_alternatives`), is not identifiable.
A fit the χ² test rejects has no identifiable factor; :func:`confident_groups` is the one
rule for what may raise an alarm, a worn flag or a saved state. Measured shapes that match
no model mode (MAC < :data:`NOT_MATCHED_MAC`) are listed as not matched and left out.
See docs/identification.md.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
from scipy.special import chdtrc, chdtri, gammaincinv

from .assembly import assemble
from .condition import apply_condition
from .measurement import Channel, channel_rows, parse_channel
from .modal import dense_undamped_modes, exact_dense
from .model import FloatArray, Issue, Machine, ModelError
from .pairing import assign as _assign
from .pairing import frequency_cost, mac_matrix, pair_by_mac, pair_damped
from .progress import Progress
from .progress import report as report_progress
from .results import NUMBER, Result, about
from .verdicts import comparison as comparison_verdict
from .verdicts import identification as identification_verdict

#: Factors are searched within these bounds (×baseline).
FACTOR_BOUNDS = (0.02, 5.0)
#: Relative measurement errors assumed when the data states none.
DEFAULT_FREQUENCY_ERROR = 0.005
DEFAULT_DAMPING_ERROR = 0.10
DEFAULT_MAC_ERROR = 0.005
#: Above this condition number of the scaled Jacobian the groups are not told apart.
CONDITION_LIMIT = 1e4
#: A pair of modes whose MAC is below this is an uncertain pairing: the shapes differ too
#: much to say that the frequency shift is one mode's (close modes that rotate, a mode that
#: changed character).
UNCERTAIN_MAC = 0.8


def damped_partners(modal: Mapping[str, Any], M: np.ndarray[Any, Any]) -> list[int]:
    """For each elastic mode of a modal JSON document the index into its ``damped_modes``
    of that mode's own damped root (−1: none), by :func:`pair_damped`."""
    elastic = [m for m in modal["modes"] if not m["rigid_body"]]
    damped = modal["damped_modes"]
    if not elastic or not damped:
        return [-1] * len(elastic)
    V = np.array([m["shape"] for m in elastic]).T
    U = (
        np.array([d["shape_real"] for d in damped]).T
        + 1j * np.array([d["shape_imag"] for d in damped]).T
    )
    w = np.array([m["omega_rad_s"] for m in elastic])
    wn = 2 * np.pi * np.array([d["natural_frequency_hz"] for d in damped])
    return pair_damped(V, U, M, w, wn)


# ---------------------------------------------------------------------------- comparison


@dataclass(frozen=True)
class ModePair(Result):
    """One elastic mode of a paired with one of b by the mass-weighted MAC."""

    number: int = field(metadata=about(f"{NUMBER}; here the number in a (the reference)"))
    mode_a: int = field(metadata=about("the mode's number in a"))
    mode_b: int = field(metadata=about("the number of its partner in b (b's own numbering)"))
    mac: float = field(metadata=about("mass-weighted MAC of the pair, 0–1"))
    uncertain: bool = field(metadata=about("a weak pairing: MAC below uncertain_below"))
    frequency_a_hz: float
    frequency_b_hz: float
    shift_hz: float = field(metadata=about("f_b − f_a, Hz"))
    shift_percent: float = field(metadata=about("100 (f_b − f_a)/f_a, %"))
    damping_ratio_a: float | None = field(metadata=about("ζ of the mode's own damped root in a"))
    damping_ratio_b: float | None
    damping_ratio_change: float | None = field(metadata=about("ζ_b − ζ_a"))
    dominant_dof_a: str
    dominant_dof_b: str


@dataclass(frozen=True)
class ModalComparison(Result):
    """Elastic modes of two states paired by the mass-weighted MAC (Hungarian)."""

    modes_a: list[int] = field(metadata=about("numbers of a's elastic modes (rows of mac)"))
    modes_b: list[int] = field(metadata=about("numbers of b's elastic modes (columns of mac)"))
    mac: list[list[float]] = field(metadata=about("(modes_a × modes_b) mass-weighted MAC"))
    pairs: list[ModePair]
    uncertain_below: float = field(
        default=UNCERTAIN_MAC, metadata=about("pairs with a MAC below this are uncertain")
    )
    #: made by :mod:`.verdicts`
    verdict: str = field(default="", metadata=about("the comparison in one plain sentence"))
    action: str = field(default="", metadata=about("what to do about it"))


def compare_modal(
    a: Mapping[str, Any], b: Mapping[str, Any], M: np.ndarray[Any, Any]
) -> ModalComparison:
    """Compare two modal results (the modal JSON) of machines with the same DOFs: elastic
    modes paired by mass-weighted MAC, with frequency and damping-ratio changes (each
    mode's damping ratio is that of its own damped root, :func:`damped_partners`)."""
    ea = [m for m in a["modes"] if not m["rigid_body"]]
    eb = [m for m in b["modes"] if not m["rigid_body"]]
    va = np.array([m["shape"] for m in ea]).T
    vb = np.array([m["shape"] for m in eb]).T
    mac = mac_matrix(va, vb, M) if ea and eb else np.zeros((len(ea), len(eb)))
    da, db = damped_partners(a, M), damped_partners(b, M)
    pairs = []
    for i, j in pair_by_mac(mac):
        fa, fb = ea[i]["frequency_hz"], eb[j]["frequency_hz"]
        za = a["damped_modes"][da[i]]["damping_ratio"] if da[i] >= 0 else None
        zb = b["damped_modes"][db[j]]["damping_ratio"] if db[j] >= 0 else None
        pairs.append(
            ModePair(
                number=ea[i]["index"],
                mode_a=ea[i]["index"],
                mode_b=eb[j]["index"],
                mac=float(mac[i, j]),
                uncertain=bool(mac[i, j] < UNCERTAIN_MAC),
                frequency_a_hz=fa,
                frequency_b_hz=fb,
                shift_hz=fb - fa,
                shift_percent=100 * (fb - fa) / fa if fa else 0.0,
                damping_ratio_a=za,
                damping_ratio_b=zb,
                damping_ratio_change=None if za is None or zb is None else zb - za,
                dominant_dof_a=ea[i]["dominant_dof"],
                dominant_dof_b=eb[j]["dominant_dof"],
            )
        )
    return ModalComparison(
        modes_a=[m["index"] for m in ea],
        modes_b=[m["index"] for m in eb],
        mac=mac.tolist(),
        pairs=pairs,
        uncertain_below=UNCERTAIN_MAC,
        **comparison_verdict([p.to_dict() for p in pairs]),
    )


# ------------------------------------------------------------------------ identification


def default_groups(machine: Machine) -> dict[str, list[str]]:
    """Element groups by name stem: 'isolator-1..4' → 'isolator', 'rotor-bearing-2' →
    'rotor-bearing'; a name without a numbered suffix is its own group."""
    groups: dict[str, list[str]] = {}
    for e in machine.elements:
        stem = re.sub(r"[-_ ]?\d+$", "", e.name) or e.name
        groups.setdefault(stem, []).append(e.name)
    return groups


@dataclass(frozen=True)
class Measured:
    """Measured natural frequencies (Hz), optional damping ratios and mode shapes, at DOF
    labels (``shape_dofs``) or at measurement points and directions (``shape_points``,
    channels such as ``11+X``; ``observation`` then holds their rows of the point
    operator, one per channel, mapping the coordinates to the measured components)."""

    frequencies_hz: FloatArray
    damping_ratios: FloatArray | None = None
    shape_dofs: tuple[str, ...] = ()
    shapes: FloatArray | None = None  # (len(shape_dofs or shape_points), n_modes)
    #: relative σ of each frequency: one for all modes or one per mode
    frequency_error: float | Sequence[float] = DEFAULT_FREQUENCY_ERROR
    #: relative σ of each damping ratio: one for all modes or one per mode
    damping_error: float | Sequence[float] = DEFAULT_DAMPING_ERROR
    #: the 1 − MAC that noise alone leaves on each shape: one for all modes or one per mode
    mac_error: float | Sequence[float] = DEFAULT_MAC_ERROR
    shape_points: tuple[str, ...] = ()
    observation: FloatArray | None = None  # (len(shape_points), n_dof)

    def per_mode(self, key: str) -> FloatArray:
        """``frequency_error``, ``damping_error`` or ``mac_error`` as one value per mode."""
        v = np.asarray(getattr(self, key), dtype=float)
        n = len(self.frequencies_hz)
        if v.ndim == 0:
            return np.full(n, float(v))
        if v.shape != (n,):
            raise ModelError.single(f"measured.{key}", f"must have one value per frequency ({n})")
        return v

    def subset(self, keep: Sequence[int]) -> Measured:
        """The measured modes ``keep`` (indices) only, with their errors."""
        keep = list(keep)

        def err(key: str) -> float | list[float]:
            v = getattr(self, key)
            return v if np.ndim(v) == 0 else [float(x) for x in self.per_mode(key)[keep]]

        return dataclasses.replace(
            self,
            frequencies_hz=self.frequencies_hz[keep],
            damping_ratios=None if self.damping_ratios is None else self.damping_ratios[keep],
            shapes=None if self.shapes is None else self.shapes[:, keep],
            frequency_error=err("frequency_error"),
            damping_error=err("damping_error"),
            mac_error=err("mac_error"),
        )

    def observation_rows(self, machine: Machine) -> FloatArray:
        """The rows that take the coordinates q to the measured shape components."""
        if self.observation is not None:
            return self.observation
        rows = np.zeros((len(self.shape_dofs), machine.n_dof))
        for i, label in enumerate(self.shape_dofs):
            rows[i, machine.dof_index(label)] = 1.0
        return rows

    @classmethod
    def from_dict(cls, data: Any, machine: Machine, path: str = "measured") -> Measured:
        """Validate ``{"frequencies_hz": [...], "damping_ratios"?, "shape_dofs"? or
        "shape_points"? (channels ``<node><±X|Y|Z>`` at the machine's measurement points),
        "mode_shapes"? (one list per mode), "frequency_error"?, "damping_error"?,
        "mac_error"?}``; each error is one number for all modes or a list, one per mode."""
        issues: list[Issue] = []
        if not isinstance(data, Mapping):
            raise ModelError.single(path, "must be an object with frequencies_hz")
        issues += [Issue(f"{path}.{k}", "unknown field") for k in data if k not in _MEASURED_KEYS]
        freq = _numbers(data, "frequencies_hz", True, path, issues)
        if "frequencies_hz" not in data:
            issues.append(Issue(f"{path}.frequencies_hz", "required"))
        zeta = _numbers(data, "damping_ratios", False, path, issues)
        if freq is not None and zeta is not None and len(zeta) != len(freq):
            issues.append(Issue(f"{path}.damping_ratios", "must have one value per frequency"))
        dofs, points, observation = _measured_dofs(data, machine, path, issues)
        shapes = _mode_shapes(data.get("mode_shapes"), freq, dofs, path, issues)
        n_modes = None if freq is None else len(data["frequencies_hz"])
        errors = {
            key: _error_value(data.get(key, default), default, n_modes, f"{path}.{key}", issues)
            for key, default in (
                ("frequency_error", DEFAULT_FREQUENCY_ERROR),
                ("damping_error", DEFAULT_DAMPING_ERROR),
                ("mac_error", DEFAULT_MAC_ERROR),
            )
        }
        if issues:
            raise ModelError(issues)
        assert freq is not None
        return cls(
            freq,
            zeta,
            () if points else dofs,
            shapes,
            errors["frequency_error"],
            errors["damping_error"],
            errors["mac_error"],
            points,
            observation,
        )


#: The fields of a measured document (:meth:`Measured.from_dict`).
_MEASURED_KEYS = frozenset(
    {
        "frequencies_hz",
        "damping_ratios",
        "shape_dofs",
        "shape_points",
        "mode_shapes",
        "frequency_error",
        "damping_error",
        "mac_error",
        "note",
    }
)


def _numbers(
    data: Mapping[str, Any], key: str, positive: bool, path: str, issues: list[Issue]
) -> FloatArray | None:
    """``data[key]`` as a non-empty list of finite numbers (> 0 if ``positive``, else ≥ 0);
    None if absent or wrong, problems added to ``issues``."""
    raw = data.get(key)
    if raw is None:
        return None
    if not isinstance(raw, list) or not raw:
        issues.append(Issue(f"{path}.{key}", "must be a non-empty list of numbers"))
        return None
    out = []
    for i, v in enumerate(raw):
        ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or (positive and v <= 0) or v < 0:
            rule = "must be a finite number" + (" > 0" if positive else " ≥ 0")
            issues.append(Issue(f"{path}.{key}[{i}]", rule))
        else:
            out.append(float(v))
    return np.array(out)


def _measured_dofs(
    data: Mapping[str, Any], machine: Machine, path: str, issues: list[Issue]
) -> tuple[tuple[str, ...], tuple[str, ...], FloatArray | None]:
    """The shape components of a measured document: its ``shape_dofs`` (DOF labels) or its
    ``shape_points`` (channels) with their observation rows; problems added to ``issues``."""
    dofs = tuple(data.get("shape_dofs") or ())
    for i, label in enumerate(dofs):
        try:
            machine.dof_index(str(label))
        except KeyError:
            issues.append(Issue(f"{path}.shape_dofs[{i}]", f"unknown DOF label {label!r}"))
    points, observation = _shape_points(data.get("shape_points"), machine, path, issues)
    if points and dofs:
        issues.append(Issue(f"{path}.shape_points", "give shape_dofs or shape_points, not both"))
    return dofs or points, points, observation


def _mode_shapes(
    rows: Any, freq: FloatArray | None, dofs: Sequence[Any], path: str, issues: list[Issue]
) -> FloatArray | None:
    """``mode_shapes`` (one list per frequency, one value per shape component) as a
    (component, mode) array; None if absent or wrong, problems added to ``issues``."""
    if rows is None:
        return None
    ok = (
        isinstance(rows, list)
        and freq is not None
        and len(rows) == len(freq)
        and all(isinstance(r, list) and len(r) == len(dofs) for r in rows)
    )
    if not ok or not dofs:
        issues.append(
            Issue(
                f"{path}.mode_shapes",
                "one list per frequency, one value per shape_dofs (or shape_points) entry",
            )
        )
        return None
    shapes = np.array(rows, dtype=float).T
    if not np.isfinite(shapes).all():
        issues.append(Issue(f"{path}.mode_shapes", "must be finite numbers"))
    return shapes


def _error_value(
    raw: Any, default: float, n_modes: int | None, path: str, issues: list[Issue]
) -> float | list[float]:
    """A measurement error: a number in (0, 1), or a list of them, one per mode; problems
    are added to ``issues`` (the default is returned then)."""

    def ok(v: Any) -> bool:
        return not isinstance(v, bool) and isinstance(v, int | float) and 0 < v < 1

    if isinstance(raw, list):
        if n_modes is not None and len(raw) != n_modes:
            issues.append(
                Issue(path, f"must have one value per frequency ({n_modes}), got {len(raw)}")
            )
            return default
        bad = [i for i, v in enumerate(raw) if not ok(v)]
        for i in bad:
            issues.append(Issue(f"{path}[{i}]", "must be a relative error between 0 and 1"))
        return default if bad or not raw else [float(v) for v in raw]
    if not ok(raw):
        issues.append(
            Issue(path, "must be a relative error between 0 and 1, or a list of them per mode")
        )
        return default
    return float(raw)


def _shape_points(
    raw: Any, machine: Machine, path: str, issues: list[Issue]
) -> tuple[tuple[str, ...], FloatArray | None]:
    """Channels ``<node><±X|Y|Z>`` at the machine's measurement points and their rows of
    the point operator; problems are added to ``issues``."""
    if raw is None:
        return (), None
    if not isinstance(raw, list) or not raw:
        issues.append(Issue(f"{path}.shape_points", "must be a non-empty list of channels"))
        return (), None
    nodes = {p.node for p in machine.measurement_points}
    channels: list[Channel] = []
    for i, text in enumerate(raw):
        ch = parse_channel(text) if isinstance(text, str) else None
        if ch is None:
            issues.append(
                Issue(
                    f"{path}.shape_points[{i}]", "must be a channel such as '11+X' (node, ±X/Y/Z)"
                )
            )
        elif ch.node not in nodes:
            issues.append(
                Issue(f"{path}.shape_points[{i}]", f"node {ch.node} is not a measurement point")
            )
        else:
            channels.append(ch)
    if len(channels) != len(raw):
        return (), None
    rows = channel_rows(machine, machine.measurement_points, channels)
    return tuple(str(c) for c in channels), rows


@dataclass
class _State:
    """The model at log-factors x: scaled residuals r, their Jacobian J (∂r/∂x), and which
    model mode (elastic index) each measured mode is paired with."""

    r: FloatArray
    J: FloatArray
    idx: list[int]
    f: FloatArray
    lam: FloatArray
    V: FloatArray
    #: the damping ratio of each elastic mode's own damped root (NaN: none), when fitted
    zeta: FloatArray | None = None

    @property
    def cost(self) -> float:
        return 0.5 * float(self.r @ self.r)


@dataclass
class _Fit:
    x: FloatArray
    cost: float
    J: FloatArray


@dataclass
class _Profile:
    """A profile likelihood over one log-factor: the best cost with it fixed at each t."""

    t: list[float]
    cost: list[float]
    x: list[FloatArray]
    low: float
    high: float
    second_basin: bool
    alone_max: float  # largest cost rise moving this factor alone over the whole range


class _Problem:
    """Measured data against the model linear in the factors, parameterised by x = ln θ
    (stiffness factors, then damping factors when fitted); analytic sensitivities."""

    def __init__(
        self,
        machine: Machine,
        groups: Mapping[str, Sequence[str]],
        measured: Measured,
        fit_damping: bool,
    ) -> None:
        mats = assemble(machine, sparse=False)
        self.M, self.C0, self.B0 = mats.M, mats.C, mats.B
        self.Cg: list[FloatArray] = []
        self.Bg: list[FloatArray] = []
        all_names = [e.name for e in machine.elements]
        for names in groups.values():
            only = {n: {"stiffness": 0.0, "damping": 0.0} for n in all_names if n not in names}
            part = assemble(apply_condition(machine, only), sparse=False)
            self.Cg.append(part.C)
            self.Bg.append(part.B)
        # every evaluation is an SVD of the stiffness factor with each row's k scaled by
        # its group's factor, C(θ) = C₀ + Σ (θ_g − 1) C_g, so rigid modes are the nullity of
        # C(θ) as in the modal analysis (app.dynamics.modal), never a fraction of ω²max
        self.operator = mats.operator
        index = {e.name: i for i, e in enumerate(machine.elements)}
        self.row_groups = np.zeros((len(groups), self.operator.n_rows))
        for g, names in enumerate(groups.values()):
            for name in names:
                # every row of the element: x, y, z and a bushing's rotations
                self.row_groups[g, self.operator.row_element == index[name]] = 1.0
        self.Cs = np.stack(self.Cg)  # (g, n, n)
        self.n_g = len(self.Cg)
        self.fit_damping = fit_damping
        self.n_par = self.n_g * (2 if fit_damping else 1)
        self.measured = measured
        self.fx = measured.frequencies_hz
        self.ef = measured.per_mode("frequency_error")  # relative σ per mode
        self.sigma_f = self.ef * self.fx
        self.sigma_z = (
            measured.per_mode("damping_error") * np.maximum(measured.damping_ratios, 1e-3)
            if measured.damping_ratios is not None
            else None
        )
        self.mac_error = measured.per_mode("mac_error")
        # damping ratios are fitted in ln ζ with σ = damping_error (relative): scaling
        # ζ − ζₓ by the measured, noisy ζₓ would weigh the poles measured low the most
        self.ez = measured.per_mode("damping_error")
        self.lzx = (
            np.log(np.maximum(measured.damping_ratios, 1e-3))
            if measured.damping_ratios is not None
            else None
        )
        self.P = measured.observation_rows(machine)  # (n_s, n): q → measured components
        self.n_s = self.P.shape[0]
        if measured.shapes is not None:
            norms = np.linalg.norm(measured.shapes, axis=0)
            self.xs = measured.shapes / np.where(norms > 0, norms, 1.0)
            # mac_error is the 1 − MAC that noise alone leaves on a perfect model: isotropic
            # noise of this σ per component (relative to the shape's norm) leaves that much
            self.sigma_s = np.sqrt(self.mac_error / max(self.n_s - 1, 1))
        self.bounds = (math.log(FACTOR_BOUNDS[0]), math.log(FACTOR_BOUNDS[1]))
        self.evaluations = 0
        self._cache: dict[bytes, _State] = {}
        self._frozen: list[int] = []

    @property
    def n_obs(self) -> int:
        """Independent data: frequencies, damping ratios, n_s − 1 per measured shape."""
        n = len(self.fx) + (len(self.fx) if self.fit_damping else 0)
        if self.measured.shapes is not None:
            n += self.measured.shapes.shape[1] * max(self.n_s - 1, 0)
        return n

    def factors(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        theta = np.exp(x[: self.n_g])
        phi = np.exp(x[self.n_g :]) if self.fit_damping else np.ones(self.n_g)
        return theta, phi

    def undamped(self, theta: FloatArray) -> tuple[FloatArray, FloatArray, Any]:
        """All ω² (ascending), mass-normalised shapes and the rigid-body mask."""
        self.evaluations += 1
        scale = 1.0 + (theta - 1.0) @ self.row_groups
        op = dataclasses.replace(self.operator, k=self.operator.k * np.maximum(scale, 0.0))
        omega, V, rigid = dense_undamped_modes(op)
        return omega**2, V, rigid

    def pairing(
        self, f_model: FloatArray, V_dofs: FloatArray | None, zeta: FloatArray | None = None
    ) -> list[int]:
        """One-to-one assignment of measured to model modes (elastic, in columns) on the χ²
        each pair would add: (ln f/f_x / frequency_error)² (strictly convex), plus
        (ln ζ/ζ_x / damping_error)² when damping is fitted (f and ζ then of the damped roots, NaN:
        a mode without a root), plus (n_s − 1)(1 − MAC)/mac_error with shapes."""
        cost = frequency_cost(np.nan_to_num(f_model, nan=1.0), self.fx) / self.ef[:, None] ** 2
        if zeta is not None and self.lzx is not None:
            lz = np.log(np.maximum(np.nan_to_num(zeta, nan=1.0), 1e-6))
            cost = cost + ((lz[None, :] - self.lzx[:, None]) / self.ez[:, None]) ** 2
            cost = np.where(np.isnan(zeta)[None, :], 1e30, cost)
        if self.measured.shapes is not None and V_dofs is not None:
            mac = mac_matrix(self.measured.shapes, V_dofs)
            cost = cost + max(self.n_s - 1, 1) * (1.0 - mac) / self.mac_error[:, None]
        return _assign(cost)

    def state(self, x: FloatArray) -> _State:
        key = np.asarray(x, float).tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        if len(self._cache) > 256:
            self._cache.clear()
        out = self._evaluate(np.asarray(x, float))
        self._cache[key] = out
        return out

    def _evaluate(self, x: FloatArray) -> _State:
        theta, phi = self.factors(x)
        lam_all, V_all, rigid = self.undamped(theta)
        el = np.flatnonzero(~rigid)
        lam, V = lam_all[el], V_all[:, el]
        w = np.sqrt(lam)
        shapes = self.measured.shapes is not None
        V_dofs = self.P @ V if shapes else None
        rows: list[FloatArray] = []
        jrows: list[FloatArray] = []
        n_g = self.n_g
        if self.fit_damping:
            B = self.B0 + sum(
                ((q - 1.0) * b for q, b in zip(phi, self.Bg, strict=True)), np.zeros_like(self.B0)
            )
            p_all, wn_all, U = exact_dense(B, lam_all, V_all, rigid)
            own = np.array(pair_damped(V, U, self.M, w, wn_all))
            # measured poles are paired with the model's damped roots, on |p| and ζ (and the
            # shapes): two close modes can have their |p| in the reverse order of their ω
            has = own >= 0
            f_root = np.where(has, wn_all[np.maximum(own, 0)] / (2 * np.pi), np.nan)
            z_root = np.where(has, -p_all[np.maximum(own, 0)].real / wn_all[np.maximum(own, 0)],
                              np.nan)  # fmt: skip
            idx = self.pairing(f_root, V_dofs, z_root)
            if min(idx) < 0 or not has[idx].all():
                raise ModelError.single("measured", "a measured mode has no damped model root")
            jj = own[idx]
            n_m = len(idx)
            p, u = p_all[jj], U[:, jj]
            # ∂p = −uᵀ(p ∂B + ∂C)u / uᵀ(2pM + B)u (left = right eigenvector, symmetric)
            den = 2 * p * _quad(u, self.M) + np.einsum("ij,ik,kj->j", u, B, u)
            dp = np.zeros((n_m, self.n_par), complex)
            for g in range(n_g):
                dp[:, g] = -theta[g] * _quad(u, self.Cg[g]) / den
                dp[:, n_g + g] = -phi[g] * p * _quad(u, self.Bg[g]) / den
            a = np.abs(p)
            da = np.real(np.conj(p)[:, None] * dp) / a[:, None]
            f = a / (2 * np.pi)
            Jf = da / (2 * np.pi)
            zeta = -p.real / a
            dz = -dp.real / a[:, None] + (p.real / a**2)[:, None] * da
        else:
            idx = self.pairing(w / (2 * np.pi), V_dofs)
            Vp, wp = V[:, idx], w[idx]
            # ∂(ω²)/∂ln θ_g = θ_g vᵀ C_g v
            dlam = theta[None, :] * (Vp[None] * (self.Cs @ Vp)).sum(axis=1).T
            f = wp / (2 * np.pi)
            Jf = dlam / (2 * wp[:, None] * 2 * np.pi)
        rows.append((f - self.fx) / self.sigma_f)
        jrows.append(Jf / self.sigma_f[:, None])
        if self.fit_damping:
            assert self.lzx is not None
            zm = np.maximum(zeta, 1e-6)
            rows.append((np.log(zm) - self.lzx) / self.ez)
            jrows.append(dz / (zm * self.ez)[:, None])
        if shapes:
            r_s, J_s = self._shape_terms(theta, lam_all, V_all, el[idx])
            rows.append(r_s)
            jrows.append(J_s)
        z_all = z_root if self.fit_damping else None
        return _State(np.concatenate(rows), np.vstack(jrows), idx, f, lam, V, z_all)

    def _shape_terms(
        self, theta: FloatArray, lam_all: FloatArray, V_all: FloatArray, modes: Any
    ) -> tuple[FloatArray, FloatArray]:
        """Residual of each measured shape off the model shape at the measured DOFs,
        (x̂ − P_w x̂)/σ (so Σr² = (1 − MAC)/σ²), and its derivative from the modal expansion
        ∂v_r = Σ_{s≠r} v_s (v_sᵀ ∂C v_r)/(λ_r − λ_s) (complete basis, M constant)."""
        n_m = len(modes)
        W = self.P @ V_all[:, modes]  # (n_s, n_m)
        a = np.einsum("ij,ij->j", W, self.xs)
        b = np.einsum("ij,ij->j", W, W)
        r = (self.xs - W * (a / b)) / self.sigma_s
        gap = lam_all[modes][None, :] - lam_all[:, None]  # (s, r): λ_r − λ_s
        near = np.abs(gap) <= 1e-12 * max(float(np.max(np.abs(lam_all))), 1e-300)
        inv_gap = np.where(near, 0.0, 1.0 / np.where(near, 1.0, gap))
        J = np.zeros((self.n_s * n_m, self.n_par))
        Vd = self.P @ V_all
        for g in range(self.n_g):
            G = V_all.T @ self.Cg[g] @ V_all[:, modes]  # (s, r)
            dW = Vd @ (theta[g] * G * inv_gap)
            da = np.einsum("ij,ij->j", dW, self.xs)
            db = 2 * np.einsum("ij,ij->j", W, dW)
            dP = dW * (a / b) + W * (da / b) - W * (a * db / b**2)
            J[:, g] = (-dP / self.sigma_s).T.ravel()
        return r.T.ravel(), J

    def fit(self, x0: FloatArray, fixed: Sequence[int] = (), jacobian: str = "analytic") -> _Fit:
        """Bounded least squares from x0; the ``fixed`` log-factors stay at x0."""
        from scipy.optimize import least_squares

        free = [k for k in range(self.n_par) if k not in fixed]
        lo, hi = self.bounds
        x0 = np.clip(np.asarray(x0, float), lo, hi)

        def full(z: FloatArray) -> FloatArray:
            x = x0.copy()
            x[free] = z
            return x

        if not free:
            st = self.state(x0)
            return _Fit(x0, st.cost, st.J)
        sol = least_squares(
            lambda z: self.state(full(z)).r,
            x0[free],
            jac=(lambda z: self.state(full(z)).J[:, free]) if jacobian == "analytic" else "2-point",
            bounds=(lo, hi),
            method="trf",
            # a profile point needs its cost to ~1e-5 of the χ² threshold, not more
            **({"ftol": 1e-6, "xtol": 1e-6, "gtol": 1e-6} if fixed else {}),
        )
        x = full(np.asarray(sol.x))
        st = self.state(x)
        return _Fit(x, st.cost, st.J)

    def alone(self, k: int, best: _Fit, n_grid: int) -> tuple[list[float], list[float]]:
        """The cost with log-factor k alone moved over the whole range (the others at best)."""
        lo, hi = self.bounds
        grid = sorted(set(np.linspace(lo, hi, n_grid).tolist()) | {float(best.x[k])})
        cost = []
        for tv in grid:
            x = best.x.copy()
            x[k] = tv
            cost.append(self.state(x).cost)
        return grid, cost

    def untouched(self, k: int, best: _Fit, threshold: float, n_grid: int) -> _Profile:
        """The profile of a factor the data do not move: flat over the range, not re-fitted."""
        t, cost = self.alone(k, best, n_grid)
        lo, hi = self.bounds
        rise = max(cost) - best.cost
        return _Profile(t, cost, [best.x.copy() for _ in t], lo, hi, False, rise)

    def profile(
        self, k: int, best: _Fit, threshold: float, n_grid: int, frozen: Sequence[int] = ()
    ) -> _Profile:
        """Profile likelihood of log-factor k over the whole search range: re-fit the others
        (except the ``frozen`` ones, which the data do not move) at each grid value
        (continued from the neighbour and restarted from the best fit, the better kept),
        then the edges where it crosses best + threshold by root finding."""
        self._frozen = [j for j in frozen if j != k]
        lo, hi = self.bounds
        xk = float(best.x[k])
        grid = sorted(set(np.linspace(lo, hi, n_grid).tolist()) | {xk, 0.0})
        at = grid.index(xk)
        fits = self._grid_fits(k, grid, at, best, threshold)
        t = grid
        cost = [fits[i].cost for i in range(len(grid))]
        xs = [fits[i].x for i in range(len(grid))]
        limit = best.cost + threshold
        # the local (quadratic) prediction of the half-width narrows the bracket first
        J = best.J
        width = math.sqrt(2 * threshold * max(float(np.linalg.pinv(J.T @ J)[k, k]), 0.0))

        def edge(i_in: int, i_out: int) -> float:
            return self._edge(k, t[i_in], t[i_out], fits[i_in], best, limit, width)

        i = at
        while i + 1 < len(t) and cost[i + 1] <= limit:
            i += 1
        high = hi if i + 1 == len(t) else edge(i, i + 1)
        i_hi = i
        i = at
        while i - 1 >= 0 and cost[i - 1] <= limit:
            i -= 1
        low = lo if i == 0 else edge(i, i - 1)
        i_lo = i
        others = [j for j, c in enumerate(cost) if c <= limit and (j < i_lo or j > i_hi)]
        second = bool(others)
        if second:  # the interval is the hull of every range that fits, to the next grid point
            low = min(low, t[max(min(others) - 1, 0)])
            high = max(high, t[min(max(others) + 1, len(t) - 1)])
        alone = max(self.alone(k, best, n_grid)[1]) - best.cost
        return _Profile(t, cost, xs, low, high, second, alone)

    def _grid_fits(
        self, k: int, grid: Sequence[float], at: int, best: _Fit, threshold: float
    ) -> dict[int, _Fit]:
        """The fit at each grid value of log-factor k, continued outwards both ways from
        the best fit (at index ``at``)."""
        fits: dict[int, _Fit] = {at: best}
        for direction in (1, -1):
            prev = best
            i = at + direction
            while 0 <= i < len(grid):
                fits[i] = prev = self._fixed_fit(k, grid[i], prev, best, threshold)
                i += direction
        return fits

    def _edge(
        self, k: int, a: float, b: float, start: _Fit, best: _Fit, limit: float, width: float
    ) -> float:
        """Where the profile of log-factor k crosses ``limit`` between grid values ``a``
        (inside, fitted as ``start``) and ``b`` (outside), by root finding; the bracket is
        first narrowed about the local prediction, best ± ``width``."""

        from scipy.optimize import brentq

        def g(tv: float) -> float:
            return self._fixed_fit(k, tv, start, best, None).cost - limit

        s = 1.0 if b > a else -1.0
        e = float(best.x[k]) + s * width
        if width > 0 and (e - a) * s > 0 and (b - e) * s > 0:
            inside = g(e) <= 0
            e2 = e + s * (0.15 if inside else -0.15) * width
            if (e2 - a) * s > 0 and (b - e2) * s > 0 and (g(e2) <= 0) != inside:
                a, b = (e, e2) if inside else (e2, e)
            elif inside:
                a = e
            else:
                b = e
        return float(brentq(g, a, b, xtol=max(2e-3 * width, 1e-7)))

    def _fixed_fit(self, k: int, tv: float, prev: _Fit, best: _Fit, limit: float | None) -> _Fit:
        """The fit with log-factor k at tv: continued from ``prev``; on the grid (``limit``
        given), where that rises out of the interval, also restarted from the best fit when
        pushed against a bound, and at the baseline value (tv = 0) from the baseline: the
        continuation can stay in a basin that is not the profile's minimum (e.g. a spurious
        one at a soft bearing), and the next grid points continue from the better one."""
        fixed = [k, *self._frozen]

        def from_(x_start: FloatArray) -> _Fit:
            x0 = x_start.copy()
            x0[self._frozen] = best.x[self._frozen]
            x0[k] = tv
            return self.fit(x0, fixed=fixed)

        out = from_(prev.x)
        if limit is None or out.cost <= best.cost + limit:
            return out
        lo, hi = self.bounds
        free = np.delete(out.x, fixed)
        starts = []
        if np.any((free <= lo + 1e-6) | (free >= hi - 1e-6)):  # pushed against a bound
            starts.append(best.x)
        if tv == 0.0:  # at the baseline value: the others from baseline too
            starts.append(np.zeros(self.n_par))
        for x_start in starts:
            trial = from_(x_start)
            if trial.cost < out.cost:
                out = trial
        return out


def _pairing_change(prob: _Problem, ref: _State, st: _State) -> list[str]:
    """How the pairing at ``st`` differs from that at ``ref``, in words (empty: not at all):
    each measured mode paired with another model mode (modes tracked by mass-weighted MAC;
    two modes count as different only where ``ref`` tells them apart beyond twice the
    stated errors, in frequency or damping ratio), and each unpaired model mode that moved
    into or out of the measured band (its frequencies ± twice their errors) when only
    frequencies (and damping) are measured: any pole could then be that mode. With
    measured shapes the MAC tells an unmeasured mode from the measured ones, and only
    pairing changes count."""
    track = _assign(-mac_matrix(st.V, ref.V, prob.M))  # st's mode → ref's mode
    f_ref = np.sqrt(ref.lam) / (2 * np.pi)
    out: list[str] = []
    for i, (a, j) in enumerate(zip(ref.idx, st.idx, strict=True)):
        b = track[j]
        if b == a:
            continue
        apart = b < 0 or abs(math.log(f_ref[b] / f_ref[a])) > 2 * prob.ef[i]
        if not apart and ref.zeta is not None and prob.sigma_z is not None:
            apart = bool(abs(ref.zeta[b] - ref.zeta[a]) > 2 * prob.sigma_z[i])
        if apart:
            other = "no model mode" if b < 0 else f"the model mode at {f_ref[b]:.2f} Hz"
            out.append(
                f"the measured mode at {prob.fx[i]:.2f} Hz pairs with {other} instead of the "
                f"one at {f_ref[a]:.2f} Hz"
            )
    lo_b = float(np.min(prob.fx * (1 - 2 * prob.ef)))
    hi_b = float(np.max(prob.fx * (1 + 2 * prob.ef)))

    def unpaired_in_band(state: _State) -> int:
        f = np.sqrt(state.lam) / (2 * np.pi)
        inside = (f >= lo_b) & (f <= hi_b)
        inside[state.idx] = False
        return int(np.count_nonzero(inside))

    n_ref, n_st = unpaired_in_band(ref), unpaired_in_band(st)
    if n_st != n_ref and prob.measured.shapes is None:
        went = "into" if n_st > n_ref else "out of"
        out.append(
            f"{abs(n_st - n_ref)} unmeasured model mode(s) move {went} the measured band "
            f"({lo_b:.1f}–{hi_b:.1f} Hz)"
        )
    return out


def _alternatives(
    prob: _Problem, best: _Fit, candidates: Sequence[tuple[FloatArray, float]]
) -> list[tuple[FloatArray, list[str]]]:
    """The candidate fits (log-factors, cost) that pair the measured modes otherwise than
    the best fit yet fit well enough, each with how its pairing differs. One that differs
    in q ways is a plausible alternative when its cost is within ½χ²_{q+1}(0.95) of the
    best (the factor plus q discrete choices of which model mode a pole is), or when the
    χ² test would accept it on its own (p ≥ FIT_P_MIN): a pairing with fewer modes doing
    the work can fit worse than the best and still be the truth."""
    ref = prob.state(best.x)
    dof = prob.n_obs - prob.n_par
    accept = 0.5 * float(chdtri(dof, FIT_P_MIN)) if dof > 0 else -math.inf
    out: list[tuple[FloatArray, list[str]]] = []
    for xv, cost in candidates:
        change = _pairing_change(prob, ref, prob.state(xv))
        limit = best.cost + 0.5 * _chi2_ppf(INTERVAL_LEVEL, len(change) + 1)
        if change and cost <= max(limit, accept):
            out.append((xv, change))
    return out


def _repairing(
    prob: _Problem,
    best: _Fit,
    pr: _Profile,
    k: int,
    alternatives: Sequence[tuple[FloatArray, list[str]]],
    frozen: Sequence[int],
) -> tuple[list[str], float, float]:
    """Where log-factor k's interval spans a change of pairing: the changes in words and
    the interval widened to take in every plausible alternative pairing's value of it
    (:func:`_alternatives`). Inside the interval any change counts: at the profile's grid
    points and at its two edges (re-fitted there, the ``frozen`` factors kept)."""
    ref = prob.state(best.x)
    low, high = pr.low, pr.high
    found: list[str] = []

    def add(words: Sequence[str]) -> None:
        found.extend(w for w in words if w not in found)

    for tv, xv in zip(pr.t, pr.x, strict=True):
        if low <= tv <= high:
            add(_pairing_change(prob, ref, prob.state(xv)))
    if k not in frozen:
        prob._frozen = [j for j in frozen if j != k]
        for tv in (pr.low, pr.high):
            add(_pairing_change(prob, ref, prob.state(prob._fixed_fit(k, tv, best, best, None).x)))
    for xv, words in alternatives:
        if not low <= xv[k] <= high:
            add(words)
            low, high = min(low, float(xv[k])), max(high, float(xv[k]))
    return found, low, high


#: The local fits start from the baseline and from each group alone at these stiffness
#: factors: a group that lost most of its stiffness moves its modes among others, where a
#: local fit from the baseline stops at another pairing.
START_LEVELS = (0.6, 0.25, 0.08)
#: The profile grid: points over ln(0.02)…ln(5) (a step of ×1.6).
PROFILE_POINTS = 12
#: Confidence of the profile intervals. They are simultaneous: the threshold is
#: ½χ²_p(0.95) in cost units for p fitted factors, so the box of all p intervals covers the
#: truth with at least 95 % together (the projection of the joint likelihood region), not
#: each factor's alone. One factor's interval therefore covers more than 95 % on its own.
INTERVAL_LEVEL = 0.95
#: A final cost whose χ² tail probability is below this rejects the fit.
FIT_P_MIN = 1e-3
#: σ is stated only where ±zσ (z² = χ²_p(0.95), the intervals' own scale) agrees with the
#: profile interval to this fraction, and only in a regular fit (:func:`regular_fit`).
LINEAR_TOL = 0.3
#: Why no factor of a fit the χ² test rejects is identifiable.
REJECTED_REASON = (
    "the model does not fit these data within the stated errors (χ² test), so no factor "
    "is a confident answer"
)
#: A measured mode shape whose MAC (at the measured DOFs or channels) with every mode of
#: the baseline model is below this is "not matched": it is no mode of this model (a mode
#: of the foundation or of an attached part, a noise pole, a sensor fault) and is neither
#: paired nor fitted. Two random shapes at six DOFs have a MAC of 1/6 on average; a mode of
#: the model whose element factors changed keeps a MAC well above 0.5 with its old self.
NOT_MATCHED_MAC = 0.5


#: the status of an identified factor
Status = Literal["identifiable", "not identifiable", "not determined", "at bound"]


@dataclass(frozen=True)
class GroupResult(Result):
    """One element group's identified factors (× the definition's): the factor, σ where
    the fit is linear there and regular (:func:`regular_fit`; else None), the 95 %
    profile-likelihood interval and the status; damping likewise when fitted (else None,
    and left out of the document)."""

    group: str
    elements: list[str]
    stiffness_factor: float = field(metadata=about("identified factor, × the definition's"))
    stiffness_std: float | None = field(
        metadata=about(
            "σ where the fit is linear there and every factor the data move is identifiable"
        )
    )
    stiffness_interval: list[float] = field(metadata=about("95 % profile-likelihood interval"))
    stiffness_status: Status
    damping_factor: float | None = None
    damping_std: float | None = None
    damping_interval: list[float] | None = None
    damping_status: Status | None = None
    verdict: str = field(default="", metadata=about("the group's result in words"))
    confounded_with: list[str] = field(
        default_factory=list, metadata=about("groups the data cannot tell it apart from")
    )
    stiffness_reason: str = field(
        default="", metadata=about("why the stiffness factor is no confident answer ('': it is)")
    )
    damping_reason: str | None = field(
        default=None,
        metadata=about("why the damping factor is no confident answer ('': it is)"),
    )
    #: made by :mod:`.verdicts`
    plain: str = field(default="", metadata=about("the group's state in plain words"))
    action: str = field(default="", metadata=about("what to do about the group"))

    OPTIONAL_KEYS: ClassVar[tuple[str, ...]] = (
        "damping_factor",
        "damping_std",
        "damping_interval",
        "damping_status",
        "damping_reason",
    )

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        if self.damping_status is None:  # damping not fitted
            for key in self.OPTIONAL_KEYS:
                del out[key]
        return out


@dataclass(frozen=True)
class GoodnessOfFit(Result):
    """χ² of the final fit for dof degrees of freedom, its tail probability (None: no
    redundant data) and whether it is consistent with the stated errors, in words too."""

    chi2: float
    dof: int
    p_value: float | None
    acceptable: bool
    text: str
    worst_hz: list[float] = field(
        default_factory=list,
        metadata=about("a rejected fit: the measured modes (Hz) with the largest shares of χ²"),
    )


@dataclass(frozen=True)
class Residual(Result):
    """A measured mode (Hz) against the identified model's and the baseline's frequency
    (Hz) of the same mode; residual, %."""

    measured_hz: float
    model_hz: float = field(metadata=about("the identified model's frequency of this mode, Hz"))
    baseline_hz: float = field(metadata=about("the baseline's frequency of the same shape, Hz"))
    number: int = field(metadata=about(f"{NUMBER}; the baseline's number of this mode"))
    model_mode: int = field(metadata=about("its position in the identified model's modes"))
    residual_percent: float
    chi2: float = field(
        default=0.0, metadata=about("this mode's share of χ² (frequency, damping, shape)")
    )


@dataclass(frozen=True)
class NotMatched(Result):
    """A measured mode (Hz) whose shape matches no model mode: its best MAC is below
    :data:`NOT_MATCHED_MAC`; it is neither paired nor fitted."""

    measured_hz: float
    best_mac: float = field(metadata=about("its shape's best MAC with any model mode"))


@dataclass(frozen=True)
class IdentificationReport(Result):
    """The identification report (see docs/numerics.md, Technical state)."""

    groups: list[GroupResult]
    identifiable: bool
    condition_number: float | None
    confounded: list[list[str]]
    goodness_of_fit: GoodnessOfFit
    at_bound: list[str]
    not_determined: list[str]
    measure_next: list[str] = field(metadata=about("what to measure next, in plain words"))
    residuals: list[Residual]
    rms_residual_percent: float
    cost: float
    evaluations: int
    method: str
    frequency_error: float | list[float] = field(
        metadata=about("relative σ of the frequencies: one for all modes or one per mode")
    )
    damping_fitted: bool
    condition: dict[str, dict[str, float]] = field(
        metadata=about(
            "the identified state as a snapshot condition {element: {stiffness, damping}}"
        )
    )
    not_matched: list[NotMatched] = field(
        default_factory=list,
        metadata=about(
            "measured modes whose shapes match no model mode (MAC below "
            f"{NOT_MATCHED_MAC:g} with every one): neither paired nor fitted"
        ),
    )
    #: made by :mod:`.verdicts`
    verdict: str = field(default="", metadata=about("the identification in plain words"))
    action: str = field(default="", metadata=about("the recommended action"))

    def confident_groups(self) -> list[GroupResult]:
        """The groups whose stiffness is a confident answer (:func:`confident`)."""
        ok = self.goodness_of_fit.acceptable
        return [g for g in self.groups if confident(ok, g.stiffness_status)]


def identify(
    machine: Machine,
    measured: Measured,
    groups: Mapping[str, Sequence[str]] | None = None,
    *,
    damping: bool | None = None,
    jacobian: str = "analytic",
    progress: Progress | None = None,
) -> IdentificationReport:
    """Fit stiffness (and, with measured damping ratios, damping) factors per element group
    to measured data; the report (see docs/numerics.md, Technical state). ``progress`` is
    told each start of the local fits (the first half) and each round of profiles (the
    second)."""
    groups = dict(groups) if groups else default_groups(machine)
    fit_damping = _checked_request(machine, groups, measured, damping, jacobian)
    prob, measured, not_matched = _matched_problem(machine, groups, measured, fit_damping)
    base = prob.state(np.zeros(prob.n_par))
    f0 = np.sqrt(base.lam) / (2 * np.pi)
    if len(prob.fx) > len(f0):
        raise ModelError.single(
            "measured.frequencies_hz",
            f"{len(prob.fx)} frequencies but the model has {len(f0)} modes",
        )
    fits = _local_fits(prob, jacobian, progress)
    threshold = joint_threshold(prob.n_par)
    best, profiles = _profiled(prob, min(fits, key=lambda s: s.cost), threshold, jacobian, progress)
    cond, std_ln = _spread(best.J)
    param_names = [f"{g}.stiffness" for g in groups] + (
        [f"{g}.damping" for g in groups] if fit_damping else []
    )
    chi2_value, dof, p_value, fit_ok = _chi2_test(prob, best)
    params, confounded, profiles = _parameters(
        prob, best, fits, profiles, threshold, fit_ok, std_ln, param_names
    )
    final = prob.state(best.x)
    theta, phi = prob.factors(best.x)
    advice = _advice(prob, final, base, params, param_names, profiles, machine.dof_labels)
    residual_rows = _residuals(prob, final, base, f0, machine.n_dof)
    lo, hi = FACTOR_BOUNDS
    report = IdentificationReport(
        groups=_group_results(groups, params, fit_damping),
        identifiable=bool(fit_ok and all(p["status"] == "identifiable" for p in params)),
        condition_number=_finite(cond),
        confounded=confounded,
        goodness_of_fit=_goodness(chi2_value, dof, p_value, fit_ok, residual_rows),
        at_bound=[param_names[k] for k, p in enumerate(params) if p["status"] == "at bound"],
        not_determined=[
            param_names[k] for k, p in enumerate(params) if p["status"] == "not determined"
        ],
        measure_next=advice,
        residuals=residual_rows,
        rms_residual_percent=float(
            np.sqrt(np.mean([r.residual_percent**2 for r in residual_rows]))
        ),
        cost=float(best.cost),
        evaluations=prob.evaluations,
        method=f"scipy.optimize.least_squares (trf, bounds {lo}–{hi}, {jacobian} Jacobian), "
        f"simultaneous profile-likelihood intervals ({100 * INTERVAL_LEVEL:.0f} % joint)",
        frequency_error=_error_out(measured.frequency_error),
        damping_fitted=bool(fit_damping),
        condition=_condition(groups, theta, phi if fit_damping else None),
        not_matched=not_matched,
    )
    return _in_words(report)


def _checked_request(
    machine: Machine,
    groups: Mapping[str, Sequence[str]],
    measured: Measured,
    damping: bool | None,
    jacobian: str,
) -> bool:
    """Check the groups (known, non-empty element names) and the options of
    :func:`identify`; whether damping factors are fitted (by default: when measured)."""
    names = {e.name for e in machine.elements}
    issues = [
        Issue(f"groups.{g}", f"unknown element {n!r}")
        for g, ns in groups.items()
        for n in ns
        if n not in names
    ]
    issues += [
        Issue(f"groups.{g}", "must name at least one element") for g, ns in groups.items() if not ns
    ]
    if issues:
        raise ModelError(issues)
    if jacobian not in ("analytic", "2-point"):
        raise ModelError.single("jacobian", "must be 'analytic' or '2-point'")
    fit_damping = measured.damping_ratios is not None if damping is None else damping
    if fit_damping and measured.damping_ratios is None:
        raise ModelError.single("damping", "needs measured damping_ratios")
    return fit_damping


def _matched_problem(
    machine: Machine, groups: Mapping[str, Sequence[str]], measured: Measured, fit_damping: bool
) -> tuple[_Problem, Measured, list[NotMatched]]:
    """The problem on the measured modes whose shapes match a mode of the baseline model
    (MAC ≥ :data:`NOT_MATCHED_MAC`), those modes, and the ones left out."""
    prob = _Problem(machine, groups, measured, fit_damping)
    keep, not_matched = _not_matched(prob, prob.state(np.zeros(prob.n_par)), NOT_MATCHED_MAC)
    if not keep:
        raise ModelError.single(
            "measured.mode_shapes",
            f"no measured shape matches a mode of the model (MAC ≥ {NOT_MATCHED_MAC:g})",
        )
    if not_matched:
        measured = measured.subset(keep)
        prob = _Problem(machine, groups, measured, fit_damping)
    return prob, measured, not_matched


def _local_fits(prob: _Problem, jacobian: str, progress: Progress | None) -> list[_Fit]:
    """Local fits from the baseline and from each group alone degraded to each of
    :data:`START_LEVELS`; progress runs over the first half."""
    starts = [np.zeros(prob.n_par)]
    for k, level in itertools.product(range(prob.n_g), START_LEVELS):
        x0 = np.zeros(prob.n_par)
        x0[k] = math.log(level)
        starts.append(x0)
    fits = []
    for i, x0 in enumerate(starts, start=1):
        report_progress(progress, 0.5 * (i - 1) / len(starts), f"start {i} of {len(starts)}")
        fits.append(prob.fit(x0, jacobian=jacobian))
    return fits


def _all_profiles(prob: _Problem, best: _Fit, threshold: float) -> list[_Profile]:
    """The profile of each log-factor about ``best``; factors the data do not move (alone,
    over the whole range, the cost rises less than ``threshold``) are not re-fitted."""
    flat = [
        k
        for k in range(prob.n_par)
        if max(prob.alone(k, best, PROFILE_POINTS)[1]) - best.cost < threshold
    ]
    return [
        prob.untouched(k, best, threshold, PROFILE_POINTS)
        if k in flat
        else prob.profile(k, best, threshold, PROFILE_POINTS, flat)
        for k in range(prob.n_par)
    ]


def _profiled(
    prob: _Problem, best: _Fit, threshold: float, jacobian: str, progress: Progress | None
) -> tuple[_Fit, list[_Profile]]:
    """The profiles searching globally: a profile that finds a better minimum than ``best``
    restarts from it (up to four times); the best fit and its profiles."""
    for r in range(4):
        report_progress(progress, 0.5 + 0.1 * r, f"profile likelihood, round {r + 1}")
        profiles = _all_profiles(prob, best, threshold)
        better = min(
            ((c, x) for pr in profiles for c, x in zip(pr.cost, pr.x, strict=True)),
            key=lambda cx: cx[0],
        )
        if better[0] >= best.cost - 1e-6 * max(1.0, best.cost):
            return best, profiles
        best = prob.fit(better[1], jacobian=jacobian)
    # still improving after four restarts: the profiles of the last best
    return best, _all_profiles(prob, best, threshold)


def _spread(J: FloatArray) -> tuple[float, FloatArray]:
    """The condition number of the scaled Jacobian and the linearised σ of each log-factor
    (from the covariance (JᵀJ)⁻¹)."""
    sv = np.linalg.svd(J, compute_uv=False) if J.size else np.zeros(0)
    cond = float(sv[0] / sv[-1]) if len(sv) and sv[-1] > 0 else math.inf
    cov = np.linalg.pinv(J.T @ J)
    return cond, np.sqrt(np.maximum(np.diag(cov), 0.0))


def _chi2_ppf(q: float, dof: int) -> float:
    """The χ² distribution's q-quantile for ``dof`` degrees of freedom (as scipy.stats.chi2
    computes it, without importing scipy.stats: 0.6 s of every start)."""
    return 2.0 * float(gammaincinv(dof / 2.0, q))


def _chi2_test(prob: _Problem, best: _Fit) -> tuple[float, int, float | None, bool]:
    """χ² of the best fit, its degrees of freedom, p-value (None without any) and whether
    the fit is acceptable (p ≥ :data:`FIT_P_MIN`)."""
    dof = prob.n_obs - prob.n_par
    chi2_value = 2 * best.cost
    p_value = float(chdtrc(dof, chi2_value)) if dof > 0 else None
    return chi2_value, dof, p_value, p_value is None or p_value >= FIT_P_MIN


def _parameters(
    prob: _Problem,
    best: _Fit,
    fits: Sequence[_Fit],
    profiles: Sequence[_Profile],
    threshold: float,
    fit_ok: bool,
    std_ln: FloatArray,
    param_names: Sequence[str],
) -> tuple[list[dict[str, Any]], list[list[str]], list[_Profile]]:
    """Each factor's status, value, σ, interval, confounded partners and reason; the
    groups of confounded parameters; the profiles with intervals widened over pairing
    changes and alternative fits (:func:`_repairing`)."""
    candidates = [(f.x, f.cost) for f in fits] + [
        (xv, c) for pr in profiles for xv, c in zip(pr.x, pr.cost, strict=True)
    ]
    alternatives = _alternatives(prob, best, candidates)
    flat = [k for k, pr in enumerate(profiles) if pr.alone_max < threshold]
    params: list[dict[str, Any]] = []
    confounded: list[list[str]] = []
    out: list[_Profile] = []
    for k, pr in enumerate(profiles):
        repaired, r_low, r_high = _repairing(prob, best, pr, k, alternatives, flat)
        pr = dataclasses.replace(pr, low=r_low, high=r_high)
        out.append(pr)
        xk = float(best.x[k])
        status, reason = _status(prob, pr, xk, repaired, threshold, fit_ok)
        partners: list[str] = []
        if status == "not identifiable" and fit_ok:
            partners = _partners(pr, best, k, threshold, param_names)
            group = sorted([param_names[k], *partners])
            if group not in confounded:
                confounded.append(group)
        width = (pr.high - xk, xk - pr.low)
        z = math.sqrt(2 * threshold)
        linear = status == "identifiable" and all(
            abs(w - z * std_ln[k]) <= LINEAR_TOL * z * std_ln[k] for w in width
        )
        factor = math.exp(xk)
        params.append(
            {
                "status": status,
                "factor": factor,
                "std": factor * float(std_ln[k]) if linear else None,
                "interval": [math.exp(pr.low), math.exp(pr.high)],
                "partners": sorted({p.split(".")[0] for p in partners}),
                "reason": reason,
            }
        )
    if not regular_fit([p["status"] for p in params]):
        for p in params:
            p["std"] = None
    return params, confounded, out


def regular_fit(statuses: Sequence[str]) -> bool:
    """Whether a σ may be stated at all: every factor the data move is identifiable (a
    factor no measured mode moves, "not determined", does not count). σ is the local
    covariance (JᵀJ)⁻¹ at the best fit; where another factor is at a bound, has a second
    basin or spans a change of pairing, that covariance is conditional on where that
    factor landed, and from one noise draw to the next it lands elsewhere: the estimates
    scatter more than σ says (docs/identification.md, Validation study)."""
    return all(s in ("identifiable", "not determined") for s in statuses)


def _partners(
    pr: _Profile, best: _Fit, k: int, threshold: float, param_names: Sequence[str]
) -> list[str]:
    """The parameters that move with factor ``k`` inside its interval or its near-best
    profile points (span ≥ 25 % of factor k's own): those it is confounded with."""
    inside = [xv for tv, xv in zip(pr.t, pr.x, strict=True) if pr.low <= tv <= pr.high]
    inside += [xv for c, xv in zip(pr.cost, pr.x, strict=True) if c <= best.cost + threshold]
    n_par = len(param_names)
    span = np.ptp(np.array(inside), axis=0) if inside else np.zeros(n_par)
    return [
        param_names[j] for j in range(n_par) if j != k and span[j] >= 0.25 * max(span[k], 1e-12)
    ]


def _residuals(
    prob: _Problem, final: _State, base: _State, f0: FloatArray, n_dof: int
) -> list[Residual]:
    """One row per measured mode: measured, fitted and baseline frequency (Hz), the mode
    numbers (counting rigid modes), the residual (%) and its χ² contribution."""
    n_rigid = n_dof - final.V.shape[1]
    idx = final.idx
    # the baseline frequency of each identified mode: the baseline mode of the same shape
    base_of = _assign(-mac_matrix(final.V[:, idx], base.V, prob.M))
    contribution = _mode_chi2(prob, final)
    return [
        Residual(
            measured_hz=float(prob.fx[i]),
            model_hz=float(final.f[i]),
            baseline_hz=float(f0[base_of[i]]),
            number=n_rigid + base_of[i] + 1,
            model_mode=n_rigid + idx[i] + 1,
            residual_percent=float(100 * (final.f[i] - prob.fx[i]) / prob.fx[i]),
            chi2=float(contribution[i]),
        )
        for i in range(len(prob.fx))
    ]


def _group_results(
    groups: Mapping[str, Sequence[str]], params: Sequence[Mapping[str, Any]], fit_damping: bool
) -> list[GroupResult]:
    """One result per group from its stiffness parameter (and damping, when fitted: the
    second half of ``params``)."""
    n_g = len(groups)
    out = []
    for k, (g, members) in enumerate(groups.items()):
        st = params[k]
        sd = params[n_g + k] if fit_damping else None
        out.append(
            GroupResult(
                group=g,
                elements=list(members),
                stiffness_factor=st["factor"],
                stiffness_std=st["std"],
                stiffness_interval=st["interval"],
                stiffness_status=st["status"],
                damping_factor=None if sd is None else sd["factor"],
                damping_std=None if sd is None else sd["std"],
                damping_interval=None if sd is None else sd["interval"],
                damping_status=None if sd is None else sd["status"],
                verdict=_verdict(g, st, sd),
                confounded_with=st["partners"],
                stiffness_reason=st["reason"],
                damping_reason=None if sd is None else sd["reason"],
            )
        )
    return out


def _in_words(report: IdentificationReport) -> IdentificationReport:
    """The report with its verdict in plain words and what to do (:mod:`.verdicts`), per
    group and overall."""
    words = identification_verdict(report.to_dict())
    return dataclasses.replace(
        report,
        groups=[
            dataclasses.replace(g, plain=w["plain"], action=w["action"])
            for g, w in zip(report.groups, words["groups"], strict=True)
        ],
        verdict=words["verdict"],
        action=words["action"],
    )


def joint_threshold(n_par: int) -> float:
    """The profile intervals' cost threshold for n_par fitted factors: ½χ²_p(0.95), which
    makes them simultaneous 95 % intervals (cost units: ½χ²)."""
    return 0.5 * _chi2_ppf(INTERVAL_LEVEL, max(n_par, 1))


def _status(
    prob: _Problem, pr: _Profile, xk: float, repaired: Sequence[str], threshold: float, ok: bool
) -> tuple[str, str]:
    """A factor's status (log-factor ``xk``, its profile ``pr``, the pairing changes its
    interval spans) and why it is no confident answer, in words ("" when identifiable)."""
    lo_ln, hi_ln = prob.bounds
    also = "" if ok else "; " + REJECTED_REASON
    if min(abs(xk - lo_ln), abs(xk - hi_ln)) < 1e-3:
        return "at bound", "the fit pushed it to the end of the search range" + also
    if pr.alone_max < threshold:
        return "not determined", "no measured mode moves it" + also
    if not ok:
        return "not identifiable", REJECTED_REASON
    if repaired:
        return "not identifiable", (
            "its interval spans a change of mode pairing ("
            + "; ".join(repaired[:3])
            + "): these data do not tell which model mode each measured mode is"
        )
    if pr.second_basin:
        return "not identifiable", "another range of values fits these data too"
    if pr.low <= lo_ln + 1e-9 or pr.high >= hi_ln - 1e-9:
        return "not identifiable", "its interval reaches the end of the search range"
    return "identifiable", ""


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _error_out(v: float | Sequence[float]) -> float | list[float]:
    """A stated error as in the input: one number, or one per mode."""
    a = np.asarray(v, float)
    return float(a) if a.ndim == 0 else [float(e) for e in a]


def _mode_chi2(prob: _Problem, st: _State) -> FloatArray:
    """Each measured mode's share of χ² at ``st``: its frequency, damping and shape terms."""
    n = len(prob.fx)
    r2 = st.r**2
    out = r2[:n].copy()
    at = n
    if prob.fit_damping:
        out += r2[n : 2 * n]
        at = 2 * n
    if prob.measured.shapes is not None:
        out += r2[at:].reshape(n, prob.n_s).sum(axis=1)
    return out


#: A rejected fit names at most this many modes as the ones that do not fit.
WORST_SHOWN = 3


def _goodness(
    value: float, dof: int, p_value: float | None, ok: bool, rows: Sequence[Residual]
) -> GoodnessOfFit:
    """The χ² test in numbers and words; a rejected fit names the modes that carry most of
    χ² (largest contributions first) and what to check."""
    worst = sorted(rows, key=lambda r: -r.chi2)[:WORST_SHOWN] if not ok else []
    if p_value is None:
        text = "no redundant data: the fit cannot be checked against the stated errors"
    elif ok:
        text = (
            f"χ² = {value:.1f} for {dof} degrees of freedom (p = {p_value:.2g}): "
            "consistent with the stated errors"
        )
    else:
        modes = ", ".join(
            f"{r.measured_hz:.2f} Hz (model {r.model_hz:.2f} Hz, χ² {r.chi2:.1f})" for r in worst
        )
        text = (
            f"χ² = {value:.1f} for {dof} degrees of freedom (p = {p_value:.2g}): the model "
            "does not fit the data within the stated errors, so no factor is a confident "
            f"answer. The modes that fit worst: {modes}. Check for a wrong pairing (another "
            "model mode close to these), a mode the model lacks (a part or a foundation "
            "mode not in the model), a bad measurement (a noise pole, a sensor or its "
            "position), elements outside the fitted groups, or stated errors that are too "
            "small."
        )
    return GoodnessOfFit(
        chi2=value,
        dof=dof,
        p_value=p_value,
        acceptable=ok,
        text=text,
        worst_hz=[r.measured_hz for r in worst],
    )


def confident(acceptable: bool, status: str | None) -> bool:
    """The one rule for a confident statement about a factor: it is identifiable in a fit
    the χ² test accepts. Alarms, worn flags, webhooks and saved states use only these."""
    return bool(acceptable) and status == "identifiable"


def confident_groups(report: Mapping[str, Any] | None) -> list[Mapping[str, Any]]:
    """The groups of an identification report (its JSON document, as stored) whose
    stiffness is a confident answer (:func:`confident`); none for no report."""
    if not report:
        return []
    ok = bool((report.get("goodness_of_fit") or {}).get("acceptable"))
    return [g for g in report.get("groups", []) if confident(ok, g.get("stiffness_status"))]


def _not_matched(
    prob: _Problem, base: _State, min_mac: float
) -> tuple[list[int], list[NotMatched]]:
    """The measured modes with a shape whose MAC with every baseline model mode (at the
    measured DOFs or channels) is below ``min_mac``: kept indices and those not matched."""
    if prob.measured.shapes is None:
        return list(range(len(prob.fx))), []
    best_mac = mac_matrix(prob.measured.shapes, prob.P @ base.V).max(axis=1)
    keep = [i for i, m in enumerate(best_mac) if m >= min_mac]
    out = [
        NotMatched(measured_hz=float(prob.fx[i]), best_mac=float(best_mac[i]))
        for i in range(len(prob.fx))
        if best_mac[i] < min_mac
    ]
    return keep, out


def _condition(
    groups: Mapping[str, Sequence[str]], theta: FloatArray, phi: FloatArray | None
) -> dict[str, dict[str, float]]:
    """The identified state as a snapshot condition {element: {stiffness, damping}}."""
    out: dict[str, dict[str, float]] = {}
    for k, members in enumerate(groups.values()):
        for name in members:
            out[name] = {"stiffness": float(theta[k])}
            if phi is not None:
                out[name]["damping"] = float(phi[k])
    return out


def _pc(v: float, decimals: int = 0) -> str:
    """A factor in percent: whole percent (or ``decimals`` more), three digits below 10 %."""
    return f"{100 * v:.{decimals}f}%" if v >= 0.1 else f"{100 * v:.3g}%"


def _percent(p: Mapping[str, Any]) -> str:
    """An identifiable factor with its σ, or with its 95 % interval, whose ends (and the
    factor) get as many decimals as it takes, up to 2, for the ends to differ."""
    lo, hi = p["interval"]
    if p["std"] is not None:
        return _pc(p["factor"]) + f" ± {100 * p['std']:.1f}%"
    d = next((d for d in range(2) if _pc(lo, d) != _pc(hi, d)), 2)
    return _pc(p["factor"], d) + f" (95% interval {_pc(lo, d)}–{_pc(hi, d)})"


def _verdict(group: str, stiff: Mapping[str, Any], damp: Mapping[str, Any] | None) -> str:
    """One line per group, in plain words, for each status of its factors."""
    parts = []
    for what, p in (("stiffness", stiff), ("damping", damp)):
        if p is None:
            continue
        lo, hi = p["interval"]
        if p["status"] == "identifiable":
            parts.append(f"{what} {_percent(p)}")
        elif p["status"] == "not determined":
            parts.append(f"{what} not determined by these data")
        elif p["status"] == "at bound":
            parts.append(
                f"{what} at the search bound ({_pc(p['factor'])}): not a confident "
                f"answer (95% interval {_pc(lo)}–{_pc(hi)})"
            )
        elif p["reason"] == REJECTED_REASON:
            parts.append(f"{what} not identifiable: {REJECTED_REASON} (fitted {_pc(p['factor'])})")
        else:
            with_ = f", confounded with {', '.join(p['partners'])}" if p["partners"] else ""
            why = f": {p['reason']}" if p["reason"] else ""
            parts.append(
                f"{what} not identifiable from these data (anything from {_pc(lo)} to "
                f"{_pc(hi)} fits{with_}){why}"
            )
    text = f"{group}: " + "; ".join(parts)
    if all(p is None or p["status"] == "identifiable" for p in (stiff, damp)):
        text += " of baseline"
    return text


def _advice(
    prob: _Problem,
    st: _State,
    base: _State,
    params: list[dict[str, Any]],
    names: list[str],
    profiles: list[_Profile],
    labels: list[str],
) -> list[str]:
    """What to measure next, in plain words, for each factor these data leave open: the
    unmeasured mode whose frequency moves most along the direction the data cannot see
    (the profile's), with the DOFs where that mode moves; or, when every sensitive mode is
    measured, the DOFs where the measured modes' shapes change most along it."""
    out: list[str] = []
    n_g = prob.n_g
    theta = np.asarray([params[k]["factor"] for k in range(n_g)])
    base_of = _assign(-mac_matrix(st.V, base.V, prob.M))
    lam, V = st.lam, st.V
    # ∂ln f_r/∂ln θ_g = θ_g v_rᵀ C_g v_r / (2 ω_r²), all elastic modes
    S = np.stack(
        [t * _quad(V, c) / (2 * lam) for t, c in zip(theta, prob.Cg, strict=True)],
        axis=1,
    )
    unmeasured = [r for r in range(len(lam)) if r not in st.idx]
    n_rigid = len(labels) - V.shape[1]
    energy = V * (prob.M @ V)
    done: set[tuple[str, ...]] = set()
    for k, p in enumerate(params):
        if p["status"] == "identifiable":
            continue
        if k >= n_g:  # a damping factor
            out.append(_damping_advice(prob, st, k - n_g, names[k], n_rigid))
            continue
        who = tuple(sorted({names[k].split(".")[0], *p["partners"]}))
        if who in done:
            continue
        done.add(who)
        pr = profiles[k]
        inside = [xv for tv, xv in zip(pr.t, pr.x, strict=True) if pr.low <= tv <= pr.high]
        d = (inside[-1] - inside[0])[:n_g] if len(inside) > 1 else np.zeros(n_g)
        if float(np.linalg.norm(d)) < 1e-9:  # not re-fitted (untouched): the factor alone
            d = np.eye(n_g)[k]
        d = d / float(np.linalg.norm(d))
        subject = " and ".join(who) if len(who) > 1 else who[0]
        goal = "tell " + subject + " apart" if len(who) > 1 else "determine " + subject
        sens = np.abs(S @ d)
        # a frequency within 3 errors of a mode that does not move with it could be that
        # mode's: measuring it would not tell (e.g. a spindle and a rotor mode at 120 Hz)
        close = np.abs(np.log(lam[:, None] / lam[None, :])) / 2 < 3 * float(np.median(prob.ef))
        ambiguous = (close & (sens[None, :] < 0.5 * sens[:, None])).any(axis=1)
        move = np.where(ambiguous, 0.0, sens)[unmeasured]
        if move.size and float(move.max()) > 0.1 * float(np.median(prob.ef)):
            r = unmeasured[int(np.argmax(move))]
            top = [labels[i] for i in np.argsort(energy[:, r])[::-1][:2]]
            f_base = math.sqrt(base.lam[base_of[r]]) / (2 * np.pi)
            out.append(
                f"To {goal}: measure the mode moving mostly {' and '.join(top)} (mode "
                f"{n_rigid + base_of[r] + 1} of the baseline model, {f_base:.1f} Hz there; "
                f"about {math.sqrt(lam[r]) / (2 * np.pi):.1f} Hz in the identified model): "
                "its frequency changes where these data do not."
            )
            continue
        out.append(_shape_advice(prob, st, d, theta, labels, goal))
    return out


def _damping_advice(prob: _Problem, st: _State, g: int, name: str, n_rigid: int) -> str:
    """What to measure for group ``g``'s damping factor ``name``: the mode that group damps
    most, by modal share of the damping."""
    V, lam = st.V, st.lam
    share = _quad(V, prob.Bg[g]) / np.maximum(_quad(V, prob.B0), 1e-300)
    r = int(np.argmax(share))
    where = "its damping ratio" if r not in st.idx else "its damping ratio more exactly"
    return (
        f"To determine {name}: measure {where} for mode {n_rigid + r + 1} (about "
        f"{math.sqrt(lam[r]) / (2 * np.pi):.1f} Hz), where "
        f"{name.split('.')[0]} gives {100 * share[r]:.0f}% of the damping."
    )


def _shape_advice(
    prob: _Problem, st: _State, d: FloatArray, theta: FloatArray, labels: list[str], goal: str
) -> str:
    """What to measure when no unmeasured mode's frequency moves along the unseen
    direction ``d`` (of the stiffness log-factors): the unmeasured DOFs where the measured
    modes' shapes change most along it (∂v_r by modal expansion)."""
    V, lam = st.V, st.lam
    gap = lam[st.idx][None, :] - lam[:, None]
    near = np.abs(gap) <= 1e-12 * float(lam.max())
    inv = np.where(near, 0.0, 1.0 / np.where(near, 1.0, gap))
    dV = sum(
        (d[g] * theta[g] * V @ ((V.T @ prob.Cg[g] @ V[:, st.idx]) * inv) for g in range(prob.n_g)),
        np.zeros((V.shape[0], len(st.idx))),
    )
    change = np.abs(dV).max(axis=1)
    change[np.abs(prob.P).sum(axis=0) > 0] = 0.0  # coordinates the data see
    top = [labels[i] for i in np.argsort(change)[::-1][:3] if change[i] > 0]
    if top:
        return (
            f"To {goal}: measure the mode shapes at {', '.join(top)} — the measured "
            "modes' shapes change most there where these data do not."
        )
    return f"To {goal}: no further mode or DOF of this model is sensitive to it."


def _quad(U: np.ndarray[Any, Any], A: np.ndarray[Any, Any]) -> np.ndarray[Any, Any]:
    """uⱼᵀ A uⱼ for each column (no conjugation), vectorised."""
    return np.asarray((U * (A @ U)).sum(axis=0))
