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
    from fin_designer.optimize.compare import compare_and_draw

    result = compare_and_draw(args.first, args.second, args.figure, args.min_speed / 100.0, args.force)
    if args.json:
        print_json(result)
        return 0
    a, b = result["studies"]
    rows = [("study", a["study"], b["study"], ""),
            ("stiffness", a["stiffness"], b["stiffness"], ""),
            ("front designs", str(a["n_front"]), str(b["n_front"]), ""),
            ("hypervolume mm/s", f"{a['hypervolume_m_s'] * 1e3:.4f}", f"{b['hypervolume_m_s'] * 1e3:.4f}",
             _ratio(result["hypervolume_ratio"])),
            ("top speed cm/s", f"{a['top_speed_m_s'] * 100:.3f}", f"{b['top_speed_m_s'] * 100:.3f}",
             _ratio(result["top_speed_ratio"])),
            (f"best eff. >= {args.min_speed:g} cm/s", _pct(a["best_efficiency_above_min_speed"]),
             _pct(b["best_efficiency_above_min_speed"]), _ratio(result["best_efficiency_ratio"]))]
    for label, x, y, r in rows:
        print(f"{label:<24} {x:<28} {y:<28} {r}")
    for s in (a, b):
        g = s.get("gradient")
        if g:
            print(f"gradient     {s['study']}: {g['share_stiffer_root'] * 100:.0f} % of the front stiffer at the root, "
                  f"{g['share_uniform'] * 100:.0f} % uniform, {g['share_stiffer_tip'] * 100:.0f} % stiffer at the tip; "
                  f"root {g['root_core_layers']['median']:.0f} layers, tip {g['tip_core_layers']['median']:.0f} (medians)")
    for note in result["notes"]:
        print(f"note: {note}")
    if result.get("figure"):
        print(f"wrote        {result['figure']}")
    return 0


def _ratio(r) -> str:
    return "" if r is None else f"x{r:.3f}"


def _pct(v) -> str:
    return "-" if v is None else f"{v * 100:.2f} %"
