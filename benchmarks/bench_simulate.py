"""Benchmark the simulator: fast batched path vs the scipy Radau reference, in the same run.

    .venv/bin/python benchmarks/bench_simulate.py [--designs 4000] [--reference 3] [--seed 0]

Prints: numba compile time (fresh cache dir, in a subprocess), fast-path ten-second swims per
second over seeded random designs of the genome box (all threads, and one thread), time per
integration step, reference swims per second on a few of the same designs, and the ratio.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from fin_designer.design import GENE_LOWER, GENE_UPPER, FinDesign
from fin_designer.robot import load_robot
from fin_designer.simulate import SwimSettings, swim, swim_batch

_COMPILE = """
import time
t = time.perf_counter()
from fin_designer.simulate import swim_batch
from fin_designer.robot import load_robot
swim_batch([[0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29]], load_robot())
print(time.perf_counter() - t)
"""


def compile_seconds() -> float:
    """Import + first swim with an empty numba cache (what a fresh install pays once)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, "-c", _COMPILE], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip())


def best_rate(genes, robot, settings, repeats: int) -> tuple[float, object]:
    best, result = 0.0, None
    for _ in range(repeats):
        t = time.perf_counter()
        result = swim_batch(genes, robot, settings)
        best = max(best, len(genes) / (time.perf_counter() - t))
    return best, result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=4000, help="random designs for the fast path")
    ap.add_argument("--reference", type=int, default=3, help="designs for the reference path")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3, help="fast-path repeats (best is reported)")
    args = ap.parse_args(argv)

    import numba

    robot = load_robot()
    settings = SwimSettings()
    rng = np.random.default_rng(args.seed)
    genes = GENE_LOWER + rng.random((args.designs, 6)) * (GENE_UPPER - GENE_LOWER)
    print(f"machine: {os.cpu_count()} cpus, numba {numba.__version__}, {numba.get_num_threads()} threads; "
          f"settings: {settings.steps_per_period} steps per beat, {settings.duration_s:g} s swims")

    print(f"numba compile (empty cache, incl. import): {compile_seconds():.1f} s")
    swim_batch(genes[:4], robot, settings)  # load the cache in this process

    rate, res = best_rate(genes, robot, settings, args.repeats)
    steps = np.array([settings.duration_s * f * settings.steps_per_period for f in genes[:, 1]])
    steps = np.maximum(steps, settings.duration_s / settings.max_step_s)
    print(f"fast path, {numba.get_num_threads()} threads: {rate:,.0f} swims/s over {args.designs} designs "
          f"({res.valid.mean():.1%} valid), {steps.mean():.0f} steps per swim on average")
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    one, _ = best_rate(genes[: max(200, args.designs // 8)], robot, settings, args.repeats)
    numba.set_num_threads(threads)
    print(f"fast path, 1 thread: {one:,.0f} swims/s, {1e9 / (one * steps.mean()):.0f} ns per step "
          f"(parallel speed-up {rate / one:.2f}x)")

    ref_genes = genes[: args.reference]
    t = time.perf_counter()
    refs = [swim(FinDesign.from_genes(g), robot, settings, method="reference") for g in ref_genes]
    ref_rate = len(ref_genes) / (time.perf_counter() - t)
    fast = swim_batch(ref_genes, robot, settings)
    err = max(abs(f / r.speed_m_s - 1) for f, r in zip(fast.speed_m_s, refs) if r.valid)
    print(f"reference path (Radau rtol {settings.reference_rtol:g}): {ref_rate:.3f} swims/s over "
          f"{len(ref_genes)} designs; fast vs reference speed differs by at most {err:.2%} on them")
    print(f"ratio fast/reference: {rate / ref_rate:,.0f}x (goal >= 300x); fast goal >= 1,000 swims/s: "
          f"{'met' if rate >= 1000 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
