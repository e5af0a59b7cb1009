"""Isolator selection: stiffness (and damping) factors per element group that keep every
oscillatory mode a margin away from every order's excitation, with the least vibration
severity (or floor force) at the nominal speed. Frequencies in Hz, severity in mm/s RMS,
forces in N, deflections in m.

Method. The factors θ_g are searched in ln θ over the box ``factor_range`` by scipy's
differential evolution (a global, population-based search; Sobol initial population,
fixed seed), its constraints handled by feasibility ranking: the clearance of each mode
from each order's excitation (at the nominal speed, or over the whole operating range),
and the static deflection when a limit is given. Each evaluation is the machine at the
factors on the modal basis built once (:mod:`app.dynamics.scaled`). The best point is then
polished by SLSQP with the clearance's analytic gradient (∂p/∂ln θ_g from the left and
right eigenvectors, the damped gyroscopic form of the identification's ∂ω²/∂θ = vᵀC_g v).
The exact resonance zones (:func:`app.dynamics.zones.resonance_zones`, modes tracked over
speed, ±margin) are the final check: a design the search thought clear but the zones do
not is searched again with a wider margin, then reported as not feasible.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .condition import apply_condition
from .identify import default_groups
from .model import DEFAULT_MAX_STATIC_DEFLECTION_M, FloatArray, Issue, Machine, ModelError
from .progress import Progress, report
from .results import Result, about
from .scaled import Evaluation, ScaledModel
from .spin import drive
from .static import StaticResult, static_deflection
from .transmitted import transmitted_forces
from .unbalance import unbalance_response
from .zones import ZonesResult, resonance_zones

Scope = Literal["range", "nominal"]
Objective = Literal["severity", "transmitted_force"]
GRAVITY = (0.0, 0.0, -9.80665)
#: differential evolution: population per search dimension, generations, seed
POPULATION, GENERATIONS, SEED = 10, 40, 0
#: rounds of the exact check: the search's margin widened by the zones' deficit each time
ROUNDS = 3


@dataclass(frozen=True)
class IsolatorDesign(Result):
    """A design: factors per group (stiffness; damping when tuned), whether it meets every
    constraint by the exact check, the smallest relative distance |f_e − f_n|/f_n at the
    nominal speed over modes and orders, the severity (mm/s) and floor force (N) at
    nominal before and after, the largest element's static deflection (m), the binding
    constraint when not feasible, and the machine with the factors applied. Zones before
    and after: how many resonance zones at ±margin the operating range holds."""

    factors: dict[str, float] = dataclasses.field(metadata=about("stiffness factor per group"))
    damping_factors: dict[str, float] = dataclasses.field(
        metadata=about("damping factor per group (tuned)")
    )
    groups: dict[str, list[str]]
    feasible: bool = dataclasses.field(metadata=about("every constraint holds by the exact check"))
    nominal_margin_before: float = dataclasses.field(
        metadata=about(
            "smallest |f_e − f_n|/f_n at the nominal speed over the damped roots and "
            "orders, as defined"
        )
    )
    nominal_margin: float = dataclasses.field(metadata=about("the same of the design"))
    zones_before: int = dataclasses.field(
        metadata=about("resonance zones at ±margin in the range, as defined")
    )
    zones_after: int = dataclasses.field(metadata=about("the same of the design"))
    zones_clear: bool = dataclasses.field(
        metadata=about(
            "the exact resonance zones at ±margin: none in the range (scope range) or none "
            "holding the nominal speed (scope nominal)"
        )
    )
    severity_before_mm_s: float = dataclasses.field(
        metadata=about("largest velocity RMS at nominal, mm/s")
    )
    severity_after_mm_s: float
    floor_force_before_n: float | None = dataclasses.field(
        metadata=about("floor total at nominal (transmitted forces' convention), N")
    )
    floor_force_after_n: float | None
    static_deflection_before_m: float = dataclasses.field(metadata=about("largest element sag, m"))
    static_deflection_max_m: float = dataclasses.field(
        metadata=about("largest element sag of the design, m")
    )
    margin: float
    scope: str
    objective: str
    stiffness_factor_range: list[float]
    binding: str = dataclasses.field(
        metadata=about(
            "when not feasible: 'margin', 'static deflection', 'static deflection against "
            "margin' or 'exact zones'"
        )
    )
    evaluations: int = dataclasses.field(
        metadata=about(
            f"model evaluations of the search (differential evolution, population "
            f"{POPULATION} per factor, at most {GENERATIONS} generations, then SLSQP)"
        )
    )
    definition: dict[str, Any] = dataclasses.field(
        metadata=about("the machine with the factors applied: PUT it to save as a revision")
    )
    verdict: str


def _check(
    machine: Machine,
    groups: Mapping[str, Sequence[str]] | None,
    factor_range: Sequence[float],
    margin: float,
    max_sag: float | None,
) -> dict[str, list[str]]:
    issues: list[Issue] = []
    if not machine.rotors:
        issues.append(Issue("rotors", "needs at least one rotor with speed_rpm"))
    lo, hi = (float(v) for v in factor_range)
    if not (0 < lo < hi <= 1e3):
        issues.append(Issue("stiffness_factor_range", "must be [low, high] with 0 < low < high"))
    if not 0 < margin < 1:
        issues.append(Issue("margin", "must be between 0 and 1 (relative)"))
    if max_sag is not None and not max_sag > 0:
        issues.append(Issue("max_static_deflection_m", "must be > 0"))
    chosen = {k: list(v) for k, v in (groups or default_groups(machine)).items()}
    names = {e.name for e in machine.elements}
    seen: dict[str, str] = {}
    for g, members in chosen.items():
        if not members:
            issues.append(Issue(f"groups.{g}", "must list at least one element"))
        for n in members:
            if n not in names:
                issues.append(Issue(f"groups.{g}", f"unknown element {n!r}"))
            elif n in seen:
                issues.append(Issue(f"groups.{g}", f"element {n!r} is also in {seen[n]!r}"))
            seen[n] = g
    if not chosen:
        issues.append(Issue("groups", "must hold at least one group"))
    if issues:
        raise ModelError(issues)
    return chosen


class _Search:
    """The constraints and the objective at log-factors x (stiffness, then damping)."""

    def __init__(
        self,
        model: ScaledModel,
        masks: FloatArray,
        tune_damping: bool,
        scope: Scope,
        objective: Objective,
        max_sag: float | None,
    ) -> None:
        self.model, self.masks, self.tune = model, masks, tune_damping
        self.objective, self.max_sag = objective, max_sag
        self.limits = np.array(
            [max_sag or e.max_static_deflection_m or DEFAULT_MAX_STATIC_DEFLECTION_M
             for e in model.machine.elements]
        )  # fmt: skip
        self.margin = 0.0
        d = drive(model.machine)
        speeds = (d.speed_rpm_min, d.speed_rpm_max) if scope == "range" else (d.speed_rpm_nominal,)
        fe = np.array([model.excitation_hz(s) for s in speeds])
        self.fe_lo, self.fe_hi = fe.min(axis=0), fe.max(axis=0)
        self.evaluations = 0
        self._cache: dict[bytes, tuple[Evaluation, float]] = {}

    def rows(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        g = self.masks.shape[0]
        theta = np.exp(x[:g])
        phi = np.exp(x[g:]) if self.tune else np.ones(g)
        return 1.0 + (theta - 1.0) @ self.masks, 1.0 + (phi - 1.0) @ self.masks

    def at(self, x: FloatArray) -> tuple[Evaluation, float]:
        key = np.asarray(x, float).tobytes()
        if key not in self._cache:
            self.evaluations += 1
            k_rows, b_rows = self.rows(x)
            ev = self.model.evaluate(k_rows, b_rows, left=True)
            if self.objective == "severity":
                value = self.model.severity(k_rows, b_rows)
            else:
                value = self.model.floor_force(k_rows, b_rows)
            if len(self._cache) > 512:
                self._cache.clear()
            self._cache[key] = (ev, value)
        return self._cache[key]

    def clearances(self, ev: Evaluation) -> FloatArray:
        """Each (root, order)'s clearance, relative to f_n: > 0 when the order's excitation
        stays out of f_n(1 ± margin) over the scope's speeds."""
        fn = np.abs(ev.p) / (2 * math.pi)
        lo = fn[:, None] * (1 - self.margin) - self.fe_hi[None, :]
        hi = self.fe_lo[None, :] - fn[:, None] * (1 + self.margin)
        return np.asarray(np.maximum(lo, hi) / fn[:, None])

    def clearance(self, x: FloatArray) -> float:
        c = self.clearances(self.at(x)[0])
        return float(c.min()) if c.size else 1.0

    def clearance_grad(self, x: FloatArray) -> FloatArray:
        """∂(min clearance)/∂x from the active (root, order): analytic ∂|p|/∂ln θ_g."""
        ev = self.at(x)[0]
        c = self.clearances(ev)
        if not c.size:
            return np.zeros_like(x)
        r, line = np.unravel_index(int(np.argmin(c)), c.shape)
        p = ev.p[r]
        dp = self.model.root_sensitivity(ev, self.masks)[:, r]  # (g,)
        if self.tune:
            dp = np.concatenate([dp, self.model.root_sensitivity(ev, self.masks, True)[:, r]])
        dfn = np.real(np.conj(p) * dp) / abs(p) / (2 * math.pi)
        fn = abs(p) / (2 * math.pi)
        if fn * (1 - self.margin) - self.fe_hi[line] >= self.fe_lo[line] - fn * (1 + self.margin):
            return np.asarray(self.fe_hi[line] / fn**2 * dfn)  # d/dfn of (1 − m) − fe_hi/fn
        return np.asarray(-self.fe_lo[line] / fn**2 * dfn)

    def sag(self, x: FloatArray) -> float:
        """The largest element's static sag over its limit (≤ 1 holds)."""
        k_rows, _ = self.rows(x)
        return float((self.model.sag(k_rows, GRAVITY) / self.limits).max())

    def constraints(self, x: FloatArray) -> FloatArray:
        return np.array([self.clearance(x), 1.0 - self.sag(x)])

    def cost(self, x: FloatArray) -> float:
        return math.log(max(self.at(x)[1], 1e-300))


