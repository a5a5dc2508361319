"""`fin-designer simulate`: swim one design (flags or a named solution) or a CSV table of designs."""

from __future__ import annotations

import sys

from fin_designer.cli._common import (GENE_AT_MOST, GENE_FLAGS, add_gene_flags, add_json, add_robot, add_solutions,
                                      gene_value, number, number_list, path, print_json, segment_values, whole)
from fin_designer.errors import InputError

NAME = "simulate"
ORDER = 20
HELP = "swim a fin design (Lighthill/Wang model) and report speed, efficiency and power"
DESCRIPTION = (
    "Simulate the robotic fish from rest for 10 s with the given caudal fin and report the speed, "
    "efficiency and the servo's shaft power over the final 5 s (docs/model.md; the fin's rate of working and "
    "Froude efficiency are reported too). Give the six genes as flags, "
    "or --solution NAME from a solutions file, or a CSV table with --designs IN.csv --out OUT.csv "
    "(columns amplitude_rad, frequency_Hz, length_cm, height_cm, modulus_GPa, damping_ratio; graded fins add "
    "modulus_2_GPa..modulus_N_GPa, damping_ratio_2..damping_ratio_N, planforms height_2_cm..height_N_cm; or a "
    "study's front.csv, in SI). A graded fin, whose core changes along "
    "its length, is one flag of N comma-separated values root first: --segment-modulus and/or "
    "--segment-damping (docs/model.md, Graded fins); a planform, whose height changes along it, is "
    "--segment-height (docs/model.md, Planforms)."
)

#: the per-segment flags: (dest, the gene whose single-value flag each list replaces)
_SEGMENT_FLAGS = (("segment_modulus", "modulus_Pa"), ("segment_damping", "damping_ratio"), ("segment_height", "height_m"))


def add_arguments(parser):
    add_gene_flags(parser.add_argument_group("one design by its genes"))
    graded = parser.add_argument_group(
        "a graded fin (core changing along the fin, docs/model.md 'Graded fins')",
        "One value per segment of the robot (N = [fin] segments, 5 in the shipped profile), root first, "
        "comma-separated. Each list replaces its single-value flag: --modulus / --damping may then be "
        "left out, and if given must equal the list's first value (segment 1). A list given alone leaves "
        "the other quantity uniform (its single-value flag for every segment).")
    graded.add_argument("--segment-modulus", type=number_list("positive", GENE_AT_MOST["modulus"]),
                        metavar="GPA,...", help="Young's modulus E_1..E_N of each segment, GPa")
    graded.add_argument("--segment-damping", type=number_list("nonnegative", GENE_AT_MOST["damping"]),
                        metavar="RATIO,...", help="joint damping ratio zeta_1..zeta_N of each segment")
    planform = parser.add_argument_group(
        "a planform (a height changing along the fin, docs/model.md 'Planforms')",
        "One height per segment, root first, comma-separated, like --segment-modulus; --height may then "
        "be left out, and if given must equal the first value. Swims with --reference too.")
    planform.add_argument("--segment-height", type=number_list("positive", GENE_AT_MOST["height"]),
                          metavar="CM,...", help="height d_1..d_N of each segment, cm")
    named = parser.add_argument_group("or a named solution")
    named.add_argument("--solution", metavar="NAME", help="a design by name (e.g. Fin2) from the solutions file")
    add_solutions(named)
    tab = parser.add_argument_group("or a table of designs")
    tab.add_argument("--designs", type=path, metavar="IN.csv",
                     help="CSV of designs in user units (or SI, as front.csv), one a row")
    tab.add_argument("--out", type=path, metavar="OUT.csv", help="CSV to write: the input columns plus results in SI "
                     "(default: print to stdout)")
    add_robot(parser)
    parser.add_argument("--duration", type=number("positive", at_most=600.0, unit="s"), default=10.0, metavar="S",
                        help="simulated time from rest, s (default 10, at most 600)")
    parser.add_argument("--window", type=number("positive", at_most=600.0, unit="s"), default=5.0, metavar="S",
                        help="final window the metrics average over, s (default 5, at least 0.2)")
    parser.add_argument("--reference", action="store_true",
                        help="use the slow scipy Radau reference integrator instead of the fast path")
    parser.add_argument("--plot", type=path, metavar="FILE.png", help="draw trajectory, heading, joint angles and power vs time")
    parser.add_argument("--robustness", type=whole(100_000), default=0, metavar="N",
                        help="also swim N deterministic samples of the tolerances (printer, calibration, robot "
                             "profile; docs/robustness.md) and report the invalid fraction and the median and "
                             "10th percentile of speed, efficiency and power (a --designs table: robust_* columns "
                             "for every row)")
    add_json(parser, "print one JSON object (SI units, full parameter set)")


def _given(args) -> list[str]:
    """The gene and per-segment flags given."""
    flags = [flag for flag, *_ in GENE_FLAGS.values()] + ["--" + dest.replace("_", "-") for dest, _ in _SEGMENT_FLAGS]
    return [f for f in flags if getattr(args, f[2:].replace("-", "_")) is not None]


