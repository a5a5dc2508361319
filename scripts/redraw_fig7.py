"""Redraw Fig. 7 of a shipped study from the files it ships (front.csv, solutions.toml, guidelines.json).

    .venv/bin/python scripts/redraw_fig7.py studies/paper studies/graded

A maintainer's script: `fin-designer front` draws Figs. 7-10 from the study's store
(`study.sqlite`), which the repository does not ship, so after a change to how Fig. 7 is drawn the
shipped Fig. 7 is redrawn with this, from the same front and named fins, by the same function
(`fin_designer.optimize.figures.fig7_front`). It writes `STUDY/figures/fig7_front.png` of each study
named on the command line, and nothing else: naming a reference study here is the request to
update it. Figs. 8-10 need the store (every feasible design) and stay as they were drawn.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from fin_designer.optimize.figures import fig7_front
from fin_designer.optimize.objectives import objectives_of
from fin_designer.optimize.solutions import DEFAULT_MIN_SPEED_M_S, load_solutions
from fin_designer.optimize.study_files import read_front_csv


class ShippedFront:
    """What Fig. 7 reads of a front (its columns, objectives and size), from front.csv."""

    def __init__(self, study: Path):
        self.columns, _ = read_front_csv(study / "front.csv")
        names = tuple(json.loads((study / "guidelines.json").read_text())["objectives"])
        self.objectives = objectives_of(names)

    def __len__(self) -> int:
        return len(np.asarray(self.columns["speed_m_s"]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("studies", nargs="+", type=Path, help="shipped study directories, e.g. studies/paper")
    args = ap.parse_args(argv)
    for study in args.studies:
        sols = load_solutions(study / "solutions.toml")
        out = fig7_front(ShippedFront(study), study / "figures" / "fig7_front.png", sols, DEFAULT_MIN_SPEED_M_S)
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