def _evolve(cost: Any, bounds: list[tuple[float, float]], constraints: Any = ()) -> FloatArray:
    """scipy's differential evolution with the search's settings (no built-in polish)."""
    from scipy.optimize import differential_evolution

    de = differential_evolution(
        cost,
        bounds,
        constraints=constraints,
        popsize=POPULATION,
        maxiter=GENERATIONS,
        tol=1e-3,
        seed=SEED,
        init="sobol",
        polish=False,
    )
    return np.asarray(de.x, float)


def _search(s: _Search, bounds: list[tuple[float, float]], polish: bool) -> FloatArray:
    """Differential evolution over the box, then an SLSQP polish with the analytic
    clearance gradient (kept when it stays feasible and lowers the cost)."""
    from scipy.optimize import NonlinearConstraint, minimize

    x = _evolve(s.cost, bounds, NonlinearConstraint(s.constraints, 0.0, np.inf))
    if not polish or (s.constraints(x) < 0).any():
        return x
    cons: list[dict[str, Any]] = [
        {"type": "ineq", "fun": s.clearance, "jac": s.clearance_grad},
    ]
    cons.append({"type": "ineq", "fun": lambda z: 1.0 - s.sag(z)})
    res = minimize(s.cost, x, method="SLSQP", bounds=bounds, constraints=cons,
                   options={"maxiter": 30, "ftol": 1e-6})  # fmt: skip
    xp = np.asarray(res.x, float)
    ok = (s.constraints(xp) >= 0).all() and s.cost(xp) < s.cost(x)
    return xp if ok else x


