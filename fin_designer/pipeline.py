"""The main job: calibration -> study -> front -> Fin1..Fin4 -> print files, in one call.

:func:`run_pipeline` chains the stages' own library entry points; it adds no physics of its own.
Every output goes under one run directory (default ``runs/pipeline/``), so a run never touches the
repository's shipped calibration, solutions or exports::

    runs/pipeline/
        calibration.toml        fitted from the load-cell CSV (default data/loadcell.csv)
        calibration-fig6.png
        study/                  study.sqlite, front.csv, guidelines.json, solutions.toml
        figures/                Figs. 7-10
        exports/Fin1 .. Fin4/   3MF, per-material STL, STEP, build sheet, preview
        report.html             the design report (last stage; `fin-designer report`)
        summary.json

The calibration comes first so its printable modulus range bounds the study's E gene
(docs/study.md, "The problem"). A rerun continues a finished or interrupted study (same settings) instead
of starting over; ``fresh=True`` starts over.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from fin_designer import paths
from fin_designer.errors import ExportError, StudyError
from fin_designer.fileio import atomic_write_text, transaction
from fin_designer.ownership import Kind, Outputs, check_name_length, json_keys
from fin_designer.optimize.solutions import DEFAULT_MIN_SPEED_M_S, SOLUTIONS
from fin_designer.stiffness import KINDS, PLANFORMS

#: The built-in defaults of `fin-designer pipeline`: a study of 160,800 swims that finishes in
#: about 3.5 min on 2 cores and finds a front from 3.5 to 5.7 cm/s (a population of 100 converges
#: on the fast knee alone: docs/study.md "The pipeline's default study"). The paper's scale is
#: fin_designer.optimize.scale.PAPER_SCALE.
QUICK = {"population": 200, "generations": 200, "replicates": 4}

#: The stages timed in the summary and ``summary.json``'s ``stage_times_s`` (wall seconds, and their
#: ``total``: a slow run says where its time went), in order: calibrate (the load-cell fit and
#: Fig. 6, with the fit that checks it before anything is written), study (run or resume, or the
#: read of a finished one), select (Fin1..FinN with their robustness check), front (front.csv,
#: guidelines.json, Figs. 7-10), export (the print files) and report (report.html).
STAGES = ("calibrate", "study", "select", "front", "export", "report")
#: The output kind of ``summary.json`` (fin_designer/ownership.py): recognised by its keys.
PIPELINE_SUMMARY = Kind("pipeline-summary", "a pipeline summary.json", json_keys("run_dir", "study_dir", "fins"))


def default_run_dir(printer: str = paths.DEFAULT_PRINTER, stiffness: str = "uniform", paper: bool = False,
                    planform: str = "rectangle") -> Path:
    """The run directory of a pipeline without ``--out``: ``runs/pipeline`` for the defaults, and
    one of its own for every other printer, stiffness or the paper's scale (``runs/pipeline-j750``,
    ``runs/pipeline-graded``, ``runs/pipeline-paper``, ``runs/pipeline-j750-graded`` ...), so a
    run for another printer never meets a study made with another calibration's printable cores."""
    parts = ["pipeline", *(str(v) for v, default in ((printer, paths.DEFAULT_PRINTER), (stiffness, "uniform"),
                                                     (planform, "rectangle")) if v != default)]
    if paper:
        parts.append("paper")
    return paths.project_root() / "runs" / "-".join(parts)


@dataclass(frozen=True)
class FinRow:
    """One named fin of the final table (SI)."""

    name: str
    speed_m_s: float
    efficiency: float
    power_W: float
    modulus_target_Pa: float
    modulus_achieved_Pa: float
    t_inner_m: float
    core_layers: int
    directory: Path
    invalid_fraction: float = float("nan")  #: of its tolerance samples ([solutions.robustness])
    speed_m_s_p10: float = float("nan")  #: 10th percentile speed over them, m/s


