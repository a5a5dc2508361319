"""The calibrate command as one library call: CSV -> fits -> Calibration -> file (+ Fig. 6).

Everything that can fail (reading, fitting, plotting to memory) happens before anything is
written, and files are written atomically, so bad input never leaves a half-written output.

The specimens must be the robot's laminate (:func:`_check_thickness`: geometry and export can
only use a calibration made at the fin's thickness, so a thickness column in the wrong unit is
caught here, not at export), which the calibration describes as the printer builds it, in whole
layers (:func:`printed_laminate_m`). A file that already holds this calibration is kept byte for
byte (:func:`_kept_unchanged`), so rerunning on unchanged inputs changes no hash. Both are
decisions of docs/calibration.md ("The curve E(t_inner)", "Same inputs, same file").
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import msgspec
import numpy as np
from msgspec.structs import replace

from fin_designer import paths
from fin_designer.calibration.curves import DAMPING_KINDS, KINDS, DampingCurves, ModulusCurves
from fin_designer.calibration.loadcell import ReplicateFit, fit_replicate, read_loadcell, summarize
from fin_designer.calibration.model import (
    _SLACK,
    CALIBRATION,
    SCHEMA,
    Calibration,
    DampingCalibration,
    Source,
    _calibration_from,
    calibration_to_toml_dict,
    save_calibration,
)
from fin_designer.calibration.plot import CALIBRATION_FIGURE, render_fig6
from fin_designer.calibration.prediction_error import prediction_error_of
from fin_designer.csvunits import synthetic_mark
from fin_designer.errors import CalibrationError, DataFileError, FinDesignerError, InputError, require
from fin_designer.fileio import atomic_write_bytes, first_difference, read_text, read_toml, sha256_file, toml_text
from fin_designer.materials import load_printer, load_printer_materials
from fin_designer.ownership import Outputs
from fin_designer.robot import load_robot

MODELS = ("auto", *KINDS)
DEFLECTION_LIMIT = 0.1  # w/L above this: the small-deflection Eq. 7 under-reads E
CV_LIMIT = 0.25  # replicate coefficient of variation above this: suspect specimen
R2_LIMIT = 0.98
THICKNESS_TOLERANCE = 0.05  # specimens' mean thickness vs the robot's fin thickness, relative
#: A specimen modulus outside this range (Pa) is a unit mistake, not a material: 1 kPa to 1 TPa.
PLAUSIBLE_MODULUS_PA = (1e3, 1e12)


@dataclass(frozen=True)
class CalibrationResult:
    """What ``fin-designer calibrate`` computed and wrote."""

    calibration: Calibration
    replicates: tuple[ReplicateFit, ...]
    candidates: dict
    reason: str
    warnings: tuple[str, ...]
    written: Path | None
    plot_written: Path | None
    damping: DampingResult | None
    ringdown_path: Path | None
    printer: object  # the Printer the calibration was made for (its minimum skin)
    unchanged: bool  # the calibration file already held this calibration and was kept
    fin_thickness_m: float  # the robot's fin thickness the laminate is printed for
    measured_thickness_m: float  # the specimens' mean measured thickness

    def laminate(self) -> dict:
        """The laminate the printer builds for the robot's fin, and how far it is from it (SI)."""
        cal, h = self.calibration, self.fin_thickness_m
        return {"layers": cal.total_layers(), "layer_pitch_m": cal.layer_pitch_m,
                "thickness_m": cal.total_thickness_m, "fin_thickness_m": h,
                "difference_m": cal.total_thickness_m - h, "relative_difference": cal.total_thickness_m / h - 1,
                "stiffness_change": (cal.total_thickness_m / h) ** 3 - 1,
                "specimens_measured_thickness_m": self.measured_thickness_m}

    def laminate_text(self) -> str:
        lam = self.laminate()
        same = abs(lam["difference_m"]) < 1e-12
        return (f"laminate: {lam['layers']} layers of {lam['layer_pitch_m'] * 1e6:.3g} um = "
                f"{lam['thickness_m'] * 1e3:.3f} mm, the robot's {lam['fin_thickness_m'] * 1e3:.3f} mm fin in whole "
                f"layers" + ("" if same else f" ({lam['difference_m'] * 1e3:+.3f} mm, {lam['relative_difference']:+.1%}; "
                                              f"K_s {lam['stiffness_change']:+.1%})")
                + f"; specimens measured {lam['specimens_measured_thickness_m'] * 1e3:.3f} mm")

    def as_json(self) -> dict:
        """The --json output, SI (key names carry the units)."""
        cal = self.calibration
        chosen = self.candidates[cal.kind]
        model = {"kind": cal.kind, "total_thickness_m": cal.total_thickness_m,
                 **{k: chosen.quality[k] for k in ("rmse_Pa", "relative_rmse", "loo_relative_rmse")},
                 "params": dict(cal.params), "reason": self.reason}
        if cal.kind == "three-layer":  # E_skin_Pa, E_core_Pa beside the params too
            model |= cal.params
        return {
            "specimens": [{"specimen": s.specimen, "t_inner_mm": s.t_inner_m * 1e3, "E_Pa": s.E_Pa,
                           "E_std_Pa": s.E_std_Pa, "replicates": s.replicates, "r2_min": s.r2_min}
                          for s in cal.specimens],
            "replicates": [{"specimen": r.specimen, "replicate": r.replicate, "n_points": r.n_points,
                            "stiffness_N_m": r.stiffness_N_m, "intercept_N": r.intercept_N, "r2": r.r2,
                            "E_Pa": r.modulus_Pa, "deflection_ratio": r.deflection_ratio} for r in self.replicates],
            "model": model,
            "candidates": {k: f.as_dict() for k, f in self.candidates.items()},
            "printable_range_Pa": list(cal.allowed_modulus_range_Pa(self.printer)),
            "calibrated_range_Pa": list(cal.calibrated_range_Pa),
            "t_inner_range_mm": [cal.t_inner_min_m * 1e3, cal.t_inner_max_m * 1e3],
            "layer_pitch_um": cal.layer_pitch_m * 1e6,
            "layer_range": list(cal.layer_range),
            "laminate": self.laminate(),
            "allowed_core_layers": [c.layers for c in cal.allowed_cores(self.printer)],
            "allowed_modulus_range_Pa": list(cal.allowed_modulus_range_Pa(self.printer)),
            "source": {"path": cal.source_path, "sha256": cal.source_sha256},
            "synthetic": cal.synthetic,
            "printer": cal.printer,
            "warnings": list(self.warnings),
            "written": str(self.written) if self.written else None,
            "unchanged": self.unchanged,
            "plot": str(self.plot_written) if self.plot_written else None,
            "damping": damping_json(self.damping),
            "prediction_error": None if cal.prediction_error is None else cal.prediction_error.as_toml_dict(),
        }