def _best_clearance(s: _Search, bounds: list[tuple[float, float]]) -> FloatArray:
    """The factors that keep the modes farthest from the excitation (no other rule)."""
    return _evolve(lambda x: -s.clearance(x), bounds)


def _severity(machine: Machine) -> float:
    """The largest velocity RMS at nominal over the measurement points (bodies' centres
    when none), mm/s, by the unbalance response itself."""
    points = [{"body": p.body, "point": list(p.point)} for p in machine.measurement_points]
    u = unbalance_response(machine, points or None, speeds=2)
    values = [p.nominal_velocity_rms_mm_s for p in u.points]
    return math.inf if any(v is None for v in values) else max(v or 0.0 for v in values)


def _nominal_margin(model: ScaledModel) -> tuple[float, str]:
    """The smallest |f_e − f_n|/f_n at the nominal speed over the damped roots and orders,
    and the pair in words ('82.7 Hz, 18 % below the spindle's 1× at 100.0 Hz')."""
    ev = model.evaluate(np.ones(model.k.size))
    fn = np.abs(ev.p) / (2 * math.pi)
    fe = model.excitation_hz(model.nominal_rpm)
    if not fn.size or not fe.size:
        return math.inf, "no mode meets an order"
    rel = np.abs(fe[None, :] - fn[:, None]) / fn[:, None]
    r, k = np.unravel_index(int(np.argmin(rel)), rel.shape)
    line, side = model.lines[k], "below" if fn[r] < fe[k] else "above"
    return float(rel[r, k]), (
        f"{fn[r]:.1f} Hz, {100 * rel[r, k]:.0f} % {side} the {line.rotor}'s "
        f"{line.order:g}× at {fe[k]:.1f} Hz"
    )


