"""`fin-designer report`: a study's design report, one self-contained HTML page."""

from __future__ import annotations

from fin_designer.cli._common import add_calibration, add_json, add_min_speed, add_robot_and_mount, path, print_json

NAME = "report"
ORDER = 33
HELP = "a study's design report in the browser: one offline HTML file (front, fin cards, figures)"
DESCRIPTION = (
    "Write one self-contained HTML file (plotly.js inlined; opens from file:// with no network) for a study "
    "directory: the combined front and every feasible design (Figs. 7-8; hover for genes, click for a fin's card "
    "with its planform, layup, predicted swim and printable check), links to exported files of the named fins, "
    "Figs. 9-10 and the guideline numbers beside the paper's, the calibration curve (Fig. 6) and the provenance. "
    "Works from the shipped files (front.csv, guidelines.json, solutions.toml); uses study.sqlite when present."
)


def add_arguments(p) -> None:
    p.add_argument("study", type=path, metavar="STUDY", help="study directory (holds front.csv; e.g. studies/paper)")
    p.add_argument("--out", type=path, metavar="FILE.html", help="output file (default: STUDY/report.html)")
    add_calibration(p, "printer calibration for the layups (default: STUDY/../calibration.toml if present, else "
                    "calibration/calibration.toml)", "no layups and no Fig. 6")
    p.add_argument("--solutions", type=path, metavar="FILE", help="named fins (default: STUDY/solutions.toml if present)")
    p.add_argument("--exports", type=path, metavar="DIR",
                   help="where `fin-designer export` wrote the named fins (default: STUDY/../exports if it exists, "
                        "else exports/)")
    add_robot_and_mount(p, "draw the planforms without the mount tab")
    add_min_speed(p, 2.0, "the naming cut drawn on Fig. 7, cm/s (default 2, as `select --min-speed`; 0 = none)")
    p.add_argument("--screenshot", type=path, metavar="FILE.png",
                   help="also save a PNG of the page's top 1500 x 2000 px, rendered by headless Chromium")
    p.add_argument("--compare", type=path, metavar="OTHER",
                   help="another study directory (e.g. studies/graded): a section with both fronts and their "
                        "hypervolume, top speed and best efficiency at >= 5 cm/s")
    add_json(p, "print what was written as JSON")


def run(args) -> int:
    from fin_designer.paths import shown
    from fin_designer.report import DEFAULT, build_report

    calibration = DEFAULT if args.calibration is None else (args.calibration or None)
    mount = None if args.no_mount else (args.mount or DEFAULT)
    result = build_report(args.study, args.out, calibration=calibration, solutions=args.solutions or DEFAULT,
                          exports=args.exports or DEFAULT, robot=args.robot, mount=mount,
                          min_speed_m_s=args.min_speed or None, force=args.force,
                          screenshot=args.screenshot, compare=args.compare)
    shot = result.screenshot
    if args.json:
        print_json({**result.as_dict(), "screenshot": None if shot is None else str(shot)})
        return 0
    cloud = ("no study.sqlite: the front only" if result.cloud_total is None else
             f"{result.cloud_drawn:,} of {result.cloud_total:,} feasible designs drawn")
    print(f"solutions    {shown(result.solutions) if result.solutions else 'none (no named fins)'}")
    print(f"front        {result.n_front:,} designs ({cloud})")
    print(f"named fins   {', '.join(result.named) or 'none'}"
          + (f"; exported files linked: {sum(result.linked.values())}" if result.named else ""))
    print(f"calibration  {shown(result.calibration) if result.calibration else 'none'}")
    for note in result.notes:
        print(f"note: {note}")
    print(f"wrote        {result.path}")
    if shot is not None:
        print(f"wrote        {shot}")
    return 0
