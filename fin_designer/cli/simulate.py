"""`fin-designer simulate`: swim one design (flags or a named solution) or a CSV table of designs."""

from __future__ import annotations

import math
import sys

from fin_designer.cli._common import GENE_AT_MOST, add_force, number, path, print_json, whole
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

#: gene -> (flag, what it is); the unit, the conversion to SI and the genome's range in the help come
#: from fin_designer.design (DISPLAY_UNITS, GENE_LOWER/GENE_UPPER).
_GENE_TEXT = {
    "amplitude_rad": ("--amplitude", "servo amplitude A"),
    "frequency_Hz": ("--frequency", "servo frequency F"),
    "length_m": ("--length", "fin length L"),
    "height_m": ("--height", "fin height d"),
    "modulus_Pa": ("--modulus", "fin Young's modulus E"),
    "damping_ratio": ("--damping", "joint damping ratio zeta, fraction of critical"),
}


def _gene_flags():
    """(flag, dest, metavar, help, conversion to SI), one per gene in GENE_NAMES order."""
    from fin_designer.design import DISPLAY_UNITS, GENE_NAMES, gene_range_text

    out = []
    for gene in GENE_NAMES:
        flag, what = _GENE_TEXT[gene]
        u = DISPLAY_UNITS[gene]
        unit = f", {u.unit}" if u.unit else ""
        out.append((flag, flag[2:], (u.unit or "RATIO").upper(), f"{what}{unit} (genome {gene_range_text(gene)})",
                    u.si))
    return tuple(out)


_GENE_FLAGS = _gene_flags()


def add_arguments(parser):
    genes = parser.add_argument_group("one design by its genes")
    for flag, dest, metavar, text, _ in _gene_flags():  # built now: the help shows the bounds as they are
        kind = "any" if dest == "amplitude" else "nonnegative" if dest == "damping" else "positive"
        genes.add_argument(flag, dest=dest, type=number(kind, at_most=GENE_AT_MOST[dest]), metavar=metavar, help=text)
    graded = parser.add_argument_group(
        "a graded fin (core changing along the fin, docs/model.md 'Graded fins')",
        "One value per segment of the robot (N = [fin] segments, 5 in the shipped profile), root first, "
        "comma-separated. Each list replaces its single-value flag: --modulus / --damping may then be "
        "left out, and if given must equal the list's first value (segment 1). A list given alone leaves "
        "the other quantity uniform (its single-value flag for every segment).")
    graded.add_argument("--segment-modulus", dest="segment_modulus", type=_number_list("positive", GENE_AT_MOST["modulus"]),
                        metavar="GPA,...", help="Young's modulus E_1..E_N of each segment, GPa")
    graded.add_argument("--segment-damping", dest="segment_damping", type=_number_list("nonnegative", GENE_AT_MOST["damping"]),
                        metavar="RATIO,...", help="joint damping ratio zeta_1..zeta_N of each segment")
    planform = parser.add_argument_group(
        "a planform (a height changing along the fin, docs/model.md 'Planforms')",
        "One height per segment, root first, comma-separated, like --segment-modulus; --height may then "
        "be left out, and if given must equal the first value. Swims with --reference too.")
    planform.add_argument("--segment-height", dest="segment_height", type=_number_list("positive", GENE_AT_MOST["height"]),
                          metavar="CM,...", help="height d_1..d_N of each segment, cm")
    named = parser.add_argument_group("or a named solution")
    named.add_argument("--solution", metavar="NAME", help="a design by name (e.g. Fin2) from the solutions file")
    named.add_argument("--solutions", type=path, metavar="FILE",
                       help="solutions file (default: the one `select` or `pipeline` wrote last in this project, "
                            "else studies/paper/solutions.toml; the first line of output names it)")
    tab = parser.add_argument_group("or a table of designs")
    tab.add_argument("--designs", type=path, metavar="IN.csv",
                     help="CSV of designs in user units (or SI, as front.csv), one a row")
    tab.add_argument("--out", type=path, metavar="OUT.csv", help="CSV to write: the input columns plus results in SI "
                     "(default: print to stdout)")
    parser.add_argument("--robot", type=path, metavar="FILE", help="robot profile TOML (default profiles/robot-14cm.toml)")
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
    parser.add_argument("--json", action="store_true", help="print one JSON object (SI units, full parameter set)")
    add_force(parser)


