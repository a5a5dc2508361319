"""The printer calibration: modulus vs inner-layer thickness, its inverse, layer snapping, file format.

A :class:`Calibration` maps the stiff core's thickness t_inner (m) of the 1.2 mm three-layer fin
to its effective bending modulus E (Pa) over the calibrated range [t_inner_min_m, t_inner_max_m]
(no extrapolation), and back. :meth:`Calibration.allowed_cores` lists the cores a printer may
print (whole layers, two whole-layer skins of at least its ``min_skin_layers``, equal or, with
the printer's ``odd_cores``, one layer apart);
:meth:`Calibration.snap` picks the allowed core whose modulus is nearest the wanted one and
reports the modulus actually achieved (printed flat, t_inner is quantized to the layer pitch:
dE/E ~ 3 dt/t_inner).

The file (``calibration/calibration.toml``, written by ``fin-designer calibrate``; SI, unit in
every key) is a :class:`CalibrationFile`: the fields of :class:`Calibration` in their order, with
an optional ``[damping]`` (:class:`DampingCalibration`) and ``[prediction_error]``; every key is
described in docs/calibration.md, "Output file".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any

import msgspec
import numpy as np

from fin_designer import paths
from fin_designer.calibration.curves import (
    DAMPING_KINDS,
    DAMPING_PARAM_KEYS,
    KINDS,
    PARAM_KEYS,
    build_curve,
    checked_params,
    damping_ratio,
)
from fin_designer.calibration.prediction_error import PredictionError
from fin_designer.errors import CalibrationError, DataFileError, NotFoundError, OutOfRangeError, require, warn_stale
from fin_designer.fileio import read_toml, sha256_file, write_toml
from fin_designer.materials import load_printer
from fin_designer.ownership import Kind, schema_key
from fin_designer.schema import Model, Section, count, load, quantity

SCHEMA = "fin-designer/calibration@1"
#: The output kind of a calibration file (:mod:`fin_designer.ownership`): its schema key.
CALIBRATION = Kind("calibration", "a calibration file", schema_key("fin-designer/calibration@"))
_SLACK = 1e-9  # relative float slack on range checks, so values read back from files stay inside
_LAYER_TOL = 1e-6  # a thickness within this fraction of a layer of a whole layer count is that count


_Thickness = quantity("m", ge=0.0, le=0.1)
_Core = quantity("m", ge=1e-6, le=0.1)  # a calibrated core: thinner than a micrometre is none


def first_outside(values, low: float, high: float) -> float | None:
    """The first of ``values`` (a float or an array) outside [low, high] widened by a relative
    float slack (so values read back from files stay inside), or None when all lie inside."""
    v = np.ravel(np.asarray(values, float))
    bad = ~((v >= low * (1 - _SLACK)) & (v <= high * (1 + _SLACK)))
    return float(v[np.argmax(bad)]) if np.any(bad) else None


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




class DampingCalibration(Model, FittedFrom, dict=True, kw_only=True):
    """Structural damping ratio of the printed three-layer fin vs core thickness (SI); also the
    ``[damping]`` table of the calibration file (with the informational keys of
    :class:`~fin_designer.calibration.model.DampingFile`).

    kind, params : the curve (:mod:`fin_designer.calibration.curves`). total_thickness_m : t of the section law.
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
    total_thickness_m: quantity("m", ge=1e-5, le=0.1)
    source: Source = Source()
    params: dict[str, float | list[float]]  # a curve kind's parameters
    fit_quality: dict[str, Any] = msgspec.field(default_factory=dict, name="fit")
    specimens: tuple[DampingSpecimen, ...] = ()

    __eq__ = equal_but_fit

    def check(self):
        if self.kind not in DAMPING_KINDS:
            raise CalibrationError(f"unknown damping model {self.kind!r}; use one of {', '.join(DAMPING_KINDS)}")
        if not self.t_inner_min_m < self.t_inner_max_m <= self.total_thickness_m * (1 + _SLACK):
            raise CalibrationError("damping calibration needs t_inner_min < t_inner_max <= total thickness; "
                                   "re-run `fin-designer calibrate --ringdown`")
        params = checked_params(self.kind, DAMPING_PARAM_KEYS, self.params, "damping")
        msgspec.structs.force_setattr(self, "params", params)
        z = np.asarray(damping_ratio(self.kind, params, self.total_thickness_m,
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
        return damping_ratio(self.kind, self.params, self.total_thickness_m, t)

    @property
    def ratio_range(self) -> tuple[float, float]:
        """(min, max) of zeta over the tested cores."""
        z = np.asarray(self.ratio_at(np.linspace(self.t_inner_min_m, self.t_inner_max_m, 257)))
        return float(z.min()), float(z.max())

    def as_toml_dict(self) -> dict:
        """The ``[damping]`` table: the fields and the informational keys."""
        return {**msgspec.to_builtins(self), "extrapolation": False, "ratio_range": list(self.ratio_range)}



class SpecimenSummary(Model):
    """One specimen of the calibration set: replicate moduli reduced to mean and spread (SI); also
    a ``[[specimens]]`` table of the calibration file."""

    __owner__ = "calibration specimen"
    __error__ = CalibrationError

    specimen: str
    t_inner_m: _Thickness
    thickness_m: quantity("m", ge=1e-5, le=0.1)
    E_Pa: quantity("Pa", ge=0.0, le=1e12)
    E_std_Pa: quantity("Pa", ge=0.0, le=1e12)
    replicates: count(ge=1, le=100_000, example=3)
    r2_min: float


@dataclass(frozen=True)
class CoreChoice:
    """A printable core: t_inner snapped to ``layers`` whole layer pitches, and what it achieves.

    t_inner_m : layers * layer_pitch_m, m.
    modulus_target_Pa : the modulus asked for, Pa.
    modulus_achieved_Pa : the calibration's modulus at t_inner_m, Pa.
    relative_error : (achieved - target) / target.
    skin_thickness_m : the thinner skin, m ((total - t_inner) / 2 when the skins are equal).
    skin_layers : the thinner skin in whole layers.
    skin_layers_bottom, skin_layers_top : the two skins in whole layers, bottom (tray side) and
        top; equal for an even core in an even laminate, one layer apart for an odd core (the
        extra layer goes to the bottom skin).
    """

    t_inner_m: float
    layers: int
    modulus_target_Pa: float
    modulus_achieved_Pa: float
    relative_error: float
    skin_thickness_m: float
    skin_layers: int
    skin_layers_bottom: int
    skin_layers_top: int

    @property
    def symmetric(self) -> bool:
        """True when the two skins are equal (an even core in an even laminate)."""
        return self.skin_layers_bottom == self.skin_layers_top

    @property
    def skin_bottom_m(self) -> float:
        """Bottom (tray-side) skin thickness, m."""
        return self.skin_thickness_m * self.skin_layers_bottom / self.skin_layers

    @property
    def skin_top_m(self) -> float:
        """Top skin thickness, m."""
        return self.skin_thickness_m * self.skin_layers_top / self.skin_layers


class Calibration(Model, FittedFrom, dict=True, kw_only=True):
    """Effective modulus of the printed three-layer fin as a function of core thickness (SI); also
    the calibration file (with the informational keys of :class:`CalibrationFile`).

    kind : "three-layer" | "linear" | "monotone" (see :mod:`fin_designer.calibration.curves`).
    params : the kind's parameters (:data:`~fin_designer.calibration.curves.PARAM_KEYS`), SI.
    total_thickness_m : the laminate t the curve is for: the robot's fin in whole layers (1.2e-3).
    layer_pitch_m : printer layer pitch t_inner is snapped to (30e-6, Digital Material mode).
    t_inner_min_m, t_inner_max_m : calibrated core range; nothing outside it is printable.
    source : the load-cell CSV the calibration was fitted from (:attr:`source_path`, :attr:`source_sha256`).
    created : ISO date (YYYY-MM-DD).
    printer : name of the printer the specimens were printed on (export refuses a calibration
        from another printer unless told otherwise).
    synthetic : True when the load-cell data was marked SYNTHETIC (not a measurement).
    specimens : per-specimen table of the fit.
    fit_quality : RMSE etc. of the chosen model and the candidates compared (informational; the
        file's ``[fit]``; not compared by ``==``, as it may hold NaN).
    damping : the damping ratio vs t_inner from ring-down tests, or ``None`` (then the damping
        ratio stays a design gene, bounded by :func:`fin_designer.materials.uncalibrated_damping_range`).
    prediction_error : sd of a printed part's E and zeta about this calibration's prediction, per core
        (:mod:`fin_designer.calibration.prediction_error`), or ``None`` (files written before it).

    The fields are in the file's order (:func:`calibration_to_toml_dict` writes them so).
    """

    __owner__ = "calibration"
    __error__ = CalibrationError

    created: str = ""
    kind: str
    printer: str = ""
    synthetic: bool = False
    total_thickness_m: quantity("m", ge=1e-5, le=0.1)
    layer_pitch_m: quantity("m", ge=1e-6, le=1e-3)
    t_inner_min_m: _Core
    t_inner_max_m: _Core
    source: Source = Source()
    params: dict[str, float | list[float]]  # a curve kind's parameters (monotone: knots)
    fit_quality: dict[str, Any] = msgspec.field(default_factory=dict, name="fit")
    specimens: tuple[SpecimenSummary, ...] = ()
    damping: DampingCalibration | None = None
    prediction_error: PredictionError | None = None

    __eq__ = equal_but_fit

    def check(self):
        if self.kind not in KINDS:
            raise CalibrationError(f"unknown calibration kind {self.kind!r}; use one of {', '.join(KINDS)}")
        if not self.t_inner_min_m < self.t_inner_max_m <= self.total_thickness_m * (1 + _SLACK):
            raise CalibrationError(
                f"calibration needs t_inner_min < t_inner_max <= total thickness, got "
                f"{self.t_inner_min_m * 1e3:.4g}, {self.t_inner_max_m * 1e3:.4g}, {self.total_thickness_m * 1e3:.4g} mm")
        msgspec.structs.force_setattr(self, "params", checked_params(self.kind, PARAM_KEYS, self.params, "calibration"))
        lo_layers, hi_layers = self.layer_range
        if lo_layers > hi_layers:
            raise CalibrationError(
                f"no whole number of {self.layer_pitch_m * 1e6:.3g} um layers fits the calibrated range "
                f"{self.t_inner_min_m * 1e3:.4g}-{self.t_inner_max_m * 1e3:.4g} mm; use a finer --pitch or wider specimens")
        grid = np.linspace(self.t_inner_min_m, self.t_inner_max_m, 257)
        E = np.asarray(self._curve.modulus(grid))
        if not np.all(np.isfinite(E)) or E[0] <= 0 or np.any(np.diff(E) <= 0):
            raise CalibrationError(
                f"the {self.kind} curve is not positive and strictly increasing over t_inner "
                f"{self.t_inner_min_m * 1e3:.4g}-{self.t_inner_max_m * 1e3:.4g} mm; check the data or choose another --model")

    @cached_property
    def _curve(self):
        return build_curve(self.kind, self.params, self.total_thickness_m)

    def _printer(self, printer):
        """``printer``, or for ``None`` the printer the calibration was made on (its file)."""
        return load_printer(self.printer or paths.DEFAULT_PRINTER) if printer is None else printer

    @property
    def calibrated_range_Pa(self) -> tuple[float, float]:
        """(E(t_inner_min), E(t_inner_max)), Pa: the moduli the fitted curve covers (not all of them
        printable: see :attr:`printable_range_Pa`)."""
        return float(self._curve.modulus(self.t_inner_min_m)), float(self._curve.modulus(self.t_inner_max_m))

    @property
    def printable_range_Pa(self) -> tuple[float, float]:
        """(E of the thinnest, E of the thickest allowed core), Pa, on the calibration's own printer:
        the one printable range every command states, bounds and warns with
        (:meth:`allowed_modulus_range_Pa` for another printer)."""
        return self.allowed_modulus_range_Pa(None)

    @property
    def layer_range(self) -> tuple[int, int]:
        """(fewest, most) whole core layers inside the calibrated range."""
        return (math.ceil(self.t_inner_min_m / self.layer_pitch_m - 1e-6),
                math.floor(self.t_inner_max_m / self.layer_pitch_m + 1e-6))

    def modulus_at(self, t_inner_m):
        """Effective modulus E(t_inner), Pa (float for a float, array for an array).

        Raises :class:`OutOfRangeError` for t_inner outside the calibrated range.
        """
        worst = first_outside(t_inner_m, self.t_inner_min_m, self.t_inner_max_m)
        if worst is not None:
            raise OutOfRangeError(
                f"t_inner {worst * 1e3:.4g} mm is outside the calibrated range {self.t_inner_min_m * 1e3:.4g}-"
                f"{self.t_inner_max_m * 1e3:.4g} mm; choose a core inside it or recalibrate with specimens covering it")
        return self._curve.modulus(t_inner_m)

    @property
    def has_damping(self) -> bool:
        """True when the calibration includes a ring-down damping curve zeta(t_inner)."""
        return self.damping is not None

    def damping_ratio_at(self, t_inner_m):
        """Structural damping ratio zeta(t_inner) (fraction of critical; float for a float, array for an array).

        Raises :class:`CalibrationError` when the calibration has no damping part (check
        :attr:`has_damping`), :class:`OutOfRangeError` outside the ring-down tested cores.
        """
        if self.damping is None:
            raise CalibrationError(f"calibration {self.source_path or '(in memory)'} has no damping part; run "
                                   f"`fin-designer calibrate LOADCELL.csv --ringdown RINGDOWN.csv`")
        return self.damping.ratio_at(t_inner_m)

    def thickness_for(self, E_Pa):
        """Exact inverse of :meth:`modulus_at`: core thickness t_inner (m) giving modulus E (Pa).

        Raises :class:`OutOfRangeError` (naming E and the printable range in GPa) outside the range.
        """
        E = np.asarray(E_Pa, float)
        lo, hi = self.calibrated_range_Pa
        worst = first_outside(E, lo, hi)
        if worst is not None:
            raise OutOfRangeError(
                f"modulus {worst / 1e9:.4g} GPa is outside the calibrated range {lo / 1e9:.4g}-{hi / 1e9:.4g} GPa of "
                f"this calibration ({self.source_path or 'in memory'}); choose E inside it (e.g. bound the optimiser's "
                f"modulus gene by it) or recalibrate with specimens covering it")
        t = np.clip(self._curve.thickness(np.clip(E, lo, hi)), self.t_inner_min_m, self.t_inner_max_m)
        return float(t) if np.ndim(t) == 0 else t

    def min_skin_m(self, printer=None) -> float:
        """The thinnest allowed skin, m, from ``printer``: a Printer, a whole number of this
        calibration's layers, or ``None`` for the printer the calibration was made on."""
        printer = self._printer(printer)
        require(not isinstance(printer, bool), "minimum skin", "a printer or a number of layers", printer,
                error=CalibrationError)
        if isinstance(printer, int):
            require(printer >= 1, "minimum skin", "at least 1 layer", printer, error=CalibrationError)
            return printer * self.layer_pitch_m
        return float(printer.min_skin_m)

    def total_layers(self) -> int:
        """The laminate's thickness in whole layers of ``layer_pitch_m`` (40 for 1.2 mm at 30 um).

        A printer builds whole layers, so a thickness recorded from calipers (1.2017 mm) is the
        nearest whole count; `fin-designer calibrate` already rounds it so."""
        return max(round(self.total_thickness_m / self.layer_pitch_m), 1)

    def allowed_cores(self, printer=None, *, odd_cores: bool | None = None) -> list[CoreChoice]:
        """Every core the printer may print, thinnest first.

        A core of n layers is allowed when it lies inside the calibrated range and leaves two
        skins of whole layers, each at least the printer's minimum skin (``Printer.min_skin_layers``
        layers). The skins are equal ((total_layers - n) even) or, when odd cores are allowed,
        one layer apart (the thicker one at the bottom); docs/fabrication.md ("Odd cores") shows
        that the symmetric calibration predicts such a core's modulus to a few parts in 1e5.
        ``printer``: a :class:`~fin_designer.materials.Printer`, a whole number of minimum skin
        layers, or ``None`` for the calibration's own printer (``materials/<printer>.toml``).
        ``odd_cores``: ``None`` follows the printer's ``odd_cores`` (no for a bare number of
        layers: the symmetric rule). Each CoreChoice has target = achieved modulus, error 0.
        Raises :class:`CalibrationError` when no core is allowed.
        """
        total = self.total_layers()
        printer = self._printer(printer)  # the printer file read once for both settings
        min_skin = self.min_skin_m(printer)
        if odd_cores is None:
            odd_cores = not isinstance(printer, int) and printer.odd_cores  # min_skin_m refused a bool
        lo, hi = self.layer_range
        out = []
        for n in range(lo, hi + 1):
            skin_layers, odd = divmod(total - n, 2)
            if (odd and not odd_cores) or skin_layers * self.layer_pitch_m < min_skin * (1 - _SLACK) - _LAYER_TOL * self.layer_pitch_m:
                continue
            t = n * self.layer_pitch_m
            E = float(self._curve.modulus(t))
            out.append(CoreChoice(t_inner_m=t, layers=n, modulus_target_Pa=E, modulus_achieved_Pa=E,
                                  relative_error=0.0, skin_thickness_m=skin_layers * self.layer_pitch_m,
                                  skin_layers=skin_layers, skin_layers_bottom=skin_layers + odd,
                                  skin_layers_top=skin_layers))
        if not out:
            raise CalibrationError(
                f"no core in the calibrated range {self.t_inner_min_m * 1e3:.4g}-{self.t_inner_max_m * 1e3:.4g} mm "
                f"leaves two whole-layer skins of at least {min_skin * 1e3:.3g} mm in the "
                f"{self.total_thickness_m * 1e3:.4g} mm laminate; calibrate with thinner cores or lower min_skin_layers")
        return out

    def allowed_modulus_range_Pa(self, printer=None) -> tuple[float, float]:
        """(E at the thinnest, E at the thickest allowed core), Pa (see :meth:`allowed_cores`).

        With the shipped 1.2 mm laminate, 30 um layers and 3-layer skins the top is E at
        t_inner = total - 2 * 3 layers = 34 layers = 1.02 mm."""
        cores = self.allowed_cores(printer)
        return cores[0].modulus_achieved_Pa, cores[-1].modulus_achieved_Pa

    def snap(self, E_Pa: float, printer=None) -> CoreChoice:
        """The allowed core (:meth:`allowed_cores`) whose modulus is nearest ``E_Pa`` (Pa).

        E must lie inside the calibrated range (else :class:`OutOfRangeError`); a target above
        the thickest allowed core gets that core, and the CoreChoice reports the shortfall.
        Every result has two whole-layer skins of at least the printer's minimum (one layer
        apart for an odd core, when the printer allows those).
        """
        E = float(E_Pa)
        self.thickness_for(E)  # range check with the one-line message
        best = min(self.allowed_cores(printer), key=lambda c: abs(c.modulus_achieved_Pa - E))
        return replace(best, modulus_target_Pa=E, relative_error=(best.modulus_achieved_Pa - E) / E)


class DampingFile(DampingCalibration, kw_only=True):
    """The ``[damping]`` table as the file holds it: the damping calibration and what the writer
    adds for a reader (not read back: they follow from the curve)."""

    extrapolation: bool = False
    ratio_range: list[quantity("", ge=0.0, le=10.0)] = []


class CalibrationFile(Calibration, kw_only=True):
    """The calibration file (``calibration/calibration.toml``; :mod:`fin_designer.schema`): a
    :class:`Calibration` and the keys its writer adds for a reader (not read back: they follow
    from the curve). A new entry (a tolerance) is one field of :class:`Calibration`."""

    schema: str
    extrapolation: bool = False
    printable_range_Pa: list[quantity("Pa", ge=0.0, le=1e12)] = []
    # the allowed cores (printable range); written with at least one, so an empty list is damage
    # (a calibration that allows no core prints nothing)
    allowed_core_layers: Annotated[list[count(ge=1, le=10000)], msgspec.Meta(min_length=1)] | None = None
    calibrated_range_Pa: list[quantity("Pa", ge=0.0, le=1e12)] = []  # the fitted curve's span
    damping: DampingFile | None = None


def calibration_to_toml_dict(cal: Calibration) -> dict:
    """The file layout of a calibration (see the module docstring): its fields, after the
    informational keys of :class:`CalibrationFile` (TOML writes a table's plain keys first)."""
    fields = {k: v for k, v in msgspec.to_builtins(cal).items() if v is not None}
    if cal.damping is not None:
        fields["damping"] = cal.damping.as_toml_dict()
    if cal.prediction_error is not None:
        fields["prediction_error"] = cal.prediction_error.as_toml_dict()
    return {"schema": SCHEMA, **fields, "extrapolation": False, "printable_range_Pa": list(cal.printable_range_Pa),
            "allowed_core_layers": [c.layers for c in cal.allowed_cores(None)],
            "calibrated_range_Pa": list(cal.calibrated_range_Pa)}


def save_calibration(path: str | Path, cal: Calibration, header: str = "") -> Path:
    """Write ``cal`` as TOML atomically; returns the path."""
    return write_toml(path, calibration_to_toml_dict(cal), header=header)


def load_calibration(path: str | Path | None = None) -> Calibration:
    """Read a calibration file; ``None`` reads :func:`fin_designer.paths.default_calibration_path`.

    Missing file -> :class:`NotFoundError` telling how to make one; malformed -> :class:`DataFileError`.
    """
    path = Path(path) if path is not None else paths.default_calibration_path()
    if not path.exists():  # a FIFO or a directory is there: read_toml names what it is
        raise NotFoundError(f"no calibration at {path}; run `fin-designer calibrate data/loadcell.csv` "
                            f"(or pass --out/--calibration to choose another file)")
    data = read_toml(path, "calibration")
    if data.get("schema") != SCHEMA:
        raise DataFileError(path, f"schema is {data.get('schema')!r}, not \"{SCHEMA}\"; "
                                  f"re-run `fin-designer calibrate` to rewrite it")
    cal = _calibration_from(path, data)
    check_source(path, cal)
    return cal


def check_source(path: str | Path, cal: Calibration) -> bool:
    """Warn (:class:`~fin_designer.errors.StaleSourceWarning`, one line) when the load-cell CSV the
    calibration at ``path`` records (``[source] path``, relative to the project root) exists and its
    sha256 is no longer the recorded one. A warning, not a refusal: the calibration is
    self-contained (its fitted curve is in the file), and the CSV may have been edited or replaced
    on purpose; what the user must know is that the two no longer agree. A CSV that is not there
    (moved, or the calibration was copied alone) is not checked. Returns True when it warned."""
    if not cal.source_path or not cal.source_sha256:
        return False
    source = Path(cal.source_path)
    if not source.is_absolute():
        source = paths.project_root() / source
    try:
        if not source.is_file():
            return False
        now = sha256_file(source)
    except (OSError, DataFileError):  # unreadable: what reads it will say so
        return False
    if now == cal.source_sha256:
        return False
    out = "" if Path(path).resolve() == paths.default_calibration_path().resolve() else f" --out {paths.shown(path)}"
    warn_stale(f"{paths.shown(path)} was fitted from {cal.source_path} (sha256 {cal.source_sha256[:12]}...), "
               f"which has changed since (sha256 now {now[:12]}...): the calibration may not match its data; "
               f"re-run `fin-designer calibrate {cal.source_path}{out}`")
    return True


def _calibration_from(path: Path, data: dict) -> Calibration:
    """``data`` (the parsed calibration file at ``path``) as a :class:`Calibration`; one
    :class:`DataFileError` when it is not one."""
    file = load(path, data, CalibrationFile, "re-run `fin-designer calibrate`", missing="missing key {name}")
    damping = file.damping and DampingCalibration(**{k: getattr(file.damping, k) for k in DampingCalibration.__struct_fields__})
    return Calibration(**{k: getattr(file, k) for k in Calibration.__struct_fields__ if k != "damping"}, damping=damping)
