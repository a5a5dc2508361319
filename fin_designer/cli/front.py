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
    from fin_designer.optimize.front import write_front_outputs

    from pathlib import Path

    figures = None if args.no_figures else (args.figures or Path(args.study) / "figures")
    sols_path = Path(args.study) / "solutions.toml"
    marked = figures is not None and sols_path.is_file()
    front, stats, written = write_front_outputs(args.study, figures_dir=figures, force=args.force)
    if args.json:
        from fin_designer.optimize.front import guidelines_si

        print_json({"solutions": str(sols_path) if marked else None,
                    "guidelines": guidelines_si(front), "written": {k: str(v) for k, v in written.items()}})
        return 0
    if marked:  # first line: whose named fins Fig. 7 marks
        print(f"solutions    {sols_path} (the named fins Fig. 7 marks)")
    if not front.complete:
        print(f"note: the study stopped at generation {front.generations_done} of {front.settings.generations}")
    print(f"front        {stats['n_front']} designs")
    if stats["n_front"]:
        L, r = stats["length_cm"], stats["length_to_height"]
        print("objectives   " + "; ".join(f"{o['label']} {o['min']:.4g}-{o['max']:.4g} ({o['sense']})"
                                         for o in stats["objectives"].values()))
        print(f"length       {L['min']:.2f}-{L['max']:.2f} cm (median {L['median']:.2f}); "
              f"L/d mean {r['mean']:.2f}, median {r['median']:.2f}")
        from fin_designer.design import DISPLAY_UNITS

        for gene in ("modulus_Pa", "amplitude_rad", "frequency_Hz", "damping_ratio"):
            label, g = DISPLAY_UNITS[gene].label, stats[DISPLAY_UNITS[gene].column]
            print(f"{label:<12} median {g['median']:.3g}, quartiles {g['q1']:.3g}-{g['q3']:.3g} "
                  f"(bounds {g['bound_low']:.3g}-{g['bound_high']:.3g})")
        if "power" in stats:
            p = stats["power"]
            share = [v for k, v in p.items() if k.startswith("share_above")][0]
            print(f"power        median {p['fraction_of_limit_median']:.2f} of MAX_POWER {p['max_power_mW']:.4g} mW; "
                  f"{share * 100:.0f} % of the front above 95 %")
    for name, path in written.items():
        print(f"wrote        {path}")
    return 0
