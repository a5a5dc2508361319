"""`fin-designer calibrate`: fit the printer calibration from cantilever load-cell data."""

from __future__ import annotations

import sys
from pathlib import Path

from fin_designer import paths
from fin_designer.cli._common import add_json, add_robot, number, path, print_json, table

NAME = "calibrate"
ORDER = 60
HELP = "fit modulus vs inner-layer thickness from load-cell CSV; write the printer calibration"
DESCRIPTION = (
    "Read cantilever bending tests (CSV: specimen, t_inner_mm, replicate, length_mm, width_mm, thickness_mm, "
    "displacement_mm, load_N), fit each replicate's stiffness and modulus (paper Eq. 7), fit the effective "
    "modulus vs inner-layer thickness curve (three-layer law, straight line or monotone), and write the "
    "calibration TOML that geometry and export use. No extrapolation beyond the tested t_inner range. "
    "With ring-down tests (--ringdown) it also fits the damping ratio vs t_inner and a dynamic modulus."
)


def add_arguments(parser):
    parser.add_argument("csv", type=path, metavar="CSV", help="load-cell CSV (units in the column names; mm and N)")
    parser.add_argument("--model", choices=("auto", "three-layer", "linear", "monotone"), default="auto",
                        help="curve of E vs t_inner; auto keeps the three-layer law unless another model predicts "
                             "held-out specimens clearly better (default: auto)")
    parser.add_argument("--pitch", type=number("positive", at_most=1000.0, unit="um"), metavar="UM",
                        help="layer pitch to snap t_inner to, um (default: the printer's Digital Material pitch, 30 um)")
    parser.add_argument("--printer", type=path, default=paths.DEFAULT_PRINTER, metavar="NAME",
                        help="printer file materials/NAME.toml (default: %(default)s)")
    add_robot(parser, "robot profile whose fin thickness the specimens must match")
    parser.add_argument("--out", type=path, metavar="PATH", help="calibration file to write (default: calibration/calibration.toml)")
    parser.add_argument("--plot", type=path, metavar="FILE", help="also draw Fig. 6 (specimen moduli, fitted curves; with ring-down data a second "
                             "panel of the damping ratio) to FILE (.png/.pdf/.svg)")
    ring = parser.add_mutually_exclusive_group()
    ring.add_argument("--ringdown", type=path, metavar="CSV",
                      help="also fit the damping ratio vs t_inner from cantilever ring-down tests (CSV: specimen, "
                           "t_inner_mm, replicate, length_mm, width_mm, thickness_mm, t_s, tip_displacement_mm); default: "
                           "data/ringdown.csv when CSV is the shipped data/loadcell.csv, else none")
    ring.add_argument("--no-ringdown", action="store_true", help="fit no damping, even for the shipped example")
    parser.add_argument("--damping-model", choices=("auto", "strain-energy", "linear"), default="auto",
                        help="curve of damping ratio vs t_inner; auto keeps the strain-energy law unless the straight "
                             "line predicts held-out specimens clearly better (default: auto)")
    add_json(parser, "print the result as JSON in SI units (Pa, m) instead of a table")


