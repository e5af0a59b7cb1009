"""An independent impact-test generator for the FD-3 preset (test helper, not app code).

It shares nothing numerical with :mod:`app.dynamics` (not the assembly, not the modal
solver, not :mod:`app.dynamics.simulate`): the mass, damping and stiffness matrices are
assembled here from the preset JSON (three rigid bodies, 6 DOF each at their centres of
mass, springs and dampers between body points with the small-rotation kinematics
u = x + θ × r), and the FRFs are direct solves of (K − ω²M + iωC) x = B f on the frequency
lines, accelerance −ω² x. Noise is relative on each line (complex Gaussian of standard
deviation ``noise`` × |H|), plus a floor that opens coherence dips at the anti-resonances:
at each line the response's noise floor is ``floor`` × the FRF's envelope (its largest
magnitude within ±5 % in frequency). The coherence given with the data is the one that
H1 over ``averages`` averages would show for that noise: γ² = 1 / (1 + 2·averages·σ²/|H|²).

:func:`write_uff58` writes the FRFs (function type 4) and the coherence (type 6) with
pyuff's own writer, not the project's.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pyuff

DIRECTION = {"X": 0, "Y": 1, "Z": 2}


@dataclass(frozen=True)
class Test:
    """A synthetic impact test: lines (Hz), H (responses × references × lines,
    accelerance m/(N·s²)), coherence (same shape), channel texts such as '11+X', and the
    truth: natural frequencies (Hz), damping ratios and complex residues of every mode."""

    frequency_hz: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    responses: list[str]
    references: list[str]
    truth_hz: np.ndarray
    truth_zeta: np.ndarray
    truth_shapes: np.ndarray  # responses × modes, complex (right eigenvectors at channels)
    truth_participation: np.ndarray  # references × modes, complex
    noise_sigma: np.ndarray = field(repr=False)  # σ of each line's noise (absolute)


def preset(name: str = "fd3") -> dict[str, Any]:
    """The preset JSON as a dict."""
    text = resources.files("app.dynamics.presets").joinpath(f"{name}.json").read_text()
    data: dict[str, Any] = json.loads(text)
    return data


def condition(data: dict[str, Any], factors: dict[str, float]) -> dict[str, Any]:
    """A copy of ``data`` with each element whose name starts with a key's stiffness
    multiplied by its factor (e.g. {"isolator": 0.75})."""
    out = json.loads(json.dumps(data))
    for e in out["elements"]:
        for prefix, k in factors.items():
            if e["name"].startswith(prefix):
                e["stiffness"] = [k * v for v in e["stiffness"]]
    return out


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


def _point_map(bodies: list[str], body: str | None, r: list[float]) -> np.ndarray:
    """3 × 6n: displacement of body-local point r (m from the body's position)."""
    T = np.zeros((3, 6 * len(bodies)))
    if body is None:
        return T
    b = bodies.index(body)
    T[:, 6 * b : 6 * b + 3] = np.eye(3)
    T[:, 6 * b + 3 : 6 * b + 6] = -_skew(np.asarray(r, float))  # θ × r = −r × θ
    return T


def matrices(data: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """M, C, K (6n × 6n, SI) of the rigid bodies and their springs; the body names."""
    bodies = [b["name"] for b in data["bodies"]]
    n = 6 * len(bodies)
    M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    for i, b in enumerate(data["bodies"]):
        M[6 * i : 6 * i + 3, 6 * i : 6 * i + 3] = b["mass"] * np.eye(3)
        M[6 * i + 3 : 6 * i + 6, 6 * i + 3 : 6 * i + 6] = np.asarray(b["inertia"], float)
    for e in data["elements"]:
        T = _point_map(bodies, e["body_a"], e["point_a"]) - _point_map(
            bodies, e["body_b"], e["point_b"]
        )
        K += T.T @ np.diag(e["stiffness"]) @ T
        C += T.T @ np.diag(e["damping"]) @ T
    return M, C, K, bodies


def channel_rows(data: dict[str, Any], bodies: list[str], channels: list[str]) -> np.ndarray:
    """Rows mapping the DOF to each channel ('11+X': node 11, +X)."""
    where = {p["node"]: p for p in data["measurement_points"]}
    rows = []
    for ch in channels:
        node, sign, axis = int(ch[:-2]), ch[-2], ch[-1]
        p = where[node]
        T = _point_map(bodies, p["body"], p["point"])
        rows.append((1.0 if sign == "+" else -1.0) * T[DIRECTION[axis]])
    return np.array(rows)


def _modes(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poles (Im > 0, rigid-body zeros left out) and eigenvectors (displacement part,
    scaled so that the receptance residue is φφᵀ) of the first-order form (scipy)."""
    from scipy.linalg import eig

    n = len(M)
    A = np.block([[C, M], [M, np.zeros((n, n))]])
    B = np.block([[K, np.zeros((n, n))], [np.zeros((n, n)), -M]])
    lam, V = eig(-B, A)
    keep = (lam.imag > 1e-6) & (np.abs(lam) > 1e-3)
    order = np.argsort(np.abs(lam[keep]))
    lam, phi = lam[keep][order], V[:n, keep][:, order]
    # H(s) = Σ φφᵀ / (a (s − λ)) + c.c. with a = φᵀ(C + 2λM)φ
    a = np.einsum("ir,ij,jr->r", phi, C, phi) + 2 * lam * np.einsum("ir,ij,jr->r", phi, M, phi)
    return lam, phi / np.sqrt(a)[None, :]


def _envelope(mag: np.ndarray, f: np.ndarray, rel: float = 0.05) -> np.ndarray:
    """The largest of ``mag`` (… × lines) within ±``rel`` of each line's frequency, along
    the last axis: one reduceat over every window instead of a loop over the lines (the
    long test's 81 FRFs × 18 177 lines took 12 s that way)."""
    lo = np.searchsorted(f, f * (1 - rel))
    hi = np.searchsorted(f, f * (1 + rel), "right")
    # reduceat's even entries reduce [lo, hi), a non-empty window (it holds its own line);
    # a padding line lets hi be the last line's end
    pad = np.full((*mag.shape[:-1], 1), -np.inf)
    bounds = np.column_stack([lo, hi]).ravel()
    out: np.ndarray = np.maximum.reduceat(np.concatenate([mag, pad], -1), bounds, -1)[..., ::2]
    return out


def impact_test(
    data: dict[str, Any],
    responses: list[str],
    references: list[str],
    *,
    f_min: float = 0.5,
    f_max: float = 150.0,
    df: float = 0.0625,
    noise: float = 0.02,
    floor: float = 0.05,
    averages: int = 5,
    seed: int = 0,
) -> Test:
    """Accelerance FRFs at ``responses`` for hammer hits at ``references`` on the lines
    f_min, f_min + df, … ≤ f_max (Hz), with noise as the module docstring says."""
    M, C, K, bodies = matrices(data)
    out = channel_rows(data, bodies, responses)
    inp = channel_rows(data, bodies, references)
    f = np.arange(f_min, f_max + 1e-9, df)
    w = 2 * np.pi * f
    H = np.empty((len(responses), len(references), len(f)), complex)
    for k, wk in enumerate(w):
        X = np.linalg.solve(K - wk**2 * M + 1j * wk * C, inp.T)
        H[:, :, k] = -(wk**2) * (out @ X)
    rng = np.random.default_rng(seed)
    mag = np.abs(H)
    env = _envelope(mag, f)
    sigma = noise * np.sqrt(mag**2 + (floor * env) ** 2)
    z = (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / np.sqrt(2)
    coherence = 1.0 / (1.0 + 2 * averages * (sigma / np.maximum(mag, 1e-300)) ** 2)
    lam, V = _modes(M, C, K)
    return Test(
        frequency_hz=f,
        H=H + sigma * z,
        coherence=coherence,
        responses=responses,
        references=references,
        truth_hz=np.abs(lam) / (2 * np.pi),
        truth_zeta=-lam.real / np.abs(lam),
        truth_shapes=out @ V,
        truth_participation=inp @ V,
        noise_sigma=sigma,
    )


def triaxial(data: dict[str, Any]) -> list[str]:
    """'+X', '+Y', '+Z' channels at every measurement point."""
    return [f"{p['node']}+{a}" for p in data["measurement_points"] for a in "XYZ"]


def write_uff58(path: Path, test: Test) -> None:
    """The FRFs (function type 4, accelerance: ordinate 12 over force 13) and their
    coherence (function type 6) as UFF58 with pyuff's writer."""
    steps = np.diff(test.frequency_hz)
    even = int(np.allclose(steps, steps[0], rtol=1e-9, atol=0))
    sets = []
    for i, rsp in enumerate(test.responses):
        for j, ref in enumerate(test.references):
            for ftype, y in ((4, test.H[i, j]), (6, test.coherence[i, j])):
                sets.append(
                    pyuff.prepare_58(
                        binary=1,
                        func_type=ftype,
                        rsp_node=int(rsp[:-2]),
                        rsp_dir=(1 if rsp[-2] == "+" else -1) * (DIRECTION[rsp[-1]] + 1),
                        ref_node=int(ref[:-2]),
                        ref_dir=(1 if ref[-2] == "+" else -1) * (DIRECTION[ref[-1]] + 1),
                        data=y.astype(complex) if ftype == 4 else y.astype(float),
                        x=test.frequency_hz,
                        id1=f"{'FRF' if ftype == 4 else 'COH'} {rsp}/{ref}",
                        ordinate_spec_data_type=12 if ftype == 4 else 0,
                        orddenom_spec_data_type=13 if ftype == 4 else 0,
                        abscissa_spec_data_type=18,
                        abscissa_spacing=even,
                    )
                )
    _write_sets(path, sets)


def _write_sets(path: Path, sets: list[dict[str, Any]]) -> None:
    """pyuff's ``write_sets(sets, mode="add")`` on a new file ``path``, the same bytes:
    each set is written alone to a scratch file, appended to ``path``. pyuff re-reads the
    whole file after each set it adds (``refresh``), which made the long test's 162 sets
    (37 MB) 8 s of re-reading."""
    part = path.with_name(f"{path.name}.part")
    with path.open("wb") as out:
        for dset in sets:
            part.write_bytes(b"")  # pyuff's "overwrite" truncates again after a binary header
            pyuff.UFF(str(part)).write_sets(dset, mode="add")
            out.write(part.read_bytes())
    part.unlink()


#: The long test's references and its estimate's model order (tests that must see a job's
#: stages before it ends, or cancel it while it runs).
LONG_REFERENCES = ["5+X", "11+Y", "1+Z"]
LONG_ORDER = 100
#: The long estimate's cost, 81 FRFs × 18 177 lines × (2 × 100)² = 5.9e10, is over the
#: default MAX_COST_EMA (5e10): the servers that run it raise the limit to this.
LONG_MAX_COST = 1e11


def write_long_test(path: Path, factors: dict[str, float]) -> Path:
    """A larger impact test of FD-3 under ``factors``: three references and lines 8× as
    dense as the default (18 177 lines, 81 FRFs, 37 MB of UFF58). Its estimate at
    LONG_ORDER takes several seconds on an idle machine (two references at the default
    lines: about half a second), so a job's stages are written many times before it ends."""
    data = condition(preset(), factors)
    test = impact_test(data, triaxial(data), LONG_REFERENCES, seed=12, df=0.0625 / 8)
    write_uff58(path, test)
    return path


def modal_peak_snr(test: Test) -> np.ndarray:
    """Per mode: the largest ratio, over FRFs, of the mode's own accelerance term at its
    resonance line to the noise σ there (how far the mode stands above the noise)."""
    f = test.frequency_hz
    out = np.zeros(len(test.truth_hz))
    lam = 2 * np.pi * test.truth_hz * (-test.truth_zeta + 1j * np.sqrt(1 - test.truth_zeta**2))
    for r in range(len(lam)):
        k = int(np.argmin(np.abs(f - lam[r].imag / (2 * np.pi))))
        w = 2 * np.pi * f[k]
        term = np.outer(test.truth_shapes[:, r], test.truth_participation[:, r]) / (1j * w - lam[r])
        out[r] = float(np.max(np.abs(term) * w**2 / test.noise_sigma[:, :, k]))
    return out