def _number_list(kind: str, at_most: float):
    """An argparse ``type`` for comma-separated finite numbers (each as _common.number(kind))."""
    import argparse

    one = number(kind, at_most=at_most)

    def parse(text: str) -> tuple[float, ...]:
        parts = [t.strip() for t in text.split(",")]
        if not all(parts):
            raise argparse.ArgumentTypeError(f"{text!r}: give comma-separated numbers, e.g. 0.3,0.25,0.2")
        return tuple(one(t) for t in parts)

    parse.bounds = one.bounds
    return parse


_SEGMENT_FLAGS = (("segment_modulus", "--segment-modulus", "modulus", "--modulus"),
                  ("segment_damping", "--segment-damping", "damping", "--damping"),
                  ("segment_height", "--segment-height", "height", "--height"))


def _segment_lists(args, n_segments: int) -> dict[str, tuple[float, ...]]:
    """The graded flags given, checked: N values each, the first agreeing with its single flag;
    fills the single flag from the list when it was left out. Keys: modulus, damping (display units)."""
    out = {}
    for dest, flag, single, single_flag in _SEGMENT_FLAGS:
        values = getattr(args, dest, None)
        if values is None:
            continue
        if len(values) != n_segments:
            raise InputError(f"{flag} has {len(values)} values; the robot has {n_segments} segments "
                             "(one value per segment, root first)")
        if getattr(args, single) is None:
            setattr(args, single, values[0])
        elif getattr(args, single) != values[0]:
            raise InputError(f"{single_flag} {getattr(args, single):g} and {flag}'s first value {values[0]:g} "
                             f"disagree; segment 1 is {flag}'s first value (leave {single_flag} out or make "
                             "them equal)")
        out[single] = values
    return out


