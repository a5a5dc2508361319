"""The damping part of a calibration: damping ratio vs core thickness, zeta(t_inner), from ring-down tests.

Per specimen (:func:`summarize`): mean and sample std of the records' damping ratios and
frequencies, the dynamic modulus (first cantilever mode) beside the static Eq. 7 one.

Curve kinds (:data:`KINDS`), fitted to the specimen means (:func:`fit_curve`), compared by
leave-one-out error like the modulus curve (:func:`choose`):

- "strain-energy": each layer dissipates in proportion to the bending strain energy it stores,
  zeta = (zeta_s E_s I_s + zeta_c E_c I_c) / (E_s I_s + E_c I_c), I_c ~ t_i^3, I_s ~ t^3 - t_i^3,
  with E_s, E_c the static three-layer fit of the same calibration (so the weights are the
  printer's, not the data sheet's); linear in (zeta_s, zeta_c), solved by bounded least squares
  (0 <= zeta <= 1). params zeta_skin, zeta_core, E_skin_Pa, E_core_Pa.
- "linear": zeta = zeta_0 + s t_inner, ordinary least squares. params intercept, slope_per_m.

No extrapolation: :meth:`DampingCalibration.ratio_at` raises :class:`OutOfRangeError` outside the
tested cores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from fin_designer import paths
from fin_designer.calibration.curves import checked_params
from fin_designer.errors import CalibrationError, OutOfRangeError
from fin_designer.schema import Model, Section, quantity
from fin_designer.fileio import sha256_file
from fin_designer.materials import load_material

KINDS = ("strain-energy", "linear")
PARAM_KEYS = {"strain-energy": ("zeta_skin", "zeta_core", "E_skin_Pa", "E_core_Pa"),
              "linear": ("intercept", "slope_per_m")}
CLEARLY_BETTER = 0.7  # auto keeps the physical law unless a rival's LOO error is below this fraction
_SLACK = 1e-9


def first_outside(values, low: float, high: float) -> float | None:
    """The first of ``values`` (a float or an array) outside [low, high] widened by a relative
    float slack (so values read back from files stay inside), or None when all lie inside."""
    v = np.ravel(np.asarray(values, float))
    bad = ~((v >= low * (1 - _SLACK)) & (v <= high * (1 + _SLACK)))
    return float(v[np.argmax(bad)]) if np.any(bad) else None


def core_energy_fraction(t_inner_m, total_thickness_m, E_skin_Pa, E_core_Pa):
    """Share of the section's bending strain energy stored in the core, E_c I_c / (E_s I_s + E_c I_c)."""
    x3 = (np.asarray(t_inner_m, float) / total_thickness_m) ** 3
    return E_core_Pa * x3 / (E_skin_Pa * (1.0 - x3) + E_core_Pa * x3)


def evaluate(kind: str, params: dict, total_thickness_m: float, t_inner_m):
    """zeta(t_inner) of a curve kind (no range check), float or array."""
    t = np.asarray(t_inner_m, float)
    if kind == "strain-energy":
        w = core_energy_fraction(t, total_thickness_m, params["E_skin_Pa"], params["E_core_Pa"])
        z = params["zeta_skin"] * (1.0 - w) + params["zeta_core"] * w
    elif kind == "linear":
        z = params["intercept"] + params["slope_per_m"] * t
    else:
        raise CalibrationError(f"unknown damping model {kind!r}; use one of {', '.join(KINDS)}")
    return float(z) if np.ndim(z) == 0 else z


class DampingSpecimen(Model, kw_only=False):
    """One specimen's ring-down records reduced to means (SI; frequencies in Hz, damping ratios
    dimensionless); also a ``[[damping.specimens]]`` table of the calibration file."""

    __owner__ = "damping specimen"
    __error__ = CalibrationError

    specimen: str
    t_inner_m: float
    thickness_m: float
    density_kg_m3: float
    zeta: float
    zeta_std: float
    zeta_logdec: float
    damped_frequency_Hz: float
    natural_frequency_Hz: float
    E_dynamic_Pa: float
    E_dynamic_std_Pa: float
    E_static_Pa: float
    records: int
    r2_min: float


class Source(Section):
    """The ``[source]`` table of a calibration: the data file it was fitted from and its sha256."""

    path: str = ""
    sha256: str = ""


class FittedFrom:
    """What a calibration and its damping part share: the data file they were fitted from."""

    __slots__ = ()

    @property
    def source_path(self) -> str:
        """The data file (``[source] path``, relative to the project root), "" when unknown."""
        return self.source.path

    @property
    def source_sha256(self) -> str:
        """Its sha256 when fitted (``[source] sha256``)."""
        return self.source.sha256


