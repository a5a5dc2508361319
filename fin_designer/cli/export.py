"""`fin-designer export`: print files (3MF, per-material STL, STEP, build sheet, preview) for a fin."""

from __future__ import annotations

import argparse

from fin_designer import paths
from fin_designer.cli._common import (GENE_AT_MOST, GENE_FLAGS, add_gene_flags, add_json, add_robot_and_mount,
                                      add_solutions, gene_value, number, number_list, path, print_json,
                                      segment_values)
from fin_designer.errors import InputError

NAME = "export"
ORDER = 60
HELP = "write print-ready files (3MF, STL per material, STEP, build sheet, PNG) for a named solution"
DESCRIPTION = (
    "Turn a named solution (or explicit genes) into print files in exports/<name>/: a lib3mf 3MF "
    "with two materials, one STL per material (mm, positive coordinates, for Objet Studio), a "
    "coloured STEP, a build sheet (JSON + Markdown) and a PNG preview. The core thickness comes "
    "from the calibration (snapped to print layers); every file is re-read and checked, and "
    "nothing is written unless all of it succeeds."
)

#: the part's genes, which explicit genes need, and the motion's, which take the genome's midpoint when left out
_PART = ("length_m", "height_m", "modulus_Pa")
_MOTION = ("amplitude_rad", "frequency_Hz", "damping_ratio")


def add_arguments(p: argparse.ArgumentParser) -> None:
    which = p.add_mutually_exclusive_group()
    which.add_argument("--solution", metavar="NAME", help="named solution to export (e.g. Fin3)")
    which.add_argument("--all", action="store_true", help="export every named solution of the solutions file")
    add_solutions(p)
    g = p.add_argument_group("explicit genes (instead of --solution)")
    add_gene_flags(g, _PART + _MOTION, note=lambda gene: "; optional, default mid-genome" if gene in _MOTION else "",
                   signed=False)
    g.add_argument("--segment-height", type=number_list("positive", GENE_AT_MOST["height"]), metavar="CM,...",
                   help="a planform: the height of each segment of the robot, root first, cm (--height may then be "
                        "left out; if given it must equal the first value)")
    g.add_argument("--name", default="Custom", help="name of the explicit design (default Custom)")
    p.add_argument("--calibration", type=path, metavar="FILE", help="calibration TOML (default calibration/calibration.toml)")
    p.add_argument("--printer", type=path, default=paths.DEFAULT_PRINTER, metavar="NAME",
                   help="printer file materials/NAME.toml: layers, tray and the skin/core materials "
                        "(default %(default)s; j750 for a J750/J850 with Agilus30 and VeroPureWhite)")
    p.add_argument("--allow-other-printer", action="store_true",
                   help="use a calibration made on another printer than --printer (warned; refused without this)")
    add_robot_and_mount(p, "no root mount tab (just the L x d fin)")
    p.add_argument("--corner-radius", type=number("nonnegative", at_most=1000.0, unit="mm"), default=0.0, metavar="MM",
                   help="round the trailing-edge corners, mm (default 0: the model's rectangle, same area)")
    p.add_argument("--no-step", action="store_true", help="skip the STEP file (the slow part)")
    p.add_argument("--out", type=path, metavar="DIR", help="write DIR/<name>/ (default exports/<name>/; "
                   "<name>-PRINTER/ for another --printer, e.g. exports/Fin3-j750/)")
    add_json(p, "print what was written as JSON")


def _explicit(args):
    """A NamedSolution from the gene flags, plus the motion genes not given (box midpoints)."""
    from fin_designer.design import DISPLAY_UNITS, GENE_LOWER, GENE_UPPER, FinDesign, gene_index
    from fin_designer.optimize.solutions import NamedSolution

    heights = segment_values(args, "segment_height", "height_m")  # its count: the export's robot checks it
    missing = [GENE_FLAGS[gene][0] for gene in _PART if gene_value(args, gene) is None]
    if missing:
        raise InputError(f"explicit genes need {', '.join(missing)}; or pass --solution NAME / --all")
    not_given = tuple(gene for gene in _MOTION if gene_value(args, gene) is None)
    genes = {}
    for gene in _PART + _MOTION:
        i, value = gene_index(gene), gene_value(args, gene)
        genes[gene] = 0.5 * (GENE_LOWER[i] + GENE_UPPER[i]) if value is None else DISPLAY_UNITS[gene].si(value)
    per_segment = {"height_m": tuple(DISPLAY_UNITS["height_m"].si(h) for h in heights)} if heights else {}
    return NamedSolution(args.name, FinDesign(**genes, per_segment=per_segment)), not_given


def _check(chosen) -> None:
    """Refuse a name no filesystem takes and a fin outside the model (L < 3 d); warn about genes
    outside the genome (their predicted swim is outside what the model was checked on)."""
    import sys

    from fin_designer.checks import genome_problems, slender_problem
    from fin_designer.export import name_problem

    for sol in chosen:
        bad = name_problem(sol.name)
        if bad:
            raise InputError(bad)
        genes = sol.design.to_genes()
        bad = slender_problem(genes, sol.design.layout)
        if bad:
            raise InputError(f"{sol.name}: {bad}; make the length at least 3 x the height")
        for line in genome_problems(genes, sol.design.layout):  # genes not given sit mid-box, so never appear here
            print(f"fin-designer: warning: {sol.name}: {line}", file=sys.stderr)


def run(args) -> int:
    from fin_designer.export import DEFAULT_MOUNT, export_solutions
    from fin_designer.optimize.solutions import load_solutions

    explicit = any(gene_value(args, gene) is not None for gene in _PART) or args.segment_height is not None
    if explicit and (args.solution or args.all):
        raise InputError("give either --solution/--all or explicit genes (--length/--height/--modulus), not both")
    if not (explicit or args.solution or args.all):
        raise InputError("say what to export: --solution NAME, --all, or --length CM --height CM --modulus GPA")
    not_given: tuple[str, ...] = ()
    if explicit:
        solution, not_given = _explicit(args)
        chosen, source = [solution], "explicit genes (command line)"
    else:
        sols = load_solutions(args.solutions)
        if not args.json:  # first line: whose fins these are
            print(sols.banner(), flush=True)
        chosen = list(sols.solutions) if args.all else [sols.get(args.solution)]
        source = str(sols.path)
    _check(chosen)
    mount = None if args.no_mount else (args.mount or DEFAULT_MOUNT)
    reports = export_solutions(chosen, args.out, calibration=args.calibration, robot=args.robot, mount=mount,
                               step=not args.no_step, corner_radius_m=args.corner_radius / 1000.0,
                               printer=args.printer, allow_other_printer=args.allow_other_printer,
                               solution_source=source, not_given=not_given,
                               force=args.force, inputs=(None if explicit else source,))
    if args.json:
        named = {} if explicit else {"solutions": source, "solutions_why": sols.why}
        print_json(named | {"exports": [r.as_dict() for r in reports]})
        return 0
    for r in reports:
        lay = r.layup
        print(f"{r.name}: wrote {r.directory}/")
        for line in lay.summary_lines():
            print(f"  {line}")
        print("  mass " + ", ".join(f"{m} {kg * 1e3:.2f} g" for m, kg in r.mass_kg.items()))
        for f in r.files.values():
            print(f"  {f.name}")
        for w in r.warnings:
            print(f"  warning: {w}")
    return 0
