#!/usr/bin/env python
"""How the study's answer depends on the power accounting, the cross-flow drag and the damping.

Runs one small NSGA-II study (default 80 x 60 generations x 2 replicates, the paper's operators,
the modulus bounded by the shipped calibration) per combination of
- accounting: the servo's shaft power, positive part (a hobby servo, the default), signed
  (regenerative), absolute (pays for braking too), and the fin's signed rate of working (the
  first implementation);
- cross-flow drag coefficient C_f: 0 (the paper's purely reactive model) and 0.3 (the default);
- damping: free in Table I's [0.02, 0.5], or calibrated (each design's damping from its snapped
  core; needs a calibration with ring-down data),
and prints a Markdown table of the combined fronts: speed and efficiency ranges, the share of the
front at the power limit, and median L, L/d, E, A, F and damping. Minutes on 2 cores:

    .venv/bin/python scripts/sensitivity.py --workers 2 [--quick]

The power limit is the robot profile's MAX_POWER for every accounting (fitted for the default
one), so the looser accountings are also less constrained. Recorded in docs/study.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ACCOUNTINGS = ("positive", "signed", "absolute", "fin_signed")


def one(out_dir: Path, accounting: str, cf: float, damping: str, args, robot, bounds, table) -> dict:
    from fin_designer.optimize.front import combined_front
    from fin_designer.optimize.runner import run_study

    rob = dataclasses.replace(robot, crossflow_drag_coefficient=cf)
    run_study(out_dir, population=args.population, generations=args.generations, replicates=args.replicates,
              seed=args.seed, workers=args.workers, robot=rob, modulus_bounds_Pa=bounds,
              damping_table=table if damping == "calibrated" else None,
              evaluate=f"fin_designer.optimize.accounting:{accounting}", progress=False)
    c = combined_front(out_dir).columns
    limit = robot.max_power_W
    med = lambda k, f=1.0: float(np.median(c[k]) * f)  # noqa: E731
    return {"accounting": accounting, "C_f": cf, "damping": damping, "n": len(c["id"]),
            "speed": (c["speed_m_s"].min() * 100, c["speed_m_s"].max() * 100),
            "eff": (float(np.nanmin(c["efficiency"])), float(np.nanmax(c["efficiency"]))),
            "at_limit": float(np.mean(c["power_W"] > 0.95 * limit)), "L": med("length_m", 100),
            "L_d": float(np.median(c["length_m"] / c["height_m"])), "E": med("modulus_Pa", 1e-9),
            "A": med("amplitude_rad"), "F": med("frequency_Hz"), "zeta": med("damping_ratio")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--population", type=int, default=80)
    ap.add_argument("--generations", type=int, default=60)
    ap.add_argument("--replicates", type=int, default=2)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--quick", action="store_true", help="30 x 15 x 1: a smoke run, not a result")
    ap.add_argument("--accountings", default=",".join(ACCOUNTINGS))
    args = ap.parse_args(argv)
    if args.quick:
        args.population, args.generations, args.replicates = 30, 15, 1
    from fin_designer.errors import FinDesignerError
    from fin_designer.optimize.bounds import calibrated_modulus_bounds
    from fin_designer.optimize.damping import damping_table, default_or_given_calibration
    from fin_designer.robot import load_robot

    try:
        robot = load_robot()
        bounds = calibrated_modulus_bounds()
        table = damping_table(default_or_given_calibration())
    except FinDesignerError as exc:
        print(f"sensitivity: error: {exc}", file=sys.stderr)
        return 1
    dampings = ("free", "calibrated") if table is not None else ("free",)
    rows = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for acc in args.accountings.split(","):
            for cf in (0.0, 0.3):
                for damping in dampings:
                    rows.append(one(Path(tmp) / f"{acc}-{cf}-{damping}", acc, cf, damping, args, robot, bounds, table))
                    print(f"  done {acc} C_f={cf} {damping} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    print(f"NSGA-II {args.population} x {args.generations} x {args.replicates}, seed {args.seed}, "
          f"MAX_POWER {robot.max_power_W * 1e3:.3g} mW, E {bounds[0] * 1e-9:.3g}-{bounds[1] * 1e-9:.3g} GPa\n")
    print("| accounting | C_f | damping | front speed cm/s | efficiency | at limit | L median cm | L/d | "
          "E median GPa | A median | F median Hz | zeta median |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['accounting']} | {r['C_f']:g} | {r['damping']} | {r['speed'][0]:.1f}-{r['speed'][1]:.1f} | "
              f"{r['eff'][0]:.2f}-{r['eff'][1]:.2f} | {r['at_limit']:.0%} | {r['L']:.1f} | {r['L_d']:.2f} | "
              f"{r['E']:.2f} | {r['A']:.2f} | {r['F']:.2f} | {r['zeta']:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
