"""The stabilisation diagram of one band: physical poles per model order, their
stability against the order below, clusters of stable poles and the candidates they give
(criteria: the package docstring, item 4)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..model import FloatArray
from ..pairing import mac_matrix
from .plscf import ComplexArray, PolesAtOrder

IntArray = np.ndarray[Any, np.dtype[np.int_]]
BoolArray = np.ndarray[Any, np.dtype[np.bool_]]


class Tolerances(Protocol):
    """The settings the diagram reads (:class:`~app.dynamics.ema.EmaSettings`)."""

    @property
    def max_damping(self) -> float: ...
    @property
    def frequency_tol(self) -> float: ...
    @property
    def damping_tol(self) -> float: ...
    @property
    def mac_min(self) -> float: ...
    @property
    def min_run(self) -> int: ...


@dataclass(frozen=True, eq=False)
class Candidate:
    """A chain's representative pole (rad/s) with its participation vector, the model
    order it was taken from, the chain's length and the relative spread (standard
    deviation) of frequency and damping over the chain's stable orders."""

    pole: complex
    participation: ComplexArray
    order: int
    run: int
    spread_f: float
    spread_z: float


@dataclass
class Diagram:
    """Accumulates the orders of one band (call :meth:`add` per order)."""

    f_lo: float
    f_hi: float
    tol: Tolerances
    orders: list[int] = field(default_factory=list)
    poles: list[ComplexArray] = field(default_factory=list)
    parts: list[ComplexArray] = field(default_factory=list)
    flags: list[tuple[BoolArray, BoolArray, BoolArray]] = field(default_factory=list)

    def add(self, at: PolesAtOrder) -> None:
        """The physical poles of one order, each flagged stable against the order below
        when some pole there lies within ``frequency_tol`` (flag 1), within that and
        ``damping_tol`` (flag 2), and within both with a participation MAC above
        ``mac_min`` (flag 3). Not a one-to-one matching: at high orders pLSCF often
        shows a mode as two nearby poles (the mode and a noise twin), which a matching by
        frequency pairs across orders at random, breaking the mode's stability."""
        p, v = at.poles, at.participation
        f, z = _freq_damp(p)
        ok = (
            (p.imag > 0)
            & (f >= self.f_lo)
            & (f <= self.f_hi)
            & (z > 0)
            & (z < self.tol.max_damping)
        )
        idx = np.flatnonzero(ok)
        idx = idx[np.argsort(f[idx])]
        p, v, f, z = p[idx], v[:, idx], f[idx], z[idx]
        n = len(p)
        sf: BoolArray = np.zeros(n, bool)
        sz, sm = sf.copy(), sf.copy()
        if self.poles and n and len(self.poles[-1]):
            f0, z0 = _freq_damp(self.poles[-1])
            near = np.abs(f[:, None] - f0[None, :]) < self.tol.frequency_tol * f[:, None]
            sf = np.asarray(near.any(axis=1))
            near &= np.abs(z[:, None] - z0[None, :]) < self.tol.damping_tol * z0[None, :]
            sz = np.asarray(near.any(axis=1))
            near &= mac_matrix(v, self.parts[-1]) > self.tol.mac_min
            sm = np.asarray(near.any(axis=1))
        self.orders.append(at.order)
        self.poles.append(p)
        self.parts.append(v)
        self.flags.append((sf, sz, sm))

    def candidates(self) -> list[Candidate]:
        """Clusters of stable poles (each stable against the order below on all three
        criteria): the seed is the stable pole with the most stable poles of other orders
        within ``frequency_tol`` and ``damping_tol`` of it (and participation MAC above
        ``mac_min``), the cluster is the seed and those neighbours (the nearest one per
        order); clusters spanning ``min_run`` orders or more are the candidates, each
        represented by its member of median frequency, best-populated first; one that
        repeats a better-populated candidate (:func:`_duplicate`) is dropped."""
        at = [
            (o, i) for o, fl in enumerate(self.flags) for i in np.flatnonzero(fl[0] & fl[1] & fl[2])
        ]
        if not at:
            return []
        p = np.array([self.poles[o][i] for o, i in at])
        v = np.column_stack([self.parts[o][:, i] for o, i in at])
        order = np.array([o for o, _ in at])
        f, z = _freq_damp(p)
        near = (
            (np.abs(f[:, None] - f[None, :]) < self.tol.frequency_tol * f[:, None])
            & (np.abs(z[:, None] - z[None, :]) < self.tol.damping_tol * z[:, None])
            & (mac_matrix(v, v) > self.tol.mac_min)
            & (order[:, None] != order[None, :])
        )
        free = np.ones(len(p), bool)
        out: list[Candidate] = []
        while free.any():
            counts = np.where(free, (near & free[None, :]).sum(axis=1), -1)
            seed = int(np.argmax(counts))
            members = [seed]
            for o in set(order[near[seed] & free].tolist()):
                js = np.flatnonzero(near[seed] & free & (order == o))
                members.append(int(js[np.argmin(np.abs(f[js] - f[seed]))]))
            free[members] = False
            free[seed] = False
            if len(members) < self.tol.min_run:
                continue
            mf, mz = f[members], z[members]
            k = members[int(np.argsort(mf)[len(mf) // 2])]
            o = at[k][0]
            if any(_duplicate(f[k], v[:, k], c, self.tol) for c in out) or any(
                abs(p[k] - c.pole) < SAME_POLE * abs(c.pole) for c in out
            ):
                continue
            out.append(
                Candidate(
                    complex(p[k]),
                    v[:, k],
                    self.orders[o],
                    len(members),
                    float(np.std(mf) / np.mean(mf)),
                    float(np.std(mz) / np.mean(mz)),
                )
            )
        return out

    def arrays(self) -> tuple[IntArray, FloatArray, FloatArray, BoolArray, BoolArray, BoolArray]:
        """The diagram's columns: order, frequency (Hz), damping, the three flags."""
        order = np.concatenate(
            [[o] * len(p) for o, p in zip(self.orders, self.poles, strict=True)] or [[]]
        )
        fz = [_freq_damp(p) for p in self.poles]
        return (
            np.asarray(order, int),
            _cat(f for f, _ in fz),
            _cat(z for _, z in fz),
            *(
                np.concatenate([fl[j] for fl in self.flags]).astype(bool)
                if self.flags
                else np.zeros(0, bool)
                for j in range(3)
            ),
        )  # type: ignore[return-value]


def _cat(parts: Iterable[FloatArray]) -> FloatArray:
    items = list(parts)
    return np.concatenate(items) if items else np.zeros(0)


def _duplicate(f: float, v: ComplexArray, c: Candidate, tol: Tolerances) -> bool:
    """Whether a pole at f (Hz) with participation v repeats candidate c: within
    ``frequency_tol`` and with a participation MAC above ``DUPLICATE_MAC`` (a close pair
    that the references separate differs clearly in participation and stays; a repeat
    differs only by noise)."""
    fc = abs(c.pole) / (2 * math.pi)
    mac = float(mac_matrix(v[:, None], c.participation[:, None])[0, 0])
    return bool(abs(f - fc) < tol.frequency_tol * fc and mac > DUPLICATE_MAC)


#: Relative distance |p − p_c|/|p_c| under which a candidate repeats another whatever its
#: participation (a chain that broke and restarted on the same pole): two such poles make
#: the LSFD columns nearly equal and both residues meaningless (FD-3 with 3 references:
#: 102.930 and 102.919 Hz, ζ 0.067/0.068, 1.4e-4 apart; its closest pair that any
#: reference set separates, 82.669/82.684 Hz, differs in damping: 0.036 apart).
SAME_POLE = 3e-4

#: Participation MAC above which two candidates within the frequency tolerance are one.
DUPLICATE_MAC = 0.5


def _freq_damp(p: ComplexArray) -> tuple[FloatArray, FloatArray]:
    w = np.abs(p)
    return w / (2 * math.pi), -p.real / np.where(w > 0, w, 1.0)
