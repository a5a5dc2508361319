"""Benchmark: what a graded fin's stepped bodies cost against a uniform fin's, in one run.

    .venv/bin/python benchmarks/bench_graded_export.py [--repeat 5] [--step]

In this process (imports paid first), the best of ``--repeat`` CPU times of ``prepare`` (layup,
meshing, validation) plus writing and re-reading every file, for the uniform Fin3-like fin and
for the same fin graded over five segments; prints both and their ratio. Output goes to a
temporary directory; no prediction is run (``predict=False``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def best_cpu(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return min(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--step", action="store_true", help="include the STEP (cadquery B-rep)")
    args = ap.parse_args(argv)
    from fin_designer.design import FinDesign
    from fin_designer.export import export_solution
    from fin_designer.optimize.solutions import NamedSolution

    uniform = NamedSolution("U", FinDesign(0.37, 1.28, 0.13, 0.042, 1.0e9, 0.03))
    graded = NamedSolution("G", FinDesign(0.37, 1.28, 0.13, 0.042, 1.0e9, 0.03,
                                          per_segment={"modulus_Pa": (1.0e9, 0.8e9, 0.5e9, 0.3e9, 0.1e9),
                                                       "damping_ratio": (0.03,) * 5}))
    with tempfile.TemporaryDirectory() as tmp:
        def run(sol):
            return lambda: export_solution(sol, Path(tmp), step=args.step, predict=False, force=True)

        run(uniform)()  # warm-up: lazy imports
        t_u = best_cpu(run(uniform), args.repeat)
        t_g = best_cpu(run(graded), args.repeat)
    what = "with STEP" if args.step else "no STEP"
    print(f"export ({what}), best of {args.repeat} CPU s: uniform {t_u:.3f}, graded (5 steps) {t_g:.3f}, "
          f"ratio graded/uniform {t_g / t_u:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