def _design(args, n_segments: int):
    from fin_designer.design import DISPLAY_UNITS, FinDesign

    given = [f for f, dest, *_ in _GENE_FLAGS if getattr(args, dest) is not None]
    given += [flag for dest, flag, *_ in _SEGMENT_FLAGS if getattr(args, dest, None) is not None]
    if args.solution:
        if given:
            raise InputError(f"--solution and {', '.join(given)} were both given; use one or the other")
        from fin_designer.optimize.solutions import load_solutions

        sols = load_solutions(args.solutions)
        return sols.get(args.solution).design, sols
    lists = _segment_lists(args, n_segments)
    if any(getattr(args, dest) is None for _, dest, *_ in _GENE_FLAGS):
        missing = [f for f, dest, *_ in _GENE_FLAGS if getattr(args, dest) is None]
        raise InputError(f"missing {', '.join(missing)}; give all six genes (--segment-modulus / "
                         "--segment-damping may stand for --modulus / --damping), or --solution NAME, "
                         "or --designs IN.csv")
    genes = [to_si(getattr(args, dest)) for _, dest, _, _, to_si in _GENE_FLAGS]
    per_segment = {}
    if "modulus" in lists or "damping" in lists:
        e_si = DISPLAY_UNITS["modulus_Pa"].si
        per_segment["modulus_Pa"] = tuple(e_si(v) for v in lists.get("modulus", (args.modulus,) * n_segments))
        per_segment["damping_ratio"] = tuple(float(v) for v in lists.get("damping", (args.damping,) * n_segments))
    if "height" in lists:
        per_segment["height_m"] = tuple(DISPLAY_UNITS["height_m"].si(v) for v in lists["height"])
    return FinDesign(*genes, per_segment=per_segment), None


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
    inputs = (args.robot, args.solutions)
    if args.plot:  # before the swim: a refused plot path costs nothing
        from fin_designer.simulate.plot import check_plot

        check_plot(args.plot, inputs=inputs, force=args.force)
    if args.plot and args.robustness and not args.reference:  # both kernels: one compile, one line
        from fin_designer.simulate import warm

        warm("scalar", "batch")
    result = swim(design, robot, settings, series=bool(args.plot),
                  method="reference" if args.reference else "fast")
    if args.plot:
        from fin_designer.simulate.plot import plot_swim

        plot_swim(result, args.plot, inputs=inputs, force=args.force)
    extra = _feasibility(result)
    rob_lines = []
    if args.robustness:
        if args.reference:
            raise InputError("--robustness runs on the fast path; drop --reference")
        from fin_designer.optimize.robust_select import _default_calibration
        from fin_designer.robustness import robustness, summary_lines, tolerances_for

        cal = _default_calibration()
        rob = robustness(design, robot, samples=int(args.robustness), calibration=cal, settings=settings)
        extra = extra | {"robustness": rob.as_dict()}
        rob_lines = summary_lines(rob, tolerances_for(robot, None, cal))
    if args.json:
        named = {} if sols is None else {"solution": args.solution, "solutions": str(sols.path),
                                         "solutions_why": sols.why}
        print_json(named | result.to_dict(series=False) | extra | ({"plot": args.plot} if args.plot else {}))
        return 0
    print(_summary(result, extra))
    for line in rob_lines:
        print(line)
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _run_table(args, robot, settings) -> int:
    given = [f for f, dest, *_ in _GENE_FLAGS if getattr(args, dest) is not None]
    given += [flag for dest, flag, *_ in _SEGMENT_FLAGS if getattr(args, dest, None) is not None]
    if given or args.solution or args.reference or args.plot:
        raise InputError("--designs runs a table with the fast path; drop the gene flags (graded columns go in "
                         "the table), --solution, --reference and --plot")
    from fin_designer.design_table import simulate_table

    from fin_designer.design_table import read_designs

    _, _, genes, layout = read_designs(args.designs)
    _warn_table(genes, layout)
    cal = None
    if args.robustness:  # every row at N tolerance samples: robust_* columns, as --robustness gives one design
        from fin_designer.optimize.robust_select import _default_calibration

        cal = _default_calibration()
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


def _printable():
    """(printable range Pa, its file) of the default calibration, or ``None`` without one."""
    from fin_designer import paths

    path = paths.default_calibration_path()
    if not path.is_file():
        return None
    try:
        from fin_designer.calibration import load_calibration

        return load_calibration(path).printable_range_Pa, str(path)
    except Exception:  # a broken calibration is calibrate's and export's business, not simulate's
        return None


def _warn(genes, layout=None) -> None:
    """Warn (stderr) about a design outside the genome, not slender, or not printable."""
    from fin_designer.checks import design_problems

    printable = _printable()
    for line in design_problems(genes, *(printable or (None,)), layout=layout):
        print(f"fin-designer: warning: {line}", file=sys.stderr)


def _warn_table(genes, layout) -> None:
    """One warning line per kind of problem in a table (rows of genome ``layout``), naming the first few designs."""
    from fin_designer.checks import genome_problems, printable_problem, slender_problem

    printable = _printable()
    kinds = {"genes outside the genome (Table I)": lambda g: genome_problems(g, layout),
             "L < 3 d (the model's slender-fin rule, paper Eq. 3)": lambda g: slender_problem(g, layout)}
    if printable:
        kinds[f"E outside the printable range of {printable[1]}"] = lambda g: printable_problem(g, *printable, layout)
    for what, test in kinds.items():
        rows = [i + 1 for i, g in enumerate(genes) if test(g)]
        if rows:
            shown = ", ".join(map(str, rows[:5])) + (", ..." if len(rows) > 5 else "")
            print(f"fin-designer: warning: {len(rows)} design(s) with {what}: design(s) {shown}; "
                  "their results are outside what the model or the printer supports", file=sys.stderr)


