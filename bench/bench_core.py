"""Benchmarks of the numerical core (run: `make bench` or `.venv/bin/python bench/bench_core.py`).

Every figure is a median of repeats, and every ratio is against a baseline measured in the
same run on the same machine (the FD-3 figures: CPU time on one BLAS thread, each path
interleaved with its baseline):
1. FD-3 modal + exact damped analysis vs a bare scipy.linalg.eig of its 36×36 state matrix.
2. FD-3 free response, 2 s at 1 kHz (2001 samples, 18 DOF) vs the bare modal-sum kernel
   (one eig, the modal sum as one matrix product), a naive expm stepper and solve_ivp
   DOP853 rtol 1e-10 (speed and accuracy).
3. Scale: chain of N bodies, lowest 20 modes (undamped + exact damped), time per N and the
   fitted growth exponent.
4. Sparse against its bare kernel: chains of 300…4000 bodies, lowest 20 modes (undamped +
   exact damped) against one bare shift-invert ``eigsh`` of (C, M) for the lowest 20
   (CPU time, 1 BLAS thread, interleaved), the ratio, the fitted growth exponent, the
   largest relative residual of the damped roots; and one 20,000-body chain (wall time).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla
from scipy.integrate import solve_ivp
from scipy.linalg.lapack import dgeev

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.dynamics import Machine, assemble, free_response, load_preset, modal_analysis
from app.dynamics.examples import chain
from app.dynamics.response import state_matrix
from bench.timing import interleaved_medians, median_time, one_blas_thread


def bench_modal(fd3: Machine, repeats: int) -> dict[str, float]:
    """FD-3 modal + exact damped against one bare scipy.linalg.eig (with eigenvectors) of
    its 36×36 state matrix: CPU time, interleaved. ``modal`` is the analysis as called
    (roots and shapes; energies and mode numbers on first read), ``full`` reads those
    too, ``fresh`` is the full analysis of a new Machine object each call (nothing of its
    assembly cached)."""
    A = state_matrix(assemble(fd3))
    fresh = iter([copy.copy(fd3) for _ in range(repeats + 1)])

    def full(machine: Machine) -> None:
        r = modal_analysis(machine)
        r.energy, r.damped_energy, r.damped_numbers  # noqa: B018 (computed on first read)

    t = interleaved_medians(
        {
            "eig": lambda: sla.eig(A, check_finite=False),
            "modal": lambda: modal_analysis(fd3),
            "full": lambda: full(fd3),
            "fresh": lambda: full(next(fresh)),
            "dgeev": lambda: dgeev(A, compute_vl=0),
        },
        repeats,
    )
    cpu = time.process_time
    t_json = median_time(lambda: modal_analysis(fd3).to_dict(), repeats, clock=cpu)
    data = fd3.to_dict()
    t_parse = median_time(lambda: Machine.from_dict(data), repeats, clock=cpu)
    return {
        "eig_36x36_s": t["eig"],
        "dgeev_36x36_s": t["dgeev"],
        "modal_exact_s": t["modal"],
        "modal_full_s": t["full"],
        "modal_fresh_s": t["fresh"],
        "ratio_modal_to_eig": t["modal"] / t["eig"],
        "ratio_full_to_eig": t["full"] / t["eig"],
        "ratio_fresh_to_eig": t["fresh"] / t["eig"],
        "modal_exact_with_json_s": t_json,
        "parse_validate_s": t_parse,
    }


def exponential_table(p: np.ndarray, dt: float, samples: int) -> np.ndarray:
    """e^{p_j k Δt} (samples × roots) as e^{p_j i b Δt} · e^{p_j l Δt}, k = i b + l, b ≈ √N:
    two small tables of exponentials and one product (three roundings an entry; a plain
    np.exp of the whole table costs several times more)."""
    b = math.isqrt(samples - 1) + 1
    outer = np.exp(np.outer(dt * b * np.arange(-(-samples // b)), p))
    inner = np.exp(np.outer(dt * np.arange(b), p))
    return (outer[:, None, :] * inner[None, :, :]).reshape(-1, p.size)[:samples]


def modal_sum_kernel(A: np.ndarray, x0: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The bare kernel of a free response: one eig of the state matrix, its coefficients,
    and the modal sum Re Σ z_j c_j e^{λ_j t} over one root of each conjugate pair (the
    state is real) as one complex matrix product with a cheap e^{λt} table. Not exact
    for FD-3 (its free rigid-body modes make A defective): a timing kernel only."""
    p, Z = sla.eig(A, check_finite=False)
    c = np.linalg.solve(Z, x0)
    up = p.imag >= 0
    w = np.where(p[up].imag > 0, 2.0, 1.0) * c[up]
    return np.asarray((exponential_table(p[up], t[1], t.size) @ (Z[:, up] * w).T).real)