def _clear(zones: ZonesResult, scope: Scope) -> bool:
    return not zones.zones if scope == "range" else not zones.nominal.inside


@dataclass(frozen=True)
class _Checked:
    machine: Machine
    zones: ZonesResult
    clear: bool
    static: StaticResult
    model: ScaledModel


def _designed(
    machine: Machine,
    groups: Mapping[str, Sequence[str]],
    theta: Mapping[str, float],
    phi: Mapping[str, float],
    margin: float,
    scope: Scope,
) -> _Checked:
    """The machine at the factors and its exact check (tracked zones at ±margin)."""
    condition = {
        n: {"stiffness": theta[g], "damping": phi[g]} for g, names in groups.items() for n in names
    }
    m = apply_condition(machine, condition)
    zones = resonance_zones(m, margin_percent=100 * margin)
    static = static_deflection(m, GRAVITY)
    return _Checked(m, zones, _clear(zones, scope), static, ScaledModel(m))


def _sag_ratio(static: StaticResult, max_sag: float | None) -> float:
    """The largest element's sag over its limit (the request's, or each element's own)."""
    return max((e.sag_m / (max_sag or e.limit_m) for e in static.elements), default=0.0)


def _floor_force(machine: Machine) -> float | None:
    """The floor total at nominal by the transmitted forces, N (None: unbounded there)."""
    return transmitted_forces(machine, speeds=2).nominal_floor_total_n


def _factor_words(
    machine: Machine, groups: Mapping[str, Sequence[str]], theta: Mapping[str, float]
) -> str:
    """'isolator 0.42× as stiff (about 147 kN/m each), …': each group's factor and its
    elements' largest stiffness after it."""
    by_name = {e.name: e for e in machine.elements}
    parts = []
    for g, names in groups.items():
        k = float(np.mean([by_name[n].stiffness.max() for n in names])) * theta[g]
        each = " each" if len(names) > 1 else ""
        parts.append(f"{g} {theta[g]:.2f}× as stiff (about {k / 1e3:.0f} kN/m{each})")
    return ", ".join(parts)


