"""Print materials and the printer, read from the readable TOML files in ``materials/``.

``materials/<name>.toml`` holds one material (e.g. VeroWhitePlus core, TangoBlackPlus skin;
Agilus30 skin, VeroPureWhite core) or one printer (connex350, j750); a printer names its flexible
skin and rigid core materials by role (:func:`load_printer_materials`). SI units, the unit in
every key, and a ``[sources]`` table that gives a source (or says "estimate"/"choice") for every
number in the file: :func:`load_material` and
:func:`load_printer` refuse a file with an unsourced number. docs/export.md ("Printers and
files") says what is known and what is [unverified].
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, fields
from pathlib import Path

from fin_designer import paths
from fin_designer.errors import DataFileError, InputError, NotFoundError
from fin_designer.fileio import read_toml
from fin_designer.schema import Section, as_dict, count, load, quantity

MATERIAL_SCHEMA = "fin-designer/material@1"
PRINTER_SCHEMA = "fin-designer/printer@1"
ROLES = ("core", "skin")
_COLOR = re.compile(r"^#[0-9A-Fa-f]{6}$")


def _through_schema(obj, model, owner: str) -> None:
    """Check and normalise every field of a Material/Printer through its file's schema
    (:class:`MaterialFile`, :class:`PrinterFile`): the one behaviour of a file and of a programmatic
    construction (types strict, numbers within their plausible ranges, lists as tuples)."""
    import msgspec

    from fin_designer.schema import describe

    data = {f.name: getattr(obj, f.name) for f in fields(obj)}
    data = {k: (list(v) if isinstance(v, tuple) else v) for k, v in data.items() if v is not None}
    try:
        checked = msgspec.convert({"schema": "", **data}, model, strict=True)
    except msgspec.ValidationError as exc:
        raise InputError(f"{owner} {describe(str(exc), model, data)}") from None
    for f in fields(obj):
        if f.name != "sources":
            object.__setattr__(obj, f.name, getattr(checked, f.name))


def _check_sources(owner: str, obj, sources: dict) -> dict[str, str]:
    """Every numeric field that is set must have a non-empty source text (style rule 7)."""
    clean = {str(k): str(v) for k, v in dict(sources).items()}
    for f in fields(obj):
        value = getattr(obj, f.name)
        numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
        numeric = numeric or (isinstance(value, tuple) and value and isinstance(value[0], float))
        if numeric and not clean.get(f.name, "").strip():
            raise InputError(f"{owner} {f.name} has no source; add `{f.name} = \"...\"` to its [sources] table")
    return clean


@dataclass(frozen=True)
class Material:
    """One print material, SI.

    name : the file stem, e.g. "VeroWhitePlus".
    display_color : "#RRGGBB" used for 3MF base materials and plots.
    density_kg_m3 : mass density, kg/m^3.
    role : "core" (stiff middle layer) or "skin" (soft outer layers).
    youngs_modulus_Pa : nominal tensile modulus, Pa; ``None`` when the data sheet gives none
        (TangoBlackPlus). Design uses the calibration's fitted moduli, not this.
    youngs_modulus_range_Pa : (low, high) data-sheet range, Pa, or ``None``.
    shore_a_hardness : (low, high) Shore A range, or ``None``.
    loss_factor, loss_factor_range : the material's bending loss factor eta (tan delta) near room
        temperature at 1-20 Hz, nominal and (low, high); ``None`` when unknown. Estimates until
        measured: the printed fin's damping comes from ring-down tests (docs/calibration.md).
    laminate_damping_ratio_range : (low, high) damping ratio of the skin/core/skin fin when no
        ring-down calibration exists (the core material's file carries it; see
        :func:`uncalibrated_damping_range`), or ``None``.
    trade_name, description : free text.
    sources : field name -> where the number comes from.
    """

    name: str
    display_color: str
    density_kg_m3: float
    role: str
    youngs_modulus_Pa: float | None = None
    youngs_modulus_range_Pa: tuple[float, float] | None = None
    shore_a_hardness: tuple[float, float] | None = None
    loss_factor: float | None = None
    loss_factor_range: tuple[float, float] | None = None
    laminate_damping_ratio_range: tuple[float, float] | None = None
    trade_name: str = ""
    description: str = ""
    sources: dict[str, str] = field(default_factory=dict, hash=False)

    def __post_init__(self):
        owner = f"material {self.name!r}"
        if not self.name:
            raise InputError("material name must not be empty")
        if not isinstance(self.display_color, str) or not _COLOR.match(self.display_color):
            raise InputError(f"{owner} display_color must look like \"#RRGGBB\", got {self.display_color!r}")
        if self.role not in ROLES:
            raise InputError(f"{owner} role must be one of {', '.join(ROLES)}, got {self.role!r}")
        _through_schema(self, MaterialFile, owner)
        object.__setattr__(self, "display_color", self.display_color.upper())
        for name in ("youngs_modulus_range_Pa", "shore_a_hardness", "loss_factor_range", "laminate_damping_ratio_range"):
            value = getattr(self, name)
            if value is not None and value[0] > value[1]:
                raise InputError(f"{owner} {name} must be [low, high], got {list(value)}")
        zr = self.laminate_damping_ratio_range
        if zr is not None and not zr[1] < 1:
            raise InputError(f"{owner} laminate_damping_ratio_range must lie in (0, 1), got {list(zr)}")
        object.__setattr__(self, "sources", _check_sources(owner, self, self.sources))


@dataclass(frozen=True)
class Printer:
    """A multi-material printer, SI.

    layer_pitch_m : layer thickness in Digital Material (multi-material) mode, m (30e-6).
    fine_layer_pitch_m : layer thickness in single-material high-quality mode, m (16e-6).
    tray_size_m : (x, y, z) net build volume, m.
    min_feature_m : smallest feature printed reliably, m (an estimate).
    accuracy_m : worst-case dimensional accuracy for small parts, m.
    accuracy_range_m : (best, worst) accuracy quoted, m, or ``None``.
    plane_accuracy_m : dimensional accuracy in the build plane for a part of a fin's size (above
        50 mm), m, or ``None``: the tolerance of the fin's length and height
        (:mod:`fin_designer.robustness`, sampled uniformly within +-this).
    layer_accuracy_m : accuracy of one print layer's thickness, m, or ``None``: the laminate's
        thickness varies by it per layer, independently layer to layer (robustness).
    min_skin_layers : fewest whole print layers each skin of the laminate may have; a core that
        leaves less is not printed (snapping, the study's modulus bound and export's warnings all
        use this one rule).
    skin_material : the flexible material of the two skins (a file ``materials/<name>.toml``
        whose role is "skin"), e.g. "TangoBlackPlus" or "Agilus30".
    core_material : the rigid material of the core and the mount tab (role "core"), e.g.
        "VeroWhitePlus" or "VeroPureWhite".
    odd_cores : whether a core may leave skins one layer apart (an odd core in an even laminate:
        25 cores instead of 13 for 40 layers with 3-layer skins); ``False`` (the default, and for
        printer files without the key) allows only equal skins. docs/fabrication.md ("Odd cores")
        gives the mechanics behind it.
    print_mode : the printer's multi-material mode that ``layer_pitch_m`` belongs to.
    dimension_step_m : in-plane grid every printed dimension is rounded to before meshing, m (a
        choice finer than the printer resolves, so rounding removes float noise, not shape).
    sources : field name -> where the number comes from.
    """

    name: str
    layer_pitch_m: float
    fine_layer_pitch_m: float
    tray_size_m: tuple[float, float, float]
    min_feature_m: float
    accuracy_m: float
    min_skin_layers: int
    skin_material: str
    core_material: str
    dimension_step_m: float
    accuracy_range_m: tuple[float, float] | None = None
    plane_accuracy_m: float | None = None
    layer_accuracy_m: float | None = None
    print_mode: str = ""
    description: str = ""
    odd_cores: bool = False
    sources: dict[str, str] = field(default_factory=dict, hash=False)

    def __post_init__(self):
        owner = f"printer {self.name!r}"
        if not self.name:
            raise InputError("printer name must not be empty")
        _through_schema(self, PrinterFile, owner)
        for name in ("skin_material", "core_material"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.strip():
                raise InputError(f"{owner} {name} must name a material file in materials/, got {value!r}")
        if self.skin_material == self.core_material:
            raise InputError(f"{owner} skin_material and core_material are both {self.skin_material!r}; "
                             f"the laminate needs a flexible skin and a rigid core")
        object.__setattr__(self, "sources", _check_sources(owner, self, self.sources))

    @property
    def materials(self) -> tuple[str, str]:
        """(skin_material, core_material): the names the files and the build sheet use."""
        return (self.skin_material, self.core_material)

    @property
    def min_skin_m(self) -> float:
        """The thinnest skin allowed, m: ``min_skin_layers * layer_pitch_m``."""
        return self.min_skin_layers * self.layer_pitch_m


def _resolve(name_or_path: str | Path, what: str) -> Path:
    """A bare name means ``materials/<name>.toml``; anything with a suffix or a slash is a path."""
    text = str(name_or_path)
    if text.endswith(".toml") or "/" in text or "\\" in text:
        return Path(text)
    path = paths.materials_dir() / f"{text}.toml"
    if not path.exists():  # there but not a file (a FIFO): the reader names what it is
        known = sorted(p.stem for p in paths.materials_dir().glob("*.toml"))
        raise NotFoundError(f"no {what} named {text!r} in {paths.materials_dir()}; "
                            f"known: {', '.join(known) or 'none'}")
    return path


_Length = quantity("m", ge=1e-3, le=5.0)
_Pair = tuple[quantity("", ge=1e-6, le=1e12), quantity("", ge=1e-6, le=1e12)]


class PrinterFile(Section, kw_only=True):
    """A printer file's format (``materials/connex350.toml``; :mod:`fin_designer.schema`)."""

    schema: str
    name: str | None = None
    description: str = ""
    print_mode: str = ""
    layer_pitch_m: quantity("m", ge=1e-6, le=1e-3)
    fine_layer_pitch_m: quantity("m", ge=1e-6, le=1e-3)
    tray_size_m: tuple[_Length, _Length, _Length]
    min_feature_m: quantity("m", ge=1e-6, le=0.01)
    accuracy_m: quantity("m", ge=1e-7, le=0.01)
    accuracy_range_m: tuple[quantity("m", ge=1e-7, le=0.01), quantity("m", ge=1e-7, le=0.01)] | None = None
    min_skin_layers: count(ge=1, le=100, example=3)
    skin_material: str
    core_material: str
    # a grid coarser than 0.1 mm changes the printed shape (0.02 m made a 150 x 50 mm fin 140 x 40 mm)
    dimension_step_m: quantity("m", ge=1e-7, le=1e-4)
    odd_cores: bool = False  # cores of an odd layer count (skins one layer apart; docs/fabrication.md)
    plane_accuracy_m: quantity("m", ge=0.0, le=0.01) | None = None  # tolerances (robustness)
    layer_accuracy_m: quantity("m", ge=0.0, le=1e-4) | None = None
    sources: dict[str, str] = {}


