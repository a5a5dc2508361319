"""Benchmark the robustness check of one fin: every tolerance sample in one batch vs one call per sample.

    .venv/bin/python benchmarks/bench_robustness.py [--solution Fin1] [--samples 100] [--rounds 5] [--cli 3]

In one run, alternately on the same fin (a named fin of ``studies/paper/solutions.toml``, the shipped
calibration's tolerances, seed 18): the plain swim (``swim``), the batched check
(:func:`fin_designer.robustness.robustness`: all samples in one ``swim_batch`` call on a table of
robots) and the per-sample loop the package ran before (one ``swim_batch`` call per sample, each
on its own robot). Prints the median of each, the batched check's cost, the ratio loop / batched
of the same run, and whether both give bitwise the same statistics. Then ``--cli`` rounds of the
command itself, ``fin-designer simulate --solution FIN`` with and without ``--robustness N``
alternately (the CLI entry point called in this process, warm numba cache): the cost of
``--robustness`` beyond the plain swim. The
machine is shared: the load average is printed before and after; the same-run ratio is the figure
to quote.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from fin_designer import paths
from fin_designer.calibration import load_calibration
from fin_designer.robot import load_robot
from fin_designer.robustness import DEFAULT_SEED, draw, perturbed, robustness, tolerances_for, SampleResults
from fin_designer.simulate import swim, swim_batch
from fin_designer.optimize.solutions import load_solutions

KEYS = ("speed_m_s", "efficiency", "power_W", "valid", "max_joint_angle_rad")


def per_sample(design, robot, tol, samples):
    """The robustness check as it ran before robots per row: one swim_batch call per sample."""
    rows = {k: [] for k in KEYS}
    for g, r in perturbed(design.to_genes()[None, :], robot, tol, draw(samples, DEFAULT_SEED, len(tol.fit_fields))):
        b = swim_batch(g, r)
        for k in KEYS:
            rows[k].append(np.asarray(getattr(b, k)))
    return SampleResults(**{k: np.array(v) for k, v in rows.items()}).statistics(robot.max_power_W, DEFAULT_SEED)[0]


def load() -> str:
    return "load average %.2f, %.2f, %.2f" % os.getloadavg()


def timed(fn, *args, **kw):
    t = time.perf_counter()
    out = fn(*args, **kw)
    return time.perf_counter() - t, out


def cli_seconds(args: list[str]) -> float:
    """Wall seconds of one ``fin-designer ARGS``, run in this process (the CLI's own entry point,
    output discarded): process start-up and imports, the same with and without --robustness and
    several seconds under load, would drown the difference."""
    import contextlib
    import io

    from fin_designer.cli import main as cli_main

    t = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        code = cli_main(args)
    if code:
        raise RuntimeError(f"fin-designer {' '.join(args)} exited {code}")
    return time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solution", default="Fin1")
    ap.add_argument("--samples", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--cli", type=int, default=3, help="rounds of the command itself (0: skip)")
    args = ap.parse_args(argv)

    sols = load_solutions(paths.project_root() / "studies" / "paper" / "solutions.toml")
    design = sols.get(args.solution).design
    robot, cal = load_robot(), load_calibration()
    tol = tolerances_for(robot, None, cal)
    print(f"{args.solution} of studies/paper, {args.samples} tolerance samples; at start: {load()}")
    swim(design, robot)  # load the caches
    robustness(design, robot, samples=4, calibration=cal)

    plain, batched, loop = [], [], []
    same = True
    for r in range(args.rounds):
        t_swim, _ = timed(swim, design, robot)
        order = [("batched", lambda: robustness(design, robot, samples=args.samples, calibration=cal)),
                 ("loop", lambda: per_sample(design, robot, tol, args.samples))]
        if r % 2:
            order.reverse()
        got = {}
        for name, fn in order:
            got[name] = timed(fn)
        plain.append(t_swim)
        batched.append(got["batched"][0])
        loop.append(got["loop"][0])
        same &= got["batched"][1] == got["loop"][1]
        print(f"  round {r + 1}: swim {t_swim * 1e3:.1f} ms, batched check {batched[-1] * 1e3:.0f} ms, "
              f"per-sample loop {loop[-1] * 1e3:.0f} ms, ratio {loop[-1] / batched[-1]:.1f}x ({load()})")
    mb, ml = statistics.median(batched), statistics.median(loop)
    print(f"plain swim median {statistics.median(plain) * 1e3:.1f} ms; batched check median {mb * 1e3:.0f} ms "
          f"({args.samples / mb:,.0f} swims/s); per-sample loop median {ml * 1e3:.0f} ms ({args.samples / ml:,.0f} "
          f"swims/s); ratio loop / batched, same run: median {statistics.median(l / b for l, b in zip(loop, batched)):.1f}x")
    print(f"statistics bitwise equal in every round: {same}")

    if args.cli > 0:
        base = ["simulate", "--solution", args.solution, "--solutions", "studies/paper/solutions.toml"]
        cli_seconds(base)  # warm
        plain_cli, rob_cli = [], []
        for r in range(args.cli):
            pair = [(plain_cli, base), (rob_cli, base + ["--robustness", str(args.samples)])]
            for times, cmd in (pair if r % 2 == 0 else pair[::-1]):
                times.append(cli_seconds(cmd))
        extra = statistics.median(b - a for a, b in zip(plain_cli, rob_cli))
        print(f"`fin-designer simulate --solution {args.solution}`: median {statistics.median(plain_cli):.2f} s; with "
              f"`--robustness {args.samples}`: median {statistics.median(rob_cli):.2f} s; cost of --robustness beyond "
              f"the plain swim: median {extra:.2f} s (goal < 0.2 s)")
    print(f"at end: {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