def run(args) -> int:
    from fin_designer.calibration.run import calibrate_file
    from fin_designer.robot import load_robot

    res = calibrate_file(args.csv, model=args.model, pitch_m=None if args.pitch is None else args.pitch * 1e-6,
                         printer=args.printer, out=args.out, plot=args.plot, robot=None if args.robot is None else load_robot(args.robot),
                         ringdown=None if args.no_ringdown else (Path(args.ringdown) if args.ringdown else "auto"), damping_model=args.damping_model,
                         force=args.force)
    for w in res.warnings:
        print(f"fin-designer: warning: {w}", file=sys.stderr)
    if args.json:
        print_json(res.as_json())
        return 0
    cal = res.calibration
    rows = [{"specimen": s.specimen, "t": s.t_inner_m * 1e3, "n": s.replicates, "E": s.E_Pa / 1e9,
             "sd": s.E_std_Pa / 1e9, "fit": cal.modulus_at(s.t_inner_m) / 1e9, "r2": s.r2_min} for s in cal.specimens]
    print(table(rows, [("specimen", "specimen", "s"), ("t", "t_inner_mm", ".3f"), ("n", "replicates", "d"),
                       ("E", "E_GPa", ".4f"), ("sd", "E_std_GPa", ".4f"), ("fit", "fit_GPa", ".4f"), ("r2", "R2_min", ".4f")]))
    print()
    cand = [{"kind": k, "rmse": f.quality["rmse_Pa"] / 1e6, "rel": f.quality["relative_rmse"] * 100,
             "loo": f.quality["loo_relative_rmse"] * 100,
             "note": ("chosen" if k == cal.kind else "") if not f.error else f.error}
            for k, f in res.candidates.items()]
    print(table(cand, [("kind", "model", "s"), ("rmse", "RMSE_MPa", ".3f"), ("rel", "rel_RMSE_%", ".1f"),
                       ("loo", "LOO_rel_RMSE_%", ".1f"), ("note", "", "s")]))
    cores = cal.allowed_cores(None)
    p = cal.params
    if cal.kind == "three-layer":
        print(f"\nmodel: three-layer, E_skin {p['E_skin_Pa'] / 1e6:.3f} MPa, E_core {p['E_core_Pa'] / 1e9:.4f} GPa, "
              f"t {cal.total_thickness_m * 1e3:.3f} mm")
    else:
        print(f"\nmodel: {cal.kind}")
    print(f"why: {res.reason}")
    c_lo, c_hi = cal.calibrated_range_Pa
    print(f"calibrated: E {c_lo / 1e9:.4f}-{c_hi / 1e9:.4f} GPa for t_inner {cal.t_inner_min_m * 1e3:.3f}-"
          f"{cal.t_inner_max_m * 1e3:.3f} mm")
    print(f"printable: E {cores[0].modulus_achieved_Pa / 1e9:.4f}-{cores[-1].modulus_achieved_Pa / 1e9:.4f} GPa, "
          f"{len(cores)} cores of {cores[0].layers}-{cores[-1].layers} layers of {cal.layer_pitch_m * 1e6:.3g} um "
          f"({', '.join(str(c.layers) for c in cores)}), skins of at least {min(c.skin_layers for c in cores)} layers")
    print(res.laminate_text())
    _print_damping(res)
    if res.written:
        print(f"kept {res.written} (unchanged)" if res.unchanged else f"wrote {res.written}")
    if res.plot_written:
        print(f"wrote {res.plot_written}")
    return 0


def _print_damping(res) -> None:
    """The ring-down part of the text summary: per specimen, static beside dynamic modulus."""
    if res.damping is None:
        print("damping: not calibrated (no ring-down data); the study keeps the damping ratio as a gene")
        return
    d = res.damping.damping
    rows = [{"specimen": s.specimen, "t": s.t_inner_m * 1e3, "n": s.records, "z": s.zeta, "sd": s.zeta_std,
             "ld": s.zeta_logdec, "fit": d.ratio_at(s.t_inner_m), "f": s.damped_frequency_Hz,
             "Ed": s.E_dynamic_Pa / 1e9, "Es": s.E_static_Pa / 1e9, "r2": s.r2_min} for s in d.specimens]
    print()
    print(table(rows, [("specimen", "specimen", "s"), ("t", "t_inner_mm", ".3f"), ("n", "records", "d"),
                       ("z", "zeta", ".4f"), ("sd", "zeta_std", ".4f"), ("ld", "zeta_logdec", ".4f"),
                       ("fit", "zeta_fit", ".4f"), ("f", "f_damped_Hz", ".3f"), ("Ed", "E_dynamic_GPa", ".4f"),
                       ("Es", "E_static_GPa", ".4f"), ("r2", "R2_min", ".5f")]))
    p = d.params
    model = (f"strain-energy, zeta_skin {p['zeta_skin']:.4f}, zeta_core {p['zeta_core']:.4f}" if d.kind == "strain-energy"
             else f"linear, zeta = {p['intercept']:.4f} + {p['slope_per_m'] * 1e-3:.4f} per mm of t_inner")
    lo, hi = d.ratio_range
    print(f"\ndamping: {model} (ring-down data {d.source_path})")
    print(f"why: {res.damping.reason}")
    print(f"damping ratio {lo:.4f}-{hi:.4f} for t_inner {d.t_inner_min_m * 1e3:.3f}-{d.t_inner_max_m * 1e3:.3f} mm")
