"""Poly-reference least-squares complex frequency-domain estimator (pLSCF, "PolyMAX").

Right matrix-fraction model of every response o and reference r on the band's lines:
H_o(ω) = N_o(ω) D(ω)⁻¹ with D(z) = Σ_j α_j z^j (m × m, m references, α_n = I) and
z = exp(iωΔt), Δt = 1/(2 f_hi): any evenly or unevenly placed lines inside [0, f_hi] fit;
nothing needs to start at 0 Hz. The equation error w_or(ω)(N_or − Σ_q H_oq D_qr) is
weighted per FRF line (``weights``: 1/σ of each line). Eliminating the numerators gives the
reduced normal equations M_r = Σ_o (T_or − S_orᵀ R_or⁻¹ S_or) for column r of the
denominator (Peeters, Van der Auweraer, Guillaume, Leuridan 2004). Their blocks are
Toeplitz in the lag k − j, so the weighted sums are formed once per band for the highest
order, and every lower order is a sub-block: one pass over the data per band.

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
    r = w2 @ E
    s = np.einsum("pf,pqf,fl->pql", w2, Hp, E, optimize=True)
    t = np.einsum("pf,pqf,pkf,fl->pqkl", w2, np.conj(Hp), Hp, E, optimize=True)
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


def _denominator(L: LagSums, n: int) -> FloatArray:
    """α_0 … α_{n−1} (n × m × m) of order n with α_n = I."""
    m = L.m
    R, S, T = _blocks(L, n)
    red = T - np.einsum("pjk,pjl->pkl", S, np.linalg.solve(R, S))
    alpha = np.zeros((n, m, m))
    for col in range(m):
        Mr = red[L.ref == col].sum(axis=0)
        nm = n * m
        a = np.linalg.lstsq(Mr[:nm, :nm], -Mr[:nm, nm + col], rcond=None)[0]
        alpha[:, :, col] = a.reshape(n, m)
    return alpha


def _poles(alpha: FloatArray, dt: float) -> tuple[ComplexArray, ComplexArray]:
    """Eigenvalues s (rad/s) and participation vectors of the block companion matrix."""
    n, m, _ = alpha.shape
    C = np.zeros((n * m, n * m))
    C[: (n - 1) * m, m:] = np.eye((n - 1) * m)
    C[(n - 1) * m :, :] = -np.concatenate(list(alpha), axis=1)
    z, V = np.linalg.eig(C)
    V = V[:m, :]
    V = V / np.maximum(np.linalg.norm(V, axis=0), 1e-300)
    return np.log(z.astype(complex)) / dt, V.astype(complex)


def orders(L: LagSums, n_max: int) -> Iterator[PolesAtOrder]:
    """The poles of polynomial orders 1 … n_max (lazily: a caller reports progress and may
    stop between orders)."""
    for n in range(1, n_max + 1):
        s, v = _poles(_denominator(L, n), L.dt)
        yield PolesAtOrder(n * L.m, s, v)
