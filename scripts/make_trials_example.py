"""Write the SYNTHETIC example data/trials.csv (seeded, reproducible): the named fins swum on a known robot.

    .venv/bin/python scripts/make_trials_example.py [--out data/trials.csv] [--seed N]
                     [--solutions studies/paper/solutions.toml] [--robot profiles/robot-14cm.toml]
                     [--tracks FILE]      # also video tracks of the same trials' kind (not shipped)

The "true" robot is the given profile with body.drag_coefficient and fin.crossflow_drag_coefficient
changed (fin_designer/validate/synthetic.py, TRUTH); each fin swims 5 trials with log-normal
trial-to-trial noise on speed (3 %) and power (5 %). Then:

    fin-designer validate data/trials.csv --fit body.drag_coefficient,fin.crossflow_drag_coefficient
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from fin_designer.fileio import atomic_write_text
from fin_designer.robot import load_robot
from fin_designer.optimize.solutions import load_solutions
from fin_designer.validate.synthetic import SyntheticSpec, generate, generate_tracks


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "data" / "trials.csv"))
    parser.add_argument("--seed", type=int, default=SyntheticSpec().seed)
    parser.add_argument("--solutions", help="solutions file (default studies/paper/solutions.toml)")
    parser.add_argument("--robot", help="profile the truth is derived from (default profiles/robot-14cm.toml)")
    parser.add_argument("--tracks", metavar="FILE", help="also write SYNTHETIC video tracks (fin, trial, t_s, x_mm, y_mm)")
    args = parser.parse_args()
    spec = replace(SyntheticSpec(), seed=args.seed)
    sols = load_solutions(args.solutions)
    atomic_write_text(args.out, generate(sols, load_robot(args.robot), spec))
    truth = ", ".join(f"{k} = {v}" for k, v in spec.truth.items())
    print(f"wrote {args.out}: {len(sols.solutions)} fins x {spec.trials} trials (SYNTHETIC; truth {truth})")
    if args.tracks:
        atomic_write_text(args.tracks, generate_tracks(sols, load_robot(args.robot), spec))
        print(f"wrote {args.tracks}: video tracks of the same fins (SYNTHETIC)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
