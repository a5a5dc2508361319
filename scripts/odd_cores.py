#!/usr/bin/env python
"""The numbers behind the odd-core decision (docs/fabrication.md, "Odd cores").

For every core the calibration allows on the printer (odd cores included), prints the two skins,
the calibrated modulus, the asymmetric correction of the modulus against the symmetric law the
calibration is fitted with, and the free curl a stated skin/core shrinkage mismatch would give;
then the gaps between neighbouring printable moduli with equal skins only and with odd cores.

    .venv/bin/python scripts/odd_cores.py
    .venv/bin/python scripts/odd_cores.py --mismatch 0.05 --length-mm 150 --printer j750 --calibration cal.toml
"""

from __future__ import annotations

import argparse
import sys

from fin_designer.calibration import load_calibration
from fin_designer.errors import FinDesignerError
from fin_designer.materials import load_printer

import laminate  # scripts/, beside this script


def _gaps(cores) -> tuple[float, float, float]:
    """(largest relative gap E_next / E - 1, the modulus it starts at in Pa, largest absolute gap in Pa).

    A target midway between two neighbours a and a (1 + r) is r/2 a from either: a relative
    snapping error of (r / 2) / (1 + r / 2)."""
    E = [c.modulus_achieved_Pa for c in cores]
    rel = max(zip((b / a - 1 for a, b in zip(E, E[1:])), E))
    return rel[0], rel[1], max(b - a for a, b in zip(E, E[1:]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calibration", default=None, help="calibration file (default: the project's)")
    ap.add_argument("--printer", default=None, help="printer name (default: the calibration's)")
    ap.add_argument("--mismatch", type=float, default=0.01,
                    help="linear shrinkage of the skins minus that of the core (default 0.01 = 1 %%)")
    ap.add_argument("--length-mm", type=float, default=150.0, help="fin length for the curl's tip rise (default 150)")
    args = ap.parse_args()
    try:
        cal = load_calibration(args.calibration)
        if cal.kind != "three-layer":
            raise FinDesignerError(f"the asymmetric correction needs E_skin and E_core: a three-layer calibration, "
                                   f"not {cal.kind!r}; use `fin-designer calibrate --model three-layer`")
        printer = load_printer(args.printer or cal.printer or "connex350")
        Es, Ec = cal.params["E_skin_Pa"], cal.params["E_core_Pa"]
        pitch, L = cal.layer_pitch_m, args.length_mm / 1e3
        cores = cal.allowed_cores(printer, odd_cores=True)
        print(f"{cal.source_path or 'calibration'}: E_skin {Es / 1e6:.4g} MPa, E_core {Ec / 1e9:.4g} GPa, "
              f"{cal.total_layers()} layers of {pitch * 1e6:.3g} um on the {printer.name}; "
              f"fit leave-one-out relative RMSE {cal.fit_quality.get('loo_relative_rmse', float('nan')):.2%}")
        print(f"curl for a skin-minus-core shrinkage mismatch of {args.mismatch:.3g}, tip rise over L = {args.length_mm:g} mm")
        print("layers  skins(bottom/top)  E_GPa    asym_correction  curvature_1/m  radius_m  tip_rise_mm")
        for c in cores:
            a, t, b = c.skin_bottom_m, c.t_inner_m, c.skin_top_m
            corr = laminate.asymmetry_correction(a, t, b, Es, Ec)
            kappa = laminate.mismatch_curvature_1_m(a, t, b, Es, Ec, args.mismatch)
            kappa = kappa if abs(kappa) > 1e-12 else 0.0  # equal skins: zero up to rounding
            radius = f"{1 / abs(kappa):8.1f}" if abs(kappa) > 1e-12 else "     inf"
            print(f"{c.layers:6d}  {c.skin_layers_bottom:7d}/{c.skin_layers_top:<9d}  {c.modulus_achieved_Pa / 1e9:.4f}"
                  f"   {corr:13.2e}  {kappa:13.4f}  {radius}  {kappa * L * L / 2 * 1e3:11.3f}")
        for label, chosen in (("equal skins only", cal.allowed_cores(printer, odd_cores=False)),
                              ("with odd cores", cores)):
            rel, at, absolute = _gaps(chosen)
            print(f"{label}: {len(chosen)} cores, largest gap {rel:.1%} (from {at / 1e9:.4f} GPa), "
                  f"largest absolute gap {absolute / 1e9:.4f} GPa; a target midway snaps {rel / 2 / (1 + rel / 2):.1%} off")
    except FinDesignerError as exc:
        print(f"odd_cores: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
