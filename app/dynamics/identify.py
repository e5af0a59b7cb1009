"""Technical state: mode pairing by MAC, snapshot comparison, and identification of element
stiffness (and damping) factors from measured natural frequencies (model updating).

The model is linear in the factors: C(θ) = C₀ + Σ_g (θ_g − 1) C_g with C_g the stiffness of
element group g (B likewise), so the frequency sensitivities are analytic:
∂(ω_r²)/∂θ_g = v_rᵀ C_g v_r for mass-normalised v_r. The factors are fitted by bounded
nonlinear least squares (scipy.optimize.least_squares) on residuals scaled by the stated
measurement error, so (JᵀJ)⁻¹ is their covariance; an ill-conditioned or rank-deficient
Jacobian is reported as unidentifiable, naming the confounded groups.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
from scipy.optimize import OptimizeResult, least_squares, linear_sum_assignment

from .assembly import assemble
from .condition import apply_condition
from .modal import RIGID_TOL, modal_analysis
from .model import FloatArray, Issue, Machine, ModelError

#: Factors are searched within these bounds (×baseline).
FACTOR_BOUNDS = (0.02, 5.0)
#: Relative measurement errors assumed when the data states none.
DEFAULT_FREQUENCY_ERROR = 0.005
DEFAULT_DAMPING_ERROR = 0.10
DEFAULT_MAC_ERROR = 0.005
#: Above this condition number of the scaled Jacobian the groups are not told apart.
CONDITION_LIMIT = 1e4


def mac_matrix(
    a: np.ndarray[Any, Any], b: np.ndarray[Any, Any], weight: np.ndarray[Any, Any] | None = None
) -> FloatArray:
    """MAC_ij = |a_iᴴ W b_j|² / ((a_iᴴ W a_i)(b_jᴴ W b_j)) for shapes in columns; W = I or
    the mass matrix (mass-weighted MAC, independent of the units of the DOFs)."""
    Wb = b if weight is None else weight @ b
    Wa = a if weight is None else weight @ a
    num = np.abs(np.conj(a).T @ Wb) ** 2
    na = np.real(np.einsum("ij,ij->j", np.conj(a), Wa))
    nb = np.real(np.einsum("ij,ij->j", np.conj(b), Wb))
    den = np.outer(na, nb)
    return np.asarray(np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0))


def pair_by_mac(mac: FloatArray) -> list[tuple[int, int]]:
    """Pairs (i, j) maximising the total MAC (Hungarian assignment), in i order."""
    rows, cols = linear_sum_assignment(-mac)
    return sorted(zip(rows.tolist(), cols.tolist(), strict=True))


def pair_by_frequency(
    model_hz: Sequence[float] | FloatArray, measured_hz: Sequence[float] | FloatArray
) -> list[int]:
    """For each measured frequency the model mode it belongs to: an assignment minimising
    Σ |ln(f_model / f_measured)|, robust to missing and extra modes."""
    fm = np.maximum(np.asarray(model_hz, float), 1e-12)
    fx = np.maximum(np.asarray(measured_hz, float), 1e-12)
    cost = np.abs(np.log(fm[None, :] / fx[:, None]))
    rows, cols = linear_sum_assignment(cost)
    out = [0] * len(fx)
    for r, c in zip(rows, cols, strict=True):
        out[int(r)] = int(c)
    return out


# ---------------------------------------------------------------------------- comparison


def compare_modal(
    a: Mapping[str, Any], b: Mapping[str, Any], M: np.ndarray[Any, Any]
) -> dict[str, Any]:
    """Compare two modal results (the modal JSON) of machines with the same DOFs: elastic
    modes paired by mass-weighted MAC, with frequency and damping-ratio changes."""
    ea = [m for m in a["modes"] if not m["rigid_body"]]
    eb = [m for m in b["modes"] if not m["rigid_body"]]
    va = np.array([m["shape"] for m in ea]).T
    vb = np.array([m["shape"] for m in eb]).T
    mac = mac_matrix(va, vb, M) if ea and eb else np.zeros((len(ea), len(eb)))
    pairs = []
    for i, j in pair_by_mac(mac):
        fa, fb = ea[i]["frequency_hz"], eb[j]["frequency_hz"]
        za = a["damped_modes"][i]["damping_ratio"] if i < len(a["damped_modes"]) else None
        zb = b["damped_modes"][j]["damping_ratio"] if j < len(b["damped_modes"]) else None
        pairs.append(
            {
                "mode_a": ea[i]["index"],
                "mode_b": eb[j]["index"],
                "mac": float(mac[i, j]),
                "frequency_a_hz": fa,
                "frequency_b_hz": fb,
                "shift_hz": fb - fa,
                "shift_percent": 100 * (fb - fa) / fa if fa else 0.0,
                "damping_ratio_a": za,
                "damping_ratio_b": zb,
                "damping_ratio_change": None if za is None or zb is None else zb - za,
                "dominant_dof_a": ea[i]["dominant_dof"],
                "dominant_dof_b": eb[j]["dominant_dof"],
            }
        )
    return {
        "modes_a": [m["index"] for m in ea],
        "modes_b": [m["index"] for m in eb],
        "mac": mac.tolist(),
        "pairs": pairs,
    }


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
    """Measured natural frequencies (Hz), optional damping ratios and mode shapes at DOFs."""

    frequencies_hz: FloatArray
    damping_ratios: FloatArray | None = None
    shape_dofs: tuple[str, ...] = ()
    shapes: FloatArray | None = None  # (len(shape_dofs), n_modes)
    frequency_error: float = DEFAULT_FREQUENCY_ERROR
    damping_error: float = DEFAULT_DAMPING_ERROR
    mac_error: float = DEFAULT_MAC_ERROR

    @classmethod
    def from_dict(cls, data: Any, machine: Machine, path: str = "measured") -> Measured:
        """Validate ``{"frequencies_hz": [...], "damping_ratios"?, "shape_dofs"?,
        "mode_shapes"? (one list per mode), "frequency_error"?, "damping_error"?}``."""
        issues: list[Issue] = []
        if not isinstance(data, Mapping):
            raise ModelError.single(path, "must be an object with frequencies_hz")
        allowed = {
            "frequencies_hz",
            "damping_ratios",
            "shape_dofs",
            "mode_shapes",
            "frequency_error",
            "damping_error",
            "mac_error",
            "note",
        }
        issues += [Issue(f"{path}.{k}", "unknown field") for k in data if k not in allowed]

        def numbers(key: str, positive: bool) -> FloatArray | None:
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

        freq = numbers("frequencies_hz", True)
        if "frequencies_hz" not in data:
            issues.append(Issue(f"{path}.frequencies_hz", "required"))
        zeta = numbers("damping_ratios", False)
        if freq is not None and zeta is not None and len(zeta) != len(freq):
            issues.append(Issue(f"{path}.damping_ratios", "must have one value per frequency"))
        dofs = tuple(data.get("shape_dofs") or ())
        for i, label in enumerate(dofs):
            try:
                machine.dof_index(str(label))
            except KeyError:
                issues.append(Issue(f"{path}.shape_dofs[{i}]", f"unknown DOF label {label!r}"))
        shapes = None
        if data.get("mode_shapes") is not None:
            rows = data["mode_shapes"]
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
                        "one list per frequency, one value per shape_dofs entry",
                    )
                )
            else:
                shapes = np.array(rows, dtype=float).T
                if not np.isfinite(shapes).all():
                    issues.append(Issue(f"{path}.mode_shapes", "must be finite numbers"))
        errors = {}
        for key, default in (
            ("frequency_error", DEFAULT_FREQUENCY_ERROR),
            ("damping_error", DEFAULT_DAMPING_ERROR),
            ("mac_error", DEFAULT_MAC_ERROR),
        ):
            v = data.get(key, default)
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v < 1:
                issues.append(Issue(f"{path}.{key}", "must be a relative error between 0 and 1"))
                v = default
            errors[key] = float(v)
        if issues:
            raise ModelError(issues)
        assert freq is not None
        return cls(
            freq,
            zeta,
            dofs,
            shapes,
            errors["frequency_error"],
            errors["damping_error"],
            errors["mac_error"],
        )


@dataclass
class _Model:
    machine: Machine
    groups: dict[str, list[str]]
    M: FloatArray
    C0: FloatArray
    B0: FloatArray
    Cg: list[FloatArray]
    Bg: list[FloatArray]
    evaluations: int = 0
    jacobians: int = 0
    shape_rows: list[int] = field(default_factory=list)

    @classmethod
    def build(cls, machine: Machine, groups: Mapping[str, Sequence[str]]) -> _Model:
        mats = assemble(machine, sparse=False)
        Cg, Bg = [], []
        all_names = [e.name for e in machine.elements]
        for names in groups.values():
            only = {n: {"stiffness": 0.0, "damping": 0.0} for n in all_names if n not in names}
            part = assemble(apply_condition(machine, only), sparse=False)
            Cg.append(part.C)
            Bg.append(part.B)
        return cls(machine, {k: list(v) for k, v in groups.items()}, mats.M, mats.C, mats.B, Cg, Bg)

    def stiffness(self, theta: FloatArray) -> FloatArray:
        return self.C0 + sum(
            ((t - 1.0) * c for t, c in zip(theta, self.Cg, strict=True)), np.zeros_like(self.C0)
        )

    def damping(self, phi: FloatArray) -> FloatArray:
        return self.B0 + sum(
            ((p - 1.0) * b for p, b in zip(phi, self.Bg, strict=True)), np.zeros_like(self.B0)
        )

    def modes(self, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Elastic eigenvalues ω² (ascending) and mass-normalised shapes."""
        self.evaluations += 1
        lam, V = sla.eigh(self.stiffness(theta), self.M, check_finite=False)
        keep = lam > RIGID_TOL * max(float(lam.max()), 1e-300)
        return lam[keep], V[:, keep]


