#!/usr/bin/env python
"""Fit MAX_POWER, the power limit the paper "determined experimentally" but did not publish.

Method (docs/study.md, "MAX_POWER"): run a small NSGA-II study maximising speed and minimising total
power (the servo's shaft power, by the robot profile's accounting), with only the geometric
(3 d <= L) and validity constraints, the modulus and damping as the study has them (the
calibration's printable cores, each at its calibrated E and damping; ``--no-calibration``: E
continuous over Table I). Its combined front is the
largest speed reachable with a given power, v_max(P) (made monotone by a running maximum). The
fitted MAX_POWER is the least power at which v_max reaches the paper's top speed, 5.8 cm/s,
linearly interpolated between neighbouring front designs. With that limit, the speed-efficiency
study's front tops out near 5.8 cm/s.

    .venv/bin/python scripts/fit_max_power.py --workers 2           # 100 x 100 x 4, seed 1: minutes

The defaults are the scale and seed of the fit that set the shipped profile's 2.66 mW
(2026-12-15). That fit ran on the simulator and script of then (E continuous over the printable
range, no fold-cliff margin); the model's constraints and the study's printable cores have changed
since, so these defaults now fit 2.71 mW (2 % more; docs/study.md "MAX_POWER" has the numbers of
each setting). The profile keeps 2.66 mW, the limit the shipped studies were run with.

Prints the value (mW), the front it came from and the profile's limit beside it; to change the
limit, record the value in profiles/<robot>.toml [limits] max_power_W (in W) and in docs/study.md.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from fin_designer.errors import FinDesignerError, StudyError
from fin_designer.optimize.margin import DEFAULT_JOINT_MARGIN_RAD

#: The shipped profile's limit and where it came from (docs/study.md "MAX_POWER").
SHIPPED_FIT = ("2.66 mW was fitted on 2026-12-15 at this script's defaults (100 x 100 x 4, seed 1) by the script and "
               "simulator of then (E continuous over the printable range, no fold-cliff margin); the constraints "
               "and the printable-cores search changed since, so this fit differs (docs/study.md \"MAX_POWER\"). "
               "The profile keeps 2.66 mW: the shipped studies were run with it")


def power_for_speed(power_W: np.ndarray, speed_m_s: np.ndarray, target_m_s: float) -> float:
    """Least power at which the best speed reachable with at most that power reaches ``target``.

    ``power_W``, ``speed_m_s``: front designs, shape (n,). Linear interpolation between the two
    designs around the crossing of the running-maximum speed curve.
    """
    order = np.argsort(power_W, kind="stable")
    p, v = np.asarray(power_W, float)[order], np.maximum.accumulate(np.asarray(speed_m_s, float)[order])
    if v[-1] < target_m_s:
        raise StudyError(f"the fastest design found reaches {v[-1] * 100:.3f} cm/s, below the target "
                         f"{target_m_s * 100:.3f} cm/s; run more generations or check the robot profile")
    k = int(np.argmax(v >= target_m_s))
    if k == 0:
        return float(p[0])
    return float(np.interp(target_m_s, [v[k - 1], v[k]], [p[k - 1], p[k]]))


def fit(out_dir, *, target_cm_s=5.8, population=60, generations=40, replicates=2, seed=1, workers=None,
        evaluate=None, modulus_bounds_Pa=None, robot=None, progress=True, damping=None,
        joint_margin_rad=DEFAULT_JOINT_MARGIN_RAD) -> dict:
    """Run the (speed, power) study in ``out_dir`` and return the fitted limit and its evidence.
    ``joint_margin_rad``: the fold-cliff margin (None: none; default the study's)."""
    from fin_designer.optimize.front import combined_front
    from fin_designer.optimize.runner import run_study

    margin = {"joint_margin_rad": joint_margin_rad}
    info = run_study(out_dir, population=population, generations=generations, replicates=replicates, seed=seed,
                     workers=workers, evaluate=evaluate, objectives=("speed", "power"), power_constraint=False,
                     modulus_bounds_Pa=modulus_bounds_Pa, robot=robot, progress=progress, **margin, **(damping or {}))
    front = combined_front(out_dir)
    power, speed = front.columns["power_W"], front.columns["speed_m_s"]
    limit = power_for_speed(power, speed, target_cm_s / 100)
    return {"max_power_W": limit, "target_speed_m_s": target_cm_s / 100, "n_front": len(front),
            "n_evaluated": info.n_evaluated, "front_power_W": power, "front_speed_m_s": speed,
            "study_dir": Path(out_dir), "evaluator": info.settings.evaluator}


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--target-speed", type=float, default=5.8, metavar="CM_S", help="top speed to reach, cm/s (paper: 5.8)")
    ap.add_argument("--population", type=int, default=100, metavar="N", help="designs per generation (default 100)")
    ap.add_argument("--generations", type=int, default=100, metavar="N", help="generations (default 100)")
    ap.add_argument("--replicates", type=int, default=4, metavar="N", help="replicates (default 4)")
    ap.add_argument("--seed", type=int, default=1, metavar="S", help="random seed (default 1)")
    ap.add_argument("--workers", type=int, metavar="N", help="worker processes (default: CPU count)")
    ap.add_argument("--robot", metavar="FILE", help="robot profile TOML (default profiles/robot-14cm.toml)")
    stiff = ap.add_mutually_exclusive_group()
    stiff.add_argument("--no-calibration", action="store_true", help="search Table I's modulus range, not the calibration's")
    stiff.add_argument("--continuous-modulus", action="store_true",
                       help="search E continuously over the calibration's printable range, each design at its "
                            "nearest core's damping: the setting of the shipped profile's fit (2026-12-15), before "
                            "the study searched the printable cores")
    ap.add_argument("--joint-margin", type=float, metavar="RAD", default=DEFAULT_JOINT_MARGIN_RAD,
                    help=f"largest joint angle a design may reach, rad (default: the study's "
                         f"{DEFAULT_JOINT_MARGIN_RAD}; 0 = none)")
    ap.add_argument("--evaluator", metavar="MODULE:FUNCTION", help="evaluator (default fin_designer.simulate:swim_batch)")
    ap.add_argument("--out", metavar="DIR", help="keep the (speed, power) study here (default: a temporary directory)")
    return ap


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        from fin_designer import paths
        from fin_designer.robot import load_robot

        robot_name = paths.portable_name(args.robot or paths.default_robot_path())
        robot = load_robot(args.robot) if args.robot else load_robot()

        from fin_designer.optimize.damping import default_or_given_calibration, study_stiffness

        bounds = None
        if args.continuous_modulus:
            from fin_designer.optimize.bounds import calibrated_modulus_bounds
            from fin_designer.optimize.damping import study_damping

            bounds = calibrated_modulus_bounds()
            damping = study_damping(default_or_given_calibration())
        else:
            damping = study_stiffness(None if args.no_calibration else default_or_given_calibration())
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(args.out) if args.out else Path(tmp) / "max-power"
            res = fit(out, target_cm_s=args.target_speed, population=args.population, generations=args.generations,
                      replicates=args.replicates, seed=args.seed, workers=args.workers, evaluate=args.evaluator,
                      modulus_bounds_Pa=bounds, robot=robot,
                      damping=damping, joint_margin_rad=args.joint_margin or None)
    except FinDesignerError as exc:
        print(f"fit_max_power: error: {exc}", file=sys.stderr)
        return 1
    order = np.argsort(res["front_power_W"])
    print(f"(speed, power) front of {res['n_front']} designs from {res['n_evaluated']} evaluations "
          f"({args.replicates} replicates x {args.population} x {args.generations + 1} generations, seed {args.seed}, "
          f"evaluator {res['evaluator']}):")
    for i in order[:: max(1, len(order) // 12)]:
        print(f"  power {res['front_power_W'][i] * 1e3:8.4f} mW   speed {res['front_speed_m_s'][i] * 100:7.3f} cm/s")
    print(f"MAX_POWER = {res['max_power_W'] * 1e3:.4f} mW ({res['max_power_W']:.4e} W): the least power at which the "
          f"best reachable speed is {args.target_speed} cm/s")
    if robot is not None:
        limit = robot.max_power_W
        print(f"the robot profile {robot_name} has max_power_W = {limit * 1e3:.4g} mW "
              f"({(res['max_power_W'] / limit - 1) * 100:+.1f} % from this fit)"
              + (f": {SHIPPED_FIT}" if robot_name.endswith("robot-14cm.toml") else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
