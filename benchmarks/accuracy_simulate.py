"""Accuracy of the fast path: fast vs the Radau reference and step halving on the genome corners.

Prints the markdown table of docs/model.md section 6. Run from the repository root:

    .venv/bin/python benchmarks/accuracy_simulate.py
"""

from __future__ import annotations

from fin_designer.design import FinDesign
from fin_designer.robot import RobotProfile
from fin_designer.simulate import SwimSettings, swim

CORNERS = {
    "shortest-stiffest-fast": [0.5, 3.0, 0.03, 0.01, 3.0e9, 0.02],
    "shortest-stiffest-slow": [0.08, 0.5, 0.03, 0.01, 3.0e9, 0.5],
    "longest-softest-slow": [0.5, 0.5, 0.15, 0.05, 0.1e9, 0.5],
    "longest-softest-fast": [0.15, 3.0, 0.15, 0.05, 0.1e9, 0.5],
    "sanity-1": [0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29],
    "sanity-2": [0.37, 1.28, 0.130, 0.042, 1.22e9, 0.16],
    "sanity-3": [0.39, 2.92, 0.069, 0.022, 1.46e9, 0.11],
}


def main() -> int:
    robot = RobotProfile()
    ref_settings = SwimSettings(reference_rtol=1e-6, reference_atol=1e-9)
    base = SwimSettings()
    half = SwimSettings(steps_per_period=2 * base.steps_per_period)
    print("| design (A rad, F Hz, L m, d m, E Pa, zeta) | fast cm/s | reference | diff | fast eff | ref | diff "
          f"| fast mW | ref mW | {half.steps_per_period} vs {base.steps_per_period} steps (speed) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, genes in CORNERS.items():
        d = FinDesign.from_genes(genes)
        f, r, h = swim(d, robot, base), swim(d, robot, ref_settings, method="reference"), swim(d, robot, half)
        print(f"| {name} ({', '.join(f'{g:g}' for g in genes)}) | {f.speed_m_s * 100:.4f} | {r.speed_m_s * 100:.4f} "
              f"| {(f.speed_m_s / r.speed_m_s - 1) * 100:+.3f} % | {f.efficiency:.4f} | {r.efficiency:.4f} "
              f"| {f.efficiency - r.efficiency:+.4f} | {f.power_W * 1e3:.4f} | {r.power_W * 1e3:.4f} "
              f"| {(h.speed_m_s / f.speed_m_s - 1) * 100:+.3f} % |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
