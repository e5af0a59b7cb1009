"""Weighted LSFD: residues of given poles, their variances and the poles' uncertainty.

The model of FRF k on the lines ω (rad/s): H_k(ω) = c(ω) Σ_r [A_kr/(iω − p_r) +
Ā_kr/(iω − p̄_r)] + lower and upper residual terms (complex constants times c(ω)/(iω)²
and c(ω): the modes below and above the band), c = 1, iω, (iω)² for receptance,
mobility, accelerance. sdypy-EMA's ``LSFD`` fits the same model unweighted; here every
line is weighted by one weight common to all FRFs (:func:`app.dynamics.ema.line_weights`),
so one QR factorisation of the weighted basis serves every FRF (:func:`fit`, linear: the
poles are not moved; :func:`refine` then moves them to the model's least-squares poles).

Each FRF's noise level s²_k is its weighted residual per degree of freedom; the residues'
variances are s²_k diag((XᵀX)⁻¹). The poles' covariance is the inverse of the Fisher
information Σ_k D_kᵀ(I − P)D_k / s²_k of the weighted model's derivatives D_k with
respect to (Re p, Im p), the residues' columns projected out (P = X(XᵀX)⁻¹Xᵀ): the
first-order uncertainty the noise leaves on the poles with the residues free. Every D_k
is a combination of the same 4n columns (per pole W·c/(iω − p)², times i, and both for
p̄) with FRF k's residues as coefficients, so the information is formed from those
columns' projected Gram matrix (4n × 4n), not from FRFs × 2n columns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import FloatArray
from .plscf import ComplexArray

KIND_POWER = {"receptance": 0, "mobility": 1, "accelerance": 2}


@dataclass(frozen=True, eq=False)
class Fit:
    """Residues A (FRFs × modes, complex), the reconstruction (FRFs × lines), the
    residues' variances (FRFs × modes, real and imaginary parts summed), each FRF's
    weighted residual per degree of freedom s², the orthonormal basis Q of the
    weighted columns (2·lines × columns) with the weights, and the weighted residual E
    (2·lines × FRFs, real parts over imaginary; for :func:`pole_sigma`, :func:`refine`)."""

    poles: ComplexArray
    A: ComplexArray
    H_fit: ComplexArray
    residue_var: FloatArray
    s2: FloatArray
    Q: FloatArray
    weights: FloatArray
    E: FloatArray


def _basis(poles: ComplexArray, w: FloatArray, kind: str) -> ComplexArray:
    """Lines × (2R + 4) complex columns: per mode the real and imaginary residue parts'
    columns, then lower and upper residuals (real, imaginary)."""
    iw = 1j * w[:, None]
    c = iw ** KIND_POWER[kind]
    a, b = c / (iw - poles[None, :]), c / (iw - np.conj(poles)[None, :])
    modal = np.stack([a + b, 1j * (a - b)], axis=2).reshape(len(w), 2 * len(poles))
    lower, upper = c / iw**2, c
    return np.concatenate([modal, lower, 1j * lower, upper, 1j * upper], axis=1)


def _ri(x: ComplexArray) -> FloatArray:
    """Complex rows (lines) → real parts stacked over imaginary parts."""
    return np.concatenate([x.real, x.imag], axis=0)


def fit(
    poles: ComplexArray, H: ComplexArray, weights: FloatArray, f_hz: FloatArray, kind: str
) -> Fit:
    """Residues of ``poles`` (rad/s, Im > 0) in FRFs H (FRFs × lines) with one weight per
    line (``weights``, lines), their variances and each FRF's noise level."""
    w = 2 * np.pi * f_hz
    B = _basis(np.asarray(poles, complex), w, kind)
    X = _ri(weights[:, None] * B)  # 2·lines × cols
    Y = _ri((weights[None, :] * H).T)  # 2·lines × FRFs
    scale = np.linalg.norm(X, axis=0) + 1e-300
    Q, Rm = np.linalg.qr(X / scale[None, :])
    coef = np.linalg.solve(Rm, Q.T @ Y) / scale[:, None]  # cols × FRFs
    E = Y - X @ coef
    dof = max(X.shape[0] - X.shape[1], 1)
    s2 = np.sum(E**2, axis=0) / dof
    R = len(poles)
    Ri = np.linalg.inv(Rm)
    d = (np.sum(Ri**2, axis=1) / scale**2)[: 2 * R]  # diag((XᵀX)⁻¹) of the residue parts
    var = s2[:, None] * (d[0::2] + d[1::2])[None, :]
    A = (coef[0 : 2 * R : 2] + 1j * coef[1 : 2 * R : 2]).T
    H_fit = (B @ coef).T
    return Fit(np.asarray(poles, complex), A, H_fit, var, s2, Q, weights, E)