BINDING = {
    "margin": "the margin: no factors in the range move every mode far enough",
    "static deflection": "the static deflection: even the stiffest factors sag more",
    "static deflection against margin": (
        "static sag against margin: the factors that clear the modes sag more than allowed"
    ),
    "exact zones": (
        "the exact zones: with speed (gyroscopic coupling) the modes move into the margin"
    ),
}


def _verdict(d: IsolatorDesign, words: str, where: str, nearest: str, max_sag: float | None) -> str:
    """The design in plain words: the factors, the margin reached, sag and severity; or,
    not feasible, the binding constraint and the best compromise."""
    trend = "falls" if d.severity_after_mm_s <= d.severity_before_mm_s else "rises"
    tail = (
        f"the largest static deflection is {1e3 * d.static_deflection_max_m:.1f} mm; "
        f"the largest severity {trend} from {d.severity_before_mm_s:.1f} to "
        f"{d.severity_after_mm_s:.1f} mm/s"
    )
    if d.feasible:
        return (
            f"{words[0].upper()}{words[1:]} {'keep' if len(d.factors) > 1 else 'keeps'} "
            f"every mode at least {100 * d.margin:g} % from every order {where} (nearest at "
            f"the nominal speed: a mode at {nearest}); {tail}."
        )
    lo, hi = d.stiffness_factor_range
    limit = (
        " within each element's static deflection limit"
        if max_sag is None
        else f" with a static deflection ≤ {1e3 * max_sag:g} mm"
    )
    return (
        f"No factors within {lo:g}–{hi:g}× keep every mode {100 * d.margin:g} % from every "
        f"order {where}{limit}: the binding constraint is {BINDING[d.binding]}. The best "
        f"compromise, {words}, leaves {d.zones_after} resonance zone(s) at "
        f"±{100 * d.margin:g} % and, at the nominal speed, the nearest mode at {nearest}; "
        f"{tail}."
    )


def _binding(
    s: _Search, bounds: list[tuple[float, float]], margin: float, clear_but_not_exact: bool
) -> tuple[str, FloatArray | None]:
    """Which constraint binds, and the compromise to report when it is the margin (the
    factors that keep the modes farthest from the excitation)."""
    s.margin = margin
    if clear_but_not_exact:
        return "exact zones", None
    xc = _best_clearance(s, bounds)
    if s.clearance(xc) < 0:
        return "margin", xc
    stiffest = np.array([b[1] for b in bounds])
    if s.sag(stiffest) > 1.0:
        return "static deflection", stiffest
    return "static deflection against margin", None


def _factors(x: FloatArray, names: Sequence[str], tune: bool) -> tuple[dict[str, float], ...]:
    g = len(names)
    theta = {n: float(np.exp(v)) for n, v in zip(names, x[:g], strict=True)}
    phi = {n: float(np.exp(v)) for n, v in zip(names, x[g:], strict=True)} if tune else {}
    return theta, phi


@dataclass(frozen=True)
class _Found:
    theta: dict[str, float]
    phi: dict[str, float]
    checked: _Checked
    binding: str  # "" when feasible


def _find(
    machine: Machine,
    groups: Mapping[str, Sequence[str]],
    s: _Search,
    bounds: list[tuple[float, float]],
    margin: float,
    scope: Scope,
    progress: Progress | None,
) -> _Found:
    """The search in rounds, each design judged by the exact check (a wider margin for the
    search when the zones move with speed); when none is feasible, the binding constraint
    and the compromise to report."""
    names, tune = list(groups), len(bounds) > len(groups)
    wide = margin
    for k in range(ROUNDS):
        report(progress, 0.8 * k / ROUNDS, f"global search, round {k + 1}")
        s.margin = wide
        x = _search(s, bounds, polish=True)
        surrogate = bool((s.constraints(x) >= 0).all())
        theta, phi = _factors(x, names, tune)
        checked = _designed(machine, groups, theta, phi or dict.fromkeys(names, 1.0), margin, scope)
        if not surrogate or checked.clear:
            break
        wide += 0.5 * margin  # the zones move with speed: ask the search for more room
    sag_ok = _sag_ratio(checked.static, s.max_sag) <= 1.0 + 1e-9
    if surrogate and checked.clear and sag_ok:
        return _Found(theta, phi, checked, "")
    report(progress, 0.85, "finding the binding constraint")
    binding, xc = _binding(s, bounds, margin, surrogate and sag_ok)
    if xc is not None:
        theta, phi = _factors(xc, names, tune)
        checked = _designed(machine, groups, theta, phi or dict.fromkeys(names, 1.0), margin, scope)
    return _Found(theta, phi, checked, binding)


