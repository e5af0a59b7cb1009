"""Mode pairing by MAC and the one mode numbering of a modal result.

A modal result numbers its modes once: mode r is the r-th undamped mode in ascending
frequency, 1-based, rigid-body modes (ω = 0) included and first. Every other mode-like
object — a damped root, a mode followed along speed, a resonance zone, a measured mode, a
pair of a comparison — carries the number of the undamped mode it belongs to, found here
(:func:`mode_numbers`), so one physical mode has one number in every table and chart.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .model import FloatArray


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
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(-mac)
    return sorted(zip(rows.tolist(), cols.tolist(), strict=True))


def assign(cost: FloatArray) -> list[int]:
    """For each row the column of a minimum-cost one-to-one assignment (−1: none left)."""
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(cost)
    out = [-1] * cost.shape[0]
    for r, c in zip(rows, cols, strict=True):
        out[int(r)] = int(c)
    return out


def frequency_cost(
    model_hz: Sequence[float] | FloatArray, measured_hz: Sequence[float] | FloatArray
) -> FloatArray:
    """(ln f_model / f_measured)², measured modes in rows: strictly convex in the log ratio,
    so an assignment on it never crosses two close modes (Σ|ln| ties there)."""
    fm = np.maximum(np.asarray(model_hz, float), 1e-300)
    fx = np.maximum(np.asarray(measured_hz, float), 1e-300)
    return np.asarray(np.log(fm[None, :] / fx[:, None]) ** 2)


def pair_by_frequency(
    model_hz: Sequence[float] | FloatArray, measured_hz: Sequence[float] | FloatArray
) -> list[int]:
    """For each measured frequency the model mode it belongs to: a one-to-one assignment
    minimising Σ (ln f_model/f_measured)², robust to missing and extra modes."""
    return assign(frequency_cost(model_hz, measured_hz))


def pair_damped(
    V: np.ndarray[Any, Any],
    U: np.ndarray[Any, Any],
    M: np.ndarray[Any, Any],
    omega: FloatArray,
    natural_omega: FloatArray,
) -> list[int]:
    """For each undamped mode (columns of V, ω in rad/s) its own damped root (columns of U,
    |p| in rad/s), one to one: the assignment maximising the mass-weighted MAC of the damped
    shapes with the undamped ones, the squared log-frequency ratio breaking ties between
    near-equal shapes. A damped rigid-body root matches no elastic mode and is left out;
    −1 where no root is left (overdamped pairs of a truncated result)."""
    if V.shape[1] == 0 or U.shape[1] == 0:
        return [-1] * V.shape[1]
    mac = mac_matrix(V, U, M)
    return assign(-mac + 1e-3 * frequency_cost(natural_omega, omega))


def mode_numbers(
    V: np.ndarray[Any, Any],
    rigid: np.ndarray[Any, Any],
    omega: FloatArray,
    M: np.ndarray[Any, Any],
    U: np.ndarray[Any, Any],
    natural_omega: FloatArray,
) -> list[int]:
    """The mode number of each complex shape (columns of U, n × k, with |p| in
    ``natural_omega``, rad/s): 1 + the index of the undamped mode (columns of V, n × K, ω
    ascending in rad/s, ``rigid`` marking the rigid-body ones) it belongs to, one to one.

    The elastic modes take their own roots by :func:`pair_damped`; the roots left (those
    of damped rigid-body modes) go to the rigid modes by MAC; any root still left (more
    roots than modes) is numbered on from K + 1 by ascending |p|."""
    k = U.shape[1]
    numbers = [0] * k
    elastic = np.flatnonzero(~np.asarray(rigid, bool))
    for e, r in zip(
        elastic, pair_damped(V[:, elastic], U, M, omega[elastic], natural_omega), strict=True
    ):
        if r >= 0:
            numbers[r] = int(e) + 1
    left = [j for j in range(k) if numbers[j] == 0]
    rig = np.flatnonzero(np.asarray(rigid, bool))
    if left and rig.size:
        to = assign(-mac_matrix(U[:, left], V[:, rig], M))
        for j, r in zip(left, to, strict=True):
            if r >= 0:
                numbers[j] = int(rig[r]) + 1
    rest = sorted((j for j in range(k) if numbers[j] == 0), key=lambda j: natural_omega[j])
    for extra, j in enumerate(rest, start=V.shape[1] + 1):
        numbers[j] = extra
    return numbers
