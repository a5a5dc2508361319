#!/usr/bin/env python
"""The numbers behind the graded fin's centred steps (docs/fabrication.md, "Graded fins").

For every core the calibration allows, compares the two ways a stepped core can sit in the
laminate: centred (equal skins, an odd core's extra layer at the bottom, as the uniform fin) and
one-sided (the bottom skin at the printer's minimum everywhere, the core's bottom face flat). For
each it prints the skins, the modulus correction against the symmetric law the calibration is
fitted with (``laminate.asymmetry_correction``, scripts/laminate.py) and the free curl a
stated skin/core shrinkage mismatch gives, with the rise over one segment of the fin.

    .venv/bin/python scripts/graded_steps.py
    .venv/bin/python scripts/graded_steps.py --mismatch 0.05 --segment-mm 26 --printer j750 --calibration cal.toml
"""

from __future__ import annotations

import argparse
import sys

from fin_designer.calibration import load_calibration
from fin_designer.errors import FinDesignerError
from fin_designer.materials import load_printer

import laminate  # scripts/, beside this script


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mismatch", type=float, default=0.01, help="skin minus core linear shrinkage (0.01 = 1 %%)")
    ap.add_argument("--segment-mm", type=float, default=26.0, help="segment length l = L / N, mm (130 mm / 5)")
    ap.add_argument("--printer", default=None, help="printer name (default: the calibration's)")
    ap.add_argument("--calibration", default=None, help="calibration file (default: the shipped one)")
    args = ap.parse_args(argv)
    try:
        cal = load_calibration(args.calibration)
        printer = load_printer(args.printer or cal.printer or "connex350")
        cores = cal.allowed_cores(printer)
    except FinDesignerError as exc:
        print(f"graded_steps: {exc}", file=sys.stderr)
        return 2
    es, ec = cal.params["E_skin_Pa"], cal.params["E_core_Pa"]
    p, total = cal.layer_pitch_m, cal.total_layers()
    smin = printer.min_skin_layers
    l_m = args.segment_mm / 1e3
    print(f"{cal.source_path or 'calibration'}: E_s {es / 1e6:.3g} MPa, E_c {ec / 1e9:.3g} GPa, {total} layers of "
          f"{p * 1e6:.3g} um; skin/core shrinkage mismatch {args.mismatch:.1%}; rise over a {args.segment_mm:g} mm "
          "segment = kappa l^2 / 2")
    print(f"{'core':>4} | {'centred skins':>13} {'dE/E':>9} {'kappa 1/m':>10} {'rise um':>8} | "
          f"{'one-sided skins':>15} {'dE/E':>9} {'kappa 1/m':>10} {'rise um':>8}")
    worst = [0.0, 0.0]
    for c in cores:
        n = c.layers
        rows = []
        for bottom in (c.skin_layers_bottom, smin):
            a, t, b = bottom * p, n * p, (total - n - bottom) * p
            de = laminate.asymmetry_correction(a, t, b, es, ec)
            k = laminate.mismatch_curvature_1_m(a, t, b, es, ec, args.mismatch)
            rows.append((f"{bottom}+{total - n - bottom}", de, k, abs(k) * l_m**2 / 2 * 1e6))
        worst = [max(worst[0], abs(rows[0][2])), max(worst[1], abs(rows[1][2]))]
        print(f"{n:>4} | " + " | ".join(f"{s:>{w}} {de:>9.2e} {k:>10.4f} {r:>8.2f}"
                                         for (s, de, k, r), w in zip(rows, (13, 15))))
    print(f"largest |kappa|: centred {worst[0]:.4f} 1/m, one-sided {worst[1]:.4f} 1/m "
          f"({worst[1] / worst[0]:.0f} x)" if worst[0] else "")
    return 0


if __name__ == "__main__":
    sys.exit(main())
