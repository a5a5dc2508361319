"""`fin-designer select`: name Fin1..FinN along a study's front and write a solutions file."""

from __future__ import annotations

from fin_designer.cli._common import (add_calibration, add_json, add_min_speed, again_lines, count, number, path,
                                      print_json, table, whole)
from fin_designer.simulate.evaluate import shown
from fin_designer.optimize.solutions import DEFAULT_MIN_SPEED_M_S, DEFAULT_SEPARATION, DEFAULT_TOLERANCE

NAME = "select"
ORDER = 32
HELP = "name Fin1..FinN spread along a study's front (Fin1 fastest) and write a solutions file"
DESCRIPTION = (
    "Name N fins that differ as printed parts (length, height or modulus at least --separation apart), "
    "taken from the combined front or, where the front holds fewer distinct parts, from the study's "
    "feasible designs within --tolerance of it; spread along the front, Fin1 the fastest. Writes them with "
    "their predicted speed, efficiency, power, the study's objectives and distance from the front to a solutions file (default "
    "STUDY/solutions.toml) that simulate/export --solution read, and says so when fewer distinct parts exist."
)


def add_arguments(parser):
    parser.add_argument("study", type=path, metavar="STUDY", help="study directory written by `fin-designer optimize`")
    parser.add_argument("--count", type=count(10_000), default=4, metavar="N", help="how many designs to name (default 4)")
    add_min_speed(parser, shown("speed_m_s", DEFAULT_MIN_SPEED_M_S), "only designs at least this fast, cm/s (default "
                  f"{shown('speed_m_s', DEFAULT_MIN_SPEED_M_S):g}, as the pipeline; 0 = all)")
    parser.add_argument("--separation", type=number("nonnegative", at_most=1000.0, unit="%"), default=DEFAULT_SEPARATION * 100, metavar="PCT",
                        help=f"least difference between two fins in length, height or modulus, percent "
                             f"(default {DEFAULT_SEPARATION * 100:g})")
    parser.add_argument("--tolerance", type=number("nonnegative", at_most=1000.0, unit="%"), default=DEFAULT_TOLERANCE * 100, metavar="PCT",
                        help=f"largest distance from the front of a fin taken from near it, percent in each "
                             f"objective (default {DEFAULT_TOLERANCE * 100:g}; 0 = the front only)")
    add_calibration(parser, "for a continuous-E study: predict each fin's printed part (nearest allowed core of this "
                    "calibration, its E and damping; default calibration/calibration.toml when present). A "
                    "printable-cores study's designs are printed parts already",
                    "name the designs as the study evaluated them")
    parser.add_argument("--robust-samples", type=whole(100_000), default=100, metavar="N",
                        help="tolerance samples per candidate for the robustness rule (default 100; 0 = name fins "
                             "without checking their robustness)")
    parser.add_argument("--robust-speed-drop", type=number("nonnegative", at_most=100.0, unit="%"), default=10, metavar="PCT",
                        help="largest drop of a fin's 10th percentile speed below its prediction, percent "
                             "(default 10); a fin with any invalid sample is always skipped")
    parser.add_argument("--out", type=path, metavar="FILE", help="solutions file to write (default STUDY/solutions.toml)")
    add_json(parser, "print the solutions as JSON (SI units)")


def run(args) -> int:
    from fin_designer.errors import InputError
    from fin_designer.optimize.robust_select import RobustCheck, robustness_columns, skipped_lines
    from fin_designer.optimize.select import select_solutions
    from fin_designer.robustness import RobustRule

    if not args.separation < 200:  # in the flag's unit, percent (the library takes a fraction)
        raise InputError(f"--separation {args.separation:g} is a percentage and must be below 200 (two parts' "
                         "relative difference |a - b| / mean(a, b) never reaches 200 %); e.g. --separation 10")
    if not args.tolerance < 100:
        raise InputError(f"--tolerance {args.tolerance:g} is a percentage and must be below 100; e.g. --tolerance 5")
    if args.robust_speed_drop >= 100:
        raise InputError(f"--robust-speed-drop {args.robust_speed_drop:g} must be below 100 percent")
    robust = RobustCheck(RobustRule(0.0, args.robust_speed_drop / 100), int(args.robust_samples)) \
        if args.robust_samples else False
    sols, path, report = select_solutions(args.study, count=args.count, out=args.out, min_speed_m_s=args.min_speed or None,
                                          separation=args.separation / 100, tolerance=args.tolerance / 100,
                                          calibration=args.calibration,
                                          robust=robust, force=args.force)
    if args.json:
        print_json({"path": str(path), "selection": report,
                    "solutions": [{"name": s.name, **s.design.as_dict(), "predicted": s.predicted, "part": s.part.as_dict(),
                                   "robustness": s.robustness}
                                  for s in sols.solutions]})
        return 0
    from fin_designer.design import DISPLAY_UNITS, GENE_NAMES
    from fin_designer.optimize.problem import objectives_of
    from fin_designer.simulate.evaluate import METRIC_DISPLAY

    metrics = ["speed_m_s", "efficiency", "power_W"]
    metrics += [o.field for o in objectives_of(report["objectives"]) if o.field not in metrics]
    columns = [("name", "name", "s")]
    for m in metrics:
        name, factor, unit = METRIC_DISPLAY[m]
        columns.append((m, f"{name} {unit}".strip(), ".4g" if m == "cost_of_transport" else ".3f"))
    columns += [(DISPLAY_UNITS[g].column, f"{DISPLAY_UNITS[g].symbol} {DISPLAY_UNITS[g].unit}".strip(), ".3f")
                for g in GENE_NAMES]
    columns.append(("core", "core layers", "s"))
    columns.append(("front_pct", "from front %", ".2f"))
    checked = "robust_rule" in report
    if checked:
        columns += [("invalid_pct", "invalid %", ".0f"), ("speed_p10_cm_s", "p10 cm/s", ".3f")]
    rows = []
    for s in sols.solutions:
        row = {"name": s.name, **s.design.display(), "core": _core_text(s.part), "front_pct": s.predicted.get("front_distance", float("nan")) * 100}
        row.update({m: s.predicted.get(m, float("nan")) * METRIC_DISPLAY[m][1] for m in metrics})
        row.update(robustness_columns(s))
        rows.append(row)
    for line in skipped_lines(report):
        print(line)
    print(table(rows, columns))
    print(f"predicted: {report['prediction']}")
    if checked:
        print(f"every fin is {report['robust_rule']} over {report['robust_samples']} tolerance samples; "
              f"{len(report['skipped'])} candidate(s) skipped")
    elif robust:
        print("note: robustness not checked: the study's evaluator is not the swimming model")
    if "note" in report:
        print(f"note: {report['note']}; lower --separation, raise --tolerance or ask for fewer")
    print(f"wrote {path}")
    print("simulate or export them (plain `--solution NAME` reads this file too, until another select or pipeline):")
    for line in again_lines(path, sols.solutions[0].name):
        print(f"  {line}")
    return 0


def _core_text(part) -> str:
    """The printed core: its layers, or a graded fin's root-to-tip layers (e.g. ``17>33``)."""
    seg = part.segment_core_layers
    if seg:
        return f"{seg[0]}>{seg[-1]}"
    return "-" if part.core_layers is None else str(part.core_layers)
