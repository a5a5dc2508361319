"""How far `calibrate` moves when the machine's maths library rounds differently.

    .venv/bin/python benchmarks/accuracy_machines.py [--runs 16]

Another machine (another libm, BLAS or SIMD width) gives exp, cos, sin, log, sqrt and power
results that differ from this one's in the last bit for some inputs. This stands in for it: the
calibration modules' numpy calls of those functions return, at random, the next float up or down
(an ulp) for about half of their elements. Each run fits the shipped `data/loadcell.csv` and
`data/ringdown.csv` like `fin-designer calibrate data/loadcell.csv` (nothing is written) and
prints the largest relative change of any float of the calibration file against an unperturbed
fit, with its key, and whether `calibrate` would keep the file
(:func:`fin_designer.fileio.first_difference` within its 1e-9). docs/calibration.md quotes it.
"""

from __future__ import annotations

import argparse
import tomllib
import types

import numpy as np

import fin_designer.calibration.beam as beam
import fin_designer.calibration.curves as curves
import fin_designer.calibration.loadcell as loadcell
import fin_designer.calibration.ringdown as ringdown
from fin_designer import paths
from fin_designer.calibration.model import calibration_to_toml_dict
from fin_designer.calibration.run import calibrate_file
from fin_designer.fileio import first_difference, toml_text

MODULES = (beam, curves, loadcell, ringdown)
FUNCTIONS = ("exp", "cos", "sin", "log", "sqrt", "power", "cbrt")


def _file_values() -> dict:
    res = calibrate_file(paths.project_root() / "data" / "loadcell.csv", write=False, today="2000-01-01")
    return tomllib.loads(toml_text(calibration_to_toml_dict(res.calibration)))


def _changes(a, b, key=""):
    if isinstance(a, dict):
        for k in a:
            yield from _changes(a[k], b[k], f"{key}.{k}" if key else k)
    elif isinstance(a, list):
        for i, (x, y) in enumerate(zip(a, b)):
            yield from _changes(x, y, f"{key}[{i}]")
    elif type(a) is float and a != 0:
        yield abs(a - b) / abs(a), key


def _off_by_an_ulp(rng):
    def wrap(f):
        def g(*args, **kw):
            y = f(*args, **kw)
            if isinstance(y, np.ndarray) and y.dtype == float:
                return np.where(rng.random(y.shape) < 0.5, np.nextafter(y, np.inf), np.nextafter(y, -np.inf))
            return y
        return g

    fake = types.SimpleNamespace(**{n: getattr(np, n) for n in dir(np) if not n.startswith("__")})
    for n in FUNCTIONS:
        setattr(fake, n, wrap(getattr(np, n)))
    return fake


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=16)
    args = ap.parse_args()
    ref = _file_values()
    worst_all = 0.0
    for seed in range(args.runs):
        fake = _off_by_an_ulp(np.random.default_rng(seed))
        for m in MODULES:
            m.np = fake
        try:
            new = _file_values()
        finally:
            for m in MODULES:
                m.np = np
        worst, key = max(_changes(ref, new))
        worst_all = max(worst_all, worst)
        kept = first_difference(ref, new) is None
        print(f"run {seed:2d}: largest relative change {worst:.1e} ({key}); {'kept' if kept else 'REWRITTEN'}")
    print(f"largest over {args.runs} runs: {worst_all:.1e} (calibrate keeps the file within 1e-9)")


if __name__ == "__main__":
    main()