def _pole_columns(fitted: Fit, w: FloatArray, kind: str, which: list[int]) -> FloatArray:
    """2·lines × 4n real columns spanning the weighted model's derivatives with respect to
    the poles ``which``: per pole W·c/(iω − p)², the same times i, and both for p̄."""
    iw = 1j * w[:, None]
    c = iw ** KIND_POWER[kind]
    p = fitted.poles[which]
    Wl = fitted.weights[:, None]
    da, db = Wl * c / (iw - p[None, :]) ** 2, Wl * c / (iw - np.conj(p)[None, :]) ** 2
    G = np.stack([da, 1j * da, db, 1j * db], axis=2).reshape(len(w), 4 * len(which))
    return _ri(G)


def _pole_coefficients(A: ComplexArray) -> FloatArray:
    """FRFs × 4n × 2n: the derivative of FRF k's weighted model with respect to (Re p_r,
    Im p_r) is the columns of :func:`_pole_columns` times block r of this (A = A_kr;
    ∂/∂Re p = A·a′ + Ā·b′, ∂/∂Im p = i(A·a′ − Ā·b′))."""
    K, n = A.shape
    T = np.zeros((K, 4 * n, 2 * n))
    re, im = A.real, A.imag
    for r in range(n):
        rows, x, y = slice(4 * r, 4 * r + 4), 2 * r, 2 * r + 1
        T[:, rows, x] = np.stack([re, im, re, -im], axis=1)[:, :, r]
        T[:, rows, y] = np.stack([-im, re, -im, -re], axis=1)[:, :, r]
    return T


