"""Modes followed along the drive speed by their shapes, and exact crossings of their curves.

The state matrix of a machine with spinning rotors is affine in the drive speed Ω (rpm),
A(Ω) = A₀ + Ω A₁, so its roots move continuously with Ω. Sorting them by frequency at each
speed swaps two physical modes wherever their curves cross; here each mode is followed by
its complex shape instead: the MAC between the state vectors at consecutive speeds (in the
metric that makes the earlier speed's modes orthonormal, as damped gyroscopic modes are not
orthogonal), paired one to one by the Hungarian assignment. Where that pairing is
ambiguous (shapes that change fast: veering, close modes coupled by the gyroscopic terms,
a root that stops being oscillatory) the interval is bisected until it is not.

A speed where a line c·Ω + d (Hz) meets a curve F(p(Ω)) of one tracked mode (F: the natural
frequency |p|/2π, or a band edge) is bracketed by a sign change of the continuous function
g(Ω) = c·Ω + d − F(p(Ω)) on the samples, and found by brentq. Between samples the tracked
root is followed by Rayleigh-quotient iteration from the nearer sample (checked against
that sample's shapes; a full eigen-solve when the check fails). A local extremum of the
sampled g that keeps its sign is searched for two crossings in one interval (the line
tangent to the curve), so no crossing is lost because two lie between the same samples.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .progress import Progress, report

FloatArray = np.ndarray[Any, np.dtype[np.float64]]
ComplexArray = np.ndarray[Any, np.dtype[np.complex128]]
StateMatrix = Callable[[float], FloatArray]
#: F(p) in Hz of an array of roots (1/s)
Curve = Callable[[ComplexArray], FloatArray]

#: pairs whose MAC beats every rival by less than this are ambiguous: bisect
MAC_MARGIN = 0.5
#: bisections of one grid interval at most (a 7.5 rpm step is then resolved to 0.03 rpm)
MAX_DEPTH = 8
#: a speed where a root stops (or starts) being oscillatory is located to this, rpm
MODE_RPM = 0.05
#: roots closer than this (relative) are one degenerate root: their shapes are any basis
DEGENERATE = 1e-7
#: speed tolerance of every crossing, rpm (the requirement is 0.1 rpm)
XTOL_RPM = 1e-4


def oscillatory_indices(p: ComplexArray) -> np.ndarray[Any, Any]:
    """Indices of the roots with Im p > 0, by ascending |p|."""
    keep = np.flatnonzero(p.imag > 1e-9 * np.maximum(np.abs(p), 1.0))
    return keep[np.argsort(np.abs(p[keep]), kind="stable")]


def oscillatory_roots(A: FloatArray) -> tuple[ComplexArray, ComplexArray]:
    """Roots with Im p > 0 of a real state matrix, ascending |p|, and their right
    eigenvectors (unit 2-norm columns)."""
    p, W = np.linalg.eig(A)
    idx = oscillatory_indices(p)
    return p[idx], W[:, idx]


def _inverse(W: ComplexArray) -> ComplexArray:
    """W⁻¹ of an eigenvector basis (unit columns); its pseudo-inverse when W is singular: a
    rigid mode that damping or gyroscopic terms touch but no stiffness holds is a defective
    double root 0, whose two columns are parallel (the oscillatory rows are unaffected)."""
    with np.errstate(all="ignore"):
        try:
            inv = np.linalg.inv(W)
            if np.isfinite(inv).all() and np.abs(inv).max() < 1e8:
                return np.asarray(inv)
        except np.linalg.LinAlgError:
            pass
    return np.asarray(np.linalg.pinv(W, rcond=1e-10))


@dataclass(frozen=True, eq=False)
class Sample:
    """The oscillatory roots (1/s) and state eigenvectors at one drive speed (rpm), with
    the inverse of the whole eigenvector basis (every root)."""

    rpm: float
    p: ComplexArray
    W: ComplexArray
    idx: np.ndarray[Any, Any]  # columns of the oscillatory roots in the whole basis
    inverse: ComplexArray  # of the whole eigenvector basis

    @classmethod
    def of(cls, rpm: float, A: FloatArray) -> Sample:
        p, W = np.linalg.eig(A)
        idx = oscillatory_indices(p)
        return cls(rpm, p[idx], W[:, idx], idx, _inverse(W))

    def share(self, V: ComplexArray) -> FloatArray:
        """MAC of the state vectors V (columns) with this sample's oscillatory modes in the
        metric that makes all of this sample's modes orthonormal (T = W⁻¹): the share of
        each mode in each vector, (k × columns). Unlike the plain MAC it tells apart modes
        whose shapes are alike (damped, gyroscopic modes are not orthogonal)."""
        C = self.inverse @ V
        power = np.abs(C) ** 2
        return np.asarray(power[self.idx] / np.maximum(power.sum(axis=0), 1e-300))


@dataclass(frozen=True, eq=False)
class Track:
    """One physical mode along speed: its roots and state eigenvectors at the samples
    ``rpm`` (ascending, consecutive samples of the analysis), and the root's index in each
    sample's list (``root``). ``number``: by ascending frequency where the chains start;
    the operating analyses replace it by the modal result's mode number
    (:func:`app.dynamics.pairing.mode_numbers`)."""

    number: int
    rpm: FloatArray
    p: ComplexArray
    W: ComplexArray
    samples: list[int]
    root: list[int]


def _degenerate(p: ComplexArray) -> np.ndarray[Any, np.dtype[np.bool_]]:
    """(k × k) which roots are degenerate with which (each with itself)."""
    return np.asarray(
        np.abs(p[:, None] - p[None, :]) <= DEGENERATE * np.maximum(np.abs(p)[:, None], 1e-300)
    )


def pair(a: Sample, b: Sample) -> tuple[list[tuple[int, int]], bool]:
    """One-to-one pairing (Hungarian) of the roots at a with those at b by the MAC of b's
    state vectors in a's modal metric (``Sample.share``), and whether it is ambiguous: a
    root appears or vanishes, or a pair's MAC does not beat its rivals by MAC_MARGIN
    (rivals degenerate with a partner do not count: their shapes are any basis)."""
    from scipy.optimize import linear_sum_assignment

    mm = a.share(b.W)
    rows, cols = linear_sum_assignment(mm, maximize=True)
    ambiguous = len(a.p) != len(b.p)
    if len(rows):
        da, db = _degenerate(a.p)[rows], _degenerate(b.p)[cols]
        by_col = mm[:, cols].T  # (pairs × ka)
        own = np.minimum((by_col * da).sum(axis=1), 1.0)  # the partner's degenerate subspace
        rival = np.maximum(
            np.where(db, 0.0, mm[rows]).max(axis=1), np.where(da, 0.0, by_col).max(axis=1)
        )
        ambiguous = ambiguous or bool(np.any(own - rival < MAC_MARGIN))
    links = [
        (int(i), int(j))
        for i, j in zip(rows, cols, strict=True)
        if len(a.p) == len(b.p) or mm[i, j] >= 0.5
    ]
    return links, ambiguous


class Tracker:
    """Samples of one state matrix A(Ω) over a speed grid, refined where the MAC pairing is
    ambiguous, and the tracked modes. ``progress`` is told each grid speed done."""

    def __init__(
        self,
        state_matrix: StateMatrix,
        m: int,
        grid: FloatArray,
        progress: Progress | None = None,
    ) -> None:
        self.state_matrix = state_matrix
        self.m = m
        first = self._sample(float(grid[0]))
        samples = [first]
        links: list[list[tuple[int, int]]] = []
        n = len(grid)
        for i, rpm in enumerate(grid[1:], start=2):
            b = self._sample(float(rpm))
            self._refine(samples[-1], b, MAX_DEPTH, samples, links)
            report(progress, i / n, f"speed {i} of {n} ({float(rpm):.0f} rpm)")
        self.samples = samples
        self.tracks = self._tracks(links)

    def _sample(self, rpm: float) -> Sample:
        return Sample.of(rpm, self.state_matrix(rpm))

    def _refine(
        self,
        a: Sample,
        b: Sample,
        depth: int,
        samples: list[Sample],
        links: list[list[tuple[int, int]]],
    ) -> None:
        """Append b (and bisection samples before it) and the links into it."""
        pairs, ambiguous = pair(a, b)
        # where a root appears or vanishes, bisect on until that speed is known to MODE_RPM
        count = len(a.p) != len(b.p) and b.rpm - a.rpm > MODE_RPM
        if ambiguous and (depth > 0 or count):
            mid = self._sample(0.5 * (a.rpm + b.rpm))
            self._refine(a, mid, depth - 1, samples, links)
            self._refine(mid, b, depth - 1, samples, links)
            return
        samples.append(b)
        links.append(pairs)

    def _tracks(self, links: list[list[tuple[int, int]]]) -> list[Track]:
        """Chains of linked roots; numbered by ascending frequency where they start."""
        chains: list[list[tuple[int, int]]] = [[(0, i)] for i in range(len(self.samples[0].p))]
        open_: dict[int, int] = {i: i for i in range(len(chains))}  # root index → chain
        for s, pairs in enumerate(links, start=1):
            nxt: dict[int, int] = {}
            for i, j in pairs:
                if i in open_:
                    c = open_[i]
                    chains[c].append((s, j))
                    nxt[j] = c
            for j in range(len(self.samples[s].p)):
                if j not in nxt:
                    chains.append([(s, j)])
                    nxt[j] = len(chains) - 1
            open_ = nxt
        chains.sort(key=lambda ch: (ch[0][0], abs(self.samples[ch[0][0]].p[ch[0][1]])))
        out = []
        for n, ch in enumerate(chains, start=1):
            sm = [s for s, _ in ch]
            ro = [j for _, j in ch]
            out.append(
                Track(
                    n,
                    np.array([self.samples[s].rpm for s in sm]),
                    np.array([self.samples[s].p[j] for s, j in ch]),
                    np.column_stack([self.samples[s].W[:, j] for s, j in ch]),
                    sm,
                    ro,
                )
            )
        return out

    @property
    def rpm(self) -> FloatArray:
        return np.array([s.rpm for s in self.samples])

    # ------------------------------------------------------------ between samples

    def root_at(self, track: Track, t: int, rpm: float) -> tuple[complex, ComplexArray]:
        """The tracked root and state eigenvector at ``rpm`` in [track.rpm[t], rpm[t+1]]."""
        lo, hi = track.rpm[t], track.rpm[min(t + 1, len(track.rpm) - 1)]
        near = t if hi == lo or rpm - lo <= hi - rpm else t + 1
        if rpm == track.rpm[near]:
            return complex(track.p[near]), track.W[:, near]
        w = 0.0 if hi == lo else (rpm - lo) / (hi - lo)
        guess = (1 - w) * track.p[t] + w * track.p[min(t + 1, len(track.p) - 1)]
        A = self.state_matrix(rpm)
        got = _rayleigh(A, complex(guess), track.W[:, near])
        sample = self.samples[track.samples[near]]
        own = _degenerate(sample.p)[track.root[near]]
        if got is not None and own[int(np.argmax(sample.share(got[1][:, None])[:, 0]))]:
            return got
        # the check failed: a full solve, the root the tracked mode's shares pick
        there = Sample.of(rpm, A)
        ends = [t, min(t + 1, len(track.p) - 1)]
        score = there.share(track.W[:, ends]).sum(axis=1)
        k = int(np.argmax(score))
        return complex(there.p[k]), there.W[:, k]

    def at(self, track: Track, rpm: float) -> tuple[complex, ComplexArray]:
        """The tracked root and state eigenvector at any ``rpm`` within the track."""
        x = track.rpm
        if len(x) == 1:
            return complex(track.p[0]), track.W[:, 0]
        t = int(np.clip(np.searchsorted(x, rpm, side="right") - 1, 0, len(x) - 2))
        return self.root_at(track, t, rpm)

    def crossings(
        self, track: Track, c: float, d: float, curve: Curve, lo: float, hi: float
    ) -> list[float]:
        """Speeds (rpm, ascending) in [lo, hi] where c·Ω + d = curve(p(Ω)) on this track."""
        from scipy.optimize import brentq, minimize_scalar

        x = track.rpm
        g = c * x + d - curve(track.p)

        def gx(rpm: float) -> float:
            p, _ = self.at(track, rpm)
            return float(c * rpm + d - curve(np.array([p]))[0])

        sgn = np.sign(g)
        roots = [float(r) for r in x[(g == 0.0) & (x >= lo) & (x <= hi)]]
        change = np.flatnonzero(sgn[:-1] * sgn[1:] < 0)
        brackets = [(float(x[t]), float(x[t + 1])) for t in change if x[t + 1] >= lo and x[t] <= hi]
        # a sign-keeping extremum of the samples: the line may touch the curve twice there
        dg = np.diff(g)
        ext = 1 + np.flatnonzero(
            (dg[:-1] * dg[1:] < 0)
            & (sgn[:-2] == sgn[1:-1])
            & (sgn[1:-1] == sgn[2:])
            & (sgn[1:-1] != 0)
        )
        for t in ext:
            a, b = float(x[t - 1]), float(x[t + 1])
            if b < lo or a > hi:
                continue
            res = minimize_scalar(
                lambda r, s=sgn[t]: s * gx(float(r)),
                bounds=(a, b),
                method="bounded",
                options={"xatol": XTOL_RPM},
            )
            if res.fun < 0:
                brackets += [(a, float(res.x)), (float(res.x), b)]
        for a, b in brackets:
            roots.append(float(brentq(gx, a, b, xtol=XTOL_RPM, rtol=4 * np.finfo(float).eps)))
        return sorted(r for r in roots if lo <= r <= hi)


def _rayleigh(
    A: FloatArray, sigma: complex, x: ComplexArray
) -> tuple[complex, ComplexArray] | None:
    """Rayleigh-quotient iteration from (σ, x) to an eigenpair of A, or None when it does
    not converge in a few steps."""
    n = A.shape[0]
    x = x / np.linalg.norm(x)
    eye = np.eye(n)
    scale = max(float(np.abs(A).max()), 1.0)
    for _ in range(8):
        try:
            y = np.linalg.solve(A - sigma * eye, x)
        except np.linalg.LinAlgError:
            return sigma, x  # σ is an eigenvalue to working precision
        step = 1.0 / complex(np.vdot(x, y))
        sigma = sigma + step
        x = np.asarray(y / np.linalg.norm(y), dtype=complex)
        if abs(step) <= 1e-13 * abs(sigma):
            if np.linalg.norm(A @ x - sigma * x) <= 1e-9 * scale and sigma.imag > 0:
                return sigma, x
            return None
    return None