def _feasibility(r) -> dict:
    """The optimiser's verdict on one swim: feasible, and the power as a fraction of the limit."""
    from fin_designer.checks import feasible, infeasibility

    limit = r.robot.max_power_W
    genes = r.design.to_genes()
    ok = bool(feasible(genes[None, :], [r.valid], [r.power_W], limit, r.design.layout)[0])
    return {"feasible": ok, "power_fraction_of_limit": r.power_W / limit,
            "infeasible_because": infeasibility(genes, r.valid, r.power_W, limit, r.failure or "", r.design.layout)}


def _summary(r, extra=None) -> str:
    from fin_designer.design import DISPLAY_UNITS

    d = r.design
    genes = ", ".join(f"{u.symbol} {u.show(getattr(d, g)):.3g}" + (f" {u.unit}" if u.unit else "")
                      for g, u in DISPLAY_UNITS.items())
    head = (f"{genes} on {r.robot.name} ({r.method} path, last {r.settings.window_s:g} s of "
            f"{r.settings.duration_s:g} s)")
    head += d.layout.segments_text(d.to_genes())  # a graded fin: every segment's E and zeta (the six genes show segment 1's)
    if not r.valid:
        return f"{head}\n  INVALID design: {r.failure}\n  largest joint angle {math.degrees(r.max_joint_angle_rad):.1f} deg"
    from fin_designer.simulate.evaluate import shown

    lines = [
        head,
        f"  speed            {shown('speed_m_s', r.speed_m_s):.3f} cm/s",
        f"  efficiency       {shown('efficiency', r.efficiency):.1f} %",
        f"  servo power      {shown('power_W', r.power_W):.3f} mW "
        f"({'signed mean: regenerative servo' if r.robot.servo_regenerative else 'mean of the positive part'}; "
        f"signed {shown('power_W', r.shaft_power_signed_W):.3f} mW; limit {shown('power_W', r.robot.max_power_W):.3g} mW)",
        f"  fin power        {shown('power_W', r.fin_power_W):.3f} mW (useful {shown('power_W', r.effective_power_W):.3f} mW, "
        f"wake {shown('power_W', r.wake_power_W):.3f} mW; Froude efficiency "
        f"{shown('efficiency', r.froude_efficiency):.1f} %)",
        f"  servo peaks      {r.peak_torque_N_m * 1e3:.3f} mN m, {r.peak_shaft_speed_rad_s:.3f} rad/s "
        f"(envelope use {r.servo_envelope_use:.2f})",
        f"  of the limit     {extra['power_fraction_of_limit'] * 100:.0f} %" if extra else "",
        (f"  feasible         {'yes' if extra['feasible'] else 'NO: ' + '; '.join(extra['infeasible_because'])}"
         if extra else ""),
        (f"  cost of transport {r.cost_of_transport:.4g} (power / (m g U), m {r.robot.body_mass_kg:g} kg)"),
        f"  thrust           {shown('thrust_N', r.thrust_N):.3f} mN",
        f"  path direction   {math.degrees(r.path_direction_rad):+.2f} deg from the start heading "
        f"(the last {r.settings.window_s:g} s' mean path, the paper's d_5to10s)",
        f"  path turn        {math.degrees(r.path_turn_rad):+.2f} deg (second half of the window against the "
        "first; 0 on a straight path)",
        f"  yaw phase        {math.degrees(r.heading_drift_rad):+.2f} deg (psi at the end minus psi at the "
        "window's start: the yaw oscillation, not a drift)",
        f"  max joint angle  {math.degrees(r.max_joint_angle_rad):.2f} deg",
    ]
    return "\n".join(line for line in lines if line)
