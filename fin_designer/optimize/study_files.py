"""What is read back from a study directory, and only that (SI throughout): the one reader of the
files ``front`` writes (:mod:`fin_designer.optimize.front`), used by the report, ``compare`` and
``plan``, so it lives here beside their writer, below them all.

The shipped files are enough: ``front.csv`` (read by column name through :func:`front_model`;
unknown columns are refused, a user's ``note_`` columns are kept),
``guidelines.json`` and, when present, ``solutions.toml``. The study store ``study.sqlite`` is
optional: when it is there it adds every feasible design (Fig. 8's cloud, sampled above
:data:`MAX_CLOUD` points) and the study's settings, robot and software versions.
"""

from __future__ import annotations

import difflib
import functools
import json
import math
import re
import sqlite3
import typing
from dataclasses import dataclass, field
from pathlib import Path

import msgspec
import numpy as np

from fin_designer.csvunits import data_lines, split_row
from fin_designer.design import DISPLAY_UNITS, GENE_NAMES
from fin_designer.errors import DataFileError, InputError, StudyError
from fin_designer.evaluation import FIELDS
from fin_designer.fileio import read_text, sha256_file
from fin_designer.genome import Layout
from fin_designer.optimize.front import FRONT_CSV, GUIDELINES_JSON, NEAR_LIMIT
from fin_designer.optimize.state import MAX_SCALE
from fin_designer.optimize.store import _PLAUSIBLE, _integrity_error, damaged_advice, implausible
from fin_designer.quantities import GENES, METRICS
from fin_designer.schema import Section, count, describe, quantity

SOLUTIONS_TOML = "solutions.toml"
STORE = "study.sqlite"

#: The background cloud of all feasible designs is drawn as SVG; above this many points it is a
#: uniform random sample (seed :data:`CLOUD_SEED`), and the page says so.
MAX_CLOUD = 5000
CLOUD_SEED = 0


@dataclass(frozen=True)
class Cloud:
    """Feasible designs for Fig. 8: ``speed_m_s``, ``efficiency``, ``power_W`` arrays (n,)."""

    columns: dict[str, np.ndarray]
    n_total: int
    sampled: bool


@dataclass(frozen=True)
class StudyFiles:
    """The parsed contents of one study directory.

    front : column name -> float array (n,), in file order (front.csv is sorted by speed).
    guidelines : guidelines.json as a dict ({} when absent).
    store_meta : the store's meta table (settings, robot, versions) or None without a store.
    cloud : every feasible design (possibly sampled) or None without a store.
    hashes : file name -> sha256 of the files read.
    """

    study_dir: Path
    front: dict[str, np.ndarray]
    front_names: tuple[str, ...]
    guidelines: dict
    store_meta: dict | None
    cloud: Cloud | None
    hashes: dict[str, str] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.front["speed_m_s"])


def _float(text: str) -> float:
    text = text.strip()
    if text == "" or text.lower() in ("nan", "none", "null"):
        return math.nan
    return float(text)


# -- front.csv: one declared schema ----------------------------------------------------------------
#: Columns a front.csv must have; every other declared column is optional (older files lack some).
REQUIRED = (*GENE_NAMES, "speed_m_s", "efficiency", "power_W")
#: A column of the user's own, carried along unchecked (the escape hatch of every input table).
NOTE_PREFIXES = ("note_", "comment_")
#: Integer columns: whole numbers, never empty.
_WHOLE = ("id", "replicate", "generation", "core_layers")


def _result_type(name: str):
    """A swim result: NaN (None) where the evaluator left it out, else finite and within the store's
    plausible magnitude (:data:`fin_designer.optimize.store._PLAUSIBLE`; none: within 1e300)."""
    unit = METRICS[name].si_unit if name in METRICS else ""
    bound = _PLAUSIBLE.get(name, 1e300)
    return quantity(unit, ge=-bound, le=bound) | None


def _gene_type(name: str):
    """A gene: from 0 to its plausible magnitude (fin_designer.quantities.GENES ``most``): wider
    than any study's bounds, narrow enough that a flipped exponent or a unit mistake is damage."""
    return quantity(GENES[name].si_unit, ge=0.0, le=GENES[name].most)