class MaterialFile(Section, kw_only=True):
    """A material file's format (``materials/VeroWhitePlus.toml``)."""

    schema: str
    name: str | None = None
    trade_name: str = ""
    description: str = ""
    role: str
    display_color: str
    density_kg_m3: quantity("kg/m^3", ge=10.0, le=30000.0)
    youngs_modulus_Pa: quantity("Pa", ge=1e3, le=1e12) | None = None
    youngs_modulus_range_Pa: _Pair | None = None
    shore_a_hardness: tuple[quantity("Shore A", ge=0.0, le=100.0), quantity("Shore A", ge=0.0, le=100.0)] | None = None
    loss_factor: quantity("", ge=1e-6, le=10.0) | None = None
    loss_factor_range: _Pair | None = None
    laminate_damping_ratio_range: _Pair | None = None  # (0, 1): checked with the Material, as before
    sources: dict[str, str] = {}


_FILES = {"material": MaterialFile, "printer": PrinterFile}


def _load(path: Path, schema: str, cls, what: str):
    data = read_toml(path, what)
    if data.get("schema") != schema:
        raise DataFileError(path, f"schema must be \"{schema}\", got {data.get('schema')!r}; "
                                  f"is this a {what} file?")
    parsed = as_dict(load(path, data, _FILES[what], "copy the layout of a shipped file",
                          missing=f"incomplete {what} ({{text}})"))
    kw = {k: v for k, v in parsed.items() if k != "schema" and v is not None}
    kw["name"] = kw.get("name") or path.stem
    try:
        return cls(**kw)
    except TypeError as exc:
        raise DataFileError(path, f"incomplete {what} ({exc}); copy the layout of a shipped file") from None
    except InputError as exc:
        raise DataFileError(path, str(exc)) from None