def _check_thickness(path, measured: float, robot) -> None:
    """Refuse specimens that are not the robot's laminate (see the module docstring)."""
    h = robot.fin_thickness_m
    if abs(measured - h) > THICKNESS_TOLERANCE * h:
        raise CalibrationError(
            f"{path}: the specimens average {measured * 1e3:.3f} mm thick but the robot's fin ({robot.name}) is "
            f"{h * 1e3:.3f} mm; a calibration is measured on the fin's laminate: check the thickness column "
            f"and its unit, or pass --robot FILE for a robot whose fin is {measured * 1e3:.3f} mm")


def printed_laminate_m(fin_thickness_m: float, pitch_m: float) -> float:
    """The laminate a printer builds for a fin of ``fin_thickness_m``: the nearest whole number of
    its ``pitch_m`` layers (1.2 mm: 40 layers of 30 um = 1.200 mm on the Connex350, 44 of 27 um =
    1.188 mm on the J750). The specimens passed :func:`_check_thickness`, so they are that laminate
    as printed; calipers read them a little off it (the example's 1.2017 mm would round to 45
    layers of 27 um, a laminate no export of the 1.2 mm fin would print)."""
    return float(f"{max(round(fin_thickness_m / pitch_m), 1) * pitch_m:.12g}")


def _check_moduli(path, reps, fits) -> None:
    lo, hi = PLAUSIBLE_MODULUS_PA
    for rep, f in zip(reps, fits):
        if not (math.isfinite(f.modulus_Pa) and lo <= f.modulus_Pa <= hi):
            raise DataFileError(path, f"specimen {rep.specimen!r} replicate {rep.replicate!r} gives E = "
                                f"{f.modulus_Pa:.3g} Pa, not a material's modulus ({lo:.0e}-{hi:.0e} Pa); check the "
                                "units of the load and displacement columns", row=rep.rows[0])


