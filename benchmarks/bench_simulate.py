"""Benchmark the simulator: the lane kernel against the previous kernel and the Radau reference, in one run.

    .venv/bin/python benchmarks/bench_simulate.py [--designs 4000] [--rounds 5] [--reference 3] [--seed 0]

Prints: numba compile time of a fresh install (empty cache dir, in a subprocess whose stderr is a
terminal, with the progress line it shows), then ``--rounds`` rounds that time the fast path
(``swim_batch``: the SIMD lane kernel, :mod:`fin_designer.simulate.lanes`) and the previous
kernel (one design per thread with the scalar kernel, ``benchmarks/scalar_batch.py``, with the same input checks
and metrics) alternately on the same seeded random designs of the genome box, so both see the
same machine load: swims per second of each, the median of the per-round ratios, and the load
average (``os.getloadavg``, as ``uptime``) before and after. Then one thread of each (time per
integration step), whether the two kernels' raw results are bitwise equal, and the reference
path's rate on a few of the designs. The machine is shared: the ratio measured in the same run
is the figure to quote; absolute rates move with the load.
"""

from __future__ import annotations

import argparse
import os
import pty
import resource
import select
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from fin_designer.design import GENE_LOWER, GENE_UPPER, FinDesign
from fin_designer.robot import load_robot
from fin_designer.simulate import SwimSettings, _check_batch_genes, _metrics, swim, swim_batch
from fin_designer.simulate import params

import scalar_batch  # benchmarks/, beside this script

_COMPILE = """
import time
t = time.perf_counter()
from fin_designer.simulate import swim_batch
from fin_designer.robot import load_robot
swim_batch([[0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29]], load_robot())
print(time.perf_counter() - t)
"""


def compile_seconds() -> tuple[float, float, str]:
    """Import + first swim with an empty numba cache (what a fresh install pays once): wall and CPU
    seconds (compilation is single-threaded, so CPU seconds are the wall time of an idle machine),
    and the first line the process wrote on its stderr, a terminal (the progress line)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        master, slave = pty.openpty()
        proc = subprocess.Popen([sys.executable, "-c", _COMPILE], env=env, stdout=subprocess.PIPE,
                                stderr=slave, text=True)
        os.close(slave)
        err = b""
        while proc.poll() is None or select.select([master], [], [], 0)[0]:
            if select.select([master], [], [], 0.2)[0]:
                try:
                    chunk = os.read(master, 4096)
                except OSError:
                    break
                if not chunk:
                    break
                err += chunk
        out = proc.stdout.read()
        proc.wait()
        os.close(master)
    if proc.returncode != 0:
        raise RuntimeError(f"compile run failed: {err.decode(errors='replace')}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    lines = err.decode(errors="replace").strip().splitlines()
    return float(out.strip()), cpu, (lines[0].strip() if lines else "(nothing on stderr)")


def baseline_swim_batch(genes, robot, settings):
    """swim_batch with the previous kernel: the same checks and metrics, scalar_batch's loop."""
    arr = _check_batch_genes(genes)
    raw = scalar_batch.integrate_batch(arr, params.robot_vector(robot), settings.vector())
    return raw, _metrics(raw, robot, settings)


def timed(fn, *args) -> float:
    t = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t


