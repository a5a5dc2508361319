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

from pathlib import Path
from typing import Annotated, Literal

import msgspec

from fin_designer import paths
from fin_designer.errors import DataFileError, InputError, NotFoundError
from fin_designer.fileio import read_toml
from fin_designer.schema import Model, count, load, quantity

MATERIAL_SCHEMA = "fin-designer/material@1"
PRINTER_SCHEMA = "fin-designer/printer@1"

_Name = Annotated[str, msgspec.Meta(min_length=1, extra={"want": "a name, not empty"})]
_MaterialName = Annotated[str, msgspec.Meta(pattern=r"\S", extra={"want": "the name of a material file in materials/"})]
_Color = Annotated[str, msgspec.Meta(pattern=r"^#[0-9A-Fa-f]{6}$", extra={"want": 'a colour like "#RRGGBB"'})]
_Length = quantity("m", ge=1e-3, le=5.0)
_Pair = tuple[quantity("", ge=1e-6, le=1e12), quantity("", ge=1e-6, le=1e12)]
_Accuracy = quantity("m", ge=1e-7, le=0.01)
_Shore = quantity("Shore A", ge=0.0, le=100.0)
_Ratio = quantity("", ge=1e-6, lt=1.0)


class _Sourced(Model, kw_only=True):
    """A material or printer: the runtime model is the file format (``materials/<name>.toml``),
    and every number set carries a source text (style rule 7)."""

    def _owner(self) -> str:
        return f"{self.__owner__} {self.name!r}"

    def check(self):
        for name in self.__struct_fields__:
            value = getattr(self, name)
            numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
            numeric = numeric or (isinstance(value, tuple) and value and isinstance(value[0], float))
            if numeric and not str(self.sources.get(name, "")).strip():
                raise InputError(f"{self._owner()} {name} has no source; add `{name} = \"...\"` to its [sources] table")
            if isinstance(value, tuple) and len(value) == 2 and value[0] > value[1]:  # every pair is (low, high)
                raise InputError(f"{self._owner()} {name} is [{value[0]:g}, {value[1]:g}]; write [low, high]")


class Material(_Sourced, kw_only=True):
    """One print material, SI (a file ``materials/VeroWhitePlus.toml``).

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

    __owner__ = "material"

    name: _Name
    display_color: _Color
    density_kg_m3: quantity("kg/m^3", ge=10.0, le=30000.0)
    role: Literal["core", "skin"]
    youngs_modulus_Pa: quantity("Pa", ge=1e3, le=1e12) | None = None
    youngs_modulus_range_Pa: _Pair | None = None
    shore_a_hardness: tuple[_Shore, _Shore] | None = None
    loss_factor: quantity("", ge=1e-6, le=10.0) | None = None
    loss_factor_range: _Pair | None = None
    laminate_damping_ratio_range: tuple[_Ratio, _Ratio] | None = None
    trade_name: str = ""
    description: str = ""
    sources: dict[str, str] = {}

    def check(self):
        super().check()
        msgspec.structs.force_setattr(self, "display_color", self.display_color.upper())


class Printer(_Sourced, kw_only=True):
    """A multi-material printer, SI (a file ``materials/connex350.toml``).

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
        choice finer than the printer resolves, so rounding removes float noise, not shape; a
        grid coarser than 0.1 mm changes the printed shape: 0.02 m made a 150 x 50 mm fin 140 x 40 mm).
    sources : field name -> where the number comes from.
    """

    __owner__ = "printer"

    name: _Name
    layer_pitch_m: quantity("m", ge=1e-6, le=1e-3)
    fine_layer_pitch_m: quantity("m", ge=1e-6, le=1e-3)
    tray_size_m: tuple[_Length, _Length, _Length]
    min_feature_m: quantity("m", ge=1e-6, le=0.01)
    accuracy_m: _Accuracy
    min_skin_layers: count(ge=1, le=100, example=3)
    skin_material: _MaterialName
    core_material: _MaterialName
    dimension_step_m: quantity("m", ge=1e-7, le=1e-4)
    accuracy_range_m: tuple[_Accuracy, _Accuracy] | None = None
    plane_accuracy_m: quantity("m", ge=0.0, le=0.01) | None = None  # tolerances (robustness)
    layer_accuracy_m: quantity("m", ge=0.0, le=1e-4) | None = None
    print_mode: str = ""
    description: str = ""
    odd_cores: bool = False
    sources: dict[str, str] = {}

    def check(self):
        super().check()
        if self.skin_material == self.core_material:
            raise InputError(f"{self._owner()} skin_material and core_material are both {self.skin_material!r}; "
                             f"the laminate needs a flexible skin and a rigid core")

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


def _load(path: Path, schema: str, cls, what: str):
    data = read_toml(path, what)
    if data.get("schema") != schema:
        raise DataFileError(path, f"schema is {data.get('schema')!r}, not \"{schema}\"; is this a {what} file?")
    data = {k: v for k, v in data.items() if k != "schema"}
    data["name"] = data.get("name") or path.stem
    return load(path, data, cls, "copy the layout of a shipped file", missing=f"incomplete {what} ({{text}})")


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
