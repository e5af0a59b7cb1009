"""Poly-reference least-squares complex frequency-domain estimator (pLSCF, "PolyMAX").

Right matrix-fraction model of every response o and reference r on the band's lines:
H_o(ω) = N_o(ω) D(ω)⁻¹ with D(z) = Σ_j α_j z^j (m × m, m references, α_n = I) and
z = exp(iωΔt), Δt = 1/(2 f_hi): any evenly or unevenly placed lines inside [0, f_hi] fit;
nothing needs to start at 0 Hz. The equation error w_or(ω)(N_or − Σ_q H_oq D_qr) is
weighted per FRF line (``weights``: 1/σ of each line). Eliminating the numerators gives the
reduced normal equations M_r = Σ_o (T_or − S_orᵀ R_or⁻¹ S_or) for column r of the
denominator (Peeters, Van der Auweraer, Guillaume, Leuridan 2004). Their blocks are
Toeplitz in the lag k − j, so the weighted sums are formed once per band for the highest
order, and every lower order is a sub-block: one pass over the data per band, and one
Cholesky factorisation of each R_or at the highest order (:class:`Reduced`).

The poles are the eigenvalues of the block companion matrix of D (z → s = ln z / Δt);
the first m rows of each eigenvector are the pole's participation vector (references).

sdypy-EMA's LSCF (``Model.get_poles("lscf")``) is the single-reference, unweighted form of
the same estimator on lines from 0 Hz: it has no per-line weights and no participation
vectors across references, which is why this module exists.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model import FloatArray

ComplexArray = np.ndarray[Any, np.dtype[np.complex128]]


@dataclass(frozen=True, eq=False)
class PolesAtOrder:
    """Poles of one model order: ``order`` = polynomial order × references (the number
    of poles), s (rad/s, complex) and participation vectors (m × poles, unit norm)."""

    order: int
    poles: ComplexArray
    participation: ComplexArray


@dataclass(frozen=True, eq=False)
class LagSums:
    """The weighted lag sums of one band, for lags −n…n (n: highest polynomial order):
    r[p, l] = Σ w²e^{iωΔt l}, s[p, q, l] = Σ w² H_q e^{…}, t[p, q, q', l] = Σ w² H̄_q H_q' e^{…}
    for every (response, reference) pair p (reference ``ref[p]``)."""

    n: int
    m: int
    ref: np.ndarray[Any, np.dtype[np.int_]]
    r: ComplexArray
    s: ComplexArray
    t: ComplexArray
    dt: float


def lag_sums(
    f_hz: FloatArray, H: ComplexArray, weights: FloatArray, n: int, f_hi: float
) -> LagSums:
    """The sums of :class:`LagSums` for H (responses × references × lines) on ``f_hz``
    with per-line weights of the same shape, up to polynomial order ``n``."""
    n_out, m, _ = H.shape
    dt = 1.0 / (2.0 * f_hi)
    lags = np.arange(-n, n + 1)
    E = np.exp(1j * 2 * math.pi * f_hz[:, None] * dt * lags[None, :])  # lines × lags
    w2 = (weights**2).reshape(n_out * m, -1)  # pair p = o·m + r
    Hp = np.repeat(H, m, axis=0)  # H_o· for pair (o, r): rows o·m + r
    P, F, L = w2.shape[0], w2.shape[1], len(lags)
    r = w2 @ E
    wH = w2[:, None, :] * Hp
    s = (wH.reshape(P * m, F) @ E).reshape(P, m, L)
    t = ((np.conj(Hp)[:, :, None, :] * wH[:, None, :, :]).reshape(P * m * m, F) @ E).reshape(
        P, m, m, L
    )
    ref = np.tile(np.arange(m), n_out)
    return LagSums(n, m, ref, r, s, t, dt)


def _blocks(L: LagSums, n: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """R (P × n+1 × n+1), S (P × n+1 × (n+1)m), T (P × (n+1)m × (n+1)m) of order n; the
    (n+1)m unknowns of a denominator column are ordered j-major: index j·m + q."""
    j = np.arange(n + 1)
    lag = j[None, :] - j[:, None] + L.n  # conj(Ω_j) Ω_k → lag k − j
    m = L.m
    R = L.r[:, lag].real
    S = -L.s[:, :, lag].real  # P × q × j × k
    S = S.transpose(0, 2, 3, 1).reshape(len(L.ref), n + 1, (n + 1) * m)
    T = L.t[:, :, :, lag].real  # P × q × q' × j × k
    T = T.transpose(0, 3, 1, 4, 2).reshape(len(L.ref), (n + 1) * m, (n + 1) * m)
    return R, S, T


@dataclass(frozen=True, eq=False)
class Reduced:
    """The reduced normal equations of every order of one band, from one factorisation at
    the highest order n: per reference column r, T[r] = Σ_p T_p and C[r, k] = Σ_p Σ_{i≤k}
    y_pi y_piᵀ with Y_p = L_p⁻¹ S_p, L_p the Cholesky factor of R_p (pairs p of reference
    r). For order k the blocks R, S, T are the leading sub-blocks of the highest order's
    (a polynomial basis), the Cholesky factor of a leading block is the leading block of
    the factor, so M_r(k) = T[r][:K, :K] − C[r, k][:K, :K], K = (k + 1)m."""

    n: int
    m: int
    dt: float
    T: FloatArray
    C: FloatArray


def reduce(L: LagSums) -> Reduced:
    """:class:`Reduced` of the lag sums (one Cholesky factorisation per pair)."""
    R, S, T = _blocks(L, L.n)
    # a relative jitter of 1e-13 keeps the factorisation of a nearly singular R defined
    jitter = 1e-13 * np.trace(R, axis1=1, axis2=2)[:, None, None] / R.shape[1]
    Lc = np.linalg.cholesky(R + jitter * np.eye(R.shape[1])[None])
    Y = np.linalg.solve(Lc, S)  # P × (n+1) × (n+1)m
    m, K = L.m, S.shape[2]
    Tr = np.zeros((m, K, K))
    C = np.zeros((m, L.n + 1, K, K))
    for col in range(m):
        mine = L.ref == col
        Tr[col] = T[mine].sum(axis=0)
        G = np.einsum("pic,pid->icd", Y[mine], Y[mine], optimize=True)
        C[col] = np.cumsum(G, axis=0)
    return Reduced(L.n, m, L.dt, Tr, C)


def _denominator(red: Reduced, n: int) -> FloatArray:
    """α_0 … α_{n−1} (n × m × m) of order n with α_n = I."""
    m = red.m
    K, nm = (n + 1) * m, n * m
    alpha = np.zeros((n, m, m))
    for col in range(m):
        Mr = red.T[col, :K, :K] - red.C[col, n, :K, :K]
        try:
            a = np.linalg.solve(Mr[:nm, :nm], -Mr[:nm, nm + col])
        except np.linalg.LinAlgError:
            a = np.linalg.lstsq(Mr[:nm, :nm], -Mr[:nm, nm + col], rcond=None)[0]
        alpha[:, :, col] = a.reshape(n, m)
    return alpha


def _poles(alpha: FloatArray, dt: float) -> tuple[ComplexArray, ComplexArray]:
    """Eigenvalues s (rad/s) of the block companion matrix of D and the participation
    vectors: an eigenvector's first block v solves D(z) v = 0, D(z) = zⁿ I + Σ α_j z^j,
    so v is the null vector of the m × m matrix D(z) (its last right singular vector;
    cheaper than the companion's eigenvectors)."""
    n, m, _ = alpha.shape
    C = np.zeros((n * m, n * m))
    C[: (n - 1) * m, m:] = np.eye((n - 1) * m)
    C[(n - 1) * m :, :] = -np.concatenate(list(alpha), axis=1)
    z = np.linalg.eigvals(C).astype(complex)
    D = np.broadcast_to(np.eye(m, dtype=complex), (len(z), m, m)).copy()
    for j in range(n - 1, -1, -1):  # Horner: D = (…(I z + α_{n−1}) z + …) z + α_0
        D = D * z[:, None, None] + alpha[j][None, :, :]
    V = np.conj(np.linalg.svd(D)[2][:, -1, :]).T  # m × poles
    V = V / np.maximum(np.linalg.norm(V, axis=0), 1e-300)
    return np.log(z) / dt, V


def orders(L: LagSums, n_max: int) -> Iterator[PolesAtOrder]:
    """The poles of polynomial orders 1 … n_max (lazily: a caller reports progress and may
    stop between orders), each solved from sub-blocks of :func:`reduce`."""
    red = reduce(L)
    for n in range(1, n_max + 1):
        s, v = _poles(_denominator(red, n), L.dt)
        yield PolesAtOrder(n * L.m, s, v)
