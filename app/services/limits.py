"""The limits policy: every analysis's cost, checked against its budget before any work.

One cost model per analysis kind, in units of about one multiply-add of the dominant dense
linear algebra (an eigen-decomposition or a solve of the DOF × DOF system is ~DOF³):

============================  ===================================  ==================
kind                          cost                                 budget (setting)
============================  ===================================  ==================
modal (and each snapshot)     DOF² × modes (all modes: DOF³)       MAX_COST_MODAL
response                      DOF² × (DOF + samples)               MAX_COST_RESPONSE
harmonic                      DOF³ × loads                         MAX_COST_HARMONIC
frf                           DOF² × (DOF + points)                MAX_COST_FRF
unbalance, zones, campbell,   DOF³ × speeds × orders               MAX_COST_SWEEP
transmitted
static                        DOF³ (one SVD of the stiffness       MAX_COST_MODAL
                              factor)
identify                      groups × starts × DOF³ (starts =     MAX_COST_IDENTIFY
                              groups + 1)
compare, trend                DOF³ × (snapshots + 1)               MAX_COST_CONDITION
ema (modal estimate)          FRFs × lines × (2 × max order)²      MAX_COST_EMA
tolerance                     DOF³ × samples × orders              MAX_COST_SWEEP
isolator-design               DOF³ × evaluations (population ×     MAX_COST_IDENTIFY
                              dimensions × (generations + 1))
============================  ===================================  ==================

``orders`` counts every excitation order of every rotor (at least 1). Besides the budgets,
the size rules that each analysis had (points, speeds, band points, DOF of a dense solve,
response values, time span) live here too. A refusal is a :class:`LimitExceeded` (422)
that names the setting and states the request's cost.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from app.config import Settings
from app.dynamics import Machine
from app.dynamics.identify import default_groups
from app.dynamics.isolators import GENERATIONS, POPULATION
from app.errors import LimitExceeded

Kind = Literal[
    "modal",
    "response",
    "harmonic",
    "frf",
    "unbalance",
    "resonance-zones",
    "campbell",
    "identify",
    "compare",
    "trend",
    "ema",
    "tolerance",
    "isolator-design",
    "static",
    "transmitted",
]

#: The budget (Settings attribute) of each kind.
BUDGET: dict[str, str] = {
    "modal": "max_cost_modal",
    "response": "max_cost_response",
    "harmonic": "max_cost_harmonic",
    "frf": "max_cost_frf",
    "unbalance": "max_cost_sweep",
    "resonance-zones": "max_cost_sweep",
    "campbell": "max_cost_sweep",
    "identify": "max_cost_identify",
    "compare": "max_cost_condition",
    "trend": "max_cost_condition",
    "ema": "max_cost_ema",
    "tolerance": "max_cost_sweep",
    "isolator-design": "max_cost_identify",
    "static": "max_cost_modal",
    "transmitted": "max_cost_sweep",
}


@dataclass(frozen=True)
class Size:
    """What the costs depend on in a machine definition."""

    dof: int
    elements: int
    orders: int

    @classmethod
    def of(cls, definition: Mapping[str, Any]) -> Size:
        bodies = definition.get("bodies") or []
        rotors = definition.get("rotors") or []
        orders = sum(len(r.get("orders") or [1]) for r in rotors if isinstance(r, Mapping))
        return cls(6 * len(bodies), len(definition.get("elements") or []), max(1, orders))


@dataclass(frozen=True)
class Cost:
    """A request's cost: its value and the formula with the request's numbers."""

    value: float
    formula: str


def cost(kind: str, size: Size, params: Mapping[str, Any]) -> Cost:
    """The cost of analysis ``kind`` on a machine of ``size`` with request ``params``."""
    n = size.dof
    if kind == "modal":
        modes = params.get("modes") or n
        k = min(int(modes), n)
        return Cost(float(n) ** 2 * k, f"DOF² × modes = {n}² × {k}")
    if kind == "response":
        s = int(params["samples"])
        return Cost(float(n) ** 2 * (n + s), f"DOF² × (DOF + samples) = {n}² × ({n} + {s})")
    if kind == "harmonic":
        loads = max(1, len(params.get("loads") or []))
        return Cost(float(n) ** 3 * loads, f"DOF³ × loads = {n}³ × {loads}")
    if kind == "frf":
        p = int(params["points"])
        return Cost(float(n) ** 2 * (n + p), f"DOF² × (DOF + points) = {n}² × ({n} + {p})")
    if kind == "static":
        return Cost(float(n) ** 3, f"DOF³ = {n}³")
    if kind in ("unbalance", "resonance-zones", "campbell", "transmitted"):
        s = int(params["speeds"])
        return Cost(
            float(n) ** 3 * s * size.orders,
            f"DOF³ × speeds × orders = {n}³ × {s} × {size.orders}",
        )
    if kind == "identify":
        groups = params["groups"]
        g = len(groups) if isinstance(groups, Mapping) else int(groups)
        return Cost(
            float(g) * (g + 1) * float(n) ** 3,
            f"groups × starts × DOF³ = {g} × {g + 1} × {n}³",
        )
    if kind in ("compare", "trend"):
        s = int(params.get("snapshots", 1))
        return Cost(float(n) ** 3 * (s + 1), f"DOF³ × (snapshots + 1) = {n}³ × ({s} + 1)")
    if kind == "ema":
        frfs, lines, order = int(params["frfs"]), int(params["lines"]), 2 * int(params["max_order"])
        return Cost(
            float(frfs) * lines * order**2,
            f"FRFs × lines × (2 × max order)² = {frfs} × {lines} × {order}²",
        )
    if kind == "tolerance":
        s = int(params["samples"])
        return Cost(
            float(n) ** 3 * s * size.orders,
            f"DOF³ × samples × orders = {n}³ × {s} × {size.orders}",
        )
    if kind == "isolator-design":
        return _design_cost(n, params)
    raise ValueError(f"no cost model for {kind!r}")  # a programming error, not a request's


def _design_cost(n: int, params: Mapping[str, Any]) -> Cost:
    """The isolator search's evaluations at most: population × dimensions × (generations
    + 1), dimensions = groups (twice with tuned damping)."""
    groups = params["groups"]
    g = len(groups) if isinstance(groups, Mapping) else int(groups)
    dims = g * (2 if params.get("tune_damping") else 1)
    evaluations = POPULATION * dims * (GENERATIONS + 1)
    return Cost(
        float(n) ** 3 * evaluations,
        f"DOF³ × evaluations = {n}³ × {POPULATION} × {dims} × {GENERATIONS + 1}",
    )


def check_budget(
    kind: str, definition: Mapping[str, Any], params: Mapping[str, Any], settings: Settings
) -> Cost:
    """The request's cost, or LimitExceeded naming the budget when it is over."""
    if kind == "isolator-design" and params.get("groups") is None:  # by name stem
        params = {**params, "groups": len(default_groups(Machine.from_dict(definition)))}
    c = cost(kind, Size.of(definition), params)
    name = BUDGET[kind]
    budget = float(getattr(settings, name))
    if c.value > budget:
        raise LimitExceeded(
            f"this {kind} request costs {c.value:.3g} ({c.formula}), over the limit of "
            f"{budget:.3g} ({name.upper()})",
            "",
        )
    return c


