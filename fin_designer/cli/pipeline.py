"""`fin-designer pipeline`: the main job, calibration and study to print files, on built-in defaults."""

from __future__ import annotations

from fin_designer import paths
from fin_designer.cli._common import (add_executor, add_json, add_min_speed, add_robot, again_lines, count, path,
                                      print_json, table, whole)
from fin_designer.design import DISPLAY_UNITS
from fin_designer.simulate.evaluate import shown
from fin_designer.optimize.scale import PAPER_SCALE
from fin_designer.pipeline import QUICK
from fin_designer.optimize.solutions import DEFAULT_MIN_SPEED_M_S

NAME = "pipeline"
RESUME_HINT = "rerun the same pipeline command to continue its study"
ORDER = 10
HELP = "run everything: calibration -> small study -> front -> Fin1..Fin4 -> print files -> report"
DESCRIPTION = (
    "The main job. With no arguments: fits the printer calibration to data/loadcell.csv, runs a "
    "NSGA-II study (population {population} x {generations} generations x {replicates} replicates; "
    "the whole pipeline takes about 3.5 min on 2 cores), writes "
    "the front and the paper's figures, names Fin1..Fin4 along the front and exports each as 3MF, "
    "per-material STL, STEP and a build sheet, and writes the design report (report.html), all under "
    "runs/pipeline/. Rerunning continues the study. --paper scales the study to the paper's "
    "{paper[population]} x {paper[generations]} x {paper[replicates]}."
).format(**QUICK, paper=PAPER_SCALE)


def add_arguments(p) -> None:
    p.add_argument("--out", type=path, metavar="DIR", help="run directory (default: runs/pipeline; runs/pipeline-PRINTER for "
                   "another --printer, -graded for --stiffness graded, -taper for --planform taper, -paper for --paper: "
                   "a run of its own each)")
    p.add_argument("--loadcell", type=path, metavar="CSV", help="load-cell data for the calibration (default: data/loadcell.csv)")
    p.add_argument("--population", type=count(), metavar="N",
                   help=f"individuals per generation (default {QUICK['population']})")
    p.add_argument("--generations", type=count(), metavar="N",
                   help=f"generations per replicate (default {QUICK['generations']})")
    p.add_argument("--replicates", type=count(), metavar="N", help=f"independent NSGA-II runs (default {QUICK['replicates']})")
    p.add_argument("--paper", action="store_true",
                   help="the paper's scale: population {population}, {generations} generations, "
                        "{replicates} replicates".format(**PAPER_SCALE))
    p.add_argument("--seed", type=whole(), default=1, help="random seed of the study (default 1)")
    add_executor(p)
    add_robot(p)
    p.add_argument("--printer", type=path, default=paths.DEFAULT_PRINTER, metavar="NAME",
                   help="printer file materials/NAME.toml for calibration and print files (default: %(default)s)")
    p.add_argument("--count", type=count(10_000), default=4, metavar="N", help="named fins to select and export (default 4)")
    add_min_speed(p, shown("speed_m_s", DEFAULT_MIN_SPEED_M_S), "name fins only where the front is at least this fast, "
                  f"cm/s (default {shown('speed_m_s', DEFAULT_MIN_SPEED_M_S):g}; 0 = whole front)")
    p.add_argument("--stiffness", choices=("uniform", "graded"), default="uniform",
                   help="uniform: one core (the paper's); graded: root and tip cores, a stepped core "
                        "(docs/study.md \"Graded fins\")")
    p.add_argument("--planform", choices=("rectangle", "taper"), default="rectangle",
                   help="rectangle: one height (the paper's); taper: a root and a tip height, the segments' on the "
                        "straight line between them (docs/study.md \"Planforms\")")
    p.add_argument("--no-step", action="store_true", help="skip the STEP files (the slowest writer)")
    p.add_argument("--fresh", action="store_true", help="discard an earlier study in the run directory "
                   "(only a study store fin-designer recognises; other files are kept)")
    add_json(p, "print the summary as JSON (SI units)")


def run(args) -> int:
    import sys
    from pathlib import Path

    from fin_designer.pipeline import default_run_dir, run_pipeline
    from fin_designer.robot import load_robot

    run_dir = Path(args.out) if args.out else default_run_dir(args.printer, args.stiffness, args.paper, args.planform)
    continued = not args.fresh and (run_dir / "study" / "study.sqlite").exists()
    scale = dict(population=args.population, generations=args.generations, replicates=args.replicates)
    if args.paper:
        scale = {k: v if v is not None else PAPER_SCALE[k] for k, v in scale.items()}
    report = run_pipeline(run_dir, loadcell=args.loadcell, **scale, seed=args.seed, workers=args.workers,
                          scheduler=args.scheduler, robot=load_robot(args.robot) if args.robot else None,
                          count=args.count, min_speed_m_s=args.min_speed or None, step=not args.no_step,
                          fresh=args.fresh, progress=not args.json, printer=args.printer,
                          force=args.force, stiffness=args.stiffness, planform=args.planform)
    if continued:  # said after the run, so an error stays the only line when it fails
        print(f"fin-designer: note: continued the study already in {run_dir / 'study'} "
              "(pass --fresh to start over, or --out DIR for a new run)", file=sys.stderr)
    if args.json:
        print_json(report.as_dict())
        return 0
    E = DISPLAY_UNITS["modulus_Pa"]
    rows = [{"name": f.name, "speed": shown("speed_m_s", f.speed_m_s), "eff": shown("efficiency", f.efficiency),
             "power": shown("power_W", f.power_W), "E": E.show(f.modulus_target_Pa), "Ea": E.show(f.modulus_achieved_Pa),
             "t": f.t_inner_m * 1e3,
             "layers": f.core_layers, "invalid": 100 * f.invalid_fraction,
             "p10": shown("speed_m_s", f.speed_m_s_p10)} for f in report.fins]
    print(table(rows, [("name", "fin", "s"), ("speed", "speed cm/s", ".2f"), ("eff", "efficiency %", ".1f"),
                       ("power", "power mW", ".3f"), ("E", "E target GPa", ".3f"), ("Ea", "E achieved GPa", ".3f"),
                       ("t", "t_inner mm", ".3f"), ("layers", "layers", "d"),
                       ("invalid", "invalid %", ".0f"), ("p10", "p10 cm/s", ".2f")]))
    for line in report.summary_lines():
        print(line)
    print("\nthese fins again (plain `--solution NAME` reads them too, until another select or pipeline):")
    first = report.fins[0].name if report.fins else "Fin1"
    printer = "" if args.printer == paths.DEFAULT_PRINTER else f" --printer {args.printer}"
    export = f" --calibration {paths.shown(report.calibration_path)}{printer} --out {paths.shown(report.run_dir / 'exports')}"
    for line in again_lines(report.solutions_path, first, export):
        print(f"  {line}")
    return 0
