"""Prints the FD-3 validation tables of docs/validation.md (markdown).

Run: `.venv/bin/python bench/fd3_validation.py`.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.dynamics import load_preset, modal_analysis
from app.dynamics.golden import fd3_paper

PAPER = fd3_paper()


def main() -> None:
    fd3 = load_preset("fd3")
    exact = modal_analysis(fd3)
    paper = modal_analysis(fd3, method="paper")
    d = exact.to_dict()
    print("| mode | paper, Hz | ours, Hz | deviation | dominant DOF | kinetic energy by body |")
    print("|---:|---:|---:|---:|---|---|")
    zeros = ["0"] * PAPER["rigid_body_modes"]
    paper_col = zeros + [f"{f:.2f}" for f in PAPER["natural_frequencies_hz"]]
    for m, p in zip(d["modes"], paper_col, strict=True):
        dev = "—" if m["rigid_body"] else f"{(m['frequency_hz'] / float(p) - 1) * 100:+.3f} %"
        shares = ", ".join(f"{k} {v:.2f}" for k, v in m["energy_by_body"].items() if v >= 0.01)
        print(
            f"| {m['index']} | {p} | {m['frequency_hz']:.3f} | {dev} | {m['dominant_dof']} | "
            f"{shares} |"
        )
    print()
    print(
        "| mode | f_n exact, Hz | ζ exact | ζ paper | Δζ | α exact, 1/s | α paper, 1/s | "
        "t(1 %) exact, s | t(1 %) paper, s | quiet within 1 s? |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    quiet = PAPER["quiet_within_s"]
    for j in range(exact.eigenvalues.size):
        ze, zp = exact.damping_ratios[j], paper.damping_ratios[j]
        te, tp = exact.settling_times[j], paper.settling_times[j]
        quiet_now = "yes" if te <= quiet else "**no**"
        print(
            f"| {j + 1} | {exact.natural_omega[j] / 6.283185307179586:.3f} | {ze:.4f} | "
            f"{zp:.4f} | {(zp / ze - 1) * 100:+.1f} % | {exact.decay_rates[j]:.3f} | "
            f"{paper.decay_rates[j]:.3f} | {te:.3f} | {tp:.3f} | {quiet_now} |"
        )


if __name__ == "__main__":
    main()