def load() -> str:
    return "load average %.2f, %.2f, %.2f" % os.getloadavg()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=4000, help="random designs for the fast path")
    ap.add_argument("--rounds", type=int, default=5, help="alternating rounds of new and previous kernel")
    ap.add_argument("--reference", type=int, default=3, help="designs for the reference path (0: skip)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-compile", action="store_true", help="skip the fresh-install compile measurement")
    args = ap.parse_args(argv)

    import numba

    robot = load_robot()
    settings = SwimSettings()
    rng = np.random.default_rng(args.seed)
    genes = GENE_LOWER + rng.random((args.designs, 6)) * (GENE_UPPER - GENE_LOWER)
    threads = numba.get_num_threads()
    print(f"machine: {os.cpu_count()} cpus, numba {numba.__version__}, {threads} threads; "
          f"settings: {settings.steps_per_period} steps per beat, {settings.duration_s:g} s swims")
    print(f"at start: {load()}")

    if not args.no_compile:
        seconds, cpu, line = compile_seconds()
        print(f"numba compile (empty cache, incl. import): {seconds:.1f} s wall, {cpu:.1f} s CPU; "
              f"stderr showed: {line!r}")
    swim_batch(genes[:4], robot, settings)  # load the caches in this process
    baseline_swim_batch(genes[:4], robot, settings)

    steps = np.array([settings.duration_s * f * settings.steps_per_period for f in genes[:, 1]])
    steps = np.maximum(steps, settings.duration_s / settings.max_step_s)
    new, old, ratios = [], [], []
    for r in range(args.rounds):
        pair = [("new", swim_batch), ("old", baseline_swim_batch)]
        if r % 2:
            pair.reverse()
        got = {name: args.designs / timed(fn, genes, robot, settings) for name, fn in pair}
        new.append(got["new"])
        old.append(got["old"])
        ratios.append(got["new"] / got["old"])
        print(f"  round {r + 1}: lane kernel {got['new']:,.0f} swims/s, previous kernel {got['old']:,.0f} swims/s, "
              f"ratio {ratios[-1]:.2f}x  ({load()})")
    res = swim_batch(genes, robot, settings)
    print(f"fast path (lane kernel), {threads} threads: median {statistics.median(new):,.0f} swims/s "
          f"(best {max(new):,.0f}) over {args.designs} designs ({res.valid.mean():.1%} valid), "
          f"{steps.mean():.0f} steps per swim on average")
    print(f"previous kernel, {threads} threads: median {statistics.median(old):,.0f} swims/s (best {max(old):,.0f})")
    print(f"ratio lane / previous, same run: median {statistics.median(ratios):.2f}x "
          f"(rounds {min(ratios):.2f}-{max(ratios):.2f}x; goal >= 1.7x); 2,000 swims/s goal: "
          f"{'met' if statistics.median(new) >= 2000 else 'NOT met'}")

    numba.set_num_threads(1)
    sub = genes[: max(200, args.designs // 8)]
    sub_steps = steps[: len(sub)].mean()
    one_new, one_old = [], []
    for r in range(3):
        one_new.append(len(sub) / timed(swim_batch, sub, robot, settings))
        one_old.append(len(sub) / timed(baseline_swim_batch, sub, robot, settings))
    numba.set_num_threads(threads)
    n1, o1 = max(one_new), max(one_old)
    print(f"1 thread: lane kernel {n1:,.0f} swims/s ({1e9 / (n1 * sub_steps):.0f} ns per step per design), "
          f"previous {o1:,.0f} swims/s ({1e9 / (o1 * sub_steps):.0f} ns per step); ratio {n1 / o1:.2f}x; "
          f"parallel speed-up of the lane kernel {statistics.median(new) / n1:.2f}x")
    from fin_designer.simulate import lanes

    rv, sv = params.robot_vector(robot), settings.vector()
    same = np.array_equal(lanes.integrate_batch(genes, rv, sv), scalar_batch.integrate_batch(genes, rv, sv),
                          equal_nan=True)
    print(f"raw results of the two kernels bitwise equal on all {args.designs} designs: {same}")
    print(f"at end: {load()}")

    if args.reference > 0:
        ref_genes = genes[: args.reference]
        t = time.perf_counter()
        refs = [swim(FinDesign.from_genes(g), robot, settings, method="reference") for g in ref_genes]
        ref_rate = len(ref_genes) / (time.perf_counter() - t)
        fast = swim_batch(ref_genes, robot, settings)
        err = max(abs(f / r.speed_m_s - 1) for f, r in zip(fast.speed_m_s, refs) if r.valid)
        print(f"reference path (Radau rtol {settings.reference_rtol:g}): {ref_rate:.3f} swims/s over "
              f"{len(ref_genes)} designs; fast vs reference speed differs by at most {err:.2%} on them")
        print(f"ratio fast/reference: {statistics.median(new) / ref_rate:,.0f}x (goal >= 300x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
