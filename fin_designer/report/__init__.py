"""A study's design report: one self-contained, offline HTML page (``fin-designer report``).

:func:`build_report` reads a study directory (``front.csv``, ``guidelines.json``,
``solutions.toml`` and, when present, ``study.sqlite``), the printer calibration and the export
directory, and writes one HTML file with the plotly.js bundle inlined: the combined front and
every feasible design (Figs. 7-8), a card per front design (planform to scale with the mount
tab, layup cross-section, predicted swim, printable check, exported files), Figs. 9-10 and the
guideline numbers beside the paper's, the calibration curve (Fig. 6) and the provenance.

Modules: cards (per-design layup and checks), figures (Plotly
charts), paper (the comparison table), page (the HTML and its small card script), browser
(headless Chromium: load check and screenshot). The study is read by
:mod:`fin_designer.optimize.study_files`, beside its writer.
"""

from __future__ import annotations

import datetime as _dt
import html as _html
import json
import os
import platform
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fin_designer import __version__, paths
from fin_designer.design import GENE_LOWER, GENE_NAMES, GENE_UPPER, DISPLAY_UNITS
from fin_designer.genome import Layout
from fin_designer.errors import DataFileError, InputError
from fin_designer.export import export_dir_name, export_files
from fin_designer.export.buildsheet import version_of
from fin_designer.fileio import atomic_write_text, read_text, sha256_file
from fin_designer.geometry.outline import load_mount
from fin_designer.optimize.compare import DEFAULT_COMPARE_SPEED_M_S, pct, summarise
from fin_designer.optimize.solutions import load_solutions, solutions_of_study
from fin_designer.optimize.store import study_inputs
from fin_designer.ownership import Kind, Outputs, tagged
from fin_designer.report import cards, figures, page
from fin_designer.report.browser import SCREENSHOT, screenshot as take_screenshot
from fin_designer.optimize.study_files import STORE, StudyFiles, max_power_W, read_study
from fin_designer.robot import load_robot
from fin_designer.report.paper import SOURCE as PAPER_SOURCE
from fin_designer.report.paper import comparison_rows

REPORT_HTML = "report.html"
#: The output kind of a report (fin_designer/ownership.py): the title :func:`build_report` gives it.
REPORT = Kind("report", "a design report", tagged("<title>fin-designer report: "))
DEFAULT = object()  # "look for the usual file" (None means "none")


@dataclass(frozen=True)
class ReportResult:
    """What :func:`build_report` wrote and what the page holds."""

    path: Path
    n_front: int
    named: tuple[str, ...]
    linked: dict[str, int]
    cloud_total: int | None
    cloud_drawn: int | None
    calibration: Path | None
    notes: tuple[str, ...] = field(default_factory=tuple)
    solutions: Path | None = None  # the named-fins file read (None: none)
    screenshot: Path | None = None

    def as_dict(self) -> dict:
        return {"path": str(self.path), "solutions": None if self.solutions is None else str(self.solutions),
                "n_front": self.n_front, "named": list(self.named), "linked_files_count": dict(self.linked), "feasible_total": self.cloud_total,
                "feasible_drawn": self.cloud_drawn, "calibration": None if self.calibration is None
                else str(self.calibration), "notes": list(self.notes)}


def _given(arg, load, default):
    """An input of the report: none for ``None``, ``default()`` (the usual file) for
    :data:`DEFAULT`, else ``load(arg)``."""
    return None if arg is None else default() if arg is DEFAULT else load(arg)


def _robustness_text(solutions, name: str) -> str | None:
    """A named fin's ``[solutions.robustness]`` as one line for its card (None without one)."""
    r = None if solutions is None else solutions.get(name).robustness
    if not r:
        return None
    return (f"{r['invalid_fraction']:.0%} of {r['samples']} tolerance samples invalid; speed median "
            f"{r.get('speed_m_s_median', float('nan')) * 100:.3f}, 10th percentile "
            f"{r.get('speed_m_s_p10', float('nan')) * 100:.3f} cm/s; efficiency 10th percentile "
            f"{r.get('efficiency_p10', float('nan')) * 100:.1f} %")


