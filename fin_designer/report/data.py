"""What a design report reads from a study directory, and only that (SI throughout).

The shipped files are enough: ``front.csv`` (read by column name; extra columns are kept),
``guidelines.json`` and, when present, ``solutions.toml``. The study store ``study.sqlite`` is
optional: when it is there it adds every feasible design (Fig. 8's cloud, sampled above
:data:`MAX_CLOUD` points) and the study's settings, robot and software versions.
"""

from __future__ import annotations

import csv
import json
import math
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path

import msgspec
import numpy as np

from fin_designer.design import DISPLAY_UNITS, GENE_NAMES
from fin_designer.errors import DataFileError, StudyError
from fin_designer.fileio import read_text, sha256_file
from fin_designer.optimize.front import NEAR_LIMIT
from fin_designer.schema import Section, count, describe, quantity

FRONT_CSV = "front.csv"
GUIDELINES_JSON = "guidelines.json"
SOLUTIONS_TOML = "solutions.toml"
STORE = "study.sqlite"

#: Columns a front.csv must have; every other column is carried along untouched.
REQUIRED = (*GENE_NAMES, "speed_m_s", "efficiency", "power_W")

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


def read_front_csv(path: Path) -> tuple[dict[str, np.ndarray], tuple[str, ...]]:
    """front.csv -> ({column: float array}, column names in file order).

    Columns are found by name; missing required columns or a non-number is one DataFileError.
    """
    rows = list(csv.reader(line for line in read_text(path, "front CSV").splitlines() if not line.startswith("#")))
    if not rows:
        raise DataFileError(path, "empty file; write it with `fin-designer front STUDY`")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise DataFileError(path, f"lacks column(s) {', '.join(missing)}; rewrite it with `fin-designer front STUDY`")
    if len(set(header)) != len(header):
        raise DataFileError(path, "a column name appears twice; rewrite it with `fin-designer front STUDY`")
    values = np.full((len(rows) - 1, len(header)), math.nan)
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise DataFileError(path, f"has {len(row)} fields, the header {len(header)}; rewrite the file",
                                row=i + 2)
        for j, cell in enumerate(row):
            try:
                values[i, j] = _float(cell)
            except ValueError:
                raise DataFileError(path, f"{cell!r} is not a number", row=i + 2, column=header[j]) from None
    if len(values) == 0:
        raise DataFileError(path, "has no designs; the study has no feasible design yet")
    from fin_designer.optimize.store import implausible

    for j, h in enumerate(header):  # as the store's own reads: a flipped exponent is damage, not a result
        i = implausible(h, values[:, j])
        if i is not None:
            raise DataFileError(path, f"{values[i, j]:.3g} is not a value a swim can give; the file is damaged: "
                                      "rewrite it with `fin-designer front STUDY`", row=i + 2, column=h)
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


class _Span(Section):
    min: _n("")
    max: _n("")


class _ObjectiveSpan(Section):
    label: str
    sense: str
    min: _n("display unit of the label")
    max: _n("display unit of the label")


class _Ratio(Section):
    mean: _n("")
    median: _n("")
    min: _n("")
    max: _n("")


def _spread(unit: str):
    """A gene's spread over the front, in its display unit (``DISPLAY_UNITS``)."""
    return msgspec.defstruct(f"Spread_{unit or 'ratio'}", [
        *[(k, _n(unit)) for k in ("min", "q1", "median", "q3", "max", "bound_low", "bound_high")],
        ("median_position_in_bounds", _n(""))], bases=(Section,))


class _Stats(Section):
    min: _n("")
    q1: _n("")
    median: _n("")
    q3: _n("")
    max: _n("")


class _Gradient(Section):
    """A graded study's cores over its front (:func:`fin_designer.optimize.front.gradient_summary`)."""

    segments: count(ge=2, le=50)
    root_core_layers: _Stats
    tip_core_layers: _Stats
    root_minus_tip_layers: _Stats
    share_stiffer_root: quantity("", ge=0.0, le=1.0)
    share_uniform: quantity("", ge=0.0, le=1.0)
    share_stiffer_tip: quantity("", ge=0.0, le=1.0)
    stiffness_ratio_root_to_tip: _Stats


class _Stiffness(Section):
    mode: str
    description: str
    front_core_layers: dict[str, count(ge=0, le=10**9)] | None = None
    gradient: _Gradient | None = None


class _Power(Section):
    max_power_mW: quantity("mW", gt=0.0, le=1e7)
    fraction_of_limit_median: _n("")
    fraction_of_limit_min: _n("")


#: guidelines.json as ``fin-designer front`` writes it (:func:`fin_designer.optimize.front.guidelines`):
#: display units (cm/s, %, cm, GPa) as its keys say; an empty front writes ``n_front`` alone.
GuidelinesFile = msgspec.defstruct("GuidelinesFile", [
    ("n_front", count(ge=0, le=10**9)), ("complete", bool | None, None), ("generations_done", count(le=10**7) | None, None),
    ("front_source", str | None, None), ("objectives", dict[str, _ObjectiveSpan] | None, None),
    ("speed_cm_s", _Span | None, None), ("efficiency", _Span | None, None), ("length_to_height", _Ratio | None, None),
    *[(DISPLAY_UNITS[g].column, _spread(DISPLAY_UNITS[g].unit) | None, None) for g in GENE_NAMES],
    ("stiffness", _Stiffness | None, None),
    ("power", msgspec.defstruct("PowerShares", [("share_above_near_limit", _n(""),
                                                 msgspec.field(name=f"share_above_{NEAR_LIMIT:g}_of_limit"))],
                                bases=(_Power,)) | None, None)], bases=(Section,), kw_only=True)


def _read_store(path: Path) -> tuple[dict, Cloud]:
    """The store's meta and its feasible designs' objectives, read-only, without loading genes."""
    try:
        conn = sqlite3.connect(f"file:{path.resolve()}?mode=ro", uri=True, timeout=30.0)
        try:
            problems = [r[0] for r in conn.execute("PRAGMA quick_check(100)")]
            if problems != ["ok"]:
                from fin_designer.optimize.store import _integrity_error

                raise _integrity_error(path, problems, path.parent)
            meta = {k: json.loads(v) for k, v in conn.execute("SELECT key, value FROM meta")}
            rows = conn.execute("SELECT speed_m_s, efficiency, power_W FROM individuals WHERE feasible = 1").fetchall()
        finally:
            conn.close()
    except (sqlite3.DatabaseError, json.JSONDecodeError) as exc:
        from fin_designer.optimize.store import damaged_advice

        raise StudyError(f"{path} is not a readable study database ({exc}); {damaged_advice(path.parent)}") from None
    arr = np.array(rows, dtype=float).reshape(-1, 3)
    from fin_designer.optimize.store import damaged_advice, implausible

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
    if robot is not None and getattr(robot, "max_power_W", None):
        return float(robot.max_power_W), f"robot profile {robot.name}"
    return None, "none"