def equal_but_fit(a, b) -> bool:
    """``a == b`` for two calibrations: every field but the informational ``fit_quality`` (which
    may hold a NaN, equal to nothing, and does not change what the calibration predicts)."""
    if type(a) is not type(b):
        return NotImplemented
    return all(getattr(a, f) == getattr(b, f) for f in a.__struct_fields__ if f != "fit_quality")


_Core = quantity("m", ge=1e-6, le=0.1)
_Total = quantity("m", ge=1e-5, le=0.1)


class DampingCalibration(Model, FittedFrom, dict=True, kw_only=True):
    """Structural damping ratio of the printed three-layer fin vs core thickness (SI); also the
    ``[damping]`` table of the calibration file (with the informational keys of
    :class:`~fin_designer.calibration.model.DampingFile`).

    kind, params : the curve (module docstring). total_thickness_m : t of the section law.
    t_inner_min_m, t_inner_max_m : the tested cores; nothing outside is calibrated.
    source : the ring-down CSV. specimens : per-specimen table.
    fit_quality : RMSE etc. of the chosen curve and the candidates (informational; the file's
        ``[damping.fit]``; not compared by ``==``).
    """

    __owner__ = "damping"
    __error__ = CalibrationError

    kind: str
    t_inner_min_m: _Core
    t_inner_max_m: _Core
    total_thickness_m: _Total
    source: Source = Source()
    params: dict[str, float | list[float]]  # a curve kind's parameters
    fit_quality: dict[str, Any] = msgspec.field(default_factory=dict, name="fit")
    specimens: tuple[DampingSpecimen, ...] = ()

    __eq__ = equal_but_fit

    def check(self):
        if self.kind not in KINDS:
            raise CalibrationError(f"unknown damping model {self.kind!r}; use one of {', '.join(KINDS)}")
        if not self.t_inner_min_m < self.t_inner_max_m <= self.total_thickness_m * (1 + _SLACK):
            raise CalibrationError("damping calibration needs t_inner_min < t_inner_max <= total thickness; "
                                   "re-run `fin-designer calibrate --ringdown`")
        params = checked_params(self.kind, PARAM_KEYS, self.params, "damping")
        msgspec.structs.force_setattr(self, "params", params)
        z = np.asarray(evaluate(self.kind, params, self.total_thickness_m,
                                np.linspace(self.t_inner_min_m, self.t_inner_max_m, 257)))
        if not (np.all(z > 0) and np.all(z < 1)):
            raise CalibrationError(f"the {self.kind} damping curve leaves 0 < zeta < 1 over t_inner "
                                   f"{self.t_inner_min_m * 1e3:.4g}-{self.t_inner_max_m * 1e3:.4g} mm; check the "
                                   f"ring-down data or choose another --damping-model")

    def ratio_at(self, t_inner_m):
        """Damping ratio zeta(t_inner) (float for a float, array for an array); OutOfRangeError outside."""
        t = np.asarray(t_inner_m, float)
        worst = first_outside(t, self.t_inner_min_m, self.t_inner_max_m)
        if worst is not None:
            raise OutOfRangeError(
                f"t_inner {worst * 1e3:.4g} mm is outside the damping calibration's tested cores "
                f"{self.t_inner_min_m * 1e3:.4g}-{self.t_inner_max_m * 1e3:.4g} mm; choose a core inside them or "
                f"ring-down test specimens covering it")
        return evaluate(self.kind, self.params, self.total_thickness_m, t)

    @property
    def ratio_range(self) -> tuple[float, float]:
        """(min, max) of zeta over the tested cores."""
        z = np.asarray(self.ratio_at(np.linspace(self.t_inner_min_m, self.t_inner_max_m, 257)))
        return float(z.min()), float(z.max())

    def as_toml_dict(self) -> dict:
        """The ``[damping]`` table: the fields and the informational keys."""
        return {**msgspec.to_builtins(self), "extrapolation": False, "ratio_range": list(self.ratio_range)}


# ---------------------------------------------------------------------------------------------
# fitting


