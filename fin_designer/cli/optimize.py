"""`fin-designer optimize`: run or resume the NSGA-II design study."""

from __future__ import annotations

from fin_designer.cli._common import MAX_WORKERS, count, number, path, print_json, scheduler, whole

NAME = "optimize"
ALIASES = ("optimise",)  # British spelling, as the docs use for the verb
ORDER = 30
HELP = "run (or --resume) the NSGA-II study (speed vs efficiency, or --objectives); results in a SQLite study store"
DESCRIPTION = (
    "Evolve fin designs (six genes, Table I bounds; with a calibration the stiffness gene is one of its printable "
    "cores, at that core's calibrated modulus and damping) with NSGA-II (SBX 0.9/eta 10, PM prob_var 0.33/eta 10) to maximise speed "
    "and efficiency (or the --objectives given) subject to 3 d <= L, power <= MAX_POWER and model validity. Replicates run in lockstep; "
    "every generation is committed to STUDY/study.sqlite, so an interrupted run continues exactly with --resume. "
    "Flags left out on --resume keep the stored values."
)


def add_arguments(parser):
    parser.add_argument("--out", required=True, type=path, metavar="DIR", help="study directory, e.g. studies/mine "
                        "(a shipped reference study, studies/paper or studies/graded, only with --force)")
    from fin_designer.optimize.objectives import DEFAULT_OBJECTIVES, OBJECTIVES
    from fin_designer.optimize.robust import MAX_ROBUST_SAMPLES
    from fin_designer.optimize.scale import PAPER_SCALE

    parser.add_argument("--population", type=count(), metavar="N",
                        help=f"designs per generation (default {PAPER_SCALE['population']})")
    parser.add_argument("--generations", type=whole(), metavar="N",
                        help=f"evolved generations after the random initial one (default {PAPER_SCALE['generations']})")
    parser.add_argument("--replicates", type=count(), metavar="N",
                        help=f"independent runs (default {PAPER_SCALE['replicates']})")
    parser.add_argument("--objectives", type=_objectives, metavar="A,B",
                        help=f"two or more of {', '.join(f'{n} ({o.sense})' for n, o in OBJECTIVES.items())}, "
                             f"comma-separated (default {','.join(DEFAULT_OBJECTIVES)}); fixed for a study")
    parser.add_argument("--seed", type=whole(), metavar="S", help="master random seed (default: random, recorded in the study)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=count(MAX_WORKERS), metavar="N", help="local worker processes (default: CPU count; 1 = in-process)")
    where.add_argument("--scheduler", type=scheduler, metavar="tcp://HOST:PORT", help="evaluate on this Dask distributed scheduler")
    parser.add_argument("--resume", action="store_true", help="continue the study in --out (it may also be extended "
                        "with a larger --generations)")
    parser.add_argument("--robot", type=path, metavar="FILE", help="robot profile TOML (default profiles/robot-14cm.toml)")
    parser.add_argument("--max-power", type=number("positive", at_most=1e7, unit="mW"), metavar="MW",
                        help="power limit MAX_POWER, mW (default: the robot profile's limits.max_power_W)")
    cal = parser.add_mutually_exclusive_group()
    cal.add_argument("--calibration", type=path, metavar="FILE", help="search this calibration's printable cores: every design "
                     "is at one allowed core's calibrated E and damping (default: calibration/calibration.toml when present)")
    cal.add_argument("--no-calibration", action="store_true", help="search E continuously over Table I's 0.1-3 GPa "
                     "(the paper's setting)")
    parser.add_argument("--stiffness", choices=("uniform", "graded"), default=None,
                        help="uniform: one core for the whole fin (the paper's; the default of a new study); "
                             "graded: root and tip cores, each segment's core on the straight line between them "
                             "(docs/study.md \"Graded fins\"; needs a calibration); fixed for a study")
    parser.add_argument("--planform", choices=("rectangle", "taper"), default=None,
                        help="rectangle: one height (the paper's; the default of a new study); taper: a root and a "
                             "tip height, each segment's on the straight line between them, with any --stiffness "
                             "(docs/study.md \"Planforms\"; L >= 3 x the largest height); fixed for a study")
    parser.add_argument("--evaluator", metavar="MODULE:FUNCTION",
                        help="evaluate designs with this function instead of the simulator "
                             "(e.g. fin_designer.optimize.testproblems:zdt1, to check the tooling)")
    parser.add_argument("--joint-margin", type=number("nonnegative", at_most=3.0, unit="rad"), default=None, metavar="RAD",
                        help="largest joint angle a design may reach, rad: the margin from the fold cliff (default "
                             "0.45, docs/study.md \"Margin from the fold cliff\"; 0 = none); a new study only")
    parser.add_argument("--robust", type=whole(MAX_ROBUST_SAMPLES), default=0, metavar="K",
                        help="evaluate each design at K tolerance samples and optimise its 10th percentile speed "
                             "and mean efficiency with every sample valid (K x the swims; docs/study.md); a new "
                             "study only")
    parser.add_argument("--force", action="store_true",
                        help="write into a shipped reference study (studies/paper, studies/graded) on purpose")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON (SI units)")


def _objectives(text: str) -> tuple[str, ...]:
    import argparse

    from fin_designer.errors import InputError
    from fin_designer.optimize.objectives import parse_objectives

    try:
        return parse_objectives(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _check_laminate(path, robot) -> None:
    """Refuse a calibration made for another laminate thickness than the robot's fin: its printable
    range would bound E for fins that cannot be built (export would refuse them all)."""
    from fin_designer import paths
    from fin_designer.errors import CalibrationError
    from fin_designer.robot import load_robot

    if path is None:
        path = paths.default_calibration_path()
        if not path.is_file():
            return
    from fin_designer.calibration import load_calibration

    cal = load_calibration(path)
    robot = robot if robot is not None else load_robot()
    h = robot.fin_thickness_m
    if abs(cal.total_thickness_m - h) > 0.5 * cal.layer_pitch_m:
        raise CalibrationError(
            f"{path} is for a {cal.total_thickness_m * 1e3:.3f} mm laminate but the robot's fin is {h * 1e3:.3f} mm "
            "thick, so its printable E range does not apply; recalibrate with specimens of the fin's thickness "
            "(check the load-cell thickness column), or pass --no-calibration")


def _settings_si(settings: dict) -> dict:
    """The study settings for --json with the unit in every key: the genome bounds by gene name
    (SI), the damping table as {modulus_Pa: [...], damping_ratio: [...]}."""
    from fin_designer.design import GENE_NAMES

    problem = dict(settings.get("problem") or {})
    for side in ("lower", "upper"):
        values = problem.get(side)
        if isinstance(values, list) and len(values) == len(GENE_NAMES):
            problem[side] = dict(zip(GENE_NAMES, values))
    table = problem.get("damping_table")
    if isinstance(table, list) and table and all(isinstance(r, (list, tuple)) and len(r) == 2 for r in table):
        problem["damping_table"] = {"modulus_Pa": [r[0] for r in table], "damping_ratio": [r[1] for r in table]}
    return {**settings, "problem": problem}


def run(args) -> int:
    from fin_designer.design import DISPLAY_UNITS, GENE_LOWER, GENE_UPPER, gene_index
    from fin_designer.optimize.problem import hypervolume_unit, objectives_of
    from fin_designer.simulate.evaluate import metric_si, shown
    from fin_designer.optimize.damping import default_or_given_calibration, study_stiffness
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.store import db_path
    from fin_designer.robot import load_robot

    E_i = gene_index("modulus_Pa")
    resuming = args.resume and db_path(args.out).exists()
    robot = None if args.robot is None else load_robot(args.robot)
    if not args.no_calibration and (args.calibration or not resuming):
        _check_laminate(args.calibration, robot)
    if args.no_calibration:  # the paper's setting: E continuous over Table I
        stiffness = {"modulus_bounds_Pa": (float(GENE_LOWER[E_i]), float(GENE_UPPER[E_i])), **study_stiffness(None)}
    elif args.calibration or not resuming:  # the printable cores of the calibration (continuous without one)
        stiffness = study_stiffness(default_or_given_calibration(args.calibration))
    else:
        stiffness = {}
    from fin_designer.optimize.margin import DEFAULT_JOINT_MARGIN_RAD

    margin = DEFAULT_JOINT_MARGIN_RAD if args.joint_margin is None else (args.joint_margin or None)
    robust = {}
    if args.robust:
        from fin_designer.robustness import tolerances_for

        cal = None if args.no_calibration else default_or_given_calibration(args.calibration)
        robust = {"robust_samples": int(args.robust),
                  "robust_tolerances": tolerances_for(robot if robot is not None else load_robot(), None, cal)}
    info = run_study(
        args.out, population=args.population, generations=args.generations, replicates=args.replicates,
        seed=args.seed, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
        robot=robot,
        max_power_W=None if args.max_power is None else metric_si("power_W", args.max_power),
        evaluate=args.evaluator, objectives=args.objectives, progress=True,
        joint_margin_rad=margin, stiffness=args.stiffness, planform=args.planform, force=args.force, **robust, **stiffness)
    s = info.settings
    objectives = objectives_of(s.problem.objectives)
    hv_unit = hypervolume_unit(s.problem.objectives)
    best = info.best or {}
    if args.json:
        print_json({"study_dir": info.study_dir, "settings": _settings_si(s.as_dict()),
                    "generations_done": info.generations_done,
                    "resumed_from": info.resumed_from, "complete": info.complete, "n_evaluated": info.n_evaluated,
                    "best_speed_m_s": info.best_speed_m_s, "best_efficiency": info.best_efficiency,
                    "best": {o.field: best.get(o.field) for o in objectives},
                    "hypervolume": info.hypervolume, "hypervolume_unit": hv_unit,
                    "executor": info.executor, "elapsed_s": info.elapsed_s,
                    "stiffness_mode": "printable_cores" if s.problem.printable else "continuous_modulus",
                    "stiffness": s.problem.stiffness.kind})
        return 0
    E, Z = DISPLAY_UNITS["modulus_Pa"], gene_index("damping_ratio")
    lo, hi = s.problem.lower[E_i], s.problem.upper[E_i]
    limit = "none" if s.problem.max_power_W is None else f"{shown('power_W', s.problem.max_power_W):.4g} mW"
    print(f"study        {info.study_dir}")
    print(f"settings     population {s.population}, generations {s.generations}, replicates {s.replicates}, seed {s.seed}")
    zlo, zhi = s.problem.lower[Z], s.problem.upper[Z]
    zeta = (f"damping from the core ({zlo:.3g}-{zhi:.3g}, calibrated)" if s.problem.damping_derived
            else f"damping {zlo:.3g}-{zhi:.3g} (searched)")
    print(f"problem      E {E.show(lo):.4g}-{E.show(hi):.4g} {E.unit}, {zeta}, MAX_POWER {limit}, evaluator {s.evaluator}")
    margin = s.problem.max_joint_angle_rad
    print(f"stiffness    {s.problem.stiffness.mode}")
    print("objectives   " + ", ".join(f"{o.sense} {o.label}" for o in objectives)
          + (f" (robust: 10th percentile speed and mean efficiency over {s.problem.robust_samples} tolerance samples, "
             f"every sample valid)" if s.problem.robust_samples else ""))
    print("margin       " + (f"largest joint angle <= {margin:.3g} rad (fold cliff margin)" if margin is not None
                             else "none (validity only)"))
    print(f"progress     generation {info.generations_done}/{s.generations}"
          + (f" (resumed after {info.resumed_from})" if info.resumed_from >= 0 else "")
          + f", {info.n_evaluated} designs evaluated, {info.elapsed_s:.1f} s on {info.executor}")
    shown = []
    for o in objectives:
        v = best.get(o.field)
        shown.append(f"{o.display} " + ("-" if v is None else f"{v * o.scale:.4g}" + (f" {o.unit}" if o.unit else "")))
    print(f"best         {', '.join(shown)}, hypervolume {info.hypervolume:.4g} {hv_unit}")
    print(f"next         fin-designer front {info.study_dir} --figures {info.study_dir}/figures")
    return 0