def _warnings(fits, specimens, total, robot) -> list[str]:
    out = []
    h = np.array([s.thickness_m for s in specimens])
    if abs(h.mean() - robot.fin_thickness_m) > 0.5 * THICKNESS_TOLERANCE * robot.fin_thickness_m:
        out.append(f"specimens average {h.mean() * 1e3:.3f} mm thick, {abs(h.mean() / robot.fin_thickness_m - 1):.1%} "
                   f"off the robot's {robot.fin_thickness_m * 1e3:.3f} mm fin; check the thickness column")
    for f in fits:
        where = f"specimen {f.specimen!r} replicate {f.replicate!r} (row {f.first_row})"
        if f.deflection_ratio > DEFLECTION_LIMIT:
            out.append(f"{where}: max deflection is {f.deflection_ratio:.2f} L (> {DEFLECTION_LIMIT} L); "
                       f"Eq. 7 assumes small deflections, use smaller displacements")
        if f.r2 < R2_LIMIT:
            out.append(f"{where}: load/displacement fit R^2 = {f.r2:.3f}; check the ramp for slips")
        if f.n_points < 3:
            out.append(f"{where}: only {f.n_points} points; R^2 means nothing, record about 5")
    for s in specimens:
        cv = s.E_std_Pa / s.E_Pa  # E_Pa >= 1 kPa: _check_moduli
        if cv > CV_LIMIT:
            out.append(f"specimen {s.specimen!r}: replicates disagree (E coefficient of variation {cv:.0%} > "
                       f"{CV_LIMIT:.0%}); re-test it or check its clamp; fitted anyway")
    if h.max() - h.min() > 0.05 * h.mean():
        out.append(f"specimen thicknesses span {h.min() * 1e3:.3f}-{h.max() * 1e3:.3f} mm (> 5 %); the curve uses "
                   f"one total thickness, {total * 1e3:.3f} mm")
    # Thin skins are not a calibration problem: snapping uses only the printer's allowed cores
    # (Calibration.allowed_cores), so a calibrated core that leaves skins under the printer's
    # minimum is never printed; the --json output lists the allowed cores.
    return out


