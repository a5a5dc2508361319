"""Print-ready export of a named solution: 3MF, per-material STL, STEP, build sheet, preview.

One module per format (trimesh-style): :mod:`.threemf` (lib3mf), :mod:`.stl`, :mod:`.step`
(cadquery, imported lazily), each with its writer and re-reader in the one table of print formats,
:data:`.formats.FORMATS`; then :mod:`.buildsheet` and :mod:`.preview`. :func:`export_solution`
resolves every input first (so bad input fails before anything is built), builds and validates
the solid, then writes everything into a temporary sibling of ``<out_dir>/<name>/`` with
:func:`fin_designer.fileio.atomic_directory`, re-reads each file with an independent reader, and
swaps the directory in only when all of that succeeded.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from fin_designer import paths
from fin_designer.errors import CalibrationError, DataFileError, ExportError, GeometryError, InputError
from fin_designer.export import buildsheet, preview
from fin_designer.export.formats import FORMATS
from fin_designer.fileio import atomic_directory, read_text, sha256_file, transaction
from fin_designer.genome import DAMPING, MODULUS
from fin_designer.geometry import (
    MountProfile,
    Planform,
    build_solid,
    layout,
    load_mount,
    validate_solid,
)
from fin_designer.geometry.composite import Layup, fin_layup
from fin_designer.ownership import Kind, Outputs, marked_files, schema_key
from fin_designer.robot import RobotProfile, load_robot
from fin_designer.optimize.solutions import NamedSolution

__all__ = ["DEFAULT_MOUNT", "ExportPlan", "ExportReport", "export_files", "export_solution", "export_solutions",
           "prepare"]

#: Sentinel for ``mount=``: the shipped profiles/mount-servo-horn.toml.
DEFAULT_MOUNT = "default"

@dataclass(frozen=True, eq=False)
class ExportPlan:
    """Everything resolved, built and validated for one solution before any file is written.

    materials : material name -> Material; roles : "skin"/"core" -> material name (the printer's).
    """

    solution: NamedSolution
    robot: RobotProfile
    calibration: object
    calibration_info: dict
    printer: object
    materials: dict
    roles: dict
    layup: object
    outline: object
    solid: object
    solid_report: object
    predicted: dict
    not_given: tuple = ()

    @property
    def colors(self) -> dict[str, str]:
        """Material name -> display colour "#RRGGBB"."""
        return {m: mat.display_color for m, mat in self.materials.items()}

    @property
    def volumes_mm3(self) -> dict[str, float]:
        return self.solid.volume_by_material_mm3()

    @property
    def mass_kg(self) -> dict[str, float]:
        return {m: v * 1e-9 * self.materials[m].density_kg_m3 for m, v in self.volumes_mm3.items()}


@dataclass(frozen=True)
class ExportReport:
    """One solution's export: where the files are and the numbers they were built from (SI).

    files : kind ('3mf', 'stl:<material>', 'step', 'build_json', 'build_md', 'png') -> final path.
    """

    name: str
    directory: Path
    files: dict[str, Path]
    layup: Layup
    volumes_mm3: dict[str, float]
    mass_kg: dict[str, float]
    warnings: tuple[str, ...] = ()
    checks: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"name": self.name, "directory": str(self.directory), "files": {k: str(v) for k, v in self.files.items()},
                "layup": self.layup.as_dict(), "volumes_mm3": dict(self.volumes_mm3), "mass_kg": dict(self.mass_kg),
                "warnings": list(self.warnings), "checks": self.checks}


def _calibration(calibration):
    """(Calibration, the build sheet's record of it). A file is named by :func:`paths.portable_name`
    (no local absolute path) plus its sha256; an object passed in memory has no file to name."""
    from fin_designer.calibration import Calibration, load_calibration

    if isinstance(calibration, Calibration):
        cal, where, digest = calibration, "in memory (not saved to a file)", ""
    else:
        path = Path(calibration) if calibration is not None else paths.default_calibration_path()
        cal, where, digest = load_calibration(path), paths.portable_name(path), sha256_file(path)
    lo, hi = cal.printable_range_Pa
    return cal, {"path": where, "sha256": digest, "kind": cal.kind, "params": dict(cal.params),
                 "printable_range_Pa": [lo, hi], "layer_pitch_m": cal.layer_pitch_m, "printer": cal.printer,
                 "synthetic": cal.synthetic, "source_path": cal.source_path, "source_sha256": cal.source_sha256,
                 "created": cal.created}


def _check_printer(cal, printer, allow_other_printer: bool) -> list[str]:
    """Refuse a calibration made on another printer unless overridden; the notes to report."""
    notes = []
    if not cal.printer:
        notes.append(f"the calibration records no printer; it is assumed to be from the {printer.name}")
    elif cal.printer != printer.name:
        if not allow_other_printer:
            raise CalibrationError(
                f"the calibration was made on the {cal.printer}, but the export targets the {printer.name}; "
                f"calibrate on the {printer.name} (`fin-designer calibrate CSV --printer {printer.name} --out FILE`, "
                f"then --calibration FILE) or pass --allow-other-printer to use it anyway")
        notes.append(f"the calibration was made on the {cal.printer}, not the {printer.name} "
                     f"(--allow-other-printer): its moduli describe the other printer's materials")
    if abs(cal.layer_pitch_m - printer.layer_pitch_m) > 1e-9 * printer.layer_pitch_m:
        notes.append(f"the calibration snaps to {cal.layer_pitch_m * 1e6:.3g} um layers but the {printer.name} "
                     f"prints {printer.layer_pitch_m * 1e6:.3g} um layers: the interfaces will not fall on its layers")
    if cal.synthetic:
        notes.append("the calibration was fitted to SYNTHETIC load-cell data, not to printed specimens: "
                     "the core thicknesses are placeholders until you calibrate your printer")
    return notes


def _on_grid(value_m: float, step_m: float) -> float:
    """``value_m`` rounded to whole steps of the printer's dimension grid (no 149.999999 mm)."""
    return float(f"{round(value_m / step_m) * step_m:.12g}")


def _printed_design(solution: NamedSolution, layup):
    """The design that gets printed: the layup's achieved modulus and, when the calibration has
    ring-down data, the printed core's calibrated damping."""
    d = solution.design
    n = d.layout.n_segments  # a graded fin: every segment's calibrated E (and zeta) of its own step
    steps = layup.segment_layups()[:n]
    zetas = tuple(z if s.damping_ratio is None else float(s.damping_ratio) for s, z in zip(steps, d.segments(n)[1]))
    return d.with_segments({MODULUS: tuple(float(s.modulus_achieved_Pa) for s in steps), DAMPING: zetas})


def _swim_numbers(design, robot) -> dict:
    from fin_designer.simulate import swim

    r = swim(design, robot)
    out = {k: float(getattr(r, k)) for k in ("speed_m_s", "efficiency", "power_W")}
    out = {k: (v if math.isfinite(v) else None) for k, v in out.items()}  # an invalid swim has no numbers
    return {**out, "valid": bool(r.valid)}


def _predict(solution: NamedSolution, layup, robot: RobotProfile, predict: bool) -> dict:
    """The prediction of the part that gets printed (docs/export.md "Predicted swimming"): the
    solutions file's when its genes are the printed part (a printable-cores study, or select's
    printed parts), else a swim of the printed part, with the design as asked beside it."""
    printed = _printed_design(solution, layup)
    same = np.array_equal(printed.to_genes(), solution.design.to_genes())
    if solution.predicted and same:
        return {**solution.predicted, "printed_part": True,
                "source": "solutions file: the printed part, as simulated at selection"}
    if not predict:
        return {"source": "motion genes not given; pass --amplitude and --frequency to predict the printed part"}
    out = {**_swim_numbers(printed, robot), "printed_part": True,
           "source": f"fin_designer.simulate.swim of the printed part ({printed.layout.core_text(printed.to_genes())}) with robot {robot.name}"}
    d = solution.design
    asked = dict(solution.predicted) if solution.predicted else _swim_numbers(d, robot)
    out["as_designed"] = {**{k: asked[k] for k in ("speed_m_s", "efficiency", "power_W", "valid") if k in asked},
                          "modulus_Pa": d.modulus_Pa, "damping_ratio": d.damping_ratio,
                          **d.segment_fields()}  # a graded fin's every segment
    return out


def _with_calibrated_damping(solution: NamedSolution, cal, printer, not_given):
    """When the user gave no damping, the design takes the printed core's calibrated damping (not
    a box midpoint); -> (solution, not_given without the damping)."""
    if "damping_ratio" not in not_given or not getattr(cal, "has_damping", False):
        return solution, tuple(not_given)
    try:
        core = cal.snap(solution.design.modulus_Pa, printer)
    except CalibrationError:
        return solution, tuple(not_given)  # the layup reports the range error in its own words
    zeta = float(cal.damping_ratio_at(core.t_inner_m))
    return (replace(solution, design=replace(solution.design, damping_ratio=zeta)),
            tuple(g for g in not_given if g != "damping_ratio"))


def prepare(solution: NamedSolution, *, calibration=None, robot=None, mount=DEFAULT_MOUNT,
            corner_radius_m: float = 0.0, printer=paths.DEFAULT_PRINTER, allow_other_printer: bool = False,
            predict: bool = True, not_given=()) -> ExportPlan:
    """Resolve inputs, compute the layup, build and validate the solid (writes nothing).

    printer : a name in ``materials/`` or a Printer; its skin and core materials name every body.
    allow_other_printer : accept a calibration that records another printer (with a warning).
    """
    from fin_designer.materials import Printer, load_printer, load_printer_materials

    robot = robot if isinstance(robot, RobotProfile) else load_robot(robot)
    cal, cal_info = _calibration(calibration)
    printer = printer if isinstance(printer, Printer) else load_printer(printer)
    by_role = load_printer_materials(printer)
    materials = {m.name: m for m in by_role.values()}
    roles = {role: m.name for role, m in by_role.items()}
    notes = _check_printer(cal, printer, allow_other_printer)
    solution, not_given = _with_calibrated_damping(solution, cal, printer, not_given)
    predict = predict and not not_given
    try:
        solution.design.segments(robot.n_segments)  # per-segment genes for another robot's segments: refused
        layup = fin_layup(solution.design, robot, cal, printer, solution.part)
    except (CalibrationError, GeometryError, InputError) as exc:
        raise type(exc)(f"{solution.name}: {exc}") from None
    if notes:
        layup = replace(layup, warnings=tuple(notes) + layup.warnings)
    step = printer.dimension_step_m
    d = solution.design
    length, height, radius = (_on_grid(v, step) for v in (d.length_m, d.height_m, corner_radius_m))
    if not (length > 0 and height > 0):
        raise InputError(f"{solution.name}: the fin {d.length_m * 1e3:.4g} x {d.height_m * 1e3:.4g} mm rounds to "
                         f"nothing on the printer's {step * 1e3:.3g} mm grid; give a larger fin")
    planform = Planform.of_heights(length, [_on_grid(v, step) for v in d.segment_heights_m or (d.height_m,)], radius)
    if mount is not None and not isinstance(mount, MountProfile):
        mount = load_mount(None if mount == DEFAULT_MOUNT else mount)
    outline = layout(planform, mount)
    solid = build_solid(outline, layup, roles)
    report = validate_solid(solid, tuple(s * 1e3 for s in printer.tray_size_m))
    predicted = _predict(solution, layup, robot, predict)
    if predicted.get("valid") is False:
        layup = replace(layup, warnings=layup.warnings + (
            f"the printed part (E {layup.modulus_achieved_Pa / 1e9:.4g} GPa) is invalid in the model (a joint folds "
            "past 90 deg or the swim leaves the model): no swim can be predicted for it; choose another fin or core",))
    return ExportPlan(solution, robot, cal, cal_info, printer, materials, roles, layup, outline, solid, report,
                      predicted, tuple(not_given))


def export_dir_name(name: str, printer=paths.DEFAULT_PRINTER) -> str:
    """The directory an export of fin ``name`` for ``printer`` (a name or Printer) goes to inside
    its export root: ``name`` for the default printer (``exports/Fin3/``), ``name-PRINTER`` for
    any other (``Fin3-j750``), so exports of one fin for two printers never replace each other."""
    printer_name = getattr(printer, "name", None) or str(printer)
    return name if printer_name == paths.DEFAULT_PRINTER else f"{name}-{printer_name}"


def export_files(name: str, materials) -> list[tuple[str, str, str]]:
    """(key, label, file name) of every file an export of fin ``name`` writes, its STLs one per
    material of ``materials``: the print formats of :data:`FORMATS` in order, then the build
    sheet (Markdown and JSON) and the preview."""
    return [*((key, fmt.name.upper() + (f" {m}" if m else ""), file)
              for fmt in FORMATS for key, file, m in fmt.files(name, materials)),
            ("build_md", "build sheet", f"{name}-build.md"), ("build_json", "build sheet JSON", f"{name}-build.json"),
            ("png", "preview", f"{name}.png")]


#: The output kind of an export directory (fin_designer/ownership.py): its marker.
EXPORT = Kind("export", "an export directory")


def legacy_export(name: str):
    """Recognises an export directory made before the marker: it holds ``NAME-build.json`` of the build-sheet schema."""
    return lambda directory: schema_key("fin-designer/build-sheet@", json.loads)(Path(directory) / f"{name}-build.json")


def _old_sheet(final: Path, name: str) -> dict:
    """The build sheet of the export already in ``final`` (``{}`` when none is readable; read as
    :func:`fin_designer.ownership.legacy_export` reads it, so a FIFO or device is never opened for reading)."""
    try:
        data = json.loads(read_text(final / f"{name}-build.json", "build sheet"))
    except (DataFileError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _other_printer(final: Path, name: str, printer_name: str) -> str | None:
    """The printer an export already in ``final`` was made for, when it is another one."""
    old = _old_sheet(final, name).get("printer")
    old = old.get("name") if isinstance(old, dict) else old
    return old if isinstance(old, str) and old and old != printer_name else None


def _earlier_step(final: Path, tmp: Path, name: str, files: dict[str, Path]) -> tuple[Path | None, str | None]:
    """A re-export without STEP: the STEP fin-designer wrote into ``final`` earlier, copied into
    ``tmp`` when it still describes this part (every per-material STL byte-identical to the one its
    build sheet recorded), and the line that says what happened to it (``None``: there was none)."""
    old_step = final / f"{name}.step"
    if not old_step.is_file() or f"{name}.step" not in (marked_files(final) or set()):
        return None, None
    recorded = _old_sheet(final, name).get("files")
    stls = [p for k, p in files.items() if k.startswith("stl:")]
    same = isinstance(recorded, dict) and bool(stls) and all(recorded.get(p.name) == sha256_file(p) for p in stls) \
        and recorded.get(old_step.name) == sha256_file(old_step)
    if same:
        shutil.copy2(old_step, tmp / old_step.name)
        return tmp / old_step.name, f"kept the earlier {old_step.name}: the part is unchanged (its STL files are " \
                                    "byte-identical to the ones the STEP was exported with)"
    return None, (f"removed the earlier {old_step.name}: it described another part (the STL files changed); "
                  f"export without --no-step for a new one")


def _write_all(tmp: Path, plan: ExportPlan, *, step: bool, solution_source: str, final: Path) -> ExportReport:
    """Write every file of ``plan`` into ``tmp``, each re-read and checked; the report names them
    as they will be in ``final``."""
    name, d = plan.solution.name, plan.solution.design
    names = {key: file for key, _, file in export_files(name, plan.solid.materials())}
    files: dict[str, Path] = {}
    checks: dict = {"solid": plan.solid_report.as_dict()}
    for fmt in FORMATS:
        if fmt.optional and not step:
            continue
        for key, file_name, material in fmt.files(name, plan.solid.materials()):
            files[key] = fmt.write(tmp / file_name, plan, material)
            checks[key] = fmt.check(files[key], plan, material)
    notes: tuple[str, ...] = ()
    if not step:
        kept, note = _earlier_step(final, tmp, name, files)
        if kept is not None:
            files["step"] = kept
        notes = (note,) if note else ()
    heights_cm = "/".join(f"{h * 100:.1f}" for h in (d.segment_heights_m or (d.height_m,)))  # a planform's, root first
    files["png"] = preview.write_png(tmp / names["png"], plan.solid, plan.layup, plan.colors,
                                     f"{name}: {d.length_m * 100:.1f} x {heights_cm} cm, " + plan.layup.modulus_text())
    sheet = buildsheet.build_sheet(plan, solution_source=solution_source, checks=checks, step=step,
                                   files={p.name: sha256_file(p) for p in files.values()})
    files["build_json"] = buildsheet.write_json(tmp / names["build_json"], sheet)
    files["build_md"] = buildsheet.write_markdown(tmp / names["build_md"], sheet)
    return ExportReport(name=name, directory=final, files={k: final / p.name for k, p in files.items()},
                        layup=plan.layup, volumes_mm3=plan.volumes_mm3, mass_kg=plan.mass_kg,
                        warnings=(*plan.layup.warnings, *notes), checks=checks)


def export_solutions(solutions, out_dir=None, *, calibration=None, robot=None, mount=DEFAULT_MOUNT,
                     step: bool = True, corner_radius_m: float = 0.0, printer=paths.DEFAULT_PRINTER,
                     allow_other_printer: bool = False, predict: bool = True,
                     solution_source: str = "", not_given=(), force: bool = False, inputs=()) -> list[ExportReport]:
    """Export several solutions to ``<out_dir>/<name>/`` each (default out_dir: ``exports/``;
    ``<name>-PRINTER/`` for a printer other than the Connex350, :func:`export_dir_name`).

    All or nothing: every name and every target directory is checked (:func:`name_problem`;
    :class:`fin_designer.ownership.Outputs`: a directory is rebuilt only when fin-designer made it,
    ``force`` overrides, never when it holds an input) and every solution is prepared and validated
    before the first directory is written, so an out-of-range modulus in any of them writes nothing
    at all. All directories are built aside and swapped in only when every one is complete; a
    rebuilt directory keeps the files a user added to it. ``inputs``: files the caller read
    (the solutions file); the calibration, robot and mount given as paths are added.
    """
    out_dir = Path(out_dir) if out_dir is not None else paths.exports_dir()

    solutions = list(solutions)
    seen: dict[str, str] = {}
    for s in solutions:
        bad = name_problem(s.name)
        if bad:
            raise InputError(bad)
        if s.name.casefold() in seen:  # one directory on a case-insensitive filesystem
            raise InputError(f"two solutions are named {seen[s.name.casefold()]!r} and {s.name!r}; "
                             "give each fin its own name")
        seen[s.name.casefold()] = s.name
    given = [p for p in (calibration, robot, mount, *inputs) if isinstance(p, (str, os.PathLike))]
    outputs = Outputs(given, force)
    printer_name = getattr(printer, "name", None) or str(printer)
    for s in solutions:
        final = out_dir / export_dir_name(s.name, printer_name)
        outputs.directory(final, EXPORT, "--out (or another --name)", legacy=legacy_export(s.name))
        other = None if force else _other_printer(final, s.name, printer_name)
        if other is not None:
            raise ExportError(f"{final} holds {s.name}'s export for the {other}; exporting it for the "
                              f"{printer_name} would replace those files: choose another --out, or pass --force")
    plans = [prepare(s, calibration=calibration, robot=robot, mount=mount, corner_radius_m=corner_radius_m,
                     printer=printer, allow_other_printer=allow_other_printer, predict=predict, not_given=not_given)
             for s in solutions]
    reports = []
    with transaction(), contextlib.ExitStack() as stack:  # every directory complete before the first swap
        for plan in plans:
            final = out_dir / export_dir_name(plan.solution.name, printer_name)
            tmp = stack.enter_context(atomic_directory(final, kind=EXPORT))
            reports.append(_write_all(tmp, plan, step=step, solution_source=solution_source, final=final))
    return reports


#: The longest fin name, in bytes of UTF-8: the files are named after it, and their temporaries
#: add about 30 bytes, under the 255 bytes a file name may have on common filesystems.
MAX_NAME_BYTES = 100


def name_problem(name: str) -> str | None:
    """Why ``name`` cannot name an export directory and its files, or ``None``."""
    n_bytes, n_chars = len(name.encode("utf-8", "surrogatepass")), len(name)
    if n_bytes > MAX_NAME_BYTES:
        extra = "" if n_bytes == n_chars else f" ({n_bytes} bytes in UTF-8)"
        return (f"the name {name[:20]}... is {n_chars} characters{extra}; use at most {MAX_NAME_BYTES} bytes "
                "(the print files are named after it)")
    if not name or name in (".", "..") or "/" in name or "\\" in name or "\0" in name or name.startswith("."):
        return f"the name {name!r} cannot name a directory; use letters, digits, '-' or '_'"
    return None


def export_solution(solution: NamedSolution, out_dir=None, calibration=None, robot=None, mount=DEFAULT_MOUNT,
                    step: bool = True, **options) -> ExportReport:
    """Export one solution to ``<out_dir>/<name>/``: 3MF, one STL per material, STEP (``step=True``),
    build sheet (JSON + Markdown) and PNG preview, every file re-read and checked.

    calibration : a Calibration, a path, or None (calibration/calibration.toml).
    robot : a RobotProfile, a path, or None (profiles/robot-14cm.toml).
    mount : DEFAULT_MOUNT (profiles/mount-servo-horn.toml), a path, a MountProfile, or None (no tab).
    options : the keywords of :func:`export_solutions`: ``corner_radius_m`` (trailing-edge corner
    radius, m; 0 = the model's rectangle), ``printer`` (name in ``materials/`` or Printer: layer
    pitch, tray, materials), ``allow_other_printer`` (use a calibration that records another
    printer, warned, not refused), ``predict``, ``solution_source``, ``not_given``, ``force``.
    Raises InputError/CalibrationError (bad input), GeometryError (validation), ExportError (I/O);
    on any error nothing is left in ``out_dir``.
    """
    return export_solutions([solution], out_dir, calibration=calibration, robot=robot, mount=mount, step=step,
                            **options)[0]