def _match_named(study: StudyFiles, solutions) -> tuple[dict[str, np.ndarray], dict[str, int], list[str]]:
    """Rows of the card table: the front, then any named fin that is not on it. Returns the
    columns, name -> row, and notes."""
    cols = {k: v.copy() for k, v in study.front.items()}
    named, notes = {}, []
    if solutions is None:
        return cols, named, notes
    for sol in solutions.solutions:
        genes, names = sol.design.to_genes(), sol.design.gene_names
        # a graded fin is a front row only of a front that has its graded genes
        if all(g in study.front for g in names):
            G = np.column_stack([study.front[g] for g in names])
            hit = np.flatnonzero(np.all(np.isclose(G, genes, rtol=1e-12, atol=0.0), axis=1))
            if len(hit):
                named[sol.name] = int(hit[0])
                continue
        row = {**dict(zip(names, genes)), **sol.predicted}
        for g in names:  # the graded genes of a named fin, NaN for the rows that have none
            if g not in cols:
                cols[g] = np.full(len(cols["speed_m_s"]), np.nan)
        for k in cols:
            cols[k] = np.append(cols[k], float(row.get(k, np.nan)))
        named[sol.name] = len(cols["speed_m_s"]) - 1
        notes.append(f"{sol.name} is not a row of front.csv (select took it from within "
                     f"{sol.predicted.get('front_distance', float('nan')):.1%} of the front): Fig. 7 draws it as a "
                     "diamond and its card uses the solutions file's prediction")
    return cols, named, notes


def export_command(name: str, solutions_path, exports: Path | None, cal_path, printer: str, named) -> str:
    """The command that exports the named fin ``name`` of *this* report's solutions file, with its
    calibration and printer, into its export directory (paths as ``named`` writes them)."""
    parts = ["fin-designer export", f"--solution {name}"]
    if solutions_path is not None:
        parts.append(f"--solutions {named(solutions_path)}")
    if cal_path is not None:
        parts.append(f"--calibration {named(cal_path)}")
    if printer != paths.DEFAULT_PRINTER:
        parts.append(f"--printer {printer}")
    if exports is not None:
        parts.append(f"--out {named(exports)}")
    return " ".join(parts)


def _export_links(name: str, genes: np.ndarray, exports: Path | None, out_dir: Path, command: str,
                  named, printer) -> tuple[list, str]:
    """The links to fin ``name``'s export files (those ``fin-designer export`` wrote for ``printer``
    and whose build sheet has these ``genes``), or why there are none."""
    if exports is None:
        return [], "no export directory given"
    d = exports / export_dir_name(name, printer.name)
    if not d.is_dir():
        return [], f"not exported yet: `{command}` writes {named(d)}/"
    sheet = d / f"{name}-build.json"
    try:
        si = json.loads(read_text(sheet, "build sheet"))["genes"]["si"]
        same = np.allclose([float(si[g]) for g in GENE_NAMES], genes, rtol=1e-9, atol=0.0)
    except (OSError, ValueError, KeyError, TypeError, DataFileError):
        return [], f"{named(d)}/ has no readable build sheet; re-export with `{command}`"
    if not same:
        return [], (f"{named(d)}/ holds another design called {name} (its build sheet's genes differ): not linked; "
                    f"re-export with `{command}`")
    links = [{"label": label, "href": Path(os.path.relpath(d / file, out_dir)).as_posix()}
             for _, label, file in export_files(name, (printer.skin_material, printer.core_material))
             if (d / file).is_file()]
    return links, ""


def _report_title(study_dir: Path) -> str:
    """The study's name on the page: its folder, or for a pipeline run's ``study/`` the run's folder."""
    d = study_dir.resolve()
    return d.parent.name if d.name == "study" and d.parent.name else d.name


