"""Benchmarks of the numerical core (run: `make bench` or `.venv/bin/python bench/bench_core.py`).

Every figure is a median of repeats, and every ratio is against a baseline measured in the
same run on the same machine:
1. FD-3 modal + exact damped analysis vs a bare scipy.linalg.eig of its 36×36 state matrix.
2. FD-3 free response, 2 s at 1 kHz (2001 samples, 18 DOF) vs solve_ivp DOP853 rtol 1e-10.
3. Scale: chain of N bodies, lowest 20 modes (undamped + exact damped), time per N and the
   fitted growth exponent.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.dynamics import Machine, assemble, free_response, load_preset, modal_analysis
from app.dynamics.examples import chain
from app.dynamics.response import state_matrix
from bench.timing import median_time


def bench_modal(fd3: Machine, repeats: int) -> dict[str, float]:
    A = state_matrix(assemble(fd3))
    t_eig = median_time(lambda: sla.eig(A), repeats)
    t_modal = median_time(lambda: modal_analysis(fd3), repeats)
    t_json = median_time(lambda: modal_analysis(fd3).to_dict(), repeats)
    data = fd3.to_dict()
    t_parse = median_time(lambda: Machine.from_dict(data), repeats)
    return {
        "eig_36x36_s": t_eig,
        "modal_exact_s": t_modal,
        "ratio_modal_to_eig": t_modal / t_eig,
        "modal_exact_with_json_s": t_json,
        "parse_validate_s": t_parse,
    }


def bench_response(fd3: Machine, repeats: int, ivp_repeats: int) -> dict[str, float]:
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

    t_ours = median_time(ours, repeats)
    t_ivp = median_time(reference, ivp_repeats, warmup=0)
    ref = reference().y.T
    n = fd3.n_dof
    err_q = np.max(np.abs(r.q - ref[:, :n])) / np.max(np.abs(ref[:, :n]))
    err_v = np.max(np.abs(r.v - ref[:, n:])) / np.max(np.abs(ref[:, n:]))
    return {
        "response_s": t_ours,
        "solve_ivp_dop853_s": t_ivp,
        "speedup": t_ivp / t_ours,
        "max_error_q_rel_peak": float(err_q),
        "max_error_v_rel_peak": float(err_v),
    }


def bench_scale(sizes: list[int], repeats: int) -> dict[str, Any]:
    rows = []
    for n in sizes:
        machine = chain(n)
        k = min(20, machine.n_dof)
        t_build = median_time(lambda m=machine: assemble(m), repeats, warmup=0)
        t = median_time(lambda m=machine, k=k: modal_analysis(m, modes=k), repeats)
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, smaller chains")
    ap.add_argument("--json", type=Path, help="also write the figures here")
    args = ap.parse_args()
    fd3 = load_preset("fd3")
    reps = 30 if args.quick else 300
    out = {
        "modal": bench_modal(fd3, reps),
        "response": bench_response(fd3, 10 if args.quick else 50, 1 if args.quick else 5),
        "scale": bench_scale(
            [3, 30, 300] if args.quick else [3, 30, 300, 1000], 1 if args.quick else 3
        ),
    }
    m, r, s = out["modal"], out["response"], out["scale"]
    print("## FD-3 modal + exact damped (in-process)")
    print(f"bare scipy.linalg.eig 36×36:    {m['eig_36x36_s'] * 1e6:9.1f} µs")
    print(f"modal_analysis (exact):         {m['modal_exact_s'] * 1e6:9.1f} µs")
    print(f"ratio (goal ≤ 3×):              {m['ratio_modal_to_eig']:9.2f} ×")
    print(f"  + to_dict (JSON-ready):       {m['modal_exact_with_json_s'] * 1e6:9.1f} µs")
    print(f"  parse + validate FD-3:        {m['parse_validate_s'] * 1e6:9.1f} µs")
    print("## FD-3 free response, 2 s, 2001 samples, 18 DOF")
    print(f"free_response (expm doubling):  {r['response_s'] * 1e3:9.2f} ms")
    print(f"solve_ivp DOP853 rtol 1e-10:    {r['solve_ivp_dop853_s'] * 1e3:9.2f} ms")
    print(f"speed-up (goal ≥ 50×):          {r['speedup']:9.1f} ×")
    print(
        f"max |Δq| / peak, |Δv| / peak:   {r['max_error_q_rel_peak']:.1e}, "
        f"{r['max_error_v_rel_peak']:.1e}"
    )
    print("## Chain of N bodies, lowest 20 modes (undamped + exact damped)")
    print("| bodies | DOF | solver | assemble, s | modal, s |")
    print("|---:|---:|---|---:|---:|")
    for row in s["rows"]:
        print(
            f"| {row['bodies']} | {row['dof']} | {row['solver']} | {row['assemble_s']:.4f} | "
            f"{row['modal_lowest_20_s']:.4f} |"
        )
    print(f"fitted growth exponent (N ≥ 30): {s['growth_exponent_30_to_max']:.2f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
