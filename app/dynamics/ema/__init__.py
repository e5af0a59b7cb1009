"""Experimental modal analysis of measured FRFs: poly-reference LSCF poles, a
stabilisation diagram, model-guided pole choice, weighted LSFD residues, and per-mode
uncertainties.

1. **Bands.** [f_min, f_max] is split where the model's modes leave a gap of more than a
   factor 2 (:func:`auto_bands`); each band is fitted on its own lines only.
2. **Weights** (:func:`line_weights`). The LSFD fit weights every line by the median
   over the FRFs of 1/σ relative to the FRF's level, σ ∝ |H|·√((1 − γ²)/γ²) when the
   data carry coherence γ² (an H1 estimate's relative variance is proportional to
   (1 − γ²)/γ²), else σ ∝ |H| (relative noise), with a floor at 1 % of the FRF's rms;
   pLSCF balances the FRFs by their rms and lowers the lines of poor coherence.
3. **Poles.** pLSCF (:mod:`.plscf`) over every reference at once, polynomial orders
   1 … max(16, ⌈max_order/m⌉) (m references; model order = polynomial order × m poles).
4. **Stabilisation.** A physical pole (Im p > 0, in the band, 0 < ζ < ``max_damping``) is
   stable when some pole of the order below lies within ``frequency_tol`` (relative
   frequency) and ``damping_tol`` (relative damping) of it, with a MAC of the
   participation vectors above ``mac_min`` (any such pole, not one matched one-to-one:
   a heavily damped mode often shows as two nearby poles at high orders; with one reference
   the participation is a scalar and that test always passes). Consecutive stable poles
   cluster across orders (:meth:`.stabilise.Diagram.candidates`); clusters spanning
   ``min_run`` orders are the candidates, each represented by its member of median
   frequency.
5. **Refinement.** One weighted LSFD per band (:mod:`.lsfd`) with the band's candidates,
   the highest order's other frequency-stable poles and, held, the other bands'
   candidates (holding only those within a factor 2 of the band's edges found more modes
   in bench/validation/ema_noise.py but put FD-3's flagships' modes 1.8 % off and had the
   χ² test reject their fit); the band's poles are then moved to the least-squares
   poles of that LSFD model (:func:`.lsfd.refine`, variable projection: pLSCF's poles are
   biased on heavily damped modes). An other pole that the refinement brings into the
   band with 0 < ζ < ``max_damping``, a frequency σ below ``frequency_tol`` and further
   than ``close_tol`` from every candidate becomes a candidate too (:func:`_promoted`).
6. **Choice.** The candidates' residues give their shapes; candidates are paired with the
   model's damped modes by an assignment on the frequency ratio and the MAC of those
   shapes with the model's shapes at the channels; candidates that match no mode are
   listed as not matched, with their σ and the nearest model mode's MAC, and left out of
   the modes (a mode the model lacks, one the references do not separate from a
   neighbour, or noise).
7. **Uncertainty.** The stated σ of frequency and damping combine the first-order σ the
   noise leaves on the pole in that LSFD fit (Fisher information with the residues free,
   noise level from each FRF's residual) with the spread over the candidate's cluster
   of stable poles; ``mac_error`` is the 1 − MAC that the residues' variance leaves on
   the shape.
8. **Warnings.** A model mode in the band that no pole matches is named: as merged with
   its neighbour when a paired mode lies within ``close_tol`` (references that do not
   separate a close pair give one pole), as not paired when a not-matched pole lies
   within ``close_tol`` of it (with its MAC and what to check), else as not found; the
   other not-matched poles are named in one sentence.

Shapes at the response channels are the first singular vector of each mode's residue
matrix (responses × references), so a mode one reference does not excite is taken from
the others.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..identify import Measured
from ..measurement import Channel, MeasurementPoint, channel_rows, shapes_at
from ..modal import ModalResult, modal_analysis
from ..model import FloatArray, Issue, Machine, ModelError
from ..pairing import mac_matrix
from ..progress import Progress, report
from ..uff_io import ComplexArray, FrfSet
from . import lsfd, plscf, stabilise
from .document import EmaDocument, EstimatedMode, NotMatchedPole, StabilisationPoles


@dataclass(frozen=True)
class EmaSettings:
    """Band (Hz), highest model order (``max_order``: up to max_order poles per band, as
    sdypy-EMA's ``pol_order_high``, and at least 16 polynomial orders), stability
    tolerances, the pairing window (relative frequency ratio |ln f/f_model|: 0.3, a 26 %
    shift, covers FD-3's isolators at 70 %, −16 % on the frame modes; and least MAC with
    the model's shape) and the relative
    distance under which an unmatched model mode counts as merged with its neighbour."""

    f_min: float = 2.0
    f_max: float = 150.0
    max_order: int = 40
    max_damping: float = 0.4
    frequency_tol: float = 0.01
    damping_tol: float = 0.1
    mac_min: float = 0.5
    min_run: int = 5
    pair_window: float = 0.3
    pair_mac_min: float = 0.5
    close_tol: float = 0.01


@dataclass(frozen=True, eq=False)
class StabilisationDiagram:
    """Every physical pole of every order: model order (number of poles), natural
    frequency (Hz), damping ratio and its stability flags."""

    order: np.ndarray[Any, np.dtype[np.int_]]
    frequency_hz: FloatArray
    damping_ratio: FloatArray
    stable_frequency: np.ndarray[Any, np.dtype[np.bool_]]
    stable_damping: np.ndarray[Any, np.dtype[np.bool_]]
    stable_mac: np.ndarray[Any, np.dtype[np.bool_]]

    @property
    def stable(self) -> np.ndarray[Any, np.dtype[np.bool_]]:
        return np.asarray(self.stable_frequency & self.stable_damping & self.stable_mac)


_DIAGRAM_FIELDS = (
    "order",
    "frequency_hz",
    "damping_ratio",
    "stable_frequency",
    "stable_damping",
    "stable_mac",
)


@dataclass(frozen=True, eq=False)
class EmaResult:
    """Estimated modes, ascending in frequency.

    frequencies_hz: natural frequencies |p|/2π; damping_ratios: −Re p/|p|; shapes:
    (n_responses × n_modes) complex, unit norm, at ``responses``; model_mode: the index
    (0-based, into the model's damped modes) each is paired with, and numbers: that mode's
    number (the modal result's); mac_model: MAC of each shape with its model mode's shape;
    mac: the MAC matrix (estimated × model); reconstruction_error: ‖H − H_fit‖/‖H‖ per FRF
    (responses × references) in the band; selected_order: the model order each pole was
    taken from; frequency_error, damping_error: relative σ per mode; mac_error: 1 − MAC
    that noise leaves per mode; warnings: sentences on modes merged or not found;
    not_matched: the stable poles no model mode pairs with (not part of the modes).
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
    frequency_error: FloatArray
    damping_error: FloatArray
    mac_error: FloatArray
    warnings: list[str] = field(default_factory=list)
    not_matched: list[NotMatchedPole] = field(default_factory=list)

    def document(self) -> EmaDocument:
        """The estimate's document (shapes as real and imaginary parts)."""
        modes = [
            EstimatedMode(
                frequency_hz=float(self.frequencies_hz[k]),
                damping_ratio=float(self.damping_ratios[k]),
                frequency_error=float(self.frequency_error[k]),
                damping_error=float(self.damping_error[k]),
                mac_error=float(self.mac_error[k]),
                number=self.numbers[k],
                model_mode=self.model_mode[k] + 1,
                model_frequency_hz=float(self.model_frequencies_hz[self.model_mode[k]]),
                mac_model=float(self.mac_model[k]),
                order=self.selected_order[k],
                shape_real=self.shapes[:, k].real.tolist(),
                shape_imag=self.shapes[:, k].imag.tolist(),
            )
            for k in range(len(self.frequencies_hz))
        ]
        poles = StabilisationPoles(
            order=self.diagram.order.tolist(),
            frequency_hz=self.diagram.frequency_hz.tolist(),
            damping_ratio=self.diagram.damping_ratio.tolist(),
            stable=self.diagram.stable.tolist(),
        )
        return EmaDocument(
            band_hz=list(self.band_hz),
            modes=modes,
            responses=[str(c) for c in self.responses],
            references=[str(c) for c in self.references],
            reconstruction_error=self.reconstruction_error.tolist(),
            mac=self.mac.tolist(),
            warnings=list(self.warnings),
            stabilisation=poles,
            not_matched=list(self.not_matched),
        )

    def to_dict(self) -> dict[str, Any]:
        """The document as JSON-ready data."""
        return self.document().to_dict()


def _freq_damp(p: ComplexArray) -> tuple[FloatArray, FloatArray]:
    w = np.abs(p)
    return w / (2 * math.pi), -p.real / np.where(w > 0, w, 1.0)


def _mode_shapes(A: ComplexArray, n_out: int, n_ref: int) -> ComplexArray:
    """Shape per mode from its residues (rows: response-major, reference-minor):
    the first left singular vector of the (n_out × n_ref) residue matrix, unit norm,
    phase turned so that its largest entry is real positive."""
    out = np.zeros((n_out, A.shape[1]), complex)
    for k in range(A.shape[1]):
        out[:, k] = np.linalg.svd(A[:, k].reshape(n_out, n_ref), full_matrices=False)[0][:, 0]
    return _unit_phase(out)


def _unit_phase(shapes: ComplexArray) -> ComplexArray:
    """Each column at unit norm, turned so that its largest entry is real positive."""
    big = shapes[np.argmax(np.abs(shapes), axis=0), np.arange(shapes.shape[1])]
    scale = np.linalg.norm(shapes, axis=0) * big / np.maximum(np.abs(big), 1e-300)
    return np.asarray(shapes / np.where(scale == 0, 1.0, scale)[None, :])


def _band_shapes(frfs: FrfSet, bf: _BandFit, residues: lsfd.Fit, close_tol: float) -> ComplexArray:
    """The band's candidates' shapes at the responses, from their residues in
    ``residues``; with several references, a candidate within ``close_tol`` (relative
    frequency) of another takes its shape from residues tied to the pLSCF participation
    vectors instead (:func:`.lsfd.shapes`): free residues split at random between poles
    that close, tied ones keep two shapes where the references excite the two
    differently. (Tied everywhere, the heavily damped modes' rougher participation
    vectors cost their shapes: FD-3's 22 Hz pair lost its match to the model.)"""
    n_out, n_ref = len(frfs.responses), len(frfs.references)
    R = len(bf.candidates)
    out = _mode_shapes(residues.A[:, :R], n_out, n_ref)
    f = np.abs(residues.poles[:R])
    close = np.abs(np.log(f[:, None] / f[None, :])) < close_tol
    tied = np.flatnonzero(close.sum(axis=1) > 1)
    if n_ref == 1 or tied.size == 0:
        return out
    L = np.column_stack([bf.candidates[k].participation for k in tied])
    free = np.delete(residues.poles, tied)
    lines = bf.lines
    H, W = frfs.H[:, :, lines], line_weights(frfs, lines)
    psi = lsfd.shapes(residues.poles[tied], L, free, H, W, frfs.frequency_hz[lines], frfs.kind)
    out[:, tied] = _unit_phase(psi)
    return out


def auto_bands(model_hz: FloatArray, f_min: float, f_max: float) -> list[tuple[float, float]]:
    """Split [f_min, f_max] at the geometric middle of every gap of more than a factor 2
    between consecutive model frequencies: modes far apart in frequency fit better apart
    (fewer poles per fit, each band's weights balanced on its own lines)."""
    f = np.sort(model_hz[(model_hz >= f_min) & (model_hz <= f_max)])
    edges = [f_min]
    for a, b in itertools.pairwise(f):
        if b > 2 * a:
            edges.append(math.sqrt(a * b))
    edges.append(f_max)
    return list(itertools.pairwise(edges))


def check_frequencies(f: FloatArray, s: EmaSettings) -> None:
    """ModelError unless the lines are evenly spaced and increasing and the band lies
    within them (the estimator does not resample: the caller resamples if it must)."""
    issues: list[Issue] = []
    steps = np.diff(f)
    if len(f) < 8 or not np.isfinite(f).all():
        issues.append(Issue("frequency_hz", "needs at least 8 finite frequency lines"))
    elif steps[0] <= 0 or not np.allclose(steps, steps[0], rtol=1e-6, atol=0):
        issues.append(
            Issue(
                "frequency_hz",
                "must be evenly spaced and increasing (every step equal to the first within "
                f"1e-6 relative; steps range {steps.min():g}…{steps.max():g} Hz)",
            )
        )
    elif not f[0] - 1e-9 <= s.f_min < s.f_max <= f[-1] + 1e-9:
        issues.append(
            Issue(
                "band", f"must satisfy {f[0]:g} ≤ f_min < f_max ≤ {f[-1]:g} Hz (the data's lines)"
            )
        )
    if issues:
        raise ModelError(issues)


#: Largest relative σ stated (identification takes relative errors below 1): a σ this
#: large says only that the value is not determined by the data.
MAX_SIGMA = 0.99

#: Least highest polynomial order of pLSCF: with many references ⌈max_order/m⌉ orders
#: are too few for ``min_run`` stable orders of heavily damped close modes (FD-3 with 7
#: references: the 119–120 Hz bearing modes, ζ 11–16 %, were not stable with 12; found with 16).
MIN_POLY_ORDER = 16

#: Least stated σ: relative frequency σ ≥ ``BIAS_F`` × ζ (a fraction of the half-power
#: bandwidth, relative 2ζ) and relative damping σ ≥ ``BIAS_Z``: the LSFD model (residual
#: terms, one weight per line) is not the data's exact noise model, and the noise alone
#: would state σ far below its error at low noise. Chosen on the validation study
#: (bench/validation/ema_noise.py, 8 draws per level): 0.02 and 0.03 cover 99, 98 and 98 %
#: of the errors within 2σ at 1, 2 and 5 % noise; 0.02 and 0.01 95 % at 2 % (the 4.9 Hz
#: pair's damping 1–4 % off); 0.01 and 0.005 only 94, 89 and 95 %.
BIAS_F, BIAS_Z = 0.02, 0.03

#: Weight of the frequency distance within ``close_tol`` in the pairing cost (:func:`_pair`).
NEAR_WEIGHT = 0.5

#: Noise floor of the LSFD weights, relative to each FRF's rms over the lines.
FLOOR = 1e-2


def line_weights(
    frfs: FrfSet, lines: np.ndarray[Any, np.dtype[np.bool_]], *, for_lscf: bool = False
) -> FloatArray:
    """Weights of the selected lines: per line (lines,) for LSFD, per FRF line (FRFs ×
    lines) for pLSCF.

    For LSFD, each FRF's 1/σ relative to its level, σ² = (|H|·ρ)² + (``FLOOR``·rms)² with
    ρ = √((1 − γ²)/γ²) from the coherence γ² (at least 10⁻²), else 10⁻² (relative noise),
    rms the FRF's over the lines, and then the median over the FRFs: one weight per line,
    so that one factorisation serves every FRF (the floor stands for the noise a
    measurement always has: exact or leaky data have coherence 1 at the anti-resonances,
    where leakage and truncation errors are largest). For pLSCF (``for_lscf``) each FRF
    is scaled by 1/rms and its lines by the coherence factor √(γ²/(1 − γ²)) relative to
    its median, capped at 1: pLSCF is an equation-error fit, and 1/|H| weights would let
    the anti-resonances steer the poles."""
    H = frfs.H[:, :, lines].reshape(-1, int(lines.sum()))
    mag = np.abs(H)
    g = (
        None
        if frfs.coherence is None
        else np.clip(frfs.coherence[:, :, lines].reshape(H.shape), 1e-6, 1 - 1e-9)
    )
    rms = np.sqrt(np.mean(mag**2, axis=1, keepdims=True)) + 1e-300
    if for_lscf:
        w = np.ones_like(mag) / rms
        if g is not None:
            q = np.sqrt(g / (1 - g))
            w = w * np.minimum(q / np.median(q, axis=1, keepdims=True), 1.0)
        return np.asarray(w)
    rel = 1e-2 if g is None else np.sqrt(np.maximum((1.0 - g) / g, 1e-4))
    u = rms / np.sqrt((mag * rel) ** 2 + (FLOOR * rms) ** 2)
    return np.asarray(np.median(u, axis=0))


@dataclass(frozen=True, eq=False)
class _BandFit:
    """One band: its lines, diagram and candidates."""

    f_lo: float
    f_hi: float
    lines: np.ndarray[Any, np.dtype[np.bool_]]
    diagram: stabilise.Diagram
    candidates: list[stabilise.Candidate]


def _fit_band(
    frfs: FrfSet,
    lo: float,
    hi: float,
    s: EmaSettings,
    progress: Progress | None,
    where: tuple[int, int],
) -> _BandFit:
    """pLSCF over the band's lines, order by order into its stabilisation diagram
    (progress "band b of n, model order o" after each order)."""
    f = frfs.frequency_hz
    lines = (f >= lo - 1e-9) & (f <= hi + 1e-9)
    m = len(frfs.references)
    n_max = max(MIN_POLY_ORDER, math.ceil(s.max_order / m))
    W = line_weights(frfs, lines, for_lscf=True).reshape(frfs.H.shape[0], m, -1)
    sums = plscf.lag_sums(f[lines], frfs.H[:, :, lines], W, n_max, hi)
    diagram = stabilise.Diagram(lo, hi, s)
    b, nb = where
    for k, at in enumerate(plscf.orders(sums, n_max)):
        diagram.add(at)
        report(
            progress,
            0.8 * (b + (k + 1) / n_max) / nb,
            f"band {b + 1} of {nb}, model order {at.order}",
        )
    return _BandFit(lo, hi, lines, diagram, diagram.candidates())


def _pair(
    cand_f: FloatArray, mac: FloatArray, model_f: FloatArray, s: EmaSettings
) -> list[tuple[int, int]]:
    """(candidate, model mode) pairs by an assignment on |ln f/f_model|/window + 1 − MAC
    + ``NEAR_WEIGHT``·min(|ln f/f_model|, close_tol)/close_tol, within the window and
    above the least MAC, in ascending frequency. The last term decides among model modes
    closer than ``close_tol`` to each other, whose shapes mix (nearly repeated
    eigenvalues: the MAC does not tell them apart): the nearest in frequency."""
    from scipy.optimize import linear_sum_assignment

    ratio = np.abs(np.log(cand_f[:, None] / model_f[None, :]))
    near = NEAR_WEIGHT * np.minimum(ratio, s.close_tol) / s.close_tol
    ri, ci = linear_sum_assignment(ratio / s.pair_window + (1 - mac) + near)
    ok = [
        (int(r), int(c))
        for r, c in zip(ri, ci, strict=True)
        if ratio[r, c] < s.pair_window and mac[r, c] > s.pair_mac_min
    ]
    return sorted(ok, key=lambda rc: cand_f[rc[0]])


def _warnings(
    model_f: FloatArray,
    paired: Sequence[int],
    numbers: Sequence[int],
    s: EmaSettings,
    loose: tuple[Sequence[NotMatchedPole], FloatArray],
) -> list[str]:
    """A sentence per model mode in the band that no pole matched, and one for the
    not-matched poles near none of those (module item 8); ``loose``: the not-matched poles
    and their MAC with every model mode (poles × modes)."""
    out, told = [], set()
    poles, mac = loose
    inside = np.flatnonzero((model_f >= s.f_min) & (model_f <= s.f_max))
    for j in inside.tolist():
        if j in paired:
            continue
        near = [c for c in paired if abs(model_f[c] - model_f[j]) < s.close_tol * model_f[j]]
        beside = _beside(poles, float(model_f[j]), s.close_tol)
        if beside is not None and not near:
            told.add(beside)
            q = poles[beside]
            out.append(_not_paired(q, numbers[j], float(model_f[j]), float(mac[beside, j]), s))
            continue
        if near:
            c = min(near, key=lambda c: abs(model_f[c] - model_f[j]))
            gap = 100 * abs(model_f[c] - model_f[j]) / model_f[j]
            out.append(
                f"model modes {numbers[c]} and {numbers[j]} ({model_f[c]:.3f} and "
                f"{model_f[j]:.3f} Hz, {gap:.2g} % apart) came out as one pole: the "
                "references do not separate them; its frequency and damping are the pair's"
            )
        else:
            out.append(
                f"model mode {numbers[j]} ({model_f[j]:.3f} Hz) was not found in the data "
                "(no stable pole matches it)"
            )
    rest = [q for k, q in enumerate(poles) if k not in told]
    if rest:
        listed = ", ".join(f"{q.frequency_hz:.3f}" for q in rest)
        out.append(
            f"stable poles at {listed} Hz pair with no model mode (their shapes' MAC is at "
            f"most {s.pair_mac_min:g} with every mode in the pairing window, or another "
            "pole matched it better): they are listed as not matched and are not part of "
            "the measured data; each is a mode the model lacks, a mode these references do "
            "not separate from a neighbour, or noise"
        )
    return out


def _beside(poles: Sequence[NotMatchedPole], f_model: float, tol: float) -> int | None:
    """The not-matched pole nearest f_model (Hz) within ``tol`` (relative), if any: a
    cluster of close model modes that the references do not separate often shows as one
    such pole, which then lies beside each of them."""
    if not poles:
        return None
    d = [abs(math.log(q.frequency_hz / f_model)) for q in poles]
    k = int(np.argmin(d))
    return k if d[k] < tol else None


def _not_paired(q: NotMatchedPole, number: int, f_model: float, mac: float, s: EmaSettings) -> str:
    """The warning for a model mode that the not-matched pole q sits beside (``mac``: the
    MAC of q's shape with that mode's)."""
    gap = 100 * abs(q.frequency_hz / f_model - 1)
    return (
        f"model mode {number} ({f_model:.3f} Hz) was not paired: the stable pole at "
        f"{q.frequency_hz:.3f} Hz ({gap:.2g} % away, ζ {100 * q.damping_ratio:.2g} %) has a "
        f"shape of MAC {mac:.2f} with it (pairing needs more than "
        f"{s.pair_mac_min:g}), so it is listed as not matched. Check that the references "
        "excite this mode apart from its neighbours (another hammer point), and the "
        "model's shape of it"
    )


def estimate_modes(
    frfs: FrfSet,
    machine: Machine,
    points: Sequence[MeasurementPoint],
    settings: EmaSettings | None = None,
    bands: Sequence[tuple[float, float]] | None = None,
    progress: Progress | None = None,
) -> EmaResult:
    """Modal parameters from FRFs (module docstring): pLSCF poles over orders, stable-pole
    choice guided by the model's damped modes, one weighted LSFD per band, uncertainties.
    ``progress`` hears "band b of n, model order o" and may raise to cancel."""
    s = settings or EmaSettings()
    check_frequencies(frfs.frequency_hz, s)
    modal = modal_analysis(machine)
    model_f = modal.natural_omega / (2 * math.pi)
    model_shapes = shapes_at(machine, points, frfs.responses, modal.damped_shapes)
    spans = list(bands or auto_bands(model_f, s.f_min, s.f_max))
    fitted = [
        _fit_band(frfs, lo, hi, s, progress, (b, len(spans))) for b, (lo, hi) in enumerate(spans)
    ]
    cands = [(b, c) for b, bf in enumerate(fitted) for c in bf.candidates]
    if not cands:
        raise ModelError.single("frfs", "no pole is stable over the model orders")
    report(progress, 0.9, "stable poles refined, their residues and shapes (weighted LSFD)")
    held = [_outside(fitted, b) for b in range(len(fitted))]
    residues = [_band_lsfd(frfs, bf, h) for bf, h in zip(fitted, held, strict=True)]
    both = [
        _refined(frfs, bf, r, s, len(h)) for bf, r, h in zip(fitted, residues, held, strict=True)
    ]
    fitted, residues = [b for b, _ in both], [r for _, r in both]
    cands = [(b, c) for b, bf in enumerate(fitted) for c in bf.candidates]
    shapes = np.concatenate(
        [
            _band_shapes(frfs, bf, r, s.close_tol)
            for r, bf in zip(residues, fitted, strict=True)
            if r
        ],
        axis=1,
    )
    cand_f = _freq_damp(np.array([c.pole for _, c in cands]))[0]
    mac_all = mac_matrix(shapes, model_shapes)
    pairs = _pair(cand_f, mac_all, model_f, s)
    if not pairs:
        raise ModelError.single("frfs", "no stable pole matches a mode of the model")
    strength = _strengths(fitted, residues)
    loose = _not_matched(
        (frfs, fitted, residues, cands), {r for r, _ in pairs}, mac_all, modal, model_f
    )
    pairs, merged_with = _unseparated(pairs, cands, strength, model_f, s)
    sigma = _uncertainties(frfs, fitted, residues, cands, [r for r, _ in pairs])
    rows = [r for r, _ in pairs]
    model_mode = [c for _, c in pairs]
    model = (model_f, modal.damping_ratios, model_shapes)
    sigma = _merged_sigma(model, model_mode, sigma, s)
    sigma = _spread_to(sigma, [cands[r][1].pole for r in rows], merged_with)
    poles = np.array([cands[r][1].pole for r in rows])
    arrays = [bf.diagram.arrays() for bf in fitted]
    return EmaResult(
        frequencies_hz=_freq_damp(poles)[0],
        damping_ratios=_freq_damp(poles)[1],
        shapes=shapes[:, rows],
        responses=frfs.responses,
        references=frfs.references,
        model_mode=model_mode,
        numbers=[modal.damped_numbers[c] for c in model_mode],
        model_frequencies_hz=model_f,
        mac_model=np.array([mac_all[r, c] for r, c in pairs]),
        mac=mac_all[rows],
        reconstruction_error=_reconstruction(frfs, fitted, residues),
        selected_order=[cands[r][1].order for r in rows],
        diagram=StabilisationDiagram(*(np.concatenate(col) for col in zip(*arrays, strict=True))),
        band_hz=(s.f_min, s.f_max),
        frequency_error=sigma[0],
        damping_error=sigma[1],
        mac_error=sigma[2],
        warnings=_warnings(model_f, model_mode, modal.damped_numbers, s, loose),
        not_matched=list(loose[0]),
    )


#: A not-matched pole with another stable pole within this relative frequency distance
#: states σ of frequency and damping at least their distance: the fit does not tell their
#: positions apart better (bench/validation/ema_noise.py; docs/modal-estimation.md gives
#: the coverage with and without)
NEIGHBOUR_TOL = 0.02


def _strengths(fitted: Sequence[_BandFit], residues: Sequence[lsfd.Fit | None]) -> list[float]:
    """Each candidate's residue norm, in the candidates' order."""
    return [
        float(np.linalg.norm(r.A[:, k]))
        for r, bf in zip(residues, fitted, strict=True)
        if r
        for k in range(len(bf.candidates))
    ]


def _not_matched(
    fits: tuple[
        FrfSet,
        Sequence[_BandFit],
        Sequence[lsfd.Fit | None],
        Sequence[tuple[int, stabilise.Candidate]],
    ],
    paired: set[int],
    mac: FloatArray,
    modal: ModalResult,
    model_f: FloatArray,
) -> tuple[list[NotMatchedPole], FloatArray]:
    """The candidates that no pair took (module item 6), ascending in frequency, each with
    its σ and the model mode nearest in frequency, and their MAC with every model mode
    (poles × modes; ``fits``: the FRFs, band fits, their LSFD fits and the candidates;
    ``mac``: candidates × model modes)."""
    frfs, fitted, residues, cands = fits
    rows = sorted(set(range(len(cands))) - paired, key=lambda r: abs(cands[r][1].pole))
    if not rows:
        return [], mac[:0]
    every = np.array([c.pole for _, c in cands])
    fa, za = _freq_damp(every)
    f, z = fa[rows], za[rows]
    neighbours: list[list[complex]] = []
    for r in rows:  # entangled with a neighbour: σ at least their distance (_spread_to)
        d = np.abs(np.log(fa / fa[r]))
        d[r] = np.inf
        i = int(np.argmin(d))
        neighbours.append([complex(every[i])] if d[i] < NEIGHBOUR_TOL else [])
    sigma = _uncertainties(frfs, fitted, residues, cands, rows)
    sf, sz, _ = _spread_to(sigma, [complex(every[r]) for r in rows], neighbours)
    out = []
    for k, r in enumerate(rows):
        j = int(np.argmin(np.abs(model_f - f[k])))
        out.append(
            NotMatchedPole(
                frequency_hz=float(f[k]),
                damping_ratio=float(z[k]),
                frequency_error=float(sf[k]),
                damping_error=float(sz[k]),
                nearest_model_mode=j + 1,
                nearest_number=int(modal.damped_numbers[j]),
                nearest_frequency_hz=float(model_f[j]),
                nearest_mac=float(mac[r, j]),
                best_mac=float(np.max(mac[r])),
                order=int(cands[r][1].order),
            )
        )
    return out, mac[rows]


def _outside(fitted: Sequence[_BandFit], b: int) -> ComplexArray:
    """The candidates' poles of every band but ``b``."""
    return np.array([c.pole for k, bf in enumerate(fitted) if k != b for c in bf.candidates])


def _band_lsfd(frfs: FrfSet, bf: _BandFit, held: ComplexArray) -> lsfd.Fit | None:
    """One weighted LSFD on the band's own lines with the band's candidates first, then
    its unstable poles (:func:`_with_others`), then the other bands' candidates ``held``
    (rad/s), the poles refined (:func:`.lsfd.refine`, ``held`` fixed); the lower and
    upper residual terms stand for what is left outside the band. None for a band without
    candidates."""
    if not bf.candidates:
        return None
    poles = _with_others(np.array([c.pole for c in bf.candidates]), bf)
    return lsfd.refine(poles, *_band_data(frfs, bf), frfs.kind, held)


def _band_data(frfs: FrfSet, bf: _BandFit) -> tuple[ComplexArray, FloatArray, FloatArray]:
    """The band's FRFs (responses·references × lines), its LSFD line weights and its
    lines (Hz): what every LSFD fit of the band takes."""
    n = frfs.H.shape[0] * frfs.H.shape[1]
    H = frfs.H[:, :, bf.lines].reshape(n, -1)
    return H, line_weights(frfs, bf.lines), frfs.frequency_hz[bf.lines]


def _refined(
    frfs: FrfSet, bf: _BandFit, residues: lsfd.Fit | None, s: EmaSettings, held: int
) -> tuple[_BandFit, lsfd.Fit | None]:
    """The band with its candidates' poles replaced by the LSFD fit's refined ones
    (:func:`.lsfd.refine`; the candidates come first in the fit), followed by the refined
    other poles that became modes (:func:`_promoted`), and the fit with those columns
    next to the candidates'."""
    if residues is None:
        return bf, residues
    R = len(bf.candidates)
    moved = [replace(c, pole=complex(residues.poles[k])) for k, c in enumerate(bf.candidates)]
    new = _promoted(frfs, bf, residues, s, held)
    if not new:
        return replace(bf, candidates=moved), residues
    order = list(range(R)) + new + [k for k in range(R, len(residues.poles)) if k not in new]
    n_ref = len(frfs.references)
    for k in new:
        A = residues.A[:, k].reshape(-1, n_ref)
        part = np.linalg.svd(A, full_matrices=False)[2][0]
        pole = complex(residues.poles[k])
        moved.append(stabilise.Candidate(pole, part, bf.diagram.orders[-1], 0, 0.0, 0.0))
    refit = lsfd.fit(residues.poles[order], *_band_data(frfs, bf), frfs.kind)
    return replace(bf, candidates=moved), refit


def _promoted(
    frfs: FrfSet, bf: _BandFit, residues: lsfd.Fit, s: EmaSettings, held: int
) -> list[int]:
    """Indices (in the fit) of the other poles that refinement made modes: within the
    band, 0 < ζ < ``max_damping``, further than ``close_tol`` from every candidate and
    each other, and a relative frequency σ below ``frequency_tol``. (Also asking a
    damping σ below ``damping_tol``, which FD-3's noise poles miss at 0.11–0.22, dropped
    a real mode of tests/api/test_impact_chain.py and had the χ² test reject its fit; the
    noise poles kept pair with no model mode.)"""
    R = len(bf.candidates)
    f, z = _freq_damp(residues.poles)
    others = list(range(R, len(f) - held))
    if not others:
        return []
    cov = lsfd.pole_sigma(residues, frfs.frequency_hz[bf.lines], frfs.kind, others)
    sf, _ = lsfd.freq_damp_sigma(residues.poles[others], cov)
    out: list[int] = []
    for j, k in enumerate(others):
        taken = list(range(R)) + out
        inside = bf.f_lo <= f[k] <= bf.f_hi and 0 < z[k] < s.max_damping
        if not (inside and sf[j] < s.frequency_tol):
            continue
        if all(abs(math.log(f[k] / f[i])) > s.close_tol for i in taken):
            out.append(k)
    return out


def _uncertainties(
    frfs: FrfSet,
    fitted: Sequence[_BandFit],
    residues: Sequence[lsfd.Fit | None],
    cands: Sequence[tuple[int, stabilise.Candidate]],
    wanted: Sequence[int],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per wanted candidate: relative σ of frequency and damping (the LSFD fit's
    first-order σ combined with the spread over the candidate's stable orders) and the
    1 − MAC that the residues' variance leaves on the shape, E‖δφ‖²/‖φ‖²·(n − 1)/n."""
    n_out = len(frfs.responses)
    sf, sz, me = np.zeros(len(wanted)), np.zeros(len(wanted)), np.zeros(len(wanted))
    first = np.cumsum([0] + [len(bf.candidates) for bf in fitted])
    for b, (bf, res) in enumerate(zip(fitted, residues, strict=True)):
        mine = [(k, r - int(first[b])) for k, r in enumerate(wanted) if cands[r][0] == b]
        if not mine or res is None:
            continue
        idx = [i for _, i in mine]
        cov = lsfd.pole_sigma(res, frfs.frequency_hz[bf.lines], frfs.kind, idx)
        fit_f, fit_z = lsfd.freq_damp_sigma(res.poles[idx], cov)
        for j, (k, i) in enumerate(mine):
            c = bf.candidates[i]
            zeta = float(_freq_damp(np.array([c.pole]))[1][0])
            sf[k] = min(max(math.hypot(fit_f[j], c.spread_f), BIAS_F * zeta), MAX_SIGMA)
            sz[k] = min(max(math.hypot(fit_z[j], c.spread_z), BIAS_Z), MAX_SIGMA)
            a2 = float(np.sum(np.abs(res.A[:, i]) ** 2))
            mac_err = float(np.sum(res.residue_var[:, i])) / max(a2, 1e-300)
            me[k] = min(max(mac_err * (n_out - 1) / n_out, 1e-6), 0.5)
    return sf, sz, me


def _unseparated(
    pairs: list[tuple[int, int]],
    cands: Sequence[tuple[int, stabilise.Candidate]],
    strength: Sequence[float],
    model_f: FloatArray,
    s: EmaSettings,
) -> tuple[list[tuple[int, int]], list[list[complex]]]:
    """Pairs without the candidates that the references cannot tell from a neighbour:
    two candidates paired with model modes closer than ``close_tol`` whose participation
    vectors are nearly parallel (MAC above ``stabilise.DUPLICATE_MAC``; always so with
    one reference) are one pole that the fit split; the stronger (residue norm) stays and
    stands for both (the other model mode is then warned about as merged). Also, per kept
    pair, the poles (rad/s) of the candidates dropped in its favour."""
    drop: set[int] = set()
    for (ra, ca), (rb, cb) in itertools.combinations(pairs, 2):
        if abs(math.log(model_f[ca] / model_f[cb])) >= s.close_tol or {ra, rb} & drop:
            continue
        la, lb = cands[ra][1].participation, cands[rb][1].participation
        if float(mac_matrix(la[:, None], lb[:, None])[0, 0]) > stabilise.DUPLICATE_MAC:
            drop.add(rb if strength[ra] >= strength[rb] else ra)
    kept = [(r, c) for r, c in pairs if r not in drop]
    merged: list[list[complex]] = [[] for _ in kept]
    for d in sorted(drop):
        pd = cands[d][1].pole
        k = min(range(len(kept)), key=lambda k: abs(cands[kept[k][0]][1].pole - pd))
        merged[k].append(pd)
    return kept, merged


def _spread_to(
    sigma: tuple[FloatArray, FloatArray, FloatArray],
    poles: Sequence[complex],
    merged_with: Sequence[Sequence[complex]],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """σ of each kept pole at least its relative distance in frequency and damping to the
    poles it stands for (:func:`_unseparated`), capped at ``MAX_SIGMA``."""
    sf, sz, me = (a.copy() for a in sigma)
    for k, (p, others) in enumerate(zip(poles, merged_with, strict=True)):
        for q in others:
            fp, zp = _freq_damp(np.array([p, q]))
            sf[k] = min(max(sf[k], abs(math.log(fp[1] / fp[0]))), MAX_SIGMA)
            sz[k] = min(max(sz[k], abs(math.log(zp[1] / zp[0]))), MAX_SIGMA)
    return sf, sz, me


def _merged_sigma(
    model: tuple[FloatArray, FloatArray, ComplexArray],
    model_mode: Sequence[int],
    sigma: tuple[FloatArray, FloatArray, FloatArray],
    s: EmaSettings,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """σ of a pole that stands for several model modes (an unpaired model mode within
    ``close_tol`` of its own: the pair is merged, item 8): at least the pair's relative
    distance in frequency and damping, and a mac_error of at least 1 − MAC of the two
    model shapes at the channels (the merged shape is neither), capped at 0.5."""
    f, z, shapes = model
    sf, sz, me = (a.copy() for a in sigma)
    paired = set(model_mode)
    for k, c in enumerate(model_mode):
        near = [
            j
            for j in range(len(f))
            if j not in paired and j != c and abs(f[j] - f[c]) < s.close_tol * f[c]
        ]
        for j in near:
            mac = float(mac_matrix(shapes[:, [c]], shapes[:, [j]])[0, 0])
            sf[k] = min(max(sf[k], abs(math.log(f[j] / f[c]))), MAX_SIGMA)
            sz[k] = min(max(sz[k], abs(math.log(z[j] / z[c]))), MAX_SIGMA)
            me[k] = min(max(me[k], 1.0 - mac), 0.5)
    return sf, sz, me


def _reconstruction(
    frfs: FrfSet, fitted: Sequence[_BandFit], residues: Sequence[lsfd.Fit | None]
) -> FloatArray:
    """‖H − H_fit‖/‖H‖ per FRF (responses × references) over the fitted bands' lines."""
    n = frfs.H.shape[0] * frfs.H.shape[1]
    err2, norm2 = np.zeros(n), np.zeros(n)
    for bf, res in zip(fitted, residues, strict=True):
        if res is None:
            continue
        H = frfs.H[:, :, bf.lines].reshape(n, -1)
        err2 += np.linalg.norm(H - res.H_fit, axis=1) ** 2
        norm2 += np.linalg.norm(H, axis=1) ** 2
    out = np.sqrt(err2 / np.maximum(norm2, 1e-300))
    return np.asarray(out.reshape(frfs.H.shape[0], frfs.H.shape[1]))


#: Least relative distance in frequency of an unstable pole kept in the LSFD fits from the
#: candidates (and each other): a nearer one would share a candidate's columns and pull
#: it (measured on FD-3's heavily damped 21.97 Hz mode: 0.07 % off with a 1 % gap, 0.03 %
#: with 5 %).
OTHERS_GAP = 0.05


def _with_others(poles: ComplexArray, bf: _BandFit) -> ComplexArray:
    """The poles followed by the physical poles of the band's highest order that are
    frequency-stable against the order below (not fully stable: close pairs) and lie
    further than ``OTHERS_GAP`` from every one of them (and from each other): strong
    modes that are not candidates must be in the fit, or their response goes into the
    other poles' residues; the highest order's noise poles (not stable even in
    frequency) would absorb the candidates' response instead."""
    out = list(poles)
    if not bf.diagram.poles:
        return np.array(out)
    steady = bf.diagram.flags[-1][0]  # frequency-stable against the order below
    for p in bf.diagram.poles[-1][steady]:
        if all(abs(abs(p) / abs(q) - 1) > OTHERS_GAP for q in out):
            out.append(p)
    return np.array(out)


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
    errors: bool = False,
) -> Measured:
    """The estimate as identification input (:class:`~app.dynamics.identify.Measured`):
    frequencies and damping ratios, with ``shapes`` the real shapes at the measured points
    and directions (the channels' rows of the point operator); ``errors``: the per-mode
    uncertainties (arrays, one per mode) as frequency_error, damping_error and mac_error,
    else one ``frequency_error`` (or identification's default)."""
    kwargs: dict[str, Any] = {}
    if errors:
        kwargs.update(
            frequency_error=result.frequency_error,
            damping_error=result.damping_error,
            mac_error=result.mac_error,
        )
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
    frequencies, damping ratios, the per-mode uncertainties (``frequency_error`` and
    ``damping_error``: relative σ; ``mac_error``: 1 − MAC that noise leaves) and the real
    shapes at the measured channels."""
    out: dict[str, Any] = {
        "frequencies_hz": result.frequencies_hz.tolist(),
        "damping_ratios": result.damping_ratios.tolist(),
        "frequency_error": result.frequency_error.tolist(),
        "damping_error": result.damping_error.tolist(),
        "mac_error": result.mac_error.tolist(),
    }
    if shapes:
        out["shape_points"] = [str(c) for c in result.responses]
        out["mode_shapes"] = real_shapes(result.shapes).T.tolist()
    return out