def _provenance(study: StudyFiles, robot, robot_path, cal, cal_path, limit, limit_src, shown,
                sols=None) -> list[tuple[str, str, str]]:
    rows = [("study directory", shown(study.study_dir), "")]
    if sols is not None and sols.path is not None:
        rows.append(("named fins", f"{shown(sols.path)}, sha256 {sha256_file(sols.path)}", ""))
    rows += [(f"file {k}", f"sha256 {v}", "read") for k, v in study.hashes.items()]
    meta = study.store_meta
    if meta:
        s = meta.get("settings", {})
        for k in ("population", "generations", "replicates", "seed", "evaluator"):
            rows.append((f"study {k}", str(s.get(k, "-")), STORE))
        p = s.get("problem", {})
        if p:
            rows.append(("genome bounds (SI)", f"lower {p.get('lower')}, upper {p.get('upper')}", STORE))
            rows.append(("objectives", ", ".join(p.get("objectives", [])), STORE))
        rows.append(("study created", str(meta.get("created_utc", "-")), STORE))
        rows.append(("study software", ", ".join(f"{k} {v}" for k, v in meta.get("versions", {}).items()), STORE))
        if isinstance(meta.get("robot"), dict):
            rows.append(("study robot", json.dumps(meta["robot"], sort_keys=True)[:400], STORE))
    else:
        g = study.guidelines
        reps = np.unique(study.front["replicate"]) if "replicate" in study.front else []  # whole numbers, never empty
        rows.append(("study settings", "population, seed and operators are recorded only in study.sqlite, "
                     "which is not in this directory", "-"))
        if "generations_done" in g:
            rows.append(("generations done", f"{g['generations_done']} (complete: {g.get('complete')})", "guidelines.json"))
        if len(reps):
            rows.append(("replicates on the front", f"{len(reps)} (of replicate numbers {int(reps.min())}-"
                         f"{int(reps.max())})", "front.csv"))
    rows.append(("power limit", "-" if limit is None else f"{limit * 1e3:.4g} mW", limit_src))
    rows.append(("robot profile (layups)", f"{robot.name}: {shown(robot_path) if robot_path else 'given'}" + (
        f", sha256 {sha256_file(robot_path)}" if robot_path and Path(robot_path).is_file() else ""), ""))
    if cal is not None:
        rows.append(("calibration", f"{shown(cal_path)}, sha256 {sha256_file(cal_path)}", ""))
        rows.append(("calibration fit", f"{cal.kind}, created {cal.created}, printer {cal.printer}; load-cell data "
                     f"{cal.source_path} sha256 {cal.source_sha256}", shown(cal_path)))
    else:
        rows.append(("calibration", "none found", ""))
    rows.append(("report software", f"fin-designer {__version__}, python {platform.python_version()}, "
                 f"numpy {version_of('numpy', 'not installed')}, plotly {version_of('plotly', 'not installed')}", ""))
    rows.append(("report written", _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(), ""))
    return rows