def identify(
    machine: Machine,
    measured: Measured,
    groups: Mapping[str, Sequence[str]] | None = None,
    *,
    damping: bool | None = None,
    jacobian: str = "analytic",
) -> dict[str, Any]:
    """Fit stiffness (and, with measured damping ratios, damping) factors per element group
    to measured data; the report as a JSON-ready dict (see README, Technical state)."""
    groups = dict(groups) if groups else default_groups(machine)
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
    model = _Model.build(machine, groups)
    n_g = len(groups)
    n_par = n_g * (2 if fit_damping else 1)
    lam0, _ = model.modes(np.ones(n_g))
    f0 = np.sqrt(lam0) / (2 * np.pi)
    shape_idx = [machine.dof_index(d) for d in measured.shape_dofs]

    def pairing(lam: FloatArray, V: FloatArray) -> list[int]:
        f = np.sqrt(lam) / (2 * np.pi)
        if measured.shapes is not None:
            mac = mac_matrix(measured.shapes, V[shape_idx])
            # MAC decides, the frequency breaks ties between near-identical shapes
            cost = -mac + 0.1 * np.abs(np.log(f[None, :] / measured.frequencies_hz[:, None]))
            rows, cols = linear_sum_assignment(cost)
            out = [0] * len(rows)
            for r, c in zip(rows, cols, strict=True):
                out[int(r)] = int(c)
            return out
        return pair_by_frequency(f, measured.frequencies_hz)

    fx = measured.frequencies_hz
    sigma_f = measured.frequency_error * fx

    def damping_ratios(theta: FloatArray, phi: FloatArray, idx: list[int]) -> FloatArray:
        m = Machine(machine.name, machine.bodies, _scaled(machine, groups, theta, phi))
        r = modal_analysis(m)
        zeta = r.damping_ratios
        wn = r.natural_omega
        elastic_w = np.sqrt(model.modes(theta)[0])
        out = []
        for j in idx:  # damped entry nearest each paired elastic mode
            out.append(float(zeta[int(np.argmin(np.abs(wn - elastic_w[j])))]))
        return np.array(out)

    def split(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        return x[:n_g], (x[n_g:] if fit_damping else np.ones(n_g))

    def residuals(x: FloatArray) -> FloatArray:
        theta, phi = split(x)
        lam, V = model.modes(theta)
        idx = pairing(lam, V)
        f = np.sqrt(lam[idx]) / (2 * np.pi)
        res = (f - fx) / sigma_f
        if measured.shapes is not None:
            mac = mac_matrix(measured.shapes, V[shape_idx][:, idx])
            res = np.concatenate([res, (1.0 - np.diag(mac)) / measured.mac_error])
        if fit_damping:
            assert measured.damping_ratios is not None
            z = damping_ratios(theta, phi, idx)
            sz = measured.damping_error * np.maximum(measured.damping_ratios, 1e-3)
            res = np.concatenate([res, (z - measured.damping_ratios) / sz])
        return res

    def jac(x: FloatArray) -> FloatArray:
        model.jacobians += 1
        theta, _ = split(x)
        lam, V = model.modes(theta)
        idx = pairing(lam, V)
        Vp = V[:, idx]
        w = np.sqrt(lam[idx])
        # ∂f/∂θ_g = vᵀ C_g v / (2ω · 2π)
        J = (
            np.stack(
                [np.einsum("ij,ik,kj->j", Vp, Cg, Vp) / (2 * w * 2 * np.pi) for Cg in model.Cg],
                axis=1,
            )
            / sigma_f[:, None]
        )
        if measured.shapes is None and not fit_damping:
            return J
        # MAC and damping terms: forward differences (their derivatives are not closed-form)
        base = residuals(x)[len(fx) :]
        Jrest = np.zeros((len(base), n_par))
        for k in range(n_par):
            step = 1e-6 * max(1.0, abs(x[k]))
            xk = x.copy()
            xk[k] += step
            Jrest[:, k] = (residuals(xk)[len(fx) :] - base) / step
        Jf = np.zeros((len(fx), n_par))
        Jf[:, :n_g] = J
        return np.vstack([Jf, Jrest])

    if len(fx) > len(f0):
        raise ModelError.single(
            "measured.frequencies_hz", f"{len(fx)} frequencies but the model has {len(f0)} modes"
        )
    lo, hi = FACTOR_BOUNDS

    def solve(x0: FloatArray) -> OptimizeResult:
        return least_squares(
            residuals,
            x0,
            jac=jac if jacobian == "analytic" else "2-point",
            bounds=(lo, hi),
            x_scale="jac",
            method="trf",
        )

    # several starts (baseline, and each group alone degraded): a second minimum as good as
    # the best means the data cannot tell those groups apart (e.g. symmetric isolators)
    starts = [np.ones(n_par)]
    for k in range(n_g):
        x0 = np.ones(n_par)
        x0[k] = 0.6
        starts.append(x0)
    solutions = [solve(x0) for x0 in starts]
    sol = min(solutions, key=lambda r: float(r.cost))
    J = np.asarray(sol.jac)
    sv = np.linalg.svd(J, compute_uv=False) if J.size else np.zeros(0)
    cond = float(sv[0] / sv[-1]) if len(sv) and sv[-1] > 0 else math.inf
    n_obs = J.shape[0]
    identifiable = n_obs >= n_par and cond < CONDITION_LIMIT
    param_names = [f"{g}.stiffness" for g in groups] + (
        [f"{g}.damping" for g in groups] if fit_damping else []
    )
    confounded: list[list[str]] = []
    std = np.full(n_par, math.nan)
    if identifiable:
        cov = np.linalg.inv(J.T @ J)
        std = np.sqrt(np.diag(cov))
    else:
        _, s, Vt = np.linalg.svd(J, full_matrices=True)
        s_full = np.concatenate([s, np.zeros(n_par - len(s))])
        for k in range(n_par):
            if s_full[k] <= s_full[0] / CONDITION_LIMIT or k >= n_obs:
                vec = Vt[k]
                involved = [param_names[i] for i in np.flatnonzero(np.abs(vec) > 0.2)]
                if involved:
                    confounded.append(involved)
    # rivals: other minima that fit (cost within χ² 2 of the best) yet differ by > 3σ
    spread = std if identifiable else np.full(n_par, 0.05)
    for other in solutions:
        if float(other.cost) > float(sol.cost) + 2.0:
            continue
        differ = np.abs(np.asarray(other.x) - np.asarray(sol.x)) > 3 * np.maximum(spread, 0.01)
        if np.count_nonzero(differ):
            rival = [param_names[i] for i in np.flatnonzero(differ)]
            if rival not in confounded:
                confounded.append(rival)
    if confounded:
        identifiable = False
    theta, phi = split(np.asarray(sol.x))
    lam, V = model.modes(theta)
    idx = pairing(lam, V)
    f_fit = np.sqrt(lam[idx]) / (2 * np.pi)
    report_groups = []
    for k, (g, members) in enumerate(groups.items()):
        entry: dict[str, Any] = {
            "group": g,
            "elements": members,
            "stiffness_factor": float(theta[k]),
            "stiffness_std": _finite(std[k]),
        }
        if fit_damping:
            entry["damping_factor"] = float(phi[k])
            entry["damping_std"] = _finite(std[n_g + k])
        entry["verdict"] = _verdict(g, entry, identifiable, confounded, param_names)
        report_groups.append(entry)
    residual_rows = [
        {
            "measured_hz": float(fx[i]),
            "model_hz": float(f_fit[i]),
            "baseline_hz": float(f0[idx[i]]),
            "model_mode": int(idx[i]) + 1,
            "residual_percent": float(100 * (f_fit[i] - fx[i]) / fx[i]),
        }
        for i in range(len(fx))
    ]
    return {
        "groups": report_groups,
        "identifiable": bool(identifiable),
        "condition_number": _finite(cond),
        "confounded": confounded,
        "residuals": residual_rows,
        "rms_residual_percent": float(
            np.sqrt(np.mean([r["residual_percent"] ** 2 for r in residual_rows]))
        ),
        "cost": float(sol.cost),
        "evaluations": model.evaluations,
        "jacobian_evaluations": model.jacobians if jacobian == "analytic" else int(sol.njev or 0),
        "method": f"scipy.optimize.least_squares (trf, bounds {lo}–{hi}, {jacobian} Jacobian)",
        "frequency_error": measured.frequency_error,
        "damping_fitted": bool(fit_damping),
        "condition": _condition(groups, theta, phi if fit_damping else None),
    }


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _scaled(
    machine: Machine, groups: Mapping[str, Sequence[str]], theta: FloatArray, phi: FloatArray
) -> tuple[Any, ...]:
    cond = _condition(groups, theta, phi)
    return apply_condition(machine, cond).elements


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


def _verdict(
    group: str,
    entry: Mapping[str, Any],
    identifiable: bool,
    confounded: list[list[str]],
    names: list[str],
) -> str:
    mine = [c for c in confounded if any(p.startswith(f"{group}.") for p in c)]
    if not identifiable and mine:
        others = sorted({p.split(".")[0] for c in mine for p in c} - {group})
        with_ = f" with {', '.join(others)}" if others else ""
        return f"{group}: not identifiable from these data (confounded{with_})"
    k, s = entry["stiffness_factor"], entry.get("stiffness_std")
    text = f"{group}: stiffness {100 * k:.0f}%" + (f" ± {100 * s:.1f}%" if s is not None else "")
    if "damping_factor" in entry:
        d, sd = entry["damping_factor"], entry.get("damping_std")
        text += f", damping {100 * d:.0f}%" + (f" ± {100 * sd:.1f}%" if sd is not None else "")
    return text + " of baseline"
