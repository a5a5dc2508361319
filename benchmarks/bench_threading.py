"""Benchmark numba's threading layers on the batch kernel, in one run: why fin-designer fixes ``workqueue``.

    .venv/bin/python benchmarks/bench_threading.py [--designs 2000] [--rounds 3] [--seed 0]

For every layer this machine can load (``tbb``, ``omp``, ``workqueue``), a fresh process per round
imports the package, switches numba to that layer before the first parallel launch, swims the
same seeded random designs once to warm up, then times ``swim_batch`` on them; the rounds
alternate the layers so each sees the same machine load. Printed per layer: swims per second
(median of the rounds), its ratio to ``workqueue`` (the median of the per-round ratios), the
layer numba reports it ran, and the seconds from the last swim to the process's end (the exit,
where TBB's ``tbb::finalize`` can spin on a loaded machine). A layer that cannot load here is
listed as unavailable. The machine is shared: quote the ratios, not the rates.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

LAYERS = ("workqueue", "omp", "tbb")

_CHILD = r"""
import json, sys, time
import numpy as np
from fin_designer.design import GENE_LOWER, GENE_UPPER
from fin_designer.robot import load_robot
from fin_designer.simulate import swim_batch, threads  # threads fixes workqueue at import
import numba
numba.config.THREADING_LAYER = sys.argv[1]
n, seed = int(sys.argv[2]), int(sys.argv[3])
rng = np.random.default_rng(seed)
genes = GENE_LOWER + rng.random((n, len(GENE_LOWER))) * (GENE_UPPER - GENE_LOWER)
robot = load_robot()
swim_batch(genes[:64], robot)  # load the cache, start the layer's threads
t = time.perf_counter()
swim_batch(genes, robot)
dt = time.perf_counter() - t
print(json.dumps({"seconds": dt, "layer": numba.threading_layer(), "done": time.time()}), flush=True)
"""


def available(layer: str) -> bool:
    """Whether numba can load ``layer`` on this machine (a tiny parallel kernel in a child)."""
    code = ("import numba, numpy as np\n"
            f"numba.config.THREADING_LAYER = {layer!r}\n"
            "@numba.njit(parallel=True)\n"
            "def f(a):\n"
            "    s = 0.0\n"
            "    for i in numba.prange(a.size):\n"
            "        s += a[i]\n"
            "    return s\n"
            "f(np.ones(8)); print(numba.threading_layer())\n")
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    except subprocess.TimeoutExpired:
        return False
    return out.returncode == 0 and out.stdout.strip() == layer


def one_round(layer: str, designs: int, seed: int) -> dict:
    proc = subprocess.run([sys.executable, "-c", _CHILD, layer, str(designs), str(seed)],
                          capture_output=True, text=True, timeout=3600)
    ended = time.time()
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise SystemExit(f"bench_threading: the {layer} child failed: {tail}")
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    row["exit_s"] = ended - row["done"]
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=2000, help="random designs per timing")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds over the layers")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    layers = [layer for layer in LAYERS if available(layer)]
    missing = [layer for layer in LAYERS if layer not in layers]
    print(f"load average before: {os.getloadavg()[0]:.2f}; cores: {os.cpu_count()}; "
          f"{args.designs} designs x {args.rounds} rounds")
    rows: dict[str, list[dict]] = {layer: [] for layer in layers}
    for r in range(args.rounds):
        for layer in (layers if r % 2 == 0 else layers[::-1]):
            rows[layer].append(one_round(layer, args.designs, args.seed))
    base = [row["seconds"] for row in rows["workqueue"]]
    print(f"{'layer':10s} {'swims/s':>9s} {'vs workqueue':>13s} {'ran as':>10s} {'exit s (max)':>13s}")
    for layer in layers:
        secs = [row["seconds"] for row in rows[layer]]
        ratio = statistics.median(b / s for b, s in zip(base, secs))
        print(f"{layer:10s} {args.designs / statistics.median(secs):9.0f} {ratio:13.3f} "
              f"{rows[layer][0]['layer']:>10s} {max(row['exit_s'] for row in rows[layer]):13.2f}")
    for layer in missing:
        print(f"{layer:10s} unavailable on this machine")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
