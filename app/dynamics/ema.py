"""Experimental modal analysis of measured FRFs with sdypy-EMA (LSCF poles, LSFD residues).

The library computes the poles of every model order (LSCF, a common-denominator fit of all
FRFs) and the residues of chosen poles (LSFD with lower and upper residual terms). What is
ours is the choice of poles:

1. At each order keep the physical poles: Im p > 0, natural frequency in the band,
   0 < ζ < ``max_damping``. Their residue vectors come from LSFD at that order.
2. A pole is stable when it continues a pole of the order below (matched one-to-one by
   frequency) within ``frequency_tol`` (relative), ``damping_tol`` (relative) and a MAC of
   the residue vectors above ``mac_min``; consecutive stable poles form a chain.
3. Chains stable over at least ``min_run`` orders are the physical candidates; the model's
   damped modes (frequency and shape at the measured channels) are the starting guess:
   candidates are paired with model modes by an assignment on frequency ratio and MAC, so
   close modes are told apart by their shapes, and spurious poles that match no mode
   are left out.

Shapes at the response channels are the first singular vector of each mode's residue
matrix (responses × references), so a mode that one reference does not excite is taken
from the others.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from .identify import Measured
from .measurement import Channel, MeasurementPoint, channel_rows, shapes_at
from .modal import modal_analysis
from .model import FloatArray, Issue, Machine, ModelError
from .pairing import mac_matrix
from .uff_io import ComplexArray, FrfSet


@dataclass(frozen=True)
class EmaSettings:
    """Band (Hz), highest LSCF order (the library's ``pol_order_high``: orders 2, 4, …,
    2 × max_order), stability tolerances and the pairing window (relative frequency
    ratio |ln f/f_model| and minimum MAC against the model's shape)."""

    f_min: float = 2.0
    f_max: float = 150.0
    max_order: int = 40
    max_damping: float = 0.4
    frequency_tol: float = 0.01
    damping_tol: float = 0.05
    mac_min: float = 0.98
    min_run: int = 5
    pair_window: float = 0.3
    pair_mac_min: float = 0.5


@dataclass(frozen=True, eq=False)
class StabilisationDiagram:
    """Every physical pole of every order: model order (polynomial order of LSCF),
    natural frequency (Hz), damping ratio and its stability flags."""

    order: np.ndarray[Any, np.dtype[np.int_]]
    frequency_hz: FloatArray
    damping_ratio: FloatArray
    stable_frequency: np.ndarray[Any, np.dtype[np.bool_]]
    stable_damping: np.ndarray[Any, np.dtype[np.bool_]]
    stable_mac: np.ndarray[Any, np.dtype[np.bool_]]

    @property
    def stable(self) -> np.ndarray[Any, np.dtype[np.bool_]]:
        return np.asarray(self.stable_frequency & self.stable_damping & self.stable_mac)


@dataclass(frozen=True, eq=False)
class EmaResult:
    """Estimated modes, ascending in frequency.

    frequencies_hz: natural frequencies |p|/2π; damping_ratios: −Re p/|p|; shapes:
    (n_responses × n_modes) complex, unit norm, at ``responses``; model_mode: the index
    (0-based, into the model's damped modes) each is paired with, and number: that mode's
    number (the modal result's, :mod:`.pairing`: what every table shows); mac_model: MAC of each
    shape with its model mode's shape at the channels; mac: the full MAC matrix
    (estimated × model); reconstruction_error: ‖H − H_LSFD‖/‖H‖ per FRF (responses ×
    references) in the band; selected_order: the LSCF order each pole was taken from.
    """

    frequencies_hz: FloatArray
    damping_ratios: FloatArray
    shapes: ComplexArray
    responses: tuple[Channel, ...]
    references: tuple[Channel, ...]
    model_mode: list[int]
    numbers: list[int]
    model_frequencies_hz: FloatArray
    mac_model: FloatArray
    mac: FloatArray
    reconstruction_error: FloatArray
    selected_order: list[int]
    diagram: StabilisationDiagram
    band_hz: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (shapes as real and imaginary parts)."""
        return {
            "band_hz": list(self.band_hz),
            "modes": [
                {
                    "frequency_hz": float(self.frequencies_hz[k]),
                    "damping_ratio": float(self.damping_ratios[k]),
                    "number": self.numbers[k],
                    "model_mode": self.model_mode[k] + 1,
                    "model_frequency_hz": float(self.model_frequencies_hz[self.model_mode[k]]),
                    "mac_model": float(self.mac_model[k]),
                    "order": self.selected_order[k],
                    "shape_real": self.shapes[:, k].real.tolist(),
                    "shape_imag": self.shapes[:, k].imag.tolist(),
                }
                for k in range(len(self.frequencies_hz))
            ],
            "responses": [str(c) for c in self.responses],
            "references": [str(c) for c in self.references],
            "reconstruction_error": self.reconstruction_error.tolist(),
            "stabilisation": {
                "order": self.diagram.order.tolist(),
                "frequency_hz": self.diagram.frequency_hz.tolist(),
                "damping_ratio": self.diagram.damping_ratio.tolist(),
                "stable": self.diagram.stable.tolist(),
            },
        }


def _freq_damp(p: ComplexArray) -> tuple[FloatArray, FloatArray]:
    w = np.abs(p)
    return w / (2 * math.pi), -p.real / np.where(w > 0, w, 1.0)


def _mode_shapes(A: ComplexArray, n_out: int, n_ref: int) -> ComplexArray:
    """Shape per mode from its residues (rows: response-major, reference-minor):
    the first left singular vector of the (n_out × n_ref) residue matrix, unit norm,
    phase turned so that its largest entry is real positive."""
    out = np.zeros((n_out, A.shape[1]), complex)
    for k in range(A.shape[1]):
        R = A[:, k].reshape(n_out, n_ref)
        u = np.linalg.svd(R, full_matrices=False)[0][:, 0]
        big = u[int(np.argmax(np.abs(u)))]
        out[:, k] = u * np.conj(big) / abs(big)
    return out


@dataclass
class _Band:
    """One band's LSCF model (the library object), its physical poles per order and
    their residue shapes, and the stability chains."""

    lib: Any
    f_lo: float
    f_hi: float
    lo: int
    hi: int
    kept: list[np.ndarray[Any, np.dtype[np.int_]]]
    shapes: list[ComplexArray]
    chain: list[np.ndarray[Any, np.dtype[np.int_]]]
    run: list[np.ndarray[Any, np.dtype[np.int_]]]
    diagram: StabilisationDiagram

    def pole(self, o: int, i: int) -> complex:
        return complex(self.lib.all_poles[o][self.kept[o][i]])


def auto_bands(model_hz: FloatArray, f_min: float, f_max: float) -> list[tuple[float, float]]:
    """Split [f_min, f_max] at the geometric middle of every gap of more than a factor 2
    between consecutive model frequencies: an unweighted LSCF fit of accelerances is
    dominated by the high band and misses the low modes otherwise."""
    f = np.sort(model_hz[(model_hz >= f_min) & (model_hz <= f_max)])
    edges = [f_min]
    for a, b in itertools.pairwise(f):
        if b > 2 * a:
            edges.append(math.sqrt(a * b))
    edges.append(f_max)
    return list(itertools.pairwise(edges))


def _band(frfs: FrfSet, f_lo: float, f_hi: float, s: EmaSettings) -> _Band:
    """LSCF over [s.f_min, f_hi] (the library's LSCF is more robust from the band's low
    end than from an inner lower limit), keeping the poles in [f_lo, f_hi]."""
    from sdypy import EMA  # imported here: the library pulls in matplotlib (~2 s)

    n_out, n_ref = len(frfs.responses), len(frfs.references)
    f = frfs.frequency_hz
    rows = frfs.H.reshape(n_out * n_ref, len(f))
    # the library cuts its data at the line nearest `upper`: keep one line past f_hi
    upper = float(f[min(int(np.searchsorted(f, f_hi)) + 1, len(f) - 1)])
    lib = EMA.Model(
        frf=rows,
        freq=f,
        lower=s.f_min,
        upper=upper,
        pol_order_high=s.max_order,
        frf_form=frfs.kind,
    )
    lib.get_poles("lscf", show_progress=False)
    lo = int(np.argmin(np.abs(lib.freq - s.f_min)))
    hi = int(np.argmin(np.abs(lib.freq - f_hi)))

    # 1. physical poles per order and their residue vectors (for the MAC criterion only:
    # LSFD on every step-th frequency line, at most ~600 lines in the band)
    step = max(1, (hi - lo) // 600)
    sub_f, sub_h = lib.freq[::step], lib.frf[:, ::step]
    kept: list[np.ndarray[Any, np.dtype[np.int_]]] = []
    shapes: list[ComplexArray] = []
    for poles in lib.all_poles:
        fp, zp = _freq_damp(poles)
        phys = (poles.imag > 0) & (fp >= s.f_min) & (fp <= f_hi) & (zp > 0) & (zp < s.max_damping)
        every = np.flatnonzero(phys)
        ok = np.flatnonzero(phys & (fp >= f_lo))
        ok = ok[np.argsort(fp[ok])]
        kept.append(ok)
        if len(ok):
            # residues with every physical pole of the fitted range, lower bands' too
            A = EMA.EMA.LSFD(
                poles[every], sub_h, sub_f, True, True, lo // step, hi // step, frfs.kind
            )[0]
            shapes.append(_mode_shapes(A[:, np.searchsorted(every, ok)], n_out, n_ref))
        else:
            shapes.append(np.zeros((n_out, 0), complex))

    # 2. stability against the order below, one-to-one by frequency
    orders, fr, zr, sf, sz, sm = [], [], [], [], [], []
    chain: list[np.ndarray[Any, np.dtype[np.int_]]] = []
    run: list[np.ndarray[Any, np.dtype[np.int_]]] = []
    next_id = 0
    for o, (poles, ok) in enumerate(zip(lib.all_poles, kept, strict=True)):
        fp, zp = _freq_damp(poles[ok])
        ids = np.full(len(ok), -1)
        length = np.zeros(len(ok), int)
        st_f = np.zeros(len(ok), bool)
        st_z = np.zeros(len(ok), bool)
        st_m = np.zeros(len(ok), bool)
        if o > 0 and len(ok) and len(kept[o - 1]):
            f0, z0 = _freq_damp(lib.all_poles[o - 1][kept[o - 1]])
            cost = np.abs(fp[:, None] - f0[None, :]) / fp[:, None]
            ri, ci = linear_sum_assignment(cost)
            mac = mac_matrix(shapes[o], shapes[o - 1])
            for i, k in zip(ri, ci, strict=True):
                st_f[i] = cost[i, k] < s.frequency_tol
                st_z[i] = abs(zp[i] - z0[k]) < s.damping_tol * z0[k]
                st_m[i] = mac[i, k] > s.mac_min
                if st_f[i] and st_z[i] and st_m[i]:
                    ids[i] = chain[o - 1][k]
                    length[i] = run[o - 1][k] + 1
        for i in np.flatnonzero(ids < 0):
            ids[i], length[i] = next_id, 1
            next_id += 1
        chain.append(ids)
        run.append(length)
        orders += [2 * (o + 1)] * len(ok)
        fr.append(fp)
        zr.append(zp)
        sf.append(st_f)
        sz.append(st_z)
        sm.append(st_m)
    diagram = StabilisationDiagram(
        np.array(orders, int),
        np.concatenate(fr),
        np.concatenate(zr),
        np.concatenate(sf),
        np.concatenate(sz),
        np.concatenate(sm),
    )
    return _Band(lib, f_lo, f_hi, lo, hi, kept, shapes, chain, run, diagram)


def _candidates(b: _Band, s: EmaSettings) -> list[tuple[int, int]]:
    """The last pole (order, index) of each chain stable over ``min_run`` orders; a chain
    that broke and restarted on the same physical pole is a duplicate (the longer stays)."""
    last: dict[int, tuple[int, int]] = {}
    for o in range(len(b.chain)):
        for i in np.flatnonzero(b.run[o] >= s.min_run).tolist():
            last[int(b.chain[o][i])] = (o, i)
    longest = sorted(last.values(), key=lambda oi: -int(b.run[oi[0]][oi[1]]))
    out: list[tuple[int, int]] = []
    for o, i in longest:
        p = b.pole(o, i)
        fo, zo = _freq_damp(np.array([p] + [b.pole(a, c) for a, c in out]))
        same = (np.abs(fo[1:] - fo[0]) < s.frequency_tol * fo[1:]) & (
            np.abs(zo[1:] - zo[0]) < s.damping_tol * zo[1:]
        )
        if not same.any():
            out.append((o, i))
    return out


def estimate_modes(
    frfs: FrfSet,
    machine: Machine,
    points: Sequence[MeasurementPoint],
    settings: EmaSettings | None = None,
    bands: Sequence[tuple[float, float]] | None = None,
) -> EmaResult:
    """Modal parameters from FRFs: LSCF poles over orders, automatic stable-pole choice
    guided by the model's damped modes, LSFD shapes (see the module docstring). The band
    [f_min, f_max] is fitted in ``bands`` (default :func:`auto_bands` of the model)."""
    s = settings or EmaSettings()
    f = frfs.frequency_hz
    issues: list[Issue] = []
    if len(f) < 8 or abs(f[0]) > 1e-12 or not np.allclose(np.diff(f), f[1] - f[0], rtol=1e-6):
        issues.append(Issue("frequency_hz", "LSCF needs evenly spaced frequencies from 0 Hz"))
    elif not 0 <= s.f_min < s.f_max < f[-1]:
        issues.append(Issue("band", f"must satisfy 0 ≤ f_min < f_max < {f[-1]:g} Hz"))
    if issues:
        raise ModelError(issues)
    n_out, n_ref = len(frfs.responses), len(frfs.references)
    modal = modal_analysis(machine)
    model_f = modal.natural_omega / (2 * math.pi)
    model_shapes = shapes_at(machine, points, frfs.responses, modal.damped_shapes)
    fitted = [_band(frfs, lo, hi, s) for lo, hi in (bands or auto_bands(model_f, s.f_min, s.f_max))]

    # 3. pair the candidates of all bands with the model's modes (frequency and MAC)
    cands = [(k, o, i) for k, b in enumerate(fitted) for o, i in _candidates(b, s)]
    if not cands:
        raise ModelError.single("frfs", "no pole is stable over the model orders")
    cand_f = _freq_damp(np.array([fitted[k].pole(o, i) for k, o, i in cands]))[0]
    cand_shape = np.column_stack([fitted[k].shapes[o][:, i] for k, o, i in cands])
    mac = mac_matrix(cand_shape, model_shapes)
    ratio = np.abs(np.log(cand_f[:, None] / model_f[None, :]))
    ri, ci = linear_sum_assignment(ratio / s.pair_window + (1 - mac))
    pairs = sorted(
        (
            (int(r), int(c))
            for r, c in zip(ri, ci, strict=True)
            if ratio[r, c] < s.pair_window and mac[r, c] > s.pair_mac_min
        ),
        key=lambda rc: cand_f[rc[0]],
    )
    if not pairs:
        raise ModelError.single("frfs", "no stable pole matches a mode of the model")

    # final LSFD with the chosen poles of every band over the whole band (the library's)
    from sdypy import EMA

    chosen = sorted(pairs, key=lambda rc: cand_f[rc[0]])
    poles = np.array([fitted[cands[r][0]].pole(cands[r][1], cands[r][2]) for r, _ in chosen])
    lo = int(np.argmin(np.abs(f - s.f_min)))
    hi = int(np.argmin(np.abs(f - s.f_max)))
    rows = frfs.H.reshape(n_out * n_ref, len(f))
    A, H_rec = EMA.EMA.LSFD(poles, rows, f, True, True, lo, hi, frfs.kind)[:2]
    meas = rows[:, lo:hi]
    err = np.linalg.norm(meas - np.asarray(H_rec)[:, lo:hi], axis=1) / np.maximum(
        np.linalg.norm(meas, axis=1), 1e-300
    )
    fz, zz = _freq_damp(poles)
    shapes = _mode_shapes(np.asarray(A), n_out, n_ref)
    mac_all = mac_matrix(shapes, model_shapes)
    model_mode = [c for _, c in chosen]
    diagrams = [b.diagram for b in fitted]
    return EmaResult(
        frequencies_hz=fz,
        damping_ratios=zz,
        shapes=shapes,
        responses=frfs.responses,
        references=frfs.references,
        model_mode=model_mode,
        numbers=[modal.damped_numbers[c] for c in model_mode],
        model_frequencies_hz=model_f,
        mac_model=np.array([mac_all[j, c] for j, c in enumerate(model_mode)]),
        mac=mac_all,
        reconstruction_error=err.reshape(n_out, n_ref),
        selected_order=[2 * (cands[r][1] + 1) for r, _ in chosen],
        diagram=StabilisationDiagram(
            *(np.concatenate([getattr(d, name) for d in diagrams]) for name in _DIAGRAM_FIELDS)
        ),
        band_hz=(s.f_min, s.f_max),
    )


_DIAGRAM_FIELDS = (
    "order",
    "frequency_hz",
    "damping_ratio",
    "stable_frequency",
    "stable_damping",
    "stable_mac",
)


def real_shapes(shapes: ComplexArray) -> FloatArray:
    """Real mode shapes from complex ones: each turned by the phase that makes it most
    nearly real (θ = ½ arg Σ φ²), then its real part."""
    theta = 0.5 * np.angle(np.sum(shapes**2, axis=0))
    return np.asarray((shapes * np.exp(-1j * theta)[None, :]).real)


def to_measured(
    result: EmaResult,
    machine: Machine,
    points: Sequence[MeasurementPoint],
    *,
    shapes: bool = False,
    frequency_error: float | None = None,
) -> Measured:
    """The estimate as identification input (:class:`~app.dynamics.identify.Measured`):
    frequencies and damping ratios, and with ``shapes`` the real shapes at the measured
    points and directions (the channels' rows of the point operator)."""
    kwargs: dict[str, Any] = {}
    if frequency_error is not None:
        kwargs["frequency_error"] = frequency_error
    if not shapes:
        return Measured(result.frequencies_hz, result.damping_ratios, **kwargs)
    return Measured(
        result.frequencies_hz,
        result.damping_ratios,
        shapes=real_shapes(result.shapes),
        shape_points=tuple(str(c) for c in result.responses),
        observation=channel_rows(machine, points, result.responses),
        **kwargs,
    )


def measured_dict(result: EmaResult, *, shapes: bool = True) -> dict[str, Any]:
    """The estimate as stored measured data (JSON, :meth:`Measured.from_dict`):
    frequencies, damping ratios and the real shapes at the measured channels."""
    out: dict[str, Any] = {
        "frequencies_hz": result.frequencies_hz.tolist(),
        "damping_ratios": result.damping_ratios.tolist(),
    }
    if shapes:
        out["shape_points"] = [str(c) for c in result.responses]
        out["mode_shapes"] = real_shapes(result.shapes).T.tolist()
    return out