# ------------------------------------------------------------------ size rules per kind


def check_modal(definition: Mapping[str, Any], modes: int | None, settings: Settings) -> None:
    n = Size.of(definition).dof
    if n > settings.max_dense_dof and (modes is None or 3 * modes > n):
        raise LimitExceeded(
            f"a machine of {n} DOF needs modes ≤ {n // 3}: a full analysis is limited to "
            f"{settings.max_dense_dof} DOF (MAX_DENSE_DOF)",
            "modes",
        )


def check_response(
    definition: Mapping[str, Any], t_end: float, samples: int, settings: Settings
) -> None:
    check_dense("response", definition, settings)
    n = Size.of(definition).dof
    if t_end > settings.max_t_end:
        raise LimitExceeded(f"must be ≤ {settings.max_t_end} s (MAX_T_END)", "t_end")
    if samples * n > settings.max_response_values:
        raise LimitExceeded(
            f"samples × DOF = {samples} × {n} = {samples * n} exceeds the limit of "
            f"{settings.max_response_values} (MAX_RESPONSE_VALUES)",
            "samples",
        )


def check_dense(what: str, definition: Mapping[str, Any], settings: Settings) -> None:
    """An analysis on dense matrices (every mode, a dense solve) within MAX_DENSE_DOF."""
    n = Size.of(definition).dof
    if n > settings.max_dense_dof:
        raise LimitExceeded(
            f"a {what} is limited to {settings.max_dense_dof} DOF (MAX_DENSE_DOF); "
            f"this machine has {n}",
            "machine",
        )


def check_operating(kind: str, req: Mapping[str, Any], settings: Settings) -> None:
    """Points, band and speeds of the operating-condition analyses (what the request alone
    decides, checked before the machine is loaded)."""
    field = "outputs" if "outputs" in req else "points"
    listed = req.get(field)
    points = len(listed) if isinstance(listed, list) else 0
    if points > settings.max_output_points:
        raise LimitExceeded(
            f"{points} points exceed the limit of {settings.max_output_points} (MAX_OUTPUT_POINTS)",
            field,
        )
    if kind == "frf":
        if req["points"] > settings.max_band_points:
            raise LimitExceeded(f"must be ≤ {settings.max_band_points} (MAX_BAND_POINTS)", "points")
        if req["f_max_hz"] <= req["f_min_hz"]:
            raise LimitExceeded("must be greater than f_min_hz", "f_max_hz")
    if req.get("speeds", 0) > settings.max_speeds:
        raise LimitExceeded(f"must be ≤ {settings.max_speeds} (MAX_SPEEDS)", "speeds")


def check(
    kind: str, definition: Mapping[str, Any], params: Mapping[str, Any], settings: Settings
) -> Cost:
    """Every rule of ``kind`` for this machine and request: the size rules, then the budget.
    Call before any work starts."""
    if kind == "modal":
        check_modal(definition, params.get("modes"), settings)
    elif kind == "response":
        check_response(definition, params["t_end"], params["samples"], settings)
    elif kind in ("harmonic", "frf", "unbalance", "resonance-zones", "campbell", "transmitted"):
        check_operating(kind, params, settings)
    elif kind == "static":
        check_dense("static deflection", definition, settings)
    return check_budget(kind, definition, params, settings)