@functools.lru_cache(maxsize=None)
def front_model(layout: Layout = Layout(), printable: bool = False):
    """front.csv as ``fin-designer front`` writes it (:func:`fin_designer.optimize.front.front_csv_text`),
    one list per column: ``id``, ``replicate``, ``generation``, the genes (``n_segments`` >= 2: each
    family's segments 2..N, a graded core's or a planform's), ``core_layers`` (and ``core_layers_i`` of a graded
    printable study), every swim result. Unknown columns are refused (``forbid_unknown_fields``)."""
    whole = {"id": count(ge=0, le=2**63 - 1), "replicate": count(ge=0, le=MAX_SCALE["replicates"]),
             "generation": count(ge=0, le=MAX_SCALE["generations"]), "core_layers": count(ge=1, le=10_000)}
    fields = [(name, list[whole[name]], None) for name in ("id", "replicate", "generation")]
    fields += [(name, list[_gene_type(layout.base_of(name))]) for name in layout.names]
    layers = layout.layer_columns[1:] if printable else ()  # core_layers_2 .. of a graded printable study
    fields += [(name, list[whole["core_layers"]]) for name in layers]
    # core_layers is required when the per-segment layers are (segments 2..N are written together)
    fields.append(("core_layers", list[whole["core_layers"]], *(() if layers else (None,))))
    fields += [(name, list[_result_type(name)], *(() if name in REQUIRED else (None,))) for name in FIELDS]
    fields.sort(key=lambda f: len(f) == 3)  # msgspec: required fields first
    return msgspec.defstruct(f"FrontCsv{layout.width}x{layout.n_segments}{'p' if printable else ''}", fields,
                             bases=(Section,))


def _cell_problem(model, name: str, value) -> str:
    """The schema's one line for one bad cell (its unit and range), from a one-column model."""
    tp = typing.get_args(typing.get_type_hints(model, include_extras=True)[name])[0]
    cell = msgspec.defstruct("Cell", [(name, tp)], bases=(Section,))
    try:
        msgspec.convert({name: value}, cell, strict=True)
    except msgspec.ValidationError as exc:
        return describe(str(exc), cell, {name: value})
    return f"{name}: {value!r} is not allowed"


def read_front_csv(path: Path) -> tuple[dict[str, np.ndarray], tuple[str, ...]]:
    """front.csv -> ({column: float array}, column names in file order), through :func:`front_model`.

    Columns are found by name, in any order. A missing required column, an unknown column (with a
    did-you-mean; a user's own column is kept when prefixed ``note_``, unchecked, non-numbers as
    NaN), a repeated one, a non-number, a fraction in a whole-number column or a value outside its
    column's plausible range (a flipped exponent: efficiency 5.7e182) is one DataFileError calling
    the file damaged, with the fix: rewrite it with ``fin-designer front STUDY``.
    """
    fix = "rewrite it with `fin-designer front STUDY`"
    _, header, lines = data_lines(path, read_text(path, "front CSV"), f"empty file; {fix}")
    header = [h.strip() for h in header]
    if len(set(header)) != len(header):
        raise DataFileError(path, f"a column name appears twice; {fix}")
    try:  # the gene columns: all of the genome's (a graded or planform fin's segments 2..N together)
        layout = Layout.of_names(header, fix)
    except InputError as exc:
        raise DataFileError(path, str(exc)) from None
    model = front_model(layout, any(h.startswith("core_layers_") for h in header))
    declared = list(model.__struct_fields__)
    notes = {h for h in header if h.startswith(NOTE_PREFIXES)}
    unknown = [h for h in header if h not in declared and h not in notes]
    close = {h: difflib.get_close_matches(h, declared, n=1, cutoff=0.6) for h in unknown}
    missing = [c for c in REQUIRED if c not in header]
    h = min(unknown, key=lambda h: not close[h], default=None)  # a misspelling first, then absence
    if h is not None and (close[h] or not missing):
        hint = f"did you mean '{close[h][0]}'?" if close[h] else "a front.csv holds only the columns `fin-designer front` writes"
        raise DataFileError(path, f"unknown column '{h}'; {hint} (prefix a column of your own with note_ to keep "
                                  f"it; otherwise {fix})", column=h)
    if missing:
        raise DataFileError(path, f"lacks column(s) {', '.join(missing)}; {fix}")
    values = np.full((len(lines), len(header)), math.nan)
    for i, (row, line) in enumerate(lines):
        for j, cell in enumerate(split_row(path, line, row, len(header), fix)):
            try:
                values[i, j] = _float(cell)
            except ValueError:
                if header[j] in notes:
                    continue
                raise DataFileError(path, f"{cell!r} is not a number; {fix}", row=row, column=header[j]) from None
    if len(values) == 0:
        raise DataFileError(path, "has no designs; the study has no feasible design yet")
    data = {}
    for j, h in enumerate(header):
        if h in notes:
            continue
        col = values[:, j]
        if h in _WHOLE or h.startswith("core_layers_"):
            data[h] = [int(v) if math.isfinite(v) and v == int(v) else v for v in col.tolist()]
        elif h in layout.names:
            data[h] = col.tolist()
        else:
            data[h] = [None if math.isnan(v) else v for v in col.tolist()]
    try:
        msgspec.convert(data, model, strict=True)
    except msgspec.ValidationError as exc:
        where = re.search(r"at `\$\.(?P<col>[^\[`]+)\[(?P<i>\d+)\]`", str(exc))
        if where is None:
            text = describe(str(exc), model, data)
            raise DataFileError(path, (f"lacks column {text[8:]}" if text.startswith("missing ") else text)
                                + f"; {fix}") from None
        name, i = where.group("col"), int(where.group("i"))
        raise DataFileError(path, f"{_cell_problem(model, name, data[name][i])}: not a value a study writes; the "
                                  f"file is damaged: {fix}", row=lines[i][0], column=name) from None
    return {h: values[:, j] for j, h in enumerate(header)}, tuple(header)


