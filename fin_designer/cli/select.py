"""`fin-designer select`: name Fin1..FinN along a study's front and write a solutions file."""

from __future__ import annotations

from fin_designer.cli._common import count, number, print_json, table

NAME = "select"
ORDER = 32
HELP = "name Fin1..FinN spread along a study's front (Fin1 fastest) and write a solutions file"
DESCRIPTION = (
    "Pick N designs evenly spaced in arc length along the normalised combined front (both ends included; "
    "Fin1 the fastest, FinN the most efficient) and write them with their predicted speed, efficiency and "
    "power to a solutions file (default STUDY/solutions.toml) that simulate/export --solution read."
)


def add_arguments(parser):
    parser.add_argument("study", metavar="STUDY", help="study directory written by `fin-designer optimize`")
    parser.add_argument("--count", type=count, default=4, metavar="N", help="how many designs to name (default 4)")
    parser.add_argument("--min-speed", type=number("nonnegative"), metavar="CM_S",
                        help="only the part of the front at least this fast, cm/s (default: the whole front)")
    parser.add_argument("--out", metavar="FILE", help="solutions file to write (default STUDY/solutions.toml)")
    parser.add_argument("--json", action="store_true", help="print the solutions as JSON (SI units)")


def run(args) -> int:
    from fin_designer.optimize.select import select_solutions

    min_speed = None if args.min_speed is None else args.min_speed / 100
    sols, path = select_solutions(args.study, count=args.count, out=args.out, min_speed_m_s=min_speed)
    if args.json:
        print_json({"path": str(path), "solutions": [{"name": s.name, **s.design.as_dict(), "predicted": s.predicted}
                                                     for s in sols.solutions]})
        return 0
    rows = [{"name": s.name, **s.design.display(), "speed_cm_s": s.predicted.get("speed_m_s", float("nan")) * 100,
             "efficiency": s.predicted.get("efficiency"), "power_mW": s.predicted.get("power_W", float("nan")) * 1e3}
            for s in sols.solutions]
    print(table(rows, [("name", "name", "s"), ("speed_cm_s", "speed cm/s", ".3f"), ("efficiency", "eff", ".3f"),
                       ("power_mW", "P mW", ".3f"), ("amplitude_rad", "A rad", ".3f"), ("frequency_Hz", "F Hz", ".3f"),
                       ("length_cm", "L cm", ".2f"), ("height_cm", "d cm", ".2f"), ("modulus_GPa", "E GPa", ".3f"),
                       ("damping_ratio", "zeta", ".3f")]))
    print(f"wrote {path}")
    return 0