def calibrate_file(path: str | Path, *, model: str = "auto", pitch_m: float | None = None,
                   printer: str = paths.DEFAULT_PRINTER, out: str | Path | None = None, plot: str | Path | None = None,
                   write: bool = True, today: str | None = None, ringdown: str | Path | None = "auto",
                   damping_model: str = "auto", robot=None, force: bool = False) -> CalibrationResult:
    """Fit a printer calibration to a load-cell CSV and (``write``) save it.

    path : load-cell CSV (see :mod:`fin_designer.calibration.loadcell`).
    model : "auto" (see :meth:`fin_designer.calibration.curves.Curves.choose`) or a curve kind.
    pitch_m : layer pitch to snap to, m; default the printer's ``layer_pitch_m`` (30e-6).
        The calibration's total thickness is the robot's fin thickness rounded to whole layers
        of this pitch (:func:`printed_laminate_m`: the laminate the printer builds for the fin
        the specimens, within 5 % of it, were printed as).
    out : calibration file; default :func:`fin_designer.paths.default_calibration_path`.
    plot : Fig. 6 image (.png, .pdf, .svg), drawn before anything is written.
    today : ISO date to record (default: today; an existing file equal but for its date is kept).
    ringdown : ring-down CSV for the damping curve; "auto" (default): the shipped example's partner
        (:func:`example_ringdown`), ``None`` fits no damping. damping_model : "auto" or a damping kind.
    robot : the RobotProfile whose fin the specimens must match (default: the shipped profile).
    force : replace an ``out``/``plot`` file fin-designer did not write (never an input;
        :mod:`fin_designer.ownership`).
    """
    if model not in MODELS:
        raise InputError(f"unknown --model {model!r}; use one of {', '.join(MODELS)}")
    if pitch_m is not None:
        require(math.isfinite(pitch_m) and pitch_m > 0, "layer pitch", "a positive number of um", pitch_m * 1e6)
    path = Path(path)
    prn = load_printer(printer)
    pitch = float(f"{prn.layer_pitch_m if pitch_m is None else pitch_m:.12g}")  # 30 * 1e-6 -> 3e-05
    reps = read_loadcell(path)
    fits = tuple(fit_replicate(r) for r in reps)
    _check_moduli(path, reps, fits)
    specimens = summarize(reps, fits)
    # The fin is printed at a whole number of layers; calipers read the specimens a little off it.
    measured = float(np.mean([s.thickness_m for s in specimens]))
    robot = load_robot() if robot is None else robot
    _check_thickness(path, measured, robot)
    total = printed_laminate_m(robot.fin_thickness_m, pitch)
    candidates, reason, fitted = ModulusCurves(total).fitted(specimens, model)
    cal = Calibration(**fitted, layer_pitch_m=pitch, created=today or datetime.date.today().isoformat(),
                      source=Source(path=paths.portable_name(path), sha256=sha256_file(path)), printer=prn.name,
                      # SYNTHETIC in the CSV's leading comment lines (as in data/loadcell.csv), after a BOM or not
                      synthetic=synthetic_mark(read_text(path, "load-cell file", "UTF-8 CSV")))
    warnings = _warnings(fits, specimens, total, robot)
    ringdown_path = example_ringdown(path) if ringdown == "auto" else (Path(ringdown) if ringdown is not None else None)
    damping = None
    if ringdown_path is not None:
        damping = fit_damping_file(ringdown_path, static_specimens=specimens, modulus_params=candidates["three-layer"].params,
                                   total_thickness_m=total, printer=prn, model=damping_model,
                                   source_path=paths.portable_name(ringdown_path))
        cal = replace(cal, damping=damping.damping)
        warnings += list(damping.warnings)
    try:
        cal = replace(cal, prediction_error=prediction_error_of(specimens, candidates[cal.kind].quality["loo_relative_rmse"],
                                                                cal.damping))
    except CalibrationError as exc:  # too few specimens for a held-out error: no tolerance, said so
        warnings.append(f"{exc}; the file gets no [prediction_error], so robustness samples 1 % of E and zeta")
    if cal.synthetic:
        warnings.append(f"{path.name} is marked SYNTHETIC: this calibration is an example, not a measurement "
                        f"of your printer (the file records synthetic = true)")
    image = None
    if plot is not None:
        image = render_fig6(cal, candidates, Path(plot).suffix, damping.candidates if damping is not None else None)
    written = plot_written = None
    unchanged = False
    target = Path(out) if out is not None else paths.default_calibration_path()
    outputs = Outputs(inputs=(path, ringdown_path), force=force)
    if write:
        outputs.file(target, CALIBRATION)
        old = _read_old(target)
        if out is None and not force and old is not None:
            _keep_active(target, old, cal)
    if image is not None:
        outputs.file(plot, CALIBRATION_FIGURE, "--plot", content=image)
    if write:
        if today is None and old is not None and _kept_unchanged(target, old, cal, prn):
            written, unchanged = target, True  # the same calibration: keep the file byte for byte
        else:
            written = save_calibration(target, cal, header=_header(cal, prn))
    if image is not None:
        plot_written = atomic_write_bytes(plot, image)
    return CalibrationResult(cal, fits, candidates, reason, tuple(warnings), written, plot_written, damping, ringdown_path,
                             prn, unchanged, robot.fin_thickness_m, measured)


# ---------------------------------------------------------------------------------------------
# the damping part: a ring-down CSV -> DampingCalibration

RINGDOWN_R2_LIMIT = 0.99
LOGDEC_TOLERANCE = 0.15  # relative disagreement of log decrement and least squares worth a warning
DYNAMIC_RATIO = (0.8, 1.6)  # dynamic / static modulus outside this: suspect clamp, length or density


@dataclass(frozen=True)
class DampingResult:
    """What the ring-down part of ``calibrate`` computed."""

    damping: DampingCalibration
    records: tuple  # ringdown.RecordFit, with modulus_Pa
    candidates: dict
    reason: str
    warnings: tuple[str, ...]


def fit_damping_file(path, *, static_specimens, modulus_params: dict | None, total_thickness_m: float,
                     printer, model: str = "auto", source_path: str = "") -> DampingResult:
    """Read a ring-down CSV, fit every record, reduce per specimen and fit zeta(t_inner).

    static_specimens : the load-cell SpecimenSummary table (for E_static beside E_dynamic).
    modulus_params : the static three-layer fit (E_skin_Pa, E_core_Pa) weighting the strain-energy law.
    printer : a materials.Printer; its core and skin materials give the laminate density.
    """
    from fin_designer.calibration import ringdown  # lazily: scipy.optimize.least_squares only with ring-down data

    if model != "auto" and model not in DAMPING_KINDS:
        raise CalibrationError(f"unknown --damping-model {model!r}; use auto or one of {', '.join(DAMPING_KINDS)}")
    mats = load_printer_materials(printer)  # the core and skin densities give the laminate's
    records = ringdown.read_ringdown(path)
    fits, densities = [], {}
    for rec in records:
        rho = float(ringdown.laminate_density_kg_m3(rec.t_inner_m, rec.thickness_m, mats["core"].density_kg_m3,
                                                    mats["skin"].density_kg_m3))
        f = ringdown.fit_record(rec)
        E = float(ringdown.dynamic_modulus_Pa(f.natural_frequency_Hz, rec.length_m, rec.thickness_m, rho))
        fits.append(dataclasses.replace(f, modulus_Pa=E))
        densities[(rec.specimen, rec.replicate)] = rho
    static = {s.specimen: s.E_Pa for s in static_specimens}
    specimens = ringdown.summarize(records, fits, static, densities)
    candidates, reason, fitted = DampingCurves(total_thickness_m, modulus_params).fitted(specimens, model)
    damping = DampingCalibration(**fitted, source=Source(path=source_path, sha256=sha256_file(path)))
    return DampingResult(damping, tuple(fits), candidates, reason, tuple(_damping_warnings(path, fits, specimens,
                                                                                           static_specimens)))


