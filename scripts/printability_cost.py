#!/usr/bin/env python
"""What printability costs: the printable-cores front against the continuous-E front of one seed.

Runs (or resumes) two studies with the same seed, operators, robot, margin and power limit, one
over the calibration's printable cores (the default with a calibration) and one with E continuous
over the same range (the allowed cores' E range intersected with Table I) and each design's
damping that of the core its E is nearest (the calibrated damping, as the studies before the
printable cores had it), so the two differ only in whether E is restricted to makeable cores. It
compares their combined fronts: top speed, best efficiency, the hypervolume, the best speed
reachable at equal power (the best over front designs at or below each power) and the best
efficiency at equal speed (over front designs at or above each speed). The continuous front's designs are
not parts the printer can make; the comparison says what the restriction to makeable parts
costs in the model (docs/study.md "What printability costs").

    .venv/bin/python scripts/printability_cost.py --out runs/printability --population 100 \\
        --generations 100 --replicates 4 --seed 2014 --workers 2
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from fin_designer.errors import FinDesignerError


SPEEDS_CM_S = (3.0, 4.0, 5.0)


def best_at_power(power_W: np.ndarray, value: np.ndarray, levels_W) -> np.ndarray:
    """The best ``value`` among designs drawing at most each power of ``levels_W`` (NaN: none)."""
    out = []
    for level in levels_W:
        ok = power_W <= level
        out.append(float(np.max(value[ok])) if ok.any() else float("nan"))
    return np.array(out)


def run(out: Path, population: int, generations: int, replicates: int, seed: int, workers) -> dict:
    from fin_designer.optimize.bounds import calibration_modulus_bounds
    from fin_designer.optimize.damping import default_or_given_calibration, study_damping, study_stiffness
    from fin_designer.optimize.front import combined_front
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.store import db_path

    cal = default_or_given_calibration()
    if cal is None:
        raise FinDesignerError("no calibration/calibration.toml; run `fin-designer calibrate data/loadcell.csv`")
    fronts = {}
    continuous = {"modulus_bounds_Pa": calibration_modulus_bounds(cal), **study_damping(cal)}
    for name, stiffness in (("printable", study_stiffness(cal)), ("continuous", continuous)):
        d = out / name
        info = run_study(d, population=population, generations=generations, replicates=replicates, seed=seed,
                         workers=workers, resume=db_path(d).exists(), progress=True, **stiffness)
        front = combined_front(d)
        fronts[name] = {"columns": front.columns, "hypervolume": info.hypervolume, "elapsed_s": info.elapsed_s,
                        "max_power_W": info.settings.problem.max_power_W, "mode": info.settings.problem.stiffness.mode}
    return fronts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/printability", metavar="DIR", help="where the two studies are kept")
    ap.add_argument("--population", type=int, default=100, metavar="N")
    ap.add_argument("--generations", type=int, default=100, metavar="N")
    ap.add_argument("--replicates", type=int, default=4, metavar="N")
    ap.add_argument("--seed", type=int, default=2014, metavar="S")
    ap.add_argument("--workers", type=int, metavar="N")
    args = ap.parse_args(argv)
    try:
        fronts = run(Path(args.out), args.population, args.generations, args.replicates, args.seed, args.workers)
    except FinDesignerError as exc:
        print(f"printability_cost: error: {exc}", file=sys.stderr)
        return 1
    limit = fronts["printable"]["max_power_W"]
    levels = limit * np.array([0.25, 0.5, 0.75, 1.0])
    print(f"{args.replicates} x {args.population} x {args.generations} generations, seed {args.seed}, "
          f"MAX_POWER {limit * 1e3:.3g} mW")
    print(f"{'study':<11} {'front':>5} {'top speed cm/s':>14} {'best eff %':>10} {'HV m/s':>9} "
          + " ".join(f"{'v@' + format(p * 1e3, '.2f') + 'mW':>10}" for p in levels)
          + " " + " ".join(f"{'eff@>=' + format(v, 'g') + 'cm/s':>12}" for v in SPEEDS_CM_S) + "  time s")
    for name, f in fronts.items():
        c = f["columns"]
        v = best_at_power(c["power_W"], c["speed_m_s"], levels) * 100
        e = best_at_power(-c["speed_m_s"], c["efficiency"], [-v / 100 for v in SPEEDS_CM_S]) * 100  # speed >= v
        print(f"{name:<11} {len(c['id']):>5} {np.max(c['speed_m_s']) * 100:>14.3f} {np.max(c['efficiency']) * 100:>10.2f} "
              f"{f['hypervolume']:>9.5f} " + " ".join(f"{x:>10.3f}" for x in v) + " "
              + " ".join(f"{x:>12.2f}" for x in e) + f"  {f['elapsed_s']:.0f}")
        if name == "printable":
            layers, counts = np.unique(c["core_layers"].astype(int), return_counts=True)
            print(f"{'':<11} front cores: " + ", ".join(f"{n} layers x {k}" for n, k in zip(layers, counts)))
        else:
            print(f"{'':<11} front E: median {np.median(c['modulus_Pa']) / 1e9:.3f} GPa, "
                  f"{np.min(c['modulus_Pa']) / 1e9:.3f}-{np.max(c['modulus_Pa']) / 1e9:.3f} GPa")
    return 0


if __name__ == "__main__":
    sys.exit(main())
