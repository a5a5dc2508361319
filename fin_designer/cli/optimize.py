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


def run(args) -> int:
    from fin_designer.optimize.damping import study_calibration
    from fin_designer.optimize.margin import DEFAULT_JOINT_MARGIN_RAD
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.store import db_path
    from fin_designer.robot import load_robot
    from fin_designer.simulate.evaluate import metric_si

    robot = None if args.robot is None else load_robot(args.robot)
    calibration = study_calibration(args.calibration, robot=robot,
                                    resuming=args.resume and db_path(args.out).exists(), robust_samples=args.robust)
    info = run_study(
        args.out, population=args.population, generations=args.generations, replicates=args.replicates,
        seed=args.seed, workers=args.workers, scheduler=args.scheduler, resume=args.resume, robot=robot,
        max_power_W=None if args.max_power is None else metric_si("power_W", args.max_power),
        evaluate=args.evaluator, objectives=args.objectives, progress=True,
        joint_margin_rad=DEFAULT_JOINT_MARGIN_RAD if args.joint_margin is None else (args.joint_margin or None),
        stiffness=args.stiffness, planform=args.planform, force=args.force, **calibration)
    if args.json:
        print_json(info.as_dict())
        return 0
    for line in info.summary_lines():
        print(line)
    return 0
