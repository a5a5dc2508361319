"""Write tests/golden/simulate.csv: today's swims of fixed designs, which tests/test_simulate_golden.py pins.

    .venv/bin/python tests/golden/make_simulate_golden.py

Rows: the shipped named fins of both studies (studies/paper, studies/graded: uniform and graded
genes), the genome's corners and 24 seeded random designs, each swum by ``swim_batch`` on the
shipped robot with the default settings (10 s, window 5 s). Columns: the genes (SI, graded rows
padded with empty cells) and the metrics the test compares, printed with 17 significant digits.
Only designs that swim valid and keep 0.1 rad from the fold limit are kept, so another machine's
last-bit differences cannot flip a row's validity. Regenerate only when the model changes on
purpose, and say so in the commit.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(ROOT))

from fin_designer.design import GENE_LOWER, GENE_UPPER  # noqa: E402
from fin_designer.genome import Layout  # noqa: E402
from fin_designer.robot import load_robot  # noqa: E402
from fin_designer.simulate import SwimSettings, swim_batch  # noqa: E402
from fin_designer.optimize.solutions import load_solutions  # noqa: E402

METRICS = ("speed_m_s", "efficiency", "power_W", "effective_power_W", "max_joint_angle_rad", "thrust_N")


def designs(n_segments: int) -> list[np.ndarray]:
    rows = []
    for study in ("paper", "graded"):
        for sol in load_solutions(ROOT / "studies" / study / "solutions.toml").solutions:
            rows.append(np.asarray(sol.design.to_genes(), dtype=float))
    corners = np.array(np.meshgrid(*zip(GENE_LOWER, GENE_UPPER))).reshape(6, -1).T
    rows += list(corners[::5])
    rng = np.random.default_rng(2026)
    rows += list(GENE_LOWER + rng.random((24, 6)) * (GENE_UPPER - GENE_LOWER))
    return rows


def main() -> int:
    robot = load_robot()
    settings = SwimSettings()
    names = list(Layout(robot.n_segments).names)
    out = []
    for g in designs(robot.n_segments):
        b = swim_batch(g[None, :], robot, settings)
        if not bool(b.valid[0]) or float(b.max_joint_angle_rad[0]) > settings.fold_limit_rad - 0.1:
            continue
        cells = [repr(float(x)) for x in g] + [""] * (len(names) - len(g))
        out.append(cells + [repr(float(getattr(b, m)[0])) for m in METRICS])
    path = HERE / "simulate.csv"
    with path.open("w", newline="") as fh:
        fh.write("# written by tests/golden/make_simulate_golden.py; pinned by tests/test_simulate_golden.py\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(names + list(METRICS))
        w.writerows(out)
    print(f"{path}: {len(out)} designs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
