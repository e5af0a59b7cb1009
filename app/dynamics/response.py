"""Free damped response q(t), q̇(t) of M q̈ + B q̇ + C q = 0 from q(0), q̇(0).

The state x = [q, q̇] obeys ẋ = A x with A = [[0, I], [−M⁻¹C, −M⁻¹B]], so at uniform
samples x_{k} = Φᵏ x₀ with Φ = exp(A Δt) (scipy's Padé scaling-and-squaring). This is
exact for the linear system — no integration step error — and stays correct when A is
defective, as it is for free rigid-body modes (a spindle given a spin rate turns at a
constant rate), where a modal (eigenvector) expansion would fail. The samples are filled
by doubling: x_{j+2ᵏ} = Φ^{2ᵏ} x_j for a block of j at once, so only ~log₂(samples)
matrix products are needed.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
from threadpoolctl import ThreadpoolController

from .assembly import SystemMatrices, assemble
from .model import FloatArray, Issue, Machine, ModelError
from .results import Result, about

InitialValues = Mapping[str, float] | FloatArray | None

#: Below this state size the products run on one BLAS thread: for small matrices the
#: hand-off to a second thread costs more than it saves (10× on FD-3 on two cores).
SINGLE_THREAD_MAX_STATE = 400
_BLAS = ThreadpoolController()
_BLAS_LIBS = _BLAS.select(user_api="blas").lib_controllers


@dataclass(frozen=True, eq=False)
class ResponseResult:
    """Time samples t (s), displacements q (samples × n; m or rad) and velocities v (m/s, rad/s)."""

    t: FloatArray
    dof_labels: list[str]
    q: FloatArray
    v: FloatArray

    def to_dict(self) -> dict[str, Any]:
        """The response JSON document (:class:`ResponseDocument`)."""
        return ResponseDocument(
            t=self.t.tolist(),
            dof_labels=self.dof_labels,
            q=dict(zip(self.dof_labels, self.q.T.tolist(), strict=True)),
            v=dict(zip(self.dof_labels, self.v.T.tolist(), strict=True)),
        ).to_dict()


@dataclass(frozen=True)
class ResponseDocument(Result):
    """The free response's JSON document: q(t) and q̇(t) by DOF label."""

    t: list[float] = field(metadata=about("time, s"))
    dof_labels: list[str]
    q: dict[str, list[float]] = field(metadata=about("displacements by label, m or rad"))
    v: dict[str, list[float]] = field(metadata=about("velocities by label, m/s or rad/s"))


