"""`fin-designer front`: the combined Pareto front of a study, its figures and guideline numbers."""

from __future__ import annotations

from fin_designer.cli._common import add_json, path, print_json

NAME = "front"
ORDER = 31
HELP = "combined Pareto front of a study: front.csv, guidelines.json, Figs. 7-10"
DESCRIPTION = (
    "Combine the replicates of a study: the non-dominated feasible designs of all final populations. Writes "
    "STUDY/front.csv (SI columns) and STUDY/guidelines.json (length range, L/d ratio, where E, amplitude and "
    "frequency converge, closeness to the power limit) and Figs. 7-10 of the paper as PNG into STUDY/figures "
    "(--figures DIR for another folder, --no-figures for none; Fig. 7 marks the fins of STUDY/solutions.toml)."
)


def add_arguments(parser):
    parser.add_argument("study", type=path, metavar="STUDY", help="study directory written by `fin-designer optimize`")
    figs = parser.add_mutually_exclusive_group()
    figs.add_argument("--figures", type=path, metavar="DIR",
                      help="write fig7_front.png .. fig10_parallel.png into DIR (default STUDY/figures)")
    figs.add_argument("--no-figures", action="store_true", help="write no figures (front.csv and guidelines.json only)")
    add_json(parser, "print the guideline numbers as JSON (SI, the unit in every key; guidelines.json keeps the "
             "display units of the paper's section IV)")


def run(args) -> int:
    from pathlib import Path

    from fin_designer.optimize.front import front_lines, guidelines_si, write_front_outputs

    figures = None if args.no_figures else (args.figures or Path(args.study) / "figures")
    sols_path = Path(args.study) / "solutions.toml"
    marked = figures is not None and sols_path.is_file()
    front, stats, written = write_front_outputs(args.study, figures_dir=figures, force=args.force)
    if args.json:
        print_json({"solutions": str(sols_path) if marked else None,
                    "guidelines": guidelines_si(front), "written": {k: str(v) for k, v in written.items()}})
        return 0
    if marked:  # first line: whose named fins Fig. 7 marks
        print(f"solutions    {sols_path} (the named fins Fig. 7 marks)")
    for line in front_lines(front, stats):
        print(line)
    for name, path in written.items():
        print(f"wrote        {path}")
    return 0