def expm_steps(A: np.ndarray, x0: np.ndarray, t: np.ndarray) -> np.ndarray:
    """A naive exact stepper: Φ = expm(AΔt), then samples − 1 mat-vecs x_{k+1} = Φ x_k."""
    step = sla.expm(A * t[1])
    X = np.empty((t.size, x0.size))
    X[0] = x0
    for k in range(1, t.size):
        X[k] = step @ X[k - 1]
    return X


def bench_response(fd3: Machine, repeats: int, ivp_repeats: int) -> dict[str, float]:
    """FD-3 free response against the bare modal-sum kernel and a naive expm stepper (CPU
    time, interleaved), and against solve_ivp DOP853 (wall time; also the accuracy)."""
    q0, v0 = {"frame.x": 1e-3}, {"spindle.rz": 10.0}
    t_end, samples = 2.0, 2001

    def ours() -> Any:
        return free_response(fd3, q0, v0, t_end=t_end, samples=samples)

    r = ours()
    A = state_matrix(assemble(fd3))
    x0 = np.concatenate([r.q[0], r.v[0]])

    def reference() -> Any:
        return solve_ivp(
            lambda t, x: A @ x, (0, t_end), x0, method="DOP853", rtol=1e-10, atol=1e-14,
            t_eval=r.t,
        )  # fmt: skip

    t = interleaved_medians(
        {
            "ours": ours,
            "kernel": lambda: modal_sum_kernel(A, x0, r.t),
            "steps": lambda: expm_steps(A, x0, r.t),
        },
        repeats,
    )
    t_ivp = median_time(reference, ivp_repeats, warmup=0)
    n = fd3.n_dof
    out = {
        "response_s": t["ours"],
        "modal_sum_kernel_s": t["kernel"],
        "expm_steps_s": t["steps"],
        "ratio_to_kernel": t["ours"] / t["kernel"],
        "ratio_to_expm_steps": t["ours"] / t["steps"],
        "solve_ivp_dop853_s": t_ivp,
        "speedup": t_ivp / t["ours"],
    }
    for name, ref in (("ivp", reference().y.T), ("steps", expm_steps(A, x0, r.t))):
        out[f"max_error_q_rel_peak_{name}"] = float(
            np.max(np.abs(r.q - ref[:, :n])) / np.max(np.abs(ref[:, :n]))
        )
        out[f"max_error_v_rel_peak_{name}"] = float(
            np.max(np.abs(r.v - ref[:, n:])) / np.max(np.abs(ref[:, n:]))
        )
    return out


def bench_scale(sizes: list[int], repeats: int) -> dict[str, Any]:
    rows = []
    for n in sizes:
        machine = chain(n)
        k = min(20, machine.n_dof)
        # a new Machine object each call: the assembly is not taken from the cache
        t_build = median_time(lambda m=machine: assemble(copy.copy(m)), repeats, warmup=0)
        t = median_time(lambda m=machine, k=k: modal_analysis(copy.copy(m), modes=k), repeats)
        res = modal_analysis(machine, modes=k)
        rows.append(
            {
                "bodies": n,
                "dof": machine.n_dof,
                "solver": res.solver,
                "assemble_s": t_build,
                "modal_lowest_20_s": t,
                "lowest_hz": float(res.frequencies_hz[0]),
            }
        )
    big = [r for r in rows if r["bodies"] >= 30]
    slope = float(
        np.polyfit(
            [math.log(r["bodies"]) for r in big], [math.log(r["modal_lowest_20_s"]) for r in big], 1
        )[0]
    )
    return {"rows": rows, "growth_exponent_30_to_max": slope}


def damped_residual(machine: Machine, res: Any) -> tuple[float, float]:
    """Largest relative residual of the damped roots, ‖(p²M + pB + C)u‖ / (|p|²‖Mu‖ +
    |p|‖Bu‖ + ‖Cu‖), and largest normwise backward error, ‖(p²M + pB + C)u‖ / ((|p|²‖M‖₁ +
    |p|‖B‖₁ + ‖C‖₁)‖u‖), both computed here from the assembled matrices (independent of
    the solver)."""
    mats = assemble(machine, sparse=True)
    U, p = res.damped_shapes, res.eigenvalues
    MU, BU, CU = mats.M @ U, mats.B @ U, mats.C @ U
    r = np.linalg.norm(p**2 * MU + p * BU + CU, axis=0)
    a = np.abs(p)
    den = a**2 * np.linalg.norm(MU, axis=0) + a * np.linalg.norm(BU, axis=0)
    nm, nb, nc = (float(spla.norm(A, 1)) for A in (mats.M, mats.B, mats.C))
    backward = r / ((a**2 * nm + a * nb + nc) * np.linalg.norm(U, axis=0))
    return float(np.max(r / (den + np.linalg.norm(CU, axis=0)))), float(np.max(backward))