def _damping_warnings(path, fits, specimens, static_specimens) -> list[str]:
    out = []
    for f in fits:
        where = f"{path}: ring-down record {f.replicate!r} of specimen {f.specimen!r} (row {f.first_row})"
        if f.r2 < RINGDOWN_R2_LIMIT:
            out.append(f"{where}: damped-oscillation fit R^2 = {f.r2:.3f}; check for a second mode, slip or drift")
        if math.isfinite(f.zeta_logdec) and abs(f.zeta_logdec - f.zeta) > LOGDEC_TOLERANCE * f.zeta:
            out.append(f"{where}: log-decrement zeta {f.zeta_logdec:.4f} differs from the fit's {f.zeta:.4f} by more "
                       f"than {LOGDEC_TOLERANCE:.0%}; the damping may not be viscous (amplitude dependent)")
    for s in specimens:
        if not math.isfinite(s.E_static_Pa):
            out.append(f"{path}: ring-down specimen {s.specimen!r} is not in the load-cell data; its dynamic modulus "
                       f"has no static value beside it")
        elif not DYNAMIC_RATIO[0] <= s.E_dynamic_Pa / s.E_static_Pa <= DYNAMIC_RATIO[1]:
            out.append(f"{path}: specimen {s.specimen!r} dynamic modulus {s.E_dynamic_Pa / 1e9:.3g} GPa is "
                       f"{s.E_dynamic_Pa / s.E_static_Pa:.2f} x the static {s.E_static_Pa / 1e9:.3g} GPa; check the free "
                       f"length, the clamp and the thickness of both tests")
    t_static = [s.t_inner_m for s in static_specimens]
    t_damp = [s.t_inner_m for s in specimens]
    if t_static and (min(t_damp) > min(t_static) * (1 + _SLACK) or max(t_damp) < max(t_static) * (1 - _SLACK)):
        out.append(f"{path}: ring-down cores span {min(t_damp) * 1e3:.3g}-{max(t_damp) * 1e3:.3g} mm, narrower than the "
                   f"load-cell {min(t_static) * 1e3:.3g}-{max(t_static) * 1e3:.3g} mm; damping is calibrated only there")
    return out


def example_ringdown(loadcell_path):
    """The ring-down CSV paired with a load-cell CSV when none is named: the shipped example's partner.

    Only the shipped ``data/loadcell.csv`` (same file, by resolved path) is paired, with the shipped
    ``data/ringdown.csv`` (one synthetic experiment); a user's own is never paired with made-up
    damping (docs/calibration.md, "Which ring-down file is used"). Returns a Path or None.
    """
    data = paths.project_root() / "data"
    shipped, partner = data / "loadcell.csv", data / "ringdown.csv"
    try:
        same = Path(loadcell_path).resolve() == shipped.resolve()
    except OSError:
        return None
    return partner if same and partner.is_file() else None


