"""Write the SYNTHETIC example data/loadcell.csv (seeded, reproducible) from the three-layer law.

    .venv/bin/python scripts/make_loadcell_example.py [--out data/loadcell.csv] [--seed N]

Then: fin-designer calibrate data/loadcell.csv   (rewrites calibration/calibration.toml)
The model of the fake experiment is documented in fin_designer/calibration/synthetic.py.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from fin_designer.calibration.synthetic import SyntheticSpec, generate
from fin_designer.fileio import atomic_write_text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "data" / "loadcell.csv"))
    parser.add_argument("--seed", type=int, default=SyntheticSpec().seed)
    args = parser.parse_args()
    text, truth = generate(replace(SyntheticSpec(), seed=args.seed))
    atomic_write_text(args.out, text)
    print(f"wrote {args.out}: {len(truth)} replicates (SYNTHETIC)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
