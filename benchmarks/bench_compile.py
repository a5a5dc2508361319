"""What each command pays for numba compilation on a fresh install: empty cache against warm cache.

    .venv/bin/python benchmarks/bench_compile.py [--only simulate,export]

Every command runs twice in a fresh process, writing into a scratch directory: first with an
empty numba cache (``NUMBA_CACHE_DIR`` pointing at a new empty directory: what a fresh install
pays), then again with the cache that run filled. Printed per command: CPU seconds (user + system
of the process) and wall seconds of both runs, and their difference, the compile cost. Compilation
is single-threaded, so on an idle machine its CPU seconds are its wall seconds; on a loaded one the
wall time grows with the load. The table in README.md ("Compile time") comes from this script.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# (name, arguments after `fin-designer`; {tmp} is a scratch directory)
COMMANDS = [
    ("calibrate", ["calibrate", "data/loadcell.csv", "--out", "{tmp}/cal.toml"]),
    ("simulate", ["simulate", "--solution", "Fin2", "--solutions", "studies/paper/solutions.toml"]),
    ("simulate --plot", ["simulate", "--solution", "Fin2", "--solutions", "studies/paper/solutions.toml",
                         "--plot", "{tmp}/swim.png"]),
    ("simulate --plot --robustness", ["simulate", "--solution", "Fin2", "--solutions", "studies/paper/solutions.toml",
                                      "--plot", "{tmp}/swim.png", "--robustness", "10"]),
    ("export --no-step", ["export", "--solution", "Fin3", "--solutions", "studies/paper/solutions.toml",
                          "--no-step", "--out", "{tmp}/exports"]),
    ("validate", ["validate", "data/trials.csv", "--solutions", "studies/paper/solutions.toml"]),
    ("optimize (tiny)", ["optimize", "--out", "{tmp}/study", "--population", "8", "--generations", "1",
                         "--replicates", "1", "--workers", "1", "--seed", "1"]),
    ("report", ["report", "studies/paper", "--out", "{tmp}/report.html"]),
]


def run(args: list[str], cache: str, tmp: str) -> tuple[float, float]:
    """CPU and wall seconds of one command in a fresh process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, FIN_DESIGNER_LATEST_SOLUTIONS=f"{tmp}/latest.txt")
    proc = subprocess.run([sys.executable, "-m", "fin_designer", *[a.format(tmp=tmp) for a in args]],
                          cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        line = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise SystemExit(f"bench_compile: `fin-designer {' '.join(args)}` failed: {line}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="comma-separated command names (default: all)")
    args = ap.parse_args(argv)
    wanted = {w.strip() for w in args.only.split(",") if w.strip()}
    print(f"load average before: {os.getloadavg()[0]:.2f}; cores: {os.cpu_count()}")
    print("| command | empty cache CPU / wall s | warm cache CPU / wall s | compile CPU s |")
    print("|---|---|---|---|")
    for name, cmd in COMMANDS:
        if wanted and name.split()[0] not in wanted and name not in wanted:
            continue
        with tempfile.TemporaryDirectory() as cache:
            with tempfile.TemporaryDirectory() as tmp:
                cold = run(cmd, cache, tmp)
            with tempfile.TemporaryDirectory() as tmp:
                warm = run(cmd, cache, tmp)  # the cache the first run filled
        print(f"| `{name}` | {cold[0]:.1f} / {cold[1]:.1f} | {warm[0]:.1f} / {warm[1]:.1f} | "
              f"{max(0.0, cold[0] - warm[0]):.1f} |", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