def summarize(records, fits, static_E_Pa: dict[str, float], densities: dict[tuple[str, str], float]):
    """Per-specimen means of the record fits (order of first appearance).

    records, fits : matching sequences of ringdown.Record and ringdown.RecordFit (with modulus_Pa).
    static_E_Pa : specimen -> the load-cell (Eq. 7) mean modulus, NaN when not tested there.
    densities : (specimen, replicate) -> laminate density used for the record.
    """
    order: dict[str, list[int]] = {}
    for i, f in enumerate(fits):
        order.setdefault(f.specimen, []).append(i)

    def sd(v):
        return float(np.std(v, ddof=1)) if len(v) > 1 else 0.0

    out = []
    for name, idx in order.items():
        z = np.array([fits[i].zeta for i in idx])
        E = np.array([fits[i].modulus_Pa for i in idx])
        out.append(DampingSpecimen(
            specimen=name, t_inner_m=records[idx[0]].t_inner_m,
            thickness_m=float(np.mean([records[i].thickness_m for i in idx])),
            density_kg_m3=float(np.mean([densities[(fits[i].specimen, fits[i].replicate)] for i in idx])),
            zeta=float(z.mean()), zeta_std=sd(z), zeta_logdec=float(np.mean([fits[i].zeta_logdec for i in idx])),
            damped_frequency_Hz=float(np.mean([fits[i].damped_frequency_Hz for i in idx])),
            natural_frequency_Hz=float(np.mean([fits[i].natural_frequency_Hz for i in idx])),
            E_dynamic_Pa=float(E.mean()), E_dynamic_std_Pa=sd(E), E_static_Pa=float(static_E_Pa.get(name, math.nan)),
            records=len(idx), r2_min=float(min(fits[i].r2 for i in idx))))
    return tuple(out)


def fit_params(kind: str, specimens, total_thickness_m: float, modulus_params: dict | None) -> dict:
    """Parameters of ``kind`` fitted to the specimen mean damping ratios."""
    from scipy.optimize import lsq_linear  # lazily: loading a calibration needs no scipy

    t = np.array([s.t_inner_m for s in specimens])
    z = np.array([s.zeta for s in specimens])
    if np.unique(t).size < 2:
        raise CalibrationError(f"cannot fit a damping curve: all ring-down specimens have t_inner {t[0] * 1e3:.4g} mm; "
                               f"test specimens at >= 2 different core thicknesses")
    if kind == "strain-energy":
        if not modulus_params:
            raise CalibrationError("the strain-energy damping law needs the three-layer modulus fit (E_skin, E_core), "
                                   "which failed on this load-cell data; use --damping-model linear")
        E_s, E_c = float(modulus_params["E_skin_Pa"]), float(modulus_params["E_core_Pa"])
        w = core_energy_fraction(t, total_thickness_m, E_s, E_c)
        sol = lsq_linear(np.column_stack([1.0 - w, w]), z, bounds=(0.0, 1.0))
        return {"zeta_skin": float(sol.x[0]), "zeta_core": float(sol.x[1]), "E_skin_Pa": E_s, "E_core_Pa": E_c}
    if kind == "linear":
        slope, intercept = np.polyfit(t, z, 1)
        return {"intercept": float(intercept), "slope_per_m": float(slope)}
    raise CalibrationError(f"unknown damping model {kind!r}; use one of {', '.join(KINDS)} or auto")


@dataclass(frozen=True)
class DampingFit:
    """One candidate damping curve and its quality on the specimen means; ``error`` set when it failed."""

    kind: str
    params: dict | None
    rmse: float
    loo_rmse: float
    max_residual: float
    error: str = ""

    def as_dict(self) -> dict:
        if self.error:
            return {"error": self.error}
        return {"rmse": self.rmse, "loo_rmse": self.loo_rmse, "max_residual": self.max_residual}


def fit_curve(kind: str, specimens, total_thickness_m: float, modulus_params: dict | None) -> DampingFit:
    """Fit ``kind``; RMSE, largest residual and leave-one-out RMSE over interior specimens."""
    t = np.array([s.t_inner_m for s in specimens])
    z = np.array([s.zeta for s in specimens])
    try:
        params = fit_params(kind, specimens, total_thickness_m, modulus_params)
        grid = np.asarray(evaluate(kind, params, total_thickness_m, np.linspace(t.min(), t.max(), 257)))
        if not (np.all(grid > 0) and np.all(grid < 1)):
            raise CalibrationError(f"{kind} damping fit leaves 0 < zeta < 1 over the tested cores")
    except CalibrationError as exc:
        return DampingFit(kind, None, math.nan, math.nan, math.nan, error=str(exc))
    res = np.asarray(evaluate(kind, params, total_thickness_m, t)) - z
    errs = []
    for i in [i for i in range(t.size) if t.min() < t[i] < t.max()]:
        rest = [s for j, s in enumerate(specimens) if j != i]
        try:
            p = fit_params(kind, rest, total_thickness_m, modulus_params)
        except CalibrationError:
            errs = []
            break
        errs.append(evaluate(kind, p, total_thickness_m, t[i]) - z[i])
    loo = float(np.sqrt(np.mean(np.square(errs)))) if errs else math.nan
    return DampingFit(kind, params, float(np.sqrt(np.mean(res**2))), loo, float(np.max(np.abs(res))))


