"""`fin-designer compare`: two studies' fronts side by side (uniform against graded cores)."""

from __future__ import annotations

from fin_designer.cli._common import add_json, add_min_speed, path, print_json

NAME = "compare"
ORDER = 34
HELP = "compare two studies' fronts: hypervolume, top speed, best efficiency above a speed"
DESCRIPTION = (
    "Compare the combined fronts of two studies (their front.csv and guidelines.json, as `fin-designer front` "
    "writes them and studies/ ships them): the hypervolume in speed and efficiency, the top speed at the power "
    "limit, the best efficiency at or above --min-speed, and a graded study's gradient; with --figure, both "
    "fronts on one plot. e.g. fin-designer compare studies/paper studies/graded --figure compare.png"
)


def add_arguments(parser):
    parser.add_argument("first", type=path, metavar="STUDY", help="the reference study (e.g. studies/paper, uniform cores)")
    parser.add_argument("second", type=path, metavar="OTHER", help="the study compared with it (e.g. studies/graded)")
    add_min_speed(parser, 5.0, "best efficiency among front designs at least this fast, cm/s (default 5)")
    parser.add_argument("--figure", type=path, metavar="FILE.png", help="draw both fronts into this PNG")
    add_json(parser, "print the numbers as JSON (SI)")


def run(args) -> int:
    from fin_designer.optimize.compare import compare_and_draw, comparison_lines

    result = compare_and_draw(args.first, args.second, args.figure, args.min_speed, args.force)
    if args.json:
        print_json(result)
        return 0
    for line in comparison_lines(result):
        print(line)
    return 0