def build_report(study_dir, out=None, *, calibration=DEFAULT, solutions=DEFAULT, exports=DEFAULT, robot=None,
                 mount=DEFAULT, printer=DEFAULT, min_speed_m_s: float | None = 0.02,
                 force: bool = False, screenshot=None, compare=None) -> ReportResult:
    """Write the design report of ``study_dir`` to ``out`` (default ``STUDY/report.html``).

    calibration : calibration TOML path; default ``STUDY/../calibration.toml`` (a pipeline run),
        else ``calibration/calibration.toml``; ``None`` for no layups.
    solutions : named-solutions TOML; default ``STUDY/solutions.toml`` when present.
    exports : directory of ``fin-designer export`` output; default ``STUDY/../exports`` when it
        exists, else ``exports/``. Named fins link their files there (by relative path).
    robot : RobotProfile or profile path (default the shipped profile); mount : mount profile
        path, ``None`` for no tab. min_speed_m_s : the naming cut drawn on Fig. 7 (m/s).
    printer : printer name or Printer of the layups and export file names; default the
        calibration's own printer (:data:`fin_designer.paths.DEFAULT_PRINTER` without one).
    force : replace an ``out`` fin-designer did not write (never an input; docs/robustness.md).
    screenshot : also save a PNG of the page there (headless Chromium), checked with ``out``.
    compare : another study directory: a section draws both fronts and sets their hypervolume,
        top speed and best efficiency at >= 5 cm/s side by side (:mod:`fin_designer.optimize.compare`).
    """
    from fin_designer.calibration import load_calibration
    from fin_designer.materials import load_printer

    study_dir = Path(study_dir)
    out = Path(out) if out is not None else study_dir / REPORT_HTML
    if out.suffix.lower() not in (".html", ".htm"):
        raise InputError(f"--out {out} must end in .html; the report is one HTML file")
    given = [p for p in (calibration, solutions, robot, mount) if isinstance(p, (str, os.PathLike))]
    outputs = Outputs((*study_inputs(study_dir), study_dir / "front.csv", study_dir / "guidelines.json",
                       study_dir / "solutions.toml", *given), force)
    outputs.file(out, REPORT)
    if screenshot is not None:
        if Path(screenshot).suffix.lower() != ".png":
            raise InputError(f"--screenshot {screenshot} must end in .png")
        outputs.file(screenshot, SCREENSHOT, "--screenshot")
    study = read_study(study_dir)
    robot_path = None
    if not hasattr(robot, "fin_thickness_m"):
        robot_path = Path(robot) if robot is not None else paths.default_robot_path()
        robot = load_robot(robot_path)
    usual_cal = (study_dir.parent / "calibration.toml", paths.default_calibration_path())  # a pipeline run's first
    cal_path = _given(calibration, Path, lambda: next((p for p in usual_cal if p.is_file()), None))
    cal = None if cal_path is None else load_calibration(cal_path)
    sols = _given(solutions, load_solutions, lambda: solutions_of_study(study_dir, "the report"))
    beside = study_dir.parent / "exports"
    exports_dir = _given(exports, Path, lambda: beside if beside.is_dir() else paths.exports_dir())
    mount_profile = _given(mount, load_mount, lambda: load_mount(None))
    if printer is DEFAULT:  # the printer the calibration was made on (the export's files are named for it)
        printer = getattr(cal, "printer", None) or paths.DEFAULT_PRINTER
    printer_obj = load_printer(printer) if isinstance(printer, (str, Path)) else printer
    limit, limit_src = max_power_W(study, robot)

    cols, named, notes = _match_named(study, sols)
    n_front = len(study)
    gene_layout = Layout.of_table(cols)
    genes = {g: cols[g] for g in gene_layout.names}
    card = cards.card_columns(genes, robot, cal, printer_obj, mount_profile)
    messages: dict[str, int] = {}
    check_idx = [[messages.setdefault(m, len(messages)) for m in checks] for checks in card.pop("checks")]

    display = {DISPLAY_UNITS[g].column: cards.finite_or_none(DISPLAY_UNITS[g].show(cols[g])) for g in GENE_NAMES}
    display.update(gene_layout.card_lists(cols))  # a graded fin's card: every segment's modulus, root first
    display.update(speed_cm_s=cards.finite_or_none(cols["speed_m_s"] * 100),
                   efficiency_pct=cards.finite_or_none(cols["efficiency"] * 100),
                   power_mW=cards.finite_or_none(cols["power_W"] * 1e3),
                   power_fraction=cards.finite_or_none(cols["power_W"] / limit) if limit
                   else [None] * len(cols["power_W"]))
    out_dir = out.parent.resolve() if out.parent.exists() else Path(os.path.abspath(out.parent))

    def shown(p) -> str:  # how the page names a file: never a local absolute path
        return paths.relative_name(p, out_dir)

    printer_name = printer_obj.name
    named_rows, linked = [], {}
    for name, i in named.items():
        command = export_command(name, None if sols is None else sols.path, exports_dir, cal_path, printer_name, shown)
        links, note = _export_links(name, np.array([cols[g][i] for g in GENE_NAMES]), exports_dir, out_dir,
                                    command, shown, printer_obj)
        linked[name] = len(links)
        named_rows.append({"name": name, "index": i, "files": links, "export_note": note,
                           "export_dir": "" if exports_dir is None else
                           shown(exports_dir / export_dir_name(name, printer_name)),
                           "robustness": _robustness_text(sols, name)})
    data = {"designs": {"n": n_front, "columns": list(study.front_names),
                        "ids": [int(v) for v in study.front["id"]] if "id" in study.front else None,
                        "raw": {c: cards.finite_or_none(cols[c]) for c in study.front_names},
                        "display": display, "card": card, "check_messages": list(messages), "check_idx": check_idx},
            "named": named_rows, "mount": cards.mount_dict(mount_profile, printer_obj.core_material), "limit_mW": None if limit is None
            else limit * 1e3, "layer_pitch_mm": None if cal is None else cal.layer_pitch_m * 1e3,
            "skin_material": printer_obj.skin_material, "core_material": printer_obj.core_material}

    problem = ((study.store_meta or {}).get("settings") or {}).get("problem") or {}
    xo, yo = figures.front_axes(cols, problem.get("objectives"))  # Fig. 7's axes, for the page's marker
    display.update(front_x=cards.finite_or_none(cols[xo.field] * xo.scale),
                   front_y=cards.finite_or_none(cols[yo.field] * yo.scale))
    lower, upper = problem.get("lower"), problem.get("upper")
    if lower is None or upper is None or len(lower) != len(GENE_NAMES) or len(upper) != len(GENE_NAMES):
        lower, upper = GENE_LOWER, np.array(GENE_UPPER, float)
        if cal is not None:  # a study's E gene is bounded by the printable range (docs/study.md)
            k = GENE_NAMES.index("modulus_Pa")
            upper[k] = min(upper[k], cal.printable_range_Pa[1])
    distance = {} if sols is None else {s.name: float(s.predicted.get("front_distance", 0.0)) for s in sols.solutions}
    figs = {"fig-front": figures.fig_front(cols, named, limit, min_speed_m_s, problem.get("objectives"),
                                           n_front=n_front, distance=distance),
            "fig-feasible": figures.fig_feasible(study.front, study.cloud),
            "fig-power": figures.fig_power(study.front, study.cloud, limit),
            "fig-9": figures.fig9_length(study.front),
            "fig-10": figures.fig10_parallel(study.front, lower, upper)}
    page_notes = {"front": f"<p class='note'>Every one of the {n_front:,} rows of front.csv is one marker "
                           "(hover for its genes, objectives and power; click for its card). Cards show the "
                           "layup the calibration prints, the planform with the mount tab and the printable "
                           "check of <code>fin-designer export</code> (without its solid-model validation).</p>"}
    if study.cloud is None:
        page_notes["cloud"] = (f"<p class='note'>No {STORE} in {_html.escape(shown(study_dir))}: Fig. 8 and "
                               "the power chart show the front only. Every feasible design is in the study store that <code>fin-designer "
                               "optimize</code> writes (not shipped with the repository); rerun the report where "
                               "it is present.</p>")
    elif study.cloud.sampled:
        page_notes["cloud"] = (f"<p class='note'>The study evaluated {study.cloud.n_total:,} feasible designs; the "
                               f"grey cloud is a uniform random sample of {len(study.cloud.columns['speed_m_s']):,} "
                               "of them (seed 0), so the page stays responsive. The front is drawn in full.</p>")
    else:
        page_notes["cloud"] = f"<p class='note'>All {study.cloud.n_total:,} feasible designs are drawn.</p>"
    if cal is not None:
        cores = {k: (card["t_inner_mm"][i], card["E_achieved_GPa"][i]) for k, i in named.items()
                 if card["t_inner_mm"][i] is not None}
        figs["fig-6"] = figures.fig6_calibration(cal, cores, printer_obj.core_material)
        page_notes["calibration"] = (f"<p class='note'>Calibration {_html.escape(shown(cal_path))}; printable E "
                                     f"{cal.printable_range_Pa[0] * 1e-9:.4g}-{cal.printable_range_Pa[1] * 1e-9:.4g} GPa "
                                     f"over the calibrated cores (no extrapolation); see docs/calibration.md.</p>")
    else:
        page_notes["calibration"] = ("<p class='note'>No calibration found: run <code>fin-designer calibrate "
                                     "data/loadcell.csv</code> or pass <code>--calibration FILE</code>.</p>")
    page_notes["guidelines"] = (f"<p class='note'>Paper: {PAPER_SOURCE}. This study: "
                                f"{_html.escape(shown(study_dir))}/guidelines.json and front.csv.</p>")
    if notes:
        page_notes["provenance"] = "".join(f"<p class='note'>{_html.escape(n)}</p>" for n in notes)
    compare_table = None
    if compare is not None:
        compare_table = _comparison(study, Path(compare), figs, page_notes, shown)
    charts = {k: page.chart(f, k, first=(j == 0)) for j, (k, f) in enumerate(figs.items())}

    named_html = "<ul id='named-list'>" + "".join(
        f"<li><button data-index='{i}' data-name='{k}'>{k}</button></li>" for k, i in named.items()) + "</ul>" \
        if named else "<p class='note'>no named fins (no solutions.toml; run <code>fin-designer select</code>)</p>"
    cloud_txt = "" if study.cloud is None else f", {study.cloud.n_total:,} feasible designs"
    subtitle = (f"{n_front:,} front designs{cloud_txt}, {len(named)} named fins"
                + ("" if limit is None else f", power limit {limit * 1e3:.3g} mW") + f". Written by fin-designer "
                f"{__version__}; opens offline.")
    html = page.page(
        title=f"fin-designer report: {_report_title(study_dir)}", subtitle=subtitle, charts=charts,
        named_html=named_html, notes=page_notes,
        guideline_table=page.table(("quantity", "paper", "this study"), comparison_rows(study.guidelines, study.front)),
        provenance_table=page.table(("item", "value", "from"),
                                    _provenance(study, robot, robot_path, cal, cal_path, limit, limit_src, shown,
                                                sols)),
        data=data, compare_table=compare_table)
    atomic_write_text(out, html)
    shot = None
    if screenshot is not None:
        shot = take_screenshot(out, screenshot)
    return ReportResult(out, n_front, tuple(named), linked, None if study.cloud is None else study.cloud.n_total,
                        None if study.cloud is None else len(study.cloud.columns["speed_m_s"]), cal_path,
                        tuple(notes), None if sols is None else sols.path, shot)