def state_matrix(mats: SystemMatrices) -> FloatArray:
    """A = [[0, I], [−M⁻¹C, −M⁻¹B]] (2n × 2n, dense)."""
    d = mats.dense()
    n = d.M.shape[0]
    factor = sla.cho_factor(d.M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -sla.cho_solve(factor, d.C)
    A[n:, n:] = -sla.cho_solve(factor, d.B)
    return A


def initial_vector(machine: Machine, values: InitialValues, path: str) -> FloatArray:
    """A length-n vector from ``{label: value}`` (missing labels are 0) or an array."""
    n = machine.n_dof
    out = np.zeros(n)
    if values is None:
        return out
    if isinstance(values, np.ndarray):
        if values.shape != (n,) or not np.all(np.isfinite(values)):
            raise ModelError.single(path, f"must be {n} finite numbers")
        return values.astype(float)
    if not isinstance(values, Mapping):
        raise ModelError.single(path, "must be an object {DOF label: value}")
    issues: list[Issue] = []
    for label, value in values.items():
        p = f"{path}[{label}]"
        try:
            i = machine.dof_index(str(label))
        except KeyError:
            issues.append(
                Issue(p, "unknown DOF label (expected '<body>.<x|y|z|rx|ry|rz>' of this machine)")
            )
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            issues.append(Issue(p, "must be a number"))
        elif not math.isfinite(value):
            issues.append(Issue(p, "must be a finite number"))
        else:
            out[i] = float(value)
    if issues:
        raise ModelError(issues)
    return out


def check_times(t_end: Any, samples: Any) -> None:
    """t_end: finite, > 0 (s); samples: integer ≥ 2."""
    issues = []
    if isinstance(t_end, bool) or not isinstance(t_end, int | float) or not math.isfinite(t_end):
        issues.append(Issue("t_end", "must be a finite number"))
    elif t_end <= 0:
        issues.append(Issue("t_end", "must be > 0"))
    if isinstance(samples, bool) or not isinstance(samples, int):
        issues.append(Issue("samples", "must be an integer"))
    elif samples < 2:
        issues.append(Issue("samples", "must be >= 2"))
    if issues:
        raise ModelError(issues)


def _one_blas_thread(state_size: int) -> AbstractContextManager[Any]:
    """One BLAS thread for a state of up to SINGLE_THREAD_MAX_STATE (nothing to do when
    the libraries run one already, as in the service's workers: the limit costs ~40 µs)."""
    if state_size > SINGLE_THREAD_MAX_STATE or all(c.num_threads == 1 for c in _BLAS_LIBS):
        return contextlib.nullcontext()
    limit: AbstractContextManager[Any] = _BLAS.limit(limits=1, user_api="blas")
    return limit


def propagate(A: FloatArray, x0: FloatArray, dt: float, samples: int) -> FloatArray:
    """States x(k Δt), k = 0 … samples−1, of ẋ = A x, as a (samples × 2n) array."""
    with _one_blas_thread(x0.size):
        X = np.empty((samples, x0.size))
        X[0] = x0
        P = sla.expm(A * dt)
        filled = 1
        while filled < samples:
            count = min(filled, samples - filled)
            X[filled : filled + count] = X[:count] @ P.T  # P = Φ^filled
            filled += count
            if filled < samples:
                P = P @ P
    return X


def free_response(
    machine: Machine,
    initial: InitialValues = None,
    initial_velocity: InitialValues = None,
    *,
    t_end: float,
    samples: int,
    matrices: SystemMatrices | None = None,
) -> ResponseResult:
    """Free damped response over [0, t_end] s at ``samples`` uniform instants.

    initial: q(0) as ``{"frame.x": 0.001}`` (m, rad); initial_velocity: q̇(0) (m/s, rad/s).
    """
    check_times(t_end, samples)
    issues: list[Issue] = []
    vecs = []
    for path, vals in (("initial", initial), ("initial_velocity", initial_velocity)):
        try:
            vecs.append(initial_vector(machine, vals, path))
        except ModelError as err:
            issues += err.issues
    if issues:
        raise ModelError(issues)
    A = state_matrix(matrices if matrices is not None else assemble(machine, sparse=False))
    n = machine.n_dof
    X = propagate(A, np.concatenate(vecs), float(t_end) / (samples - 1), samples)
    t = np.linspace(0.0, float(t_end), samples)
    return ResponseResult(t=t, dof_labels=machine.dof_labels, q=X[:, :n], v=X[:, n:])


def mechanical_energy(mats: SystemMatrices, result: ResponseResult) -> FloatArray:
    """E(t) = ½ q̇ᵀ M q̇ + ½ qᵀ C q at each sample, J."""
    d = mats.dense()
    q, v = result.q, result.v
    return np.asarray(
        0.5 * np.einsum("ti,ij,tj->t", v, d.M, v) + 0.5 * np.einsum("ti,ij,tj->t", q, d.C, q)
    )


def dominant_decay_rate(
    machine: Machine,
    modal: Mapping[str, Any],
    initial: InitialValues,
    initial_velocity: InitialValues,
) -> float | None:
    """Decay rate α (1/s) of the elastic mode holding most of the initial energy
    ½(ω² a² + b²), a = vᵀM q(0), b = vᵀM q̇(0), from the modal analysis document
    (``ModalResult.to_dict()``); None if nothing moves."""
    mats = assemble(machine, sparse=False)
    q0 = initial_vector(machine, initial, "initial")
    v0 = initial_vector(machine, initial_velocity, "initial_velocity")
    elastic = [m for m in modal["modes"] if not m["rigid_body"]]
    if not elastic or not modal["damped_modes"]:
        return None
    V = np.array([m["shape"] for m in elastic]).T
    w = np.array([m["omega_rad_s"] for m in elastic])
    a, b = V.T @ (mats.M @ q0), V.T @ (mats.M @ v0)
    energy = 0.5 * (w**2 * a**2 + b**2)
    if not np.any(energy > 0):
        return None
    target = float(w[int(np.argmax(energy))]) / (2 * np.pi)
    nearest = min(modal["damped_modes"], key=lambda d: abs(d["natural_frequency_hz"] - target))
    return float(nearest["decay_rate_per_s"])
