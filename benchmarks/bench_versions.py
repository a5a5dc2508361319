"""Benchmark the batch kernel of two checkouts against each other, alternately in one run.

    .venv/bin/python benchmarks/bench_versions.py OTHER_CHECKOUT [--designs 4000] [--rounds 6] [--seed 0]

Times ``swim_batch`` on the same seeded random designs of the genome box in this checkout and in
``OTHER_CHECKOUT`` (e.g. a worktree of main), each in a fresh process with that checkout first on
the path, alternating which goes first, so both see the same machine load. Each process loads its
numba cache on a few designs first (untimed; a cold cache compiles there), then times one batch.
Prints swims/s of each per round and the median of the per-round ratios (this / other), and
whether both returned bitwise the same results: the figure to quote for "the kernel's speed
stayed within noise" on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent

_RUN = """
import hashlib, json, sys, time
import numpy as np
from fin_designer.design import GENE_LOWER, GENE_UPPER
from fin_designer.robot import load_robot
from fin_designer.simulate import swim_batch
n, seed = int(sys.argv[1]), int(sys.argv[2])
rng = np.random.default_rng(seed)
genes = GENE_LOWER + rng.random((n, 6)) * (GENE_UPPER - GENE_LOWER)
robot = load_robot()
swim_batch(genes[:8], robot)
t = time.perf_counter()
r = swim_batch(genes, robot)
dt = time.perf_counter() - t
digest = hashlib.sha256(np.ascontiguousarray(np.column_stack([r.speed_m_s, r.efficiency, r.power_W])).tobytes())
print(json.dumps([n / dt, digest.hexdigest()]))
"""


def run(root: Path, designs: int, seed: int) -> tuple[float, str]:
    env = dict(os.environ, PYTHONPATH=str(root))
    out = subprocess.run([sys.executable, "-c", _RUN, str(designs), str(seed)], env=env, cwd=root,
                         capture_output=True, text=True, check=True)
    rate, digest = json.loads(out.stdout.strip().splitlines()[-1])
    return rate, digest


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other", type=Path, help="the other checkout (its root directory)")
    ap.add_argument("--designs", type=int, default=4000)
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    roots = {"this": HERE, "other": args.other.resolve()}
    ratios, digests = [], set()
    print("load average %.2f, %.2f, %.2f at start" % os.getloadavg())
    for r in range(args.rounds):
        order = ["this", "other"] if r % 2 == 0 else ["other", "this"]
        got = {}
        for name in order:
            got[name], digest = run(roots[name], args.designs, args.seed)
            digests.add(digest)
        ratios.append(got["this"] / got["other"])
        print(f"  round {r + 1}: this {got['this']:,.0f} swims/s, other {got['other']:,.0f} swims/s, "
              f"ratio {ratios[-1]:.3f}  (load %.2f)" % os.getloadavg()[0])
    print(f"ratio this / other, same run: median {statistics.median(ratios):.3f} "
          f"(rounds {min(ratios):.3f}-{max(ratios):.3f}) over {args.designs} designs; "
          f"results bitwise the same: {len(digests) == 1}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