def _design(args, n_segments: int):
    """(the design the flags give, the solutions file it was read from or None)."""
    from fin_designer.design import DISPLAY_UNITS, FinDesign
    from fin_designer.genome import FAMILIES, families_of

    if args.solution:
        if _given(args):
            raise InputError(f"--solution and {', '.join(_given(args))} were both given; use one or the other")
        from fin_designer.optimize.solutions import load_solutions

        sols = load_solutions(args.solutions)
        return sols.get(args.solution).design, sols
    # the per-segment flags given, checked, by gene (display units)
    lists = {gene: v for dest, gene in _SEGMENT_FLAGS if (v := segment_values(args, dest, gene, n_segments)) is not None}
    missing = [flag for gene, (flag, *_) in GENE_FLAGS.items() if gene_value(args, gene) is None]
    if missing:
        raise InputError(f"missing {', '.join(missing)}; give all six genes (--segment-modulus / "
                         "--segment-damping may stand for --modulus / --damping), or --solution NAME, "
                         "or --designs IN.csv")
    genes = {gene: DISPLAY_UNITS[gene].si(gene_value(args, gene)) for gene in GENE_FLAGS}
    per_segment = {}
    for f in families_of([f for f in FAMILIES if f.gene in lists]):  # a graded core's list brings its other family
        values = lists.get(f.gene, (gene_value(args, f.gene),) * n_segments)
        per_segment[f.gene] = tuple(DISPLAY_UNITS[f.gene].si(v) for v in values)
    return FinDesign(**genes, per_segment=per_segment), None


def run(args) -> int:
    from fin_designer.robot import load_robot
    from fin_designer.simulate import SwimSettings

    if args.plot and not args.plot.lower().endswith(".png"):
        raise InputError(f"--plot {args.plot}: the plot file must end in .png")
    robot = load_robot(args.robot)
    settings = SwimSettings(duration_s=args.duration, window_s=args.window)
    if args.designs:
        return _run_table(args, robot, settings)
    if args.out:
        raise InputError("--out is for --designs tables; use --json or --plot for one design")
    from fin_designer.simulate import swim

    design, sols = _design(args, robot.n_segments)
    if sols is not None and not args.json:  # first line: whose fin this is
        print(sols.banner(), flush=True)
    _warn(design.to_genes(), design.layout)
    if args.robustness and args.reference:
        raise InputError("--robustness runs on the fast path; drop --reference")
    inputs = (args.robot, args.solutions)
    if args.plot:  # before the swim: a refused plot path costs nothing
        from fin_designer.simulate.plot import check_plot

        check_plot(args.plot, inputs=inputs, force=args.force)
    if args.plot and args.robustness:  # both kernels: one compile, one line
        from fin_designer.simulate import warm

        warm("scalar", "batch")
    result = swim(design, robot, settings, series=bool(args.plot),
                  method="reference" if args.reference else "fast")
    if args.plot:
        from fin_designer.simulate.plot import plot_swim

        plot_swim(result, args.plot, inputs=inputs, force=args.force)
    extra = result.feasibility()
    rob_lines = []
    if args.robustness:
        from fin_designer.optimize.damping import default_or_given_calibration
        from fin_designer.robustness import robustness, summary_lines, tolerances_for

        cal = default_or_given_calibration()
        rob = robustness(design, robot, samples=int(args.robustness), calibration=cal, settings=settings)
        extra = extra | {"robustness": rob.as_dict()}
        rob_lines = summary_lines(rob, tolerances_for(robot, None, cal))
    if args.json:
        named = {} if sols is None else {"solution": args.solution, "solutions": str(sols.path),
                                         "solutions_why": sols.why}
        print_json(named | result.to_dict(series=False) | extra | ({"plot": args.plot} if args.plot else {}))
        return 0
    print(result.summary(extra))
    for line in rob_lines:
        print(line)
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _run_table(args, robot, settings) -> int:
    if _given(args) or args.solution or args.reference or args.plot:
        raise InputError("--designs runs a table with the fast path; drop the gene flags (graded columns go in "
                         "the table), --solution, --reference and --plot")
    from fin_designer.design_table import read_designs, simulate_table
    from fin_designer.optimize.damping import default_or_given_calibration

    _, _, genes, layout = read_designs(args.designs)
    _warn(genes, layout, table=True)
    # every row at N tolerance samples: robust_* columns, as --robustness gives one design
    cal = default_or_given_calibration() if args.robustness else None
    text, n, n_valid, n_feasible = simulate_table(args.designs, args.out, robot=robot, settings=settings,
                                                  inputs=(args.robot,), force=args.force,
                                                  robustness_samples=int(args.robustness), calibration=cal)
    if args.json:
        print_json({"designs": n, "valid": n_valid, "feasible": n_feasible, "out": args.out,
                    "robustness_samples": int(args.robustness),
                    "robot": robot.as_dict(), "settings": settings.as_dict()})
    elif args.out:
        rob = f", each at {args.robustness} tolerance samples (robust_* columns)" if args.robustness else ""
        print(f"simulated {n} designs ({n_valid} valid, {n_feasible} feasible){rob}; wrote {args.out}")
    else:
        print(text, end="")
    return 0


def _warn(genes, layout, table: bool = False) -> None:
    """Warn (stderr) about designs outside the genome, not slender or not printable (by the default
    calibration, when there is one): every problem of one design, or of a table one line per kind of
    problem, naming the first few designs."""
    from fin_designer import paths
    from fin_designer.checks import design_problems, table_problems
    from fin_designer.optimize.damping import default_or_given_calibration

    try:
        cal = default_or_given_calibration()
    except Exception:  # a broken calibration is calibrate's and export's business, not simulate's
        cal = None
    printable = (None,) if cal is None else (cal.printable_range_Pa, str(paths.default_calibration_path()))
    for line in table_problems(genes, *printable, layout=layout) if table else design_problems(genes, *printable, layout=layout):
        print(f"fin-designer: warning: {line}", file=sys.stderr)