def choose(fits: dict[str, DampingFit], requested: str) -> tuple[str, str]:
    """The damping kind to use and why; ``requested`` is a kind or "auto"."""
    if requested != "auto":
        if requested not in fits:
            raise CalibrationError(f"unknown --damping-model {requested!r}; use auto or one of {', '.join(KINDS)}")
        if fits[requested].error:
            raise CalibrationError(f"--damping-model {requested} cannot be fitted: {fits[requested].error}")
        return requested, f"requested with --damping-model {requested}"
    base, rival = fits["strain-energy"], fits["linear"]
    if base.error and rival.error:
        raise CalibrationError(f"no damping curve can be fitted: {base.error}")
    if base.error:
        return "linear", f"strain-energy law could not be fitted ({base.error})"
    if rival.error or math.isnan(base.loo_rmse) or math.isnan(rival.loo_rmse):
        return "strain-energy", "physical strain-energy law (too few interior specimens to compare by leave-one-out error)"
    if rival.loo_rmse < CLEARLY_BETTER * base.loo_rmse:
        return "linear", (f"linear predicts held-out specimens clearly better (leave-one-out RMSE {rival.loo_rmse:.2e} "
                          f"vs strain-energy {base.loo_rmse:.2e})")
    return "strain-energy", (f"physical strain-energy law; leave-one-out RMSE {base.loo_rmse:.2e} (linear "
                             f"{rival.loo_rmse:.2e}) - no rival is clearly better")


# ---------------------------------------------------------------------------------------------
# the whole damping calibration from a ring-down CSV

R2_LIMIT = 0.99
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
    from fin_designer.calibration.ringdown import dynamic_modulus_Pa, fit_record, laminate_density_kg_m3, read_ringdown

    if model != "auto" and model not in KINDS:
        raise CalibrationError(f"unknown --damping-model {model!r}; use auto or one of {', '.join(KINDS)}")
    mats = {m.role: m for m in (load_material(n) for n in printer.materials)}
    if set(mats) != {"core", "skin"}:
        raise CalibrationError(f"printer {printer.name!r} must list one core and one skin material to give the laminate "
                               f"density; fix its materials list")
    records = read_ringdown(path)
    source_sha256 = sha256_file(path)
    fits, densities = [], {}
    for rec in records:
        rho = float(laminate_density_kg_m3(rec.t_inner_m, rec.thickness_m, mats["core"].density_kg_m3,
                                           mats["skin"].density_kg_m3))
        f = fit_record(rec)
        fits.append(replace(f, modulus_Pa=float(dynamic_modulus_Pa(f.natural_frequency_Hz, rec.length_m,
                                                                  rec.thickness_m, rho))))
        densities[(rec.specimen, rec.replicate)] = rho
    static = {s.specimen: s.E_Pa for s in static_specimens}
    specimens = summarize(records, fits, static, densities)
    candidates = {k: fit_curve(k, specimens, total_thickness_m, modulus_params) for k in KINDS}
    kind, reason = choose(candidates, model)
    t = [s.t_inner_m for s in specimens]
    damping = DampingCalibration(kind=kind, params=candidates[kind].params, total_thickness_m=total_thickness_m,
                                 t_inner_min_m=min(t), t_inner_max_m=max(t), source=Source(path=source_path, sha256=source_sha256),
                                 specimens=specimens,
                                 fit_quality={"chosen": kind, "reason": reason, **candidates[kind].as_dict(),
                                              "candidates": {k: f.as_dict() for k, f in candidates.items()}})
    return DampingResult(damping, tuple(fits), candidates, reason, tuple(_warnings(path, fits, specimens, static_specimens)))


def _warnings(path, fits, specimens, static_specimens) -> list[str]:
    out = []
    for f in fits:
        where = f"{path}: ring-down record {f.replicate!r} of specimen {f.specimen!r} (row {f.first_row})"
        if f.r2 < R2_LIMIT:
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
    ``data/ringdown.csv``: both are one synthetic experiment. A user's own load-cell data is never
    paired with the example ring-down (that would mix measured stiffness with made-up damping).
    Returns a Path or None.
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