def load_material(name: str | Path) -> Material:
    """Load ``materials/<name>.toml`` (or a path to a material TOML file)."""
    return _load(_resolve(name, "material"), MATERIAL_SCHEMA, Material, "material")


def load_printer(name: str | Path = paths.DEFAULT_PRINTER) -> Printer:
    """Load ``materials/<name>.toml`` (or a path to a printer TOML file)."""
    return _load(_resolve(name, "printer"), PRINTER_SCHEMA, Printer, "printer")


def load_printer_materials(printer: Printer | str | Path = paths.DEFAULT_PRINTER) -> dict[str, Material]:
    """The printer's two materials by role: ``{"skin": Material, "core": Material}``.

    Each is read from ``materials/<name>.toml`` and must carry the role the printer gives it
    (the flexible skin material has ``role = "skin"``, the rigid one ``role = "core"``)."""
    if not isinstance(printer, Printer):
        printer = load_printer(printer)
    out = {}
    for role, name in (("skin", printer.skin_material), ("core", printer.core_material)):
        material = load_material(name)
        if material.role != role:
            raise InputError(f"printer {printer.name!r} uses {name} as its {role} material, but "
                             f"materials/{name}.toml says role = {material.role!r}; fix one of the two files")
        out[role] = material
    return out


def uncalibrated_damping_range(printer: str | Path = paths.DEFAULT_PRINTER) -> tuple[float, float]:
    """(low, high) damping ratio of the printed fin when no ring-down calibration exists.

    Read from the printer's core material file (``laminate_damping_ratio_range``, sourced there):
    the stiff core carries nearly all of the bending strain energy of the three-layer section, so
    the laminate's loss is close to the core's (docs/calibration.md, "Without a damping
    calibration"). The optimiser bounds the damping gene by it. :class:`DataFileError` when the
    core material has no such range.
    """
    core = load_printer_materials(printer)["core"]
    if core.laminate_damping_ratio_range is None:
        raise DataFileError(_resolve(core.name, "material"),
                            "no laminate_damping_ratio_range; add one (with its source) or calibrate damping with "
                            "`fin-designer calibrate LOADCELL.csv --ringdown RINGDOWN.csv`")
    lo, hi = core.laminate_damping_ratio_range
    return float(lo), float(hi)