def damping_json(result: DampingResult | None) -> dict | None:
    """The ``damping`` part of ``calibrate --json`` (SI; None without ring-down data)."""
    if result is None:
        return None
    d = result.damping
    return {"kind": d.kind, "params": dict(d.params), "reason": result.reason,
            "t_inner_range_mm": [d.t_inner_min_m * 1e3, d.t_inner_max_m * 1e3], "ratio_range": list(d.ratio_range),
            "source": {"path": d.source_path, "sha256": d.source_sha256},
            "candidates": {k: f.as_dict() for k, f in result.candidates.items()},
            "specimens": [msgspec.structs.asdict(s) for s in d.specimens],
            "records": [{"specimen": f.specimen, "replicate": f.replicate, "zeta": f.zeta, "zeta_logdec": f.zeta_logdec,
                         "damped_frequency_Hz": f.damped_frequency_Hz, "natural_frequency_Hz": f.natural_frequency_Hz,
                         "r2": f.r2, "rms_residual_m": f.rms_residual_m, "amplitude_m": f.amplitude_m,
                         "window_s": list(f.window_s), "cycles": f.cycles, "n_samples": f.n_samples,
                         "E_dynamic_Pa": f.modulus_Pa} for f in result.records]}


def _read_old(target: Path) -> dict | None:
    """The calibration file already at ``target`` as TOML, None when there is none or it is not
    readable as one (the ownership check has decided already whether it may be replaced)."""
    try:
        return read_toml(target, "calibration") if target.is_file() else None
    except (OSError, ValueError, FinDesignerError):
        return None


def _keep_active(target: Path, data: dict, cal: Calibration) -> None:
    """Refuse to replace the active calibration (``target``, the default ``--out``, holding
    ``data``) with one fitted to another load-cell file or for another printer: every later export
    and study would silently change. Its own source again (e.g. remeasured data in the same file)
    replaces it as before."""
    source = data.get("source") if isinstance(data.get("source"), dict) else {}
    old_src, old_printer = str(source.get("path", "")), str(data.get("printer", ""))
    if old_src and old_src != cal.source_path:
        why = f"was fitted to {old_src}, not {cal.source_path}"
    elif old_printer and old_printer != cal.printer:
        why = f"is for the {old_printer}, not the {cal.printer}"
    else:
        return
    raise CalibrationError(f"{paths.shown(target)} is the active calibration and {why}; write this one elsewhere "
                           f"with --out FILE (and use it with --calibration FILE), or pass --force to make it "
                           f"the active calibration")


def _kept_unchanged(target: Path, old: dict, cal: Calibration, printer) -> bool:
    """True when ``target`` (holding ``old``) already holds ``cal``: a calibration file fin-designer
    wrote (its text is what it writes for the values it holds, date included) whose every value but
    ``created`` agrees with ``cal``'s by :func:`fin_designer.fileio.first_difference` (by value, not
    bytes: a fit's last digits differ from one machine's BLAS and libm to another's)."""
    try:
        if old.get("schema") != SCHEMA or not isinstance(old.get("created"), str):
            return False
        # written by fin-designer, as it is: its own values give back its bytes (a hand edit does not)
        if target.read_bytes() != toml_text(old, _header(_calibration_from(target, old), printer)).encode("utf-8"):
            return False
        new = tomllib.loads(toml_text(calibration_to_toml_dict(replace(cal, created=old["created"]))))
        return first_difference(old, new) is None
    except (OSError, ValueError, TypeError, KeyError, FinDesignerError):
        return False


def _header(cal: Calibration, printer) -> str:
    lo, hi = cal.calibrated_range_Pa
    cores = cal.allowed_cores(printer)
    return (f"fin-designer printer calibration: written by `fin-designer calibrate {cal.source_path}`; do not edit,\n"
            f"re-run the command instead. SI units; every key carries its unit.\n"
            f"Model {cal.kind}; calibrated E {lo / 1e9:.4g}-{hi / 1e9:.4g} GPa for t_inner "
            f"{cal.t_inner_min_m * 1e3:.4g}-{cal.t_inner_max_m * 1e3:.4g} mm (no extrapolation);\n"
            f"printable E {cores[0].modulus_achieved_Pa / 1e9:.4g}-{cores[-1].modulus_achieved_Pa / 1e9:.4g} GPa: "
            f"cores of {cores[0].layers}-{cores[-1].layers} {cal.layer_pitch_m * 1e6:.3g} um layers of the "
            f"{cal.printer}\nwith skins of at least {cores[-1].skin_layers} layers. See docs/calibration.md."
            + (f"\nDamping {cal.damping.kind}: zeta {cal.damping.ratio_range[0]:.4g}-{cal.damping.ratio_range[1]:.4g} for t_inner "
               f"{cal.damping.t_inner_min_m * 1e3:.4g}-{cal.damping.t_inner_max_m * 1e3:.4g} mm, from ring-down tests "
               f"({cal.damping.source.path})." if cal.damping is not None else "")
            + ("\nSYNTHETIC: fitted to synthetic example data, not to printed specimens." if cal.synthetic else ""))
