#!/usr/bin/env python
"""Does grading pay along the whole front? Every root/tip core pair on the uniform front's designs.

A graded study can lose designs to its search: its space holds every uniform fin (root = tip),
but NSGA-II may converge on one region and never reach another (docs/study.md "Does grading
pay?"). This script asks the model directly. It takes ``--designs`` designs spread along the
uniform study's combined front (its front.csv, evenly spaced in arc length after scaling speed and
efficiency to [0, 1]), keeps each design's amplitude, frequency, length and height, and swims it
with every root and tip core of the calibration's study cores (n^2 pairs, each segment on the
straight line between them, as ``optimize --stiffness graded`` builds them). Each variant is held
to the study's constraints (3 d <= L, power <= MAX_POWER, validity, the 0.45 rad fold margin). It
prints, per speed band of the uniform front, the uniform front's best efficiency and the best
efficiency a graded variant reaches at that speed or faster, the top speed of each, the
hypervolume of the uniform front and of the non-dominated union of both, and what the best
variants' gradients are.

    .venv/bin/python scripts/graded_polish.py --uniform studies/paper --designs 120
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from fin_designer.errors import FinDesignerError

SPEED_BANDS_CM_S = (3.5, 4.0, 4.5, 5.0, 5.5, 5.75)


def _parse(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--uniform", default="studies/paper", help="the uniform study directory (front.csv)")
    p.add_argument("--designs", type=int, default=120, help="uniform front designs to grade (default 120)")
    p.add_argument("--calibration", default=None, help="calibration TOML (default calibration/calibration.toml)")
    return p.parse_args(argv)


def graded_variants(genes6: np.ndarray, spec) -> tuple[np.ndarray, np.ndarray]:
    """Every (root, tip) core pair of ``spec`` on each of the rows ``genes6`` (m, 6): the graded
    genes (m * n^2, width) and, per row, the (root, tip) indices (m * n^2, 2)."""
    n = len(spec.cores)
    k_root, k_tip = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    pairs = np.column_stack([k_root.ravel(), k_tip.ravel()]).astype(float)
    X = np.repeat(genes6, len(pairs), axis=0)
    P = np.tile(pairs, (len(genes6), 1))
    X[:, 4] = P[:, 0]
    X = np.column_stack([X, P[:, 1] - P[:, 0]])  # pymoo's seventh variable: the root-to-tip step
    return spec.stiffness.to_genes(X), P.astype(int)


def spread_indices(points: np.ndarray, count: int) -> np.ndarray:
    """Indices of ``count`` distinct rows of an ordered polyline ``points`` (n, 2), evenly spaced
    in arc length after scaling each column to [0, 1]."""
    span = np.ptp(points, axis=0)
    scaled = (points - points.min(axis=0)) / np.where(span > 0, span, 1.0)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(scaled, axis=0), axis=1))])
    targets = np.linspace(0.0, s[-1], count) if count > 1 else np.array([s[-1] / 2])
    chosen: list[int] = []
    for t in targets:
        for i in np.argsort(np.abs(s - t), kind="stable"):
            if i not in chosen:
                chosen.append(int(i))
                break
    return np.array(sorted(chosen))


def main(argv=None) -> int:
    args = _parse(argv)
    from fin_designer.calibration import load_calibration
    from fin_designer.optimize.compare import front_hypervolume
    from fin_designer.optimize.damping import study_cores
    from fin_designer.evaluation import to_evaluation
    from fin_designer.optimize.margin import DEFAULT_JOINT_MARGIN_RAD
    from fin_designer.optimize.problem import ProblemSpec, objectives_and_constraints
    from fin_designer.optimize.study_files import read_study
    from fin_designer.robot import load_robot
    from fin_designer.simulate import swim_batch

    robot = load_robot()
    cal = load_calibration(args.calibration) if args.calibration else load_calibration()
    spec = ProblemSpec.for_robot(robot, cores=study_cores(cal), graded_segments=robot.n_segments,
                                 max_joint_angle_rad=DEFAULT_JOINT_MARGIN_RAD)
    uni = read_study(args.uniform).front
    order = np.argsort(uni["speed_m_s"])
    pts = np.column_stack([uni["speed_m_s"][order], uni["efficiency"][order]])
    pick = order[spread_indices(pts, min(args.designs, len(order)))]
    genes6 = np.column_stack([uni[g][pick] for g in ("amplitude_rad", "frequency_Hz", "length_m", "height_m",
                                                      "modulus_Pa", "damping_ratio")])
    genes, pairs = graded_variants(genes6, spec)
    print(f"grading {len(pick)} of {len(order)} uniform front designs x {len(spec.cores) ** 2} core pairs "
          f"= {len(genes):,} swims", flush=True)
    b = swim_batch(genes, robot)
    ev = to_evaluation(b, len(genes))
    _, G = objectives_and_constraints(spec, genes, ev)
    ok = ev.valid & np.all(G <= 0, axis=1)
    speed, eff = np.where(ok, b.speed_m_s, np.nan), np.where(ok, b.efficiency, np.nan)
    layers = np.array([c[0] for c in spec.cores])
    print(f"feasible variants: {ok.sum():,} of {len(ok):,}")
    print(f"{'speed >= cm/s':>14} {'uniform front best eff %':>26} {'graded variant best eff %':>27}  gradient of that variant")
    for band in SPEED_BANDS_CM_S:
        u = uni["efficiency"][uni["speed_m_s"] >= band / 100]
        g = np.flatnonzero(speed >= band / 100)
        best = g[np.nanargmax(eff[g])] if len(g) else None
        grad = "-" if best is None else f"{layers[pairs[best, 0]]} -> {layers[pairs[best, 1]]} layers"
        print(f"{band:>14.2f} {(100 * u.max() if len(u) else float('nan')):>26.2f} "
              f"{(100 * eff[best] if best is not None else float('nan')):>27.2f}  {grad}")
    top = int(np.nanargmax(speed))
    print(f"top speed: uniform front {100 * uni['speed_m_s'].max():.3f} cm/s; best graded variant "
          f"{100 * speed[top]:.3f} cm/s ({layers[pairs[top, 0]]} -> {layers[pairs[top, 1]]} layers, "
          f"L {100 * genes[top, 2]:.2f} cm)")
    hv_u = front_hypervolume(uni["speed_m_s"], uni["efficiency"])
    union_v = np.concatenate([uni["speed_m_s"], speed[ok]])
    union_e = np.concatenate([uni["efficiency"], eff[ok]])
    hv_union = front_hypervolume(union_v, union_e)
    print(f"hypervolume: uniform front {1e3 * hv_u:.4f} mm/s; with the graded variants {1e3 * hv_union:.4f} mm/s "
          f"(x{hv_union / hv_u:.3f})")
    stiff_root = pairs[ok, 0] > pairs[ok, 1]
    # which gradient wins, per uniform design: the most efficient feasible variant at >= its own speed
    wins = []
    for j in range(len(pick)):
        rows = np.arange(j * len(spec.cores) ** 2, (j + 1) * len(spec.cores) ** 2)
        rows = rows[ok[rows] & (speed[rows] >= uni["speed_m_s"][pick[j]])]
        if len(rows):
            r = rows[np.nanargmax(eff[rows])]
            wins.append(layers[pairs[r, 0]] - layers[pairs[r, 1]])
    wins = np.array(wins)
    print(f"of {len(wins)} uniform designs, the most efficient variant at least as fast is stiffer at the root for "
          f"{np.mean(wins > 0):.0%}, uniform for {np.mean(wins == 0):.0%}, stiffer at the tip for {np.mean(wins < 0):.0%}; "
          f"root - tip layers median {np.median(wins):.0f} (feasible variants stiffer at the root: {stiff_root.mean():.0%})")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except FinDesignerError as exc:
        print(f"graded_polish: error: {exc}", file=sys.stderr)
        sys.exit(1)