def bare_eigsh(machine: Machine, k: int) -> Any:
    """The bare kernel: one shift-invert ``eigsh`` of (C, M) for the lowest k, at the shift
    modal_analysis uses (scipy factorises C − σM itself), from assembled matrices."""
    mats = assemble(machine, sparse=True)
    C, M = mats.C.tocsc(), mats.M.tocsc()
    shift = 1e-13 * float(np.max(C.diagonal() / M.diagonal()))
    v0 = np.random.default_rng(0).random(C.shape[0])

    def run() -> Any:
        return spla.eigsh(C, k=k, M=M, sigma=-shift, which="LM", v0=v0)

    return run


def bench_sparse(sizes: list[int], repeats: int, big: int | None) -> dict[str, Any]:
    """modal_analysis (lowest 20, exact damped) against the bare eigsh per chain size."""
    rows = []
    for n in sizes:
        machine = chain(n)
        assemble(machine, sparse=True)  # both use the cached assembly
        t = interleaved_medians(
            {
                "eigsh": bare_eigsh(machine, 20),
                "ours": lambda m=machine: modal_analysis(m, modes=20, solver="sparse"),
            },
            repeats,
        )
        res = modal_analysis(machine, modes=20, solver="sparse")
        rows.append(
            {
                "bodies": n,
                "dof": machine.n_dof,
                "eigsh_s": t["eigsh"],
                "modal_s": t["ours"],
                "ratio": t["ours"] / t["eigsh"],
                **_residuals(machine, res),
            }
        )
    logn = [math.log(r["bodies"]) for r in rows]
    out: dict[str, Any] = {
        "rows": rows,
        "growth_exponent": float(np.polyfit(logn, [math.log(r["modal_s"]) for r in rows], 1)[0]),
        "eigsh_growth_exponent": float(
            np.polyfit(logn, [math.log(r["eigsh_s"]) for r in rows], 1)[0]
        ),
    }
    if big:
        t0 = time.perf_counter()
        machine = chain(big)
        t_build = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = modal_analysis(machine, modes=20, solver="sparse")
        out["big"] = {
            "bodies": big,
            "dof": machine.n_dof,
            "build_s": t_build,
            "modal_s": time.perf_counter() - t0,
            **_residuals(machine, res),
        }
    return out


def _residuals(machine: Machine, res: Any) -> dict[str, Any]:
    """Both residual measures and the damped path the solver took (its check, when it
    has one: the code before it always ran Arnoldi)."""
    residual, backward = damped_residual(machine, res)
    check = getattr(res, "check", None)
    path = "arnoldi" if check is None else check.path
    return {"max_rel_residual": residual, "backward_error": backward, "path": path}


def print_modal(m: dict[str, float]) -> None:
    print("## FD-3 modal + exact damped (in-process; CPU time, 1 BLAS thread, interleaved)")
    print(f"bare scipy.linalg.eig 36×36:    {m['eig_36x36_s'] * 1e6:9.1f} µs")
    print(f"  (LAPACK dgeev alone:          {m['dgeev_36x36_s'] * 1e6:9.1f} µs)")
    print(f"modal_analysis (exact):         {m['modal_exact_s'] * 1e6:9.1f} µs")
    print(f"ratio (goal ≤ 2×):              {m['ratio_modal_to_eig']:9.2f} ×")
    print(f"  + energies, mode numbers:     {m['modal_full_s'] * 1e6:9.1f} µs")
    print(f"  ratio:                        {m['ratio_full_to_eig']:9.2f} ×")
    print(f"  the same, new Machine object: {m['modal_fresh_s'] * 1e6:9.1f} µs")
    print(f"  ratio:                        {m['ratio_fresh_to_eig']:9.2f} ×")
    print(f"  + to_dict (JSON-ready):       {m['modal_exact_with_json_s'] * 1e6:9.1f} µs")
    print(f"  parse + validate FD-3:        {m['parse_validate_s'] * 1e6:9.1f} µs")