def _fisher(
    fitted: Fit, f_hz: FloatArray, kind: str, which: list[int], s2: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Fisher information (2n × 2n over Re p, Im p of the poles ``which``, residues
    projected out, FRF k's noise variance s2[k]) and the gradient Σ_k Dₖᵀeₖ/s²ₖ of half
    the weighted cost's decrease along them (eₖ: FRF k's weighted residual)."""
    G = _pole_columns(fitted, 2 * np.pi * f_hz, kind, which)
    Gp = G - fitted.Q @ (fitted.Q.T @ G)
    T = _pole_coefficients(fitted.A[:, which]) / np.sqrt(np.maximum(s2, 1e-300))[:, None, None]
    info = np.einsum("kia,ij,kjb->ab", T, Gp.T @ Gp, T, optimize=True)
    GE = (G.T @ fitted.E) / np.sqrt(np.maximum(s2, 1e-300))[None, :]
    grad = np.einsum("kia,ik->a", T, GE, optimize=True)
    return np.asarray(info, float), np.asarray(grad, float)


def pole_sigma(fitted: Fit, f_hz: FloatArray, kind: str, which: list[int]) -> FloatArray:
    """Covariance (2n × 2n over Re p, Im p of the poles ``which``, the others held) of the
    poles from the fit's Fisher information (module docstring)."""
    return np.asarray(np.linalg.pinv(_fisher(fitted, f_hz, kind, which, fitted.s2)[0]), float)


def freq_damp_sigma(p: ComplexArray, cov: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Relative σ of the natural frequency |p| and of the damping ratio −Re p/|p| from the
    2 × 2 covariance blocks of (Re p, Im p) (first-order propagation)."""
    sf, sz = np.zeros(len(p)), np.zeros(len(p))
    for r, pr in enumerate(p):
        C = cov[2 * r : 2 * r + 2, 2 * r : 2 * r + 2]
        a, b = pr.real, pr.imag
        m = abs(pr)
        g_m = np.array([a, b]) / m
        zeta = -a / m
        g_z = np.array([-1 / m + a * a / m**3, a * b / m**3])
        sf[r] = float(np.sqrt(max(g_m @ C @ g_m, 0.0))) / m
        sz[r] = float(np.sqrt(max(g_z @ C @ g_z, 0.0))) / max(zeta, 1e-12)
    return sf, sz


def shapes(
    tied: ComplexArray,
    participation: ComplexArray,
    free: ComplexArray,
    H: ComplexArray,
    weights: FloatArray,
    f_hz: FloatArray,
    kind: str,
) -> ComplexArray:
    """Mode shapes ψ (responses × R, complex, unscaled) of the R poles ``tied`` (rad/s)
    with each residue matrix held to rank one, A_r = ψ_r L_rᵀ (L_r: column r of
    ``participation``, references × R, pLSCF's participation vectors); the residues of the
    poles ``free`` and the residual terms stay free per FRF. H: responses × references ×
    lines.

    Two poles much closer than their half-power bandwidth have nearly equal basis columns,
    so free residues split between them at random; with the residues tied to their
    participation vectors, references that excite the pair differently (L₁, L₂ not
    parallel) tell the two shapes apart. With one reference this is :func:`fit`'s shape."""
    w = 2 * np.pi * f_hz
    n_out, n_ref, n_lines = H.shape
    R = len(tied)
    iw = 1j * w[:, None]
    c = iw ** KIND_POWER[kind]
    a, b = c / (iw - tied[None, :]), c / (iw - np.conj(tied)[None, :])
    rest = _basis(np.asarray(free, complex), w, kind)  # lines × F
    n_free = rest.shape[1]
    X = np.zeros((n_ref * n_lines, 2 * R + n_ref * n_free), complex)
    for i in range(n_ref):
        rows = slice(i * n_lines, (i + 1) * n_lines)
        L = participation[i][None, :]
        tied = np.stack([L * a + np.conj(L) * b, 1j * (L * a - np.conj(L) * b)], axis=2)
        X[rows, : 2 * R] = tied.reshape(n_lines, 2 * R)
        X[rows, 2 * R + i * n_free : 2 * R + (i + 1) * n_free] = rest
    Wl = np.tile(weights, n_ref)[:, None]
    Xr = _ri(np.asarray(Wl * X, complex))
    Y = _ri(Wl * H.transpose(1, 2, 0).reshape(n_ref * n_lines, n_out))
    scale = np.linalg.norm(Xr, axis=0) + 1e-300
    coef = np.linalg.lstsq(Xr / scale[None, :], Y, rcond=None)[0] / scale[:, None]
    return np.asarray((coef[0 : 2 * R : 2] + 1j * coef[1 : 2 * R : 2]).T)


#: Levenberg–Marquardt steps of :func:`refine` at most.
REFINE_STEPS = 20


def refine(
    poles: ComplexArray,
    H: ComplexArray,
    weights: FloatArray,
    f_hz: FloatArray,
    kind: str,
    held: ComplexArray | None = None,
) -> Fit:
    """:func:`fit` at the poles (rad/s, Im > 0) that minimise the weighted misfit
    Σₖ ‖eₖ‖²/s²ₖ over all FRFs, s²ₖ each FRF's noise level at the starting poles (held),
    the residues re-solved at every step (variable projection): the least-squares poles
    of the LSFD model, from pLSCF's as the start (pLSCF's own are biased on heavily
    damped modes). Levenberg–Marquardt on the Fisher information (:func:`_fisher`); a step
    is taken only if it lowers the misfit and keeps every pole stable (Re p < 0 < Im p).
    The poles ``held`` (other bands' modes) are in the fit, after ``poles``, but do not
    move."""
    fixed = np.zeros(0, complex) if held is None else np.asarray(held, complex)
    fitted = fit(np.concatenate([poles, fixed]), H, weights, f_hz, kind)
    s2 = fitted.s2
    which = list(range(len(poles)))

    def misfit(f: Fit) -> float:
        return float(np.sum(np.sum(f.E**2, axis=0) / np.maximum(s2, 1e-300)))

    cost, lam = misfit(fitted), 1e-3
    for _ in range(REFINE_STEPS):
        info, grad = _fisher(fitted, f_hz, kind, which, s2)
        # a pole with no residue left has no information: floored, its step is ~0
        scale = np.maximum(np.diag(info), 1e-12 * max(float(np.max(np.diag(info))), 1e-300))
        while lam < 1e8:
            try:
                step = np.linalg.solve(info + lam * np.diag(scale), grad)
            except np.linalg.LinAlgError:
                return fitted
            p = fitted.poles.copy()
            p[which] += step[0::2] + 1j * step[1::2]
            trial = (
                fit(p, H, weights, f_hz, kind) if np.all(p.real < 0) & np.all(p.imag > 0) else None
            )
            if trial is not None and (c := misfit(trial)) < cost:
                break
            lam *= 10
        else:
            return fitted
        done = cost - c < 1e-9 * cost
        fitted, cost, lam = trial, c, max(lam / 10, 1e-9)
        if done:
            break
    return fitted