def _read_guidelines(path: Path) -> dict:
    """guidelines.json through :class:`GuidelinesFile` ({} when absent); any mismatch is one
    DataFileError naming the key, calling the file damaged, and how to rewrite it."""
    if not path.is_file():
        return {}
    def constant(name):
        raise ValueError(f"{name} is not a number a study writes")

    try:
        data = json.loads(read_text(path, "guidelines JSON"), parse_constant=constant)
    except (json.JSONDecodeError, ValueError) as exc:
        raise DataFileError(path, f"not valid JSON ({exc}); rewrite it with `fin-designer front STUDY`") from None
    if not isinstance(data, dict) or "n_front" not in data:
        raise DataFileError(path, "is not a guidelines file (a JSON object with n_front); "
                                  "rewrite it with `fin-designer front STUDY`")
    try:
        msgspec.convert(data, GuidelinesFile, strict=True)
    except msgspec.ValidationError as exc:
        raise DataFileError(path, f"{describe(str(exc), GuidelinesFile, data)}; the file is damaged: "
                                  "rewrite it with `fin-designer front STUDY`") from None
    return data


#: A number of guidelines.json: beyond 1e15 in its unit it is a flipped exponent, not a result.
def _n(unit: str):
    return quantity(unit, ge=-1e15, le=1e15)


def _numbers(name: str, keys: str, unit: str = ""):
    """A table of guidelines.json: one number per key of ``keys`` (space-separated), in ``unit``."""
    return msgspec.defstruct(name, [(k, _n(unit)) for k in keys.split()], bases=(Section,))


_Span = _numbers("_Span", "min max")
_Ratio = _numbers("_Ratio", "mean median min max")
_Stats = _numbers("_Stats", "min q1 median q3 max")


class _ObjectiveSpan(Section):
    label: str
    sense: str
    min: _n("display unit of the label")
    max: _n("display unit of the label")


def _spread(unit: str):
    """A gene's spread over the front, in its display unit (``DISPLAY_UNITS``)."""
    return msgspec.defstruct(f"Spread_{unit or 'ratio'}", [
        *[(k, _n(unit)) for k in ("min", "q1", "median", "q3", "max", "bound_low", "bound_high")],
        ("median_position_in_bounds", _n(""))], bases=(Section,))


class _Gradient(Section):
    """A graded study's cores over its front (:meth:`fin_designer.stiffness.GradedCores.front_summary`)."""

    segments: count(ge=2, le=50)
    root_core_layers: _Stats
    tip_core_layers: _Stats
    root_minus_tip_layers: _Stats
    share_stiffer_root: quantity("", ge=0.0, le=1.0)
    share_uniform: quantity("", ge=0.0, le=1.0)
    share_stiffer_tip: quantity("", ge=0.0, le=1.0)
    stiffness_ratio_root_to_tip: _Stats


class _Planform(Section):
    """A planform study's heights over its front (:meth:`fin_designer.stiffness.TaperedPlanform.front_summary`)."""

    kind: str
    segments: count(ge=2, le=50)
    median_tip_to_root_height: quantity("", ge=0.0, le=1e3) | None
    share_expanding: quantity("", ge=0.0, le=1.0)


class _Stiffness(Section):
    mode: str
    description: str
    front_core_layers: dict[str, count(ge=0, le=10**9)] | None = None
    gradient: _Gradient | None = None
    planform: _Planform | None = None


