"""`fin-designer optimize`: run or resume the NSGA-II design study."""

from __future__ import annotations

from fin_designer.cli._common import (add_calibration, add_executor, add_robot, count, number, path, print_json,
                                      whole)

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
    add_executor(parser)
    parser.add_argument("--resume", action="store_true", help="continue the study in --out (it may also be extended "
                        "with a larger --generations)")
    add_robot(parser)
    parser.add_argument("--max-power", type=number("positive", at_most=1e7, unit="mW"), metavar="MW",
                        help="power limit MAX_POWER, mW (default: the robot profile's limits.max_power_W)")
    add_calibration(parser, "search this calibration's printable cores: every design is at one allowed core's "
                    "calibrated E and damping (default: calibration/calibration.toml when present)",
                    "search E continuously over Table I's 0.1-3 GPa (the paper's setting)")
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
    from fin_designer.design import DISPLAY_UNITS, gene_index
    from fin_designer.optimize.damping import study_calibration
    from fin_designer.optimize.margin import DEFAULT_JOINT_MARGIN_RAD
    from fin_designer.optimize.problem import hypervolume_unit, objectives_of
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.store import db_path
    from fin_designer.robot import load_robot
    from fin_designer.simulate.evaluate import metric_si, shown

    robot = None if args.robot is None else load_robot(args.robot)
    calibration = study_calibration(args.calibration, use=not args.no_calibration, robot=robot,
                                    resuming=args.resume and db_path(args.out).exists(), robust_samples=args.robust)
    info = run_study(
        args.out, population=args.population, generations=args.generations, replicates=args.replicates,
        seed=args.seed, workers=args.workers, scheduler=args.scheduler, resume=args.resume, robot=robot,
        max_power_W=None if args.max_power is None else metric_si("power_W", args.max_power),
        evaluate=args.evaluator, objectives=args.objectives, progress=True,
        joint_margin_rad=DEFAULT_JOINT_MARGIN_RAD if args.joint_margin is None else (args.joint_margin or None),
        stiffness=args.stiffness, planform=args.planform, force=args.force, **calibration)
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
    E, E_i, Z = DISPLAY_UNITS["modulus_Pa"], gene_index("modulus_Pa"), gene_index("damping_ratio")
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
    bests = []
    for o in objectives:
        v = best.get(o.field)
        bests.append(f"{o.display} " + ("-" if v is None else f"{v * o.scale:.4g}" + (f" {o.unit}" if o.unit else "")))
    print(f"best         {', '.join(bests)}, hypervolume {info.hypervolume:.4g} {hv_unit}")
    print(f"next         fin-designer front {info.study_dir} --figures {info.study_dir}/figures")
    return 0