def _comparison(study, other_dir: Path, figs: dict, notes: dict, shown) -> str:
    """The comparison section's table; adds its chart to ``figs`` and its note to ``notes``."""
    other = read_study(other_dir)
    a, b = summarise(study), summarise(other)
    label_a = f"{a['kind']} ({shown(study.study_dir)})"
    label_b = f"{b['kind']} ({shown(other.study_dir)})"
    figs["fig-compare"] = figures.fig_compare((study.front, other.front), (label_a, label_b))

    rows = [("front designs", a["n_front"], b["n_front"]),
            ("hypervolume (speed x efficiency), mm/s", f"{a['hypervolume_m_s'] * 1e3:.4f}",
             f"{b['hypervolume_m_s'] * 1e3:.4f}"),
            ("top speed at the power limit, cm/s", f"{a['top_speed_m_s'] * 100:.3f}", f"{b['top_speed_m_s'] * 100:.3f}"),
            (f"best efficiency at >= {DEFAULT_COMPARE_SPEED_M_S * 100:g} cm/s",
             pct(a["best_efficiency_above_min_speed"]), pct(b["best_efficiency_above_min_speed"]))]
    for s_ in (a, b):
        g = s_.get("gradient")
        if g:
            rows.append((f"gradient of the {s_['stiffness']} front",
                         f"{g['share_stiffer_root'] * 100:.0f} % stiffer root, {g['share_uniform'] * 100:.0f} % "
                         f"uniform, {g['share_stiffer_tip'] * 100:.0f} % stiffer tip", ""))
        p = s_.get("planform")
        if p:
            rows.append((f"planform of the {s_['kind']} front", f"{p['share_expanding'] * 100:.0f} % taller at the tip, "
                         f"median tip / root height {p['median_tip_to_root_height']:.3f}", ""))
    notes["compare"] = ("<p class='note'>Both fronts from their front.csv; the numbers are those of "
                        "<code>fin-designer compare</code> (docs/study.md \"Does grading pay?\", \"Does a planform pay?\").</p>")
    return page.table(("quantity", label_a, label_b), rows)


__all__ = ["ReportResult", "build_report"]