class _Power(Section):
    max_power_mW: quantity("mW", ge=1e-9, le=1e7)
    fraction_of_limit_median: _n("")
    fraction_of_limit_min: _n("")
    share_above_near_limit: _n("") = msgspec.field(name=f"share_above_{NEAR_LIMIT:g}_of_limit")


#: guidelines.json as ``fin-designer front`` writes it (:func:`fin_designer.optimize.front.guidelines`):
#: display units (cm/s, %, cm, GPa) as its keys say; an empty front writes ``n_front`` alone.
GuidelinesFile = msgspec.defstruct("GuidelinesFile", [
    ("n_front", count(ge=0, le=10**9)), ("complete", bool | None, None), ("generations_done", count(le=10**7) | None, None),
    ("front_source", str | None, None), ("objectives", dict[str, _ObjectiveSpan] | None, None),
    ("speed_cm_s", _Span | None, None), ("efficiency", _Span | None, None), ("length_to_height", _Ratio | None, None),
    *[(DISPLAY_UNITS[g].column, _spread(DISPLAY_UNITS[g].unit) | None, None) for g in GENE_NAMES],
    ("stiffness", _Stiffness | None, None),
    ("power", _Power | None, None)], bases=(Section,), kw_only=True)


def _read_store(path: Path) -> tuple[dict, Cloud]:
    """The store's meta and its feasible designs' objectives, read-only, without loading genes."""
    try:
        conn = sqlite3.connect(f"file:{path.resolve()}?mode=ro", uri=True, timeout=30.0)
        try:
            problems = [r[0] for r in conn.execute("PRAGMA quick_check(100)")]
            if problems != ["ok"]:
                raise _integrity_error(path, problems, path.parent)
            meta = {k: json.loads(v) for k, v in conn.execute("SELECT key, value FROM meta")}
            rows = conn.execute("SELECT speed_m_s, efficiency, power_W FROM individuals WHERE feasible = 1").fetchall()
        finally:
            conn.close()
    except (sqlite3.DatabaseError, json.JSONDecodeError) as exc:
        raise StudyError(f"{path} is not a readable study database ({exc}); {damaged_advice(path.parent)}") from None
    arr = np.array(rows, dtype=float).reshape(-1, 3)
    for j, name in enumerate(("speed_m_s", "efficiency", "power_W")):
        i = implausible(name, arr[:, j])
        if i is not None:
            raise StudyError(f"{path}: a stored {name} ({arr[i, j]:.3g}) is not a value a swim can give; "
                             f"{damaged_advice(path.parent)}")
    n = len(arr)
    sampled = n > MAX_CLOUD
    if sampled:
        keep = np.sort(np.random.default_rng(CLOUD_SEED).choice(n, MAX_CLOUD, replace=False))
        arr = arr[keep]
    cols = {name: arr[:, j] for j, name in enumerate(("speed_m_s", "efficiency", "power_W"))}
    return meta, Cloud(cols, n, sampled)


def read_study(study_dir) -> StudyFiles:
    """Read a study directory for the report (see the module doc)."""
    study_dir = Path(study_dir)
    if not study_dir.is_dir():
        raise StudyError(f"no study directory {study_dir}; pass the directory `fin-designer optimize --out` wrote")
    front_path = study_dir / FRONT_CSV
    if not front_path.is_file():
        hint = "run `fin-designer front " + str(study_dir) + "` first" if (study_dir / STORE).is_file() else \
            "pass a study directory that holds front.csv (e.g. studies/paper)"
        raise StudyError(f"{study_dir} holds no {FRONT_CSV}; {hint}")
    front, names = read_front_csv(front_path)
    guidelines = _read_guidelines(study_dir / GUIDELINES_JSON)
    hashes = {p.name: sha256_file(p) for p in (front_path, study_dir / GUIDELINES_JSON, study_dir / SOLUTIONS_TOML)
              if p.is_file()}
    meta, cloud = _read_store(study_dir / STORE) if (study_dir / STORE).is_file() else (None, None)
    return StudyFiles(study_dir, front, names, guidelines, meta, cloud, hashes)


def max_power_W(study: StudyFiles, robot) -> tuple[float | None, str]:
    """The study's power limit (W) and where it came from: store settings, guidelines, robot profile."""
    if study.store_meta:
        limit = study.store_meta.get("settings", {}).get("problem", {}).get("max_power_W")
        if limit is not None:
            return float(limit), "study.sqlite settings"
    p = study.guidelines.get("power", {})
    if "max_power_mW" in p:
        return float(p["max_power_mW"]) * 1e-3, "guidelines.json"
    if robot is not None and robot.max_power_W:
        return float(robot.max_power_W), f"robot profile {robot.name}"
    return None, "none"
