"""Weighted LSFD residues, Gauss–Newton pole refinement and the poles' covariance.

The model of FRF k on the lines ω (rad/s): H_k(ω) = c(ω) Σ_r [A_kr/(iω − p_r) +
Ā_kr/(iω − p̄_r)] + lower and upper residual terms (complex constants times c(ω)/(iω)²
and c(ω): the modes below and above the band), c = 1, iω, (iω)² for receptance,
mobility, accelerance. sdypy-EMA's ``LSFD`` fits the same model unweighted; here every
line is weighted by 1/σ (its standard deviation, from the coherence or relative), so
anti-resonances with poor coherence count less.

With the residues eliminated (variable projection, Kaufman's Jacobian), Gauss–Newton
moves the poles to the weighted least-squares optimum (the LSCF poles are its start: the
linearised LSCF is biased by noise, damping most). The covariance of the poles is
s²(JᵀJ)⁻¹ with s² the weighted residual per degree of freedom: the noise level is read
from the fit itself, the coherence gives only its shape over the lines.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import FloatArray
from .plscf import ComplexArray

KIND_POWER = {"receptance": 0, "mobility": 1, "accelerance": 2}


@dataclass(frozen=True, eq=False)
class Fit:
    """Residues A (FRFs × modes, complex), the reconstruction (FRFs × lines), the pole
    covariance (2R × 2R over Re p_1, Im p_1, …), per-residue variances (FRFs × modes) and
    the weighted residual per degree of freedom s²."""

    poles: ComplexArray
    A: ComplexArray
    H_fit: ComplexArray
    cov: FloatArray
    residue_var: FloatArray
    s2: float


def _basis(poles: ComplexArray, w: FloatArray, kind: str) -> ComplexArray:
    """Lines × (2R + 4) complex columns: per mode the real and imaginary residue parts'
    columns, then lower and upper residuals (real, imaginary)."""
    iw = 1j * w[:, None]
    c = iw ** KIND_POWER[kind]
    a, b = c / (iw - poles[None, :]), c / (iw - np.conj(poles)[None, :])
    modal = np.stack([a + b, 1j * (a - b)], axis=2).reshape(len(w), 2 * len(poles))
    lower, upper = c / iw**2, c
    return np.concatenate([modal, lower, 1j * lower, upper, 1j * upper], axis=1)


def _derivs(poles: ComplexArray, A: ComplexArray, w: FloatArray, kind: str) -> ComplexArray:
    """FRFs × lines × 2R: ∂H/∂Re p_r and ∂H/∂Im p_r at residues A."""
    iw = 1j * w[None, :, None]
    c = iw ** KIND_POWER[kind]
    da = c / (iw - poles[None, None, :]) ** 2
    db = c / (iw - np.conj(poles)[None, None, :]) ** 2
    Ak = A[:, None, :]
    d_re = Ak * da + np.conj(Ak) * db
    d_im = 1j * (Ak * da - np.conj(Ak) * db)
    return np.stack([d_re, d_im], axis=3).reshape(A.shape[0], len(w), 2 * len(poles))


def _ri(x: ComplexArray, axis: int = -2) -> FloatArray:
    """Complex lines (along ``axis``) → real and imaginary parts stacked there."""
    return np.concatenate([x.real, x.imag], axis=axis)


def _solve(
    poles: ComplexArray, H: ComplexArray, W: FloatArray, w: FloatArray, kind: str
) -> tuple[FloatArray, tuple[FloatArray, FloatArray], FloatArray, float]:
    """Per FRF the weighted LS coefficients, the column-scaled weighted columns X_s and
    the inverse of their normal matrix G (for projections), the weighted residual; the
    total cost Σ‖e‖². Normal equations: Gram products only (a QR per FRF is ~100× slower
    in numpy's batched form)."""
    X = _ri(W[:, :, None] * _basis(poles, w, kind)[None, :, :])  # FRFs × 2·lines × cols
    y = _ri(W * H, axis=-1)[:, :, None]  # FRFs × 2·lines × 1
    scale = np.sqrt(np.einsum("kfc,kfc->kc", X, X)) + 1e-300
    Xs = X / scale[:, None, :]
    G = np.matmul(Xs.transpose(0, 2, 1), Xs)
    G += 1e-12 * np.eye(G.shape[1])[None]
    Gi = np.linalg.inv(G)
    cs = np.matmul(Xs.transpose(0, 2, 1), y)
    coef = (np.linalg.solve(G, cs)[:, :, 0]) / scale
    e = y[:, :, 0] - np.matmul(X, coef[:, :, None])[:, :, 0]
    return coef, (Xs, Gi), e, float(np.sum(e**2))


def _residues(coef: FloatArray, R: int) -> ComplexArray:
    return np.asarray(coef[:, 0 : 2 * R : 2] + 1j * coef[:, 1 : 2 * R : 2])


def fit(
    poles: ComplexArray,
    H: ComplexArray,
    weights: FloatArray,
    f_hz: FloatArray,
    kind: str,
    iterations: int = 4,
    covariance: bool = True,
    free: int | None = None,
) -> Fit:
    """Refined poles (rad/s, Im > 0), residues and covariances of FRFs H (FRFs × lines)
    with per-line weights 1/σ (same shape), ``iterations`` Levenberg–Marquardt steps on
    the first ``free`` poles (default all; the others stay where they are); without
    ``covariance`` the covariances are zeros (residues only: cheaper)."""
    w = 2 * np.pi * f_hz
    p = np.asarray(poles, complex).copy()
    R = len(p)
    coef, Q, e, cost = _solve(p, H, weights, w, kind)
    lam = 1e-3
    n_free = 2 * (R if free is None else min(free, R))
    for _ in range(iterations if n_free else 0):
        J, g = _normal(p, coef, Q, e, weights, w, kind)
        J, g = J[:n_free, :n_free], g[:n_free]
        for _ in range(4):
            step = np.zeros(2 * R)
            step[:n_free] = np.linalg.solve(J + lam * np.diag(np.diag(J) + 1e-300), -g)
            trial = p + step[0::2] + 1j * step[1::2]
            trial = trial.real.clip(max=-1e-9) + 1j * np.abs(trial.imag)
            c2, Q2, e2, cost2 = _solve(trial, H, weights, w, kind)
            if cost2 < cost:
                p, coef, Q, e, lam = trial, c2, Q2, e2, lam / 3
                done = cost - cost2 < 1e-9 * cost
                cost = cost2
                break
            lam *= 10
        else:
            break
        if done:
            break
    A = _residues(coef, R)
    H_fit = np.einsum("fc,kc->kf", _basis(p, w, kind), coef)
    if not covariance:
        return Fit(p, A, H_fit, np.zeros((2 * R, 2 * R)), np.zeros(A.shape), 0.0)
    J, _ = _normal(p, coef, Q, e, weights, w, kind)
    n_obs = e.size
    n_par = coef.size + 2 * R
    s2 = cost / max(n_obs - n_par, 1)
    cov = np.asarray(s2 * np.linalg.pinv(J), float)
    # residue variances: s² diag((XᵀX)⁻¹) per FRF, real and imaginary parts summed
    X = _ri(weights[:, :, None] * _basis(p, w, kind)[None, :, :])
    col = np.sqrt(np.einsum("kfc,kfc->kc", X, X)) + 1e-300
    d = (np.einsum("kcc->kc", Q[1]) / col**2)[:, : 2 * R]
    return Fit(p, A, H_fit, cov, s2 * (d[:, 0::2] + d[:, 1::2]), s2)


def _normal(
    p: ComplexArray,
    coef: FloatArray,
    Q: tuple[FloatArray, FloatArray],
    e: FloatArray,
    W: FloatArray,
    w: FloatArray,
    kind: str,
) -> tuple[FloatArray, FloatArray]:
    """JᵀJ and Jᵀe of the projected Jacobian (Kaufman) over every FRF."""
    D = _ri(W[:, :, None] * _derivs(p, _residues(coef, len(p)), w, kind))  # k × 2f × 2R
    Xs, Gi = Q
    # Kaufman: the residues' columns projected out of D, (I − P)D with P = X_s G⁻¹ X_sᵀ
    # (formed, not subtracted in the Gram matrix: close poles make that cancel); the
    # residual e is already orthogonal to X_s, so Jᵀe = Dᵀe
    Dp = D - np.matmul(Xs, np.matmul(Gi, np.matmul(Xs.transpose(0, 2, 1), D)))
    J = np.einsum("kfa,kfb->ab", Dp, Dp, optimize=True)
    g = -np.einsum("kfa,kf->a", D, e, optimize=True)
    return np.asarray(J), np.asarray(g)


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