def print_response(r: dict[str, float]) -> None:
    print("## FD-3 free response, 2 s, 2001 samples, 18 DOF (CPU time, 1 BLAS thread)")
    print(f"bare kernel (eig + modal sum):  {r['modal_sum_kernel_s'] * 1e3:9.3f} ms")
    print(f"free_response (expm doubling):  {r['response_s'] * 1e3:9.3f} ms")
    print(f"ratio (goal ≤ 1.5×):            {r['ratio_to_kernel']:9.2f} ×")
    print(f"  expm(AΔt) + 2000 mat-vecs:    {r['expm_steps_s'] * 1e3:9.3f} ms")
    print(f"  ratio to it:                  {r['ratio_to_expm_steps']:9.2f} ×")
    print(f"solve_ivp DOP853 rtol 1e-10:    {r['solve_ivp_dop853_s'] * 1e3:9.2f} ms (wall)")
    print(f"speed-up (goal ≥ 50×):          {r['speedup']:9.1f} ×")
    for name, what in (("ivp", "solve_ivp"), ("steps", "expm steps")):
        print(
            f"max |Δq|, |Δv| / peak vs {what}: {r['max_error_q_rel_peak_' + name]:.1e}, "
            f"{r['max_error_v_rel_peak_' + name]:.1e}"
        )


def print_scale(s: dict[str, Any]) -> None:
    print("## Chain of N bodies, lowest 20 modes (undamped + exact damped)")
    print("| bodies | DOF | solver | assemble, s | modal, s |")
    print("|---:|---:|---|---:|---:|")
    for row in s["rows"]:
        print(
            f"| {row['bodies']} | {row['dof']} | {row['solver']} | {row['assemble_s']:.4f} | "
            f"{row['modal_lowest_20_s']:.4f} |"
        )
    print(f"fitted growth exponent (N ≥ 30): {s['growth_exponent_30_to_max']:.2f}")


def print_sparse(s: dict[str, Any]) -> None:
    print("## Sparse: chain, lowest 20 modes (undamped + exact damped) vs bare eigsh")
    print("(CPU time, 1 BLAS thread, interleaved medians)")
    print("residual: max ‖Q(p)u‖ / (|p|²‖Mu‖ + |p|‖Bu‖ + ‖Cu‖); backward error: max")
    print("‖Q(p)u‖ / ((|p|²‖M‖₁ + |p|‖B‖₁ + ‖C‖₁)‖u‖); both from the assembled matrices")
    print("| bodies | DOF | bare eigsh, s | modal_analysis, s | ratio | residual | "
          "backward error | damped path |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|---:|---:|---|")
    for r in s["rows"]:
        print(
            f"| {r['bodies']} | {r['dof']} | {r['eigsh_s']:.3f} | {r['modal_s']:.3f} | "
            f"{r['ratio']:.2f}× | {r['max_rel_residual']:.1e} | {r['backward_error']:.1e} | "
            f"{r['path']} |"
        )
    print(
        f"growth exponent of modal_analysis (goal ≤ 1.05): {s['growth_exponent']:.2f}; "
        f"of the bare eigsh: {s['eigsh_growth_exponent']:.2f}"
    )
    if "big" in s:
        b = s["big"]
        print(
            f"chain of {b['bodies']} bodies ({b['dof']} DOF), lowest 20: {b['modal_s']:.1f} s "
            f"wall (goal < 30 s; building the Machine {b['build_s']:.1f} s), "
            f"residual {b['max_rel_residual']:.1e}, backward error {b['backward_error']:.1e}, "
            f"{b['path']}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, smaller chains")
    ap.add_argument("--json", type=Path, help="also write the figures here")
    ap.add_argument("--no-scale", action="store_true", help="only the FD-3 figures")
    ap.add_argument("--no-big", action="store_true", help="without the 20,000-body chain")
    ap.add_argument("--only-sparse", action="store_true", help="only the sparse chain rows")
    args = ap.parse_args()
    one_blas_thread()
    if args.only_sparse:
        big = None if args.no_big else 20_000
        out_s = {"sparse": bench_sparse([300, 1000, 2000, 4000], 3, big)}
        print_sparse(out_s["sparse"])
        if args.json:
            args.json.write_text(json.dumps(out_s, indent=2))
        return
    fd3 = load_preset("fd3")
    out: dict[str, Any] = {
        "modal": bench_modal(fd3, 30 if args.quick else 300),
        "response": bench_response(fd3, 10 if args.quick else 50, 1 if args.quick else 5),
    }
    print_modal(out["modal"])
    print_response(out["response"])
    if not args.no_scale:
        sizes = [3, 30, 300] if args.quick else [3, 30, 300, 1000]
        out["scale"] = bench_scale(sizes, 1 if args.quick else 3)
        print_scale(out["scale"])
        sparse_sizes = [300, 1000] if args.quick else [300, 1000, 2000, 4000]
        big = None if args.quick or args.no_big else 20_000
        out["sparse"] = bench_sparse(sparse_sizes, 1 if args.quick else 3, big)
        print_sparse(out["sparse"])
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
