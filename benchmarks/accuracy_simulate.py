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
#: graded fins (docs/model.md "2a"): the graded study's Fin1 (cores 22 -> 14 layers, studies/graded)
#: and the same fin with its gradient reversed; genes 6 + moduli of segments 2..5 + their damping
_E = (0.3926e9, 0.2953e9, 0.2157e9, 0.1519e9, 0.1022e9)
_Z = (0.0304, 0.0307, 0.0310, 0.0315, 0.0324)
GRADED = {
    "graded 22->14 layers (0.082, 1.54, 0.15, 0.05)": [0.082, 1.54, 0.15, 0.05, _E[0], _Z[0], *_E[1:], *_Z[1:]],
    "graded 14->22 layers (0.082, 1.54, 0.15, 0.05)": [0.082, 1.54, 0.15, 0.05, _E[-1], _Z[-1], *_E[-2::-1],
                                                        *_Z[-2::-1]],
}


def main() -> int:
    robot = RobotProfile()
    ref_settings = SwimSettings(reference_rtol=1e-6, reference_atol=1e-9)
    base = SwimSettings()
    half = SwimSettings(steps_per_period=2 * base.steps_per_period)
    print("| design (A rad, F Hz, L m, d m, E Pa, zeta) | fast cm/s | reference | diff | fast eff | ref | diff "
          f"| fast mW | ref mW | {half.steps_per_period} vs {base.steps_per_period} steps (speed) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    rows = {f"{name} ({', '.join(f'{g:g}' for g in genes)})": genes for name, genes in CORNERS.items()}
    rows.update(GRADED)
    for label, genes in rows.items():
        d = FinDesign.from_genes(genes)
        f, r, h = swim(d, robot, base), swim(d, robot, ref_settings, method="reference"), swim(d, robot, half)
        print(f"| {label} | {f.speed_m_s * 100:.4f} | {r.speed_m_s * 100:.4f} "
              f"| {(f.speed_m_s / r.speed_m_s - 1) * 100:+.3f} % | {f.efficiency:.4f} | {r.efficiency:.4f} "
              f"| {f.efficiency - r.efficiency:+.4f} | {f.power_W * 1e3:.4f} | {r.power_W * 1e3:.4f} "
              f"| {(h.speed_m_s / f.speed_m_s - 1) * 100:+.3f} % |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