def _where(machine: Machine, scope: Scope) -> str:
    d = drive(machine)
    if scope == "nominal":
        return "at the nominal speed"
    return (
        f"over the whole operating range ({d.speed_rpm_min:g}–{d.speed_rpm_max:g} rpm of "
        f"the {d.body})"
    )


def design_isolators(
    machine: Machine,
    groups: Mapping[str, Sequence[str]] | None = None,
    stiffness_factor_range: Sequence[float] = (0.2, 5.0),
    tune_damping: bool = False,
    margin: float = 0.15,
    scope: Scope = "range",
    max_static_deflection_m: float | None = None,
    objective: Objective = "severity",
    progress: Progress | None = None,
) -> IsolatorDesign:
    """Stiffness factors per group (default: all elements by name stem) within the range
    that keep every oscillatory mode ``margin`` (relative to f_n) from every order's
    excitation over the operating range (``scope="range"``) or at the nominal speed,
    within the static deflection limit, with the least ``objective`` at nominal; damping
    factors in the same range too when ``tune_damping``. See the module's method."""
    if scope not in ("range", "nominal"):
        raise ModelError.single("scope", "must be 'range' or 'nominal'")
    if objective not in ("severity", "transmitted_force"):
        raise ModelError.single("objective", "must be 'severity' or 'transmitted_force'")
    chosen = _check(machine, groups, stiffness_factor_range, margin, max_static_deflection_m)
    names = list(chosen)
    before = static_deflection(machine, GRAVITY)  # refuses a weight on a free motion
    model = ScaledModel(machine)
    masks = np.array([model.rows({n: 0.0 for n in chosen[g]}) == 0.0 for g in names], float)
    s = _Search(model, masks, tune_damping, scope, objective, max_static_deflection_m)
    lo, hi = (math.log(float(v)) for v in stiffness_factor_range)
    bounds = [(lo, hi)] * (len(names) * (2 if tune_damping else 1))
    found = _find(machine, chosen, s, bounds, margin, scope, progress)
    theta, phi, checked, binding = found.theta, found.phi, found.checked, found.binding
    report(progress, 0.95, "before and after")
    margin_before, _ = _nominal_margin(model)
    margin_after, nearest = _nominal_margin(checked.model)
    design = IsolatorDesign(
        factors=theta,
        damping_factors=phi,
        groups=chosen,
        feasible=not binding,
        nominal_margin_before=margin_before,
        nominal_margin=margin_after,
        zones_before=len(resonance_zones(machine, margin_percent=100 * margin).zones),
        zones_after=len(checked.zones.zones),
        zones_clear=checked.clear,
        severity_before_mm_s=_severity(machine),
        severity_after_mm_s=_severity(checked.machine),
        floor_force_before_n=_floor_force(machine),
        floor_force_after_n=_floor_force(checked.machine),
        static_deflection_before_m=before.max_sag_m,
        static_deflection_max_m=checked.static.max_sag_m,
        margin=margin,
        scope=scope,
        objective=objective,
        stiffness_factor_range=[float(v) for v in stiffness_factor_range],
        binding=binding,
        evaluations=s.evaluations,
        definition=checked.machine.to_dict(),
        verdict="",
    )
    words = _factor_words(machine, chosen, theta)
    text = _verdict(design, words, _where(machine, scope), nearest, max_static_deflection_m)
    report(progress, 1.0, "done")
    return dataclasses.replace(design, verdict=text)