@dataclass(frozen=True)
class PipelineReport:
    """What the pipeline did and where every file went."""

    run_dir: Path
    study_dir: Path
    calibration_path: Path
    solutions_path: Path
    figures: dict[str, Path]
    fins: tuple[FinRow, ...]
    study: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    report_path: Path | None = None
    stage_times_s: dict = field(default_factory=dict)  #: STAGES -> wall time, s, and "total"

    def as_dict(self, relative: bool = False) -> dict:
        """JSON-able; ``relative`` names every path relative to the run directory (for the
        summary.json written into it, so no written file holds a local absolute path)."""
        def name(p):
            if not relative:
                return str(p)
            try:
                return Path(p).relative_to(self.run_dir).as_posix() or "."
            except ValueError:
                return Path(p).name

        return {
            "run_dir": "." if relative else str(self.run_dir),
            "study_dir": name(self.study_dir),
            "calibration": name(self.calibration_path),
            "solutions": name(self.solutions_path),
            "figures": {k: name(v) for k, v in self.figures.items()},
            "fins": [{**{k: v for k, v in vars(f).items() if k != "directory"}, "directory": name(f.directory)}
                     for f in self.fins],
            "study": self.study,
            "warnings": list(self.warnings),
            "report": None if self.report_path is None else name(self.report_path),
            "stage_times_s": dict(self.stage_times_s),
        }

    def summary_lines(self) -> list[str]:
        """What the run did and where every file went, as `fin-designer pipeline` prints it below
        its table of fins."""
        out, s, t = [], self.study, self.stage_times_s
        selection = s.get("selection", {})
        if "robust_rule" in selection:
            out.append(f"every fin is {selection['robust_rule']} over {selection['robust_samples']} tolerance "
                       f"samples ({len(selection['skipped'])} candidate(s) skipped)")
        if s.get("reused"):
            st = s.get("stored") or {}
            took = "" if st.get("wall_time_s") is None else f", which took {st['wall_time_s']:.0f} s"
            how = (f"reused the stored study: nothing left to run; it was made {st.get('created_utc')} to "
                   f"{st.get('finished_utc')}{took}")
        else:
            how = f"{s['elapsed_s']:.0f} s, {s['executor']}"
        out.append(f"\nstudy: {s['replicates']} x {s['population']} x {s['generations_done']} "
                   f"({s['n_evaluated']} swims, {how}), front of {s.get('front_size')} designs")
        planform = "" if s.get("planform", "rectangle") == "rectangle" else f", planform {s['planform']}"
        out.append(f"stiffness: {s['stiffness']}{planform}; predictions are of the printed parts")
        if t:
            out.append("stages: " + ", ".join(f"{k} {v:.1f} s" for k, v in t.items() if k != "total")
                       + f" (total {t['total']:.1f} s)")
        out += [f"warning: {w}" for w in self.warnings]
        return out + ["\nwritten:", f"  calibration   {self.calibration_path}",
                      f"  study         {self.study_dir}  (study.sqlite, front.csv, guidelines.json)",
                      f"  solutions     {self.solutions_path}",
                      *(f"  {k:<13} {v}" for k, v in self.figures.items()),
                      *(f"  {f.name:<13} {f.directory}/" for f in self.fins),
                      f"  summary       {self.run_dir / 'summary.json'}",
                      f"  report        {self.report_path}  (open it in a browser)"]


def _stored_span(study_dir: Path) -> dict:
    """When a stored study was made: created and last generation finished (UTC, ISO) and the wall
    time between them, s (it includes any pause between an interruption and its resume)."""
    import datetime as _dt

    from fin_designer.optimize.store import StudyStore

    store = StudyStore.open(study_dir)
    try:
        created = store.meta().get("created_utc")
        finished = store.conn.execute("SELECT MAX(finished_utc) FROM generations").fetchone()[0]
    finally:
        store.close()
    try:
        span = (_dt.datetime.fromisoformat(finished) - _dt.datetime.fromisoformat(created)).total_seconds()
    except (TypeError, ValueError):
        span = None
    return {"created_utc": created, "finished_utc": finished, "wall_time_s": span}


@transaction()
def run_pipeline(out_dir=None, *, loadcell=None, population: int | None = None, generations: int | None = None,
                 replicates: int | None = None, seed: int = 1, workers: int | None = None, scheduler=None,
                 robot=None, count: int = 4, min_speed_m_s: float | None = DEFAULT_MIN_SPEED_M_S, step: bool = True,
                 fresh: bool = False, progress: bool | None = True, printer: str = paths.DEFAULT_PRINTER,
                 force: bool = False, stiffness: str = "uniform", planform: str = "rectangle") -> PipelineReport:
    """Run the whole pipeline on built-in defaults (:data:`QUICK`) or the given scale.

    out_dir : run directory (default :func:`default_run_dir`: ``runs/pipeline`` under the project
        root, ``runs/pipeline-PRINTER`` for another printer, ``-graded`` for graded cores).
    loadcell : load-cell CSV for the calibration (default ``data/loadcell.csv``).
    population, generations, replicates, seed, workers, scheduler : the study (see
        :func:`fin_designer.optimize.runner.run_study`).
    robot : a RobotProfile (default: the shipped profile).
    count : how many named fins to select and export.
    min_speed_m_s : name fins only on the front at least this fast (default 2 cm/s, as the shipped
        study: below it efficiency climbs to the model's validity edge; studies/paper/README.md).
    step : also write STEP files (the slowest writer).
    printer : printer name (``materials/<name>.toml``): the calibration and the print files use it.
    fresh : delete an existing run directory's study and start over (only a study store
        fin-designer recognises; any other file in the study directory is kept).
    force : replace outputs fin-designer did not write (docs/robustness.md); never an input.
    stiffness : ``"uniform"`` (the paper's one core) or ``"graded"`` (root and tip cores, a stepped
        core; docs/study.md "Graded fins").
    planform : ``"rectangle"`` (the paper's one height) or ``"taper"`` (a root and a tip height;
        docs/study.md "Planforms"), with either stiffness.

    All or nothing: the printer, the robot, the load-cell fit and every output path are checked
    before anything is written; the whole run is one :func:`fin_designer.fileio.transaction`
    (the decorator), so a stage that fails puts every earlier output of
    this run back as it was. The study itself is kept (it is resumable by design).
    """
    from fin_designer.calibration import calibrate_file
    from fin_designer.calibration.model import CALIBRATION
    from fin_designer.calibration.plot import CALIBRATION_FIGURE
    from fin_designer.export import EXPORT, export_dir_name, export_solutions, legacy_export
    from fin_designer.materials import load_printer
    from fin_designer.optimize.damping import study_stiffness
    from fin_designer.optimize.executors import check_scheduler_address
    from fin_designer.optimize.figures import FIGURE_FILES, GRADED_FIGURE, STUDY_FIGURE
    from fin_designer.optimize.front import FRONT_KIND, GUIDELINES_KIND, guidelines_si, write_front_outputs
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.select import select_solutions
    from fin_designer.optimize.solutions import check_latest_record
    from fin_designer.optimize.state import check_scale
    from fin_designer.optimize.store import STUDY, db_path
    from fin_designer.report import REPORT, build_report
    from fin_designer.robot import load_robot

    run_dir = Path(out_dir) if out_dir is not None else default_run_dir(printer, stiffness, planform=planform)
    loadcell = Path(loadcell) if loadcell is not None else paths.project_root() / "data" / "loadcell.csv"
    robot = robot if robot is not None else load_robot()
    study_dir = run_dir / "study"
    cal_path, fig6 = run_dir / "calibration.toml", run_dir / "calibration-fig6.png"
    # everything that can be checked, before anything is written
    if run_dir.exists() and not run_dir.is_dir():
        raise ExportError(f"--out {run_dir} is a file, not a directory; choose another --out")
    load_printer(printer)
    check_scale(population, generations, replicates)
    if isinstance(scheduler, str):
        check_scheduler_address(scheduler)
    check_name_length(run_dir, "--out")
    started = time.perf_counter()
    cal = calibrate_file(loadcell, out=cal_path, plot=None, printer=printer, write=False)
    check_s = time.perf_counter() - started
    check_latest_record()  # written last, after the study: checked before anything
    outputs = Outputs((loadcell, cal.ringdown_path), force)
    outputs.file(cal_path, CALIBRATION)
    outputs.file(fig6, CALIBRATION_FIGURE, "--out")
    if study_dir.exists() and not study_dir.is_dir():
        raise ExportError(f"{study_dir} is a file, not a study directory; choose another --out")
    if fresh and study_dir.is_dir() and not STUDY.recognise(db_path(study_dir)):
        raise StudyError(f"{study_dir} holds no fin-designer study; --fresh removes only a study, so nothing "
                         "was removed: choose another --out")
    for path, kind in ((study_dir / "solutions.toml", SOLUTIONS), (study_dir / "front.csv", FRONT_KIND),
                       (study_dir / "guidelines.json", GUIDELINES_KIND), (run_dir / "report.html", REPORT),
                       (run_dir / "summary.json", PIPELINE_SUMMARY),
                       *((run_dir / "figures" / f, STUDY_FIGURE) for f in (*FIGURE_FILES.values(), *GRADED_FIGURE.values()))):
        outputs.file(path, kind, "--out")
    for k in range(1, count + 1):
        outputs.directory(run_dir / "exports" / export_dir_name(f"Fin{k}", printer), EXPORT, "--out",
                          legacy=legacy_export(f"Fin{k}"))
    if stiffness not in KINDS:
        raise StudyError(f"unknown stiffness {stiffness!r}; use {' or '.join(map(repr, KINDS))}")
    if planform not in PLANFORMS:
        raise StudyError(f"unknown planform {planform!r}; use {' or '.join(map(repr, PLANFORMS))}")

    times: dict[str, float] = {}
    clock = [time.perf_counter()]

    def lap(stage: str) -> None:
        now = time.perf_counter()
        times[stage] = now - clock[0]
        clock[0] = now

    cal = calibrate_file(loadcell, out=cal_path, plot=fig6, printer=printer, force=force)
    warnings = list(cal.warnings)
    lap("calibrate")
    times["calibrate"] += check_s  # the fit that checked the load-cell file before the output checks

    scale = {**QUICK, **{k: v for k, v in (("population", population), ("generations", generations),
                                           ("replicates", replicates)) if v is not None}}
    resume = not fresh and (study_dir / "study.sqlite").exists()
    try:  # --fresh removes the store only once run_study holds the study's lock
        info = run_study(study_dir, **scale, seed=seed, workers=workers, scheduler=scheduler, resume=resume,
                         robot=robot, **study_stiffness(cal.calibration), progress=progress,
                         stiffness=stiffness, planform=planform, fresh=fresh, force=force)
    except StudyError as exc:
        if resume:
            raise StudyError(f"{exc} (the run directory {run_dir} holds an earlier pipeline study; "
                             "pass --fresh to start over or --out DIR for a new run)") from None
        raise
    lap("study")
    solutions, solutions_path, selection = select_solutions(study_dir, count=count, min_speed_m_s=min_speed_m_s,
                                                               record_as="pipeline", force=force)
    lap("select")
    front, stats, written = write_front_outputs(study_dir, figures_dir=run_dir / "figures", solutions=solutions,
                                                min_speed_m_s=min_speed_m_s, force=force)
    lap("front")
    # the written calibration file, so each build sheet records its name and sha256
    reports = export_solutions(solutions.solutions, run_dir / "exports", calibration=cal_path, robot=robot,
                               step=step, printer=printer, solution_source=str(solutions_path), force=force)
    lap("export")
    fins = []
    per_fin: dict[str, list[str]] = {}  # one line per distinct export warning, naming its fins
    for sol, rep in zip(solutions.solutions, reports):
        lay = rep.layup
        p = sol.predicted
        fins.append(FinRow(sol.name, p.get("speed_m_s", float("nan")), p.get("efficiency", float("nan")),
                           p.get("power_W", float("nan")), lay.modulus_target_Pa, lay.modulus_achieved_Pa,
                           lay.t_inner_m, lay.core_layers, rep.directory,
                           sol.robustness.get("invalid_fraction", float("nan")),
                           sol.robustness.get("speed_m_s_p10", float("nan"))))
        for w in rep.warnings:
            per_fin.setdefault(w, []).append(sol.name)
    warnings.extend(f"{', '.join(names)}: {w}" for w, names in per_fin.items())
    figures = {k: v for k, v in written.items() if k not in ("front_csv", "guidelines_json")}
    reused = resume and info.resumed_from >= info.settings.generations  # nothing left to run
    study = {"generations_done": info.generations_done, "n_evaluated": info.n_evaluated,
             "population": info.settings.population, "replicates": info.settings.replicates,
             "seed": info.settings.seed, "elapsed_s": info.elapsed_s, "executor": info.executor,
             "reused": bool(reused), "stored": _stored_span(study_dir) if reused else None,
             "front_size": stats.get("n_front"), "guidelines": guidelines_si(front),
             "selection": selection, "stiffness": info.settings.problem.stiffness.mode,
             "planform": "taper" if info.settings.problem.planform_segments else "rectangle"}
    if "note" in selection:
        warnings.append(f"select: {selection['note']}")
    page = build_report(study_dir, run_dir / "report.html", calibration=cal_path, solutions=solutions_path,
                        exports=run_dir / "exports", robot=robot, min_speed_m_s=min_speed_m_s, force=force)
    lap("report")
    times["total"] = sum(times[k] for k in STAGES)
    report = PipelineReport(run_dir, study_dir, cal_path, solutions_path, figures, tuple(fins), study,
                            tuple(dict.fromkeys(warnings)), page.path, {k: times[k] for k in (*STAGES, "total")})
    atomic_write_text(run_dir / "summary.json", json.dumps(report.as_dict(relative=True), indent=2, default=str) + "\n")
    return report
