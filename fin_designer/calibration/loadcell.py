"""Reader for the load-cell CSV of cantilever bending tests (strict; every failure names row/column).

One row per load/displacement point; lines starting with ``#`` are comments; blank lines are
skipped. Columns (any order, unit in every numeric name)::

    specimen, t_inner_mm, replicate, length_mm, width_mm, thickness_mm, displacement_mm, load_N

Units: lengths may be given in m, cm, mm, um or in (``length_in``), loads in N, mN, kN or lbf;
they are converted to SI. A unit outside that list, or a column with no unit, is refused with the
expected unit. Columns whose names start with ``note`` or ``comment`` are ignored; any other
unknown column is refused, suggesting the closest expected name. Row numbers in messages are file
lines as an editor shows them (1-based).

Checks: numbers finite; length, width, thickness > 0; 0 <= t_inner <= thickness; one t_inner per
specimen; one length/width/thickness per replicate; load and displacement strictly increasing
within a replicate (a loading ramp); >= 2 points per replicate.
"""

from __future__ import annotations

import csv
import difflib
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fin_designer.errors import DataFileError
from fin_designer.fileio import read_text

LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "in": 0.0254}
FORCE_UNITS = {"N": 1.0, "mN": 1e-3, "kN": 1e3, "lbf": 4.4482216152605}
#: quantity -> (unit table, canonical column name)
QUANTITIES = {
    "t_inner": (LENGTH_UNITS, "t_inner_mm"),
    "length": (LENGTH_UNITS, "length_mm"),
    "width": (LENGTH_UNITS, "width_mm"),
    "thickness": (LENGTH_UNITS, "thickness_mm"),
    "displacement": (LENGTH_UNITS, "displacement_mm"),
    "load": (FORCE_UNITS, "load_N"),
}
LABELS = ("specimen", "replicate")
CANONICAL = ("specimen", "t_inner_mm", "replicate", "length_mm", "width_mm", "thickness_mm", "displacement_mm", "load_N")


@dataclass(frozen=True, eq=False)
class Replicate:
    """One loading ramp of one specimen, SI. ``rows`` are the file lines of its points."""

    specimen: str
    replicate: str
    t_inner_m: float
    length_m: float
    width_m: float
    thickness_m: float
    displacement_m: np.ndarray
    load_N: np.ndarray
    rows: tuple[int, ...]


def _parse_header(path, names: list[str], row: int) -> dict[str, tuple[int, float]]:
    """Map quantity -> (column index, factor to SI)."""
    found: dict[str, tuple[int, float]] = {}
    for i, raw in enumerate(names):
        name = raw.strip()
        low = name.lower()
        if low.startswith(("note", "comment")):
            continue
        if name in LABELS:
            key, factor = name, 1.0
        else:
            quantity = next((q for q in sorted(QUANTITIES, key=len, reverse=True)
                             if name == q or name.startswith(q + "_")), None)
            if quantity is None:
                close = difflib.get_close_matches(name, CANONICAL, n=1, cutoff=0.6)
                hint = f"did you mean '{close[0]}'?" if close else f"expected columns: {', '.join(CANONICAL)}"
                raise DataFileError(path, f"unknown column '{name}'; {hint} (or prefix it with note_ to keep it)",
                                    row=row, column=name)
            units, canonical = QUANTITIES[quantity]
            unit = name[len(quantity) + 1:]
            if not unit:
                raise DataFileError(path, f"column '{name}' has no unit; name it '{canonical}'", row=row, column=name)
            if unit not in units:
                raise DataFileError(path, f"unit '{unit}' of column '{name}' is not understood; use '{canonical}' "
                                          f"(or {quantity}_ + one of {', '.join(units)})", row=row, column=name)
            key, factor = quantity, units[unit]
        if key in found:
            raise DataFileError(path, f"column '{name}' repeats {key}; keep one of them", row=row, column=name)
        found[key] = (i, factor)
    for key in ("specimen", "t_inner", "replicate", "length", "width", "thickness", "displacement", "load"):
        if key not in found:
            canonical = key if key in LABELS else QUANTITIES[key][1]
            present = [n.strip() for n in names]
            close = difflib.get_close_matches(canonical, present, n=1, cutoff=0.6)
            hint = f"; is '{close[0]}' a misspelling of it?" if close else f"; add it (header: {', '.join(CANONICAL)})"
            raise DataFileError(path, f"missing column '{canonical}'{hint}", row=row)
    return found


def _number(path, text: str, row: int, column: str, factor: float) -> float:
    try:
        value = float(text)
    except ValueError:
        raise DataFileError(path, f"{text.strip()!r} is not a number; write a plain decimal number",
                            row=row, column=column) from None
    if not math.isfinite(value):
        raise DataFileError(path, f"{text.strip()!r} is not a finite number; remove the point or measure it again",
                            row=row, column=column)
    # 15 significant digits drop the binary noise of the unit factor (1.05 * 1e-3 -> 0.00105)
    return float(f"{value * factor:.15g}")


def read_loadcell(path: str | Path) -> tuple[Replicate, ...]:
    """Read and validate a load-cell CSV; replicates in order of first appearance."""
    path = Path(path)
    text = read_text(path, "load-cell CSV")
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise DataFileError(path, f"no header and no data; the first non-comment line must be: {','.join(CANONICAL)}")
    header_row, header_line = lines[0]
    names = next(csv.reader(io.StringIO(header_line)))
    columns = _parse_header(path, names, header_row)
    if len(lines) < 2:
        raise DataFileError(path, "header but no data rows; add one row per load/displacement point")
    groups: dict[tuple[str, str], dict] = {}
    specimen_t: dict[str, tuple[float, int]] = {}
    for row, line in lines[1:]:
        cells = next(csv.reader(io.StringIO(line)))
        if len(cells) != len(names):
            raise DataFileError(path, f"{len(cells)} fields but the header has {len(names)}; fix the commas", row=row)
        rec = {}
        for key, (i, factor) in columns.items():
            colname = names[i].strip()
            if key in LABELS:
                rec[key] = cells[i].strip()
                if not rec[key]:
                    raise DataFileError(path, f"empty {key} label; give every row its {key}", row=row, column=colname)
            else:
                rec[key] = _number(path, cells[i], row, colname, factor)
        for key in ("length", "width", "thickness"):
            if rec[key] <= 0:
                raise DataFileError(path, f"{key} must be > 0; measure the specimen", row=row, column=names[columns[key][0]].strip())
        col_t = names[columns["t_inner"][0]].strip()
        if not 0 <= rec["t_inner"] <= rec["thickness"]:
            raise DataFileError(path, "t_inner must be between 0 and the specimen thickness; check the design value",
                                row=row, column=col_t)
        seen = specimen_t.setdefault(rec["specimen"], (rec["t_inner"], row))
        if not math.isclose(seen[0], rec["t_inner"], rel_tol=1e-9):
            raise DataFileError(path, f"specimen {rec['specimen']!r} has t_inner {seen[0] * 1e3:.4g} mm on row {seen[1]}; "
                                      f"use one t_inner per specimen (or rename the specimen)", row=row, column=col_t)
        g = groups.setdefault((rec["specimen"], rec["replicate"]),
                              {"dims": {k: rec[k] for k in ("length", "width", "thickness")}, "w": [], "P": [], "rows": []})
        for key, first in g["dims"].items():
            if not math.isclose(first, rec[key], rel_tol=1e-9):
                raise DataFileError(path, f"{key} differs from the replicate's first row {g['rows'][0]}; one replicate "
                                          f"is one specimen measurement, keep its dimensions equal",
                                    row=row, column=names[columns[key][0]].strip())
        for key, store in (("displacement", g["w"]), ("load", g["P"])):
            if store and rec[key] <= store[-1]:
                raise DataFileError(path, f"{key} does not increase within replicate {rec['replicate']!r} of specimen "
                                          f"{rec['specimen']!r}; list each loading ramp in increasing order",
                                    row=row, column=names[columns[key][0]].strip())
        g["w"].append(rec["displacement"])
        g["P"].append(rec["load"])
        g["rows"].append(row)
    out = []
    for (specimen, replicate), g in groups.items():
        if len(g["rows"]) < 2:
            raise DataFileError(path, f"replicate {replicate!r} of specimen {specimen!r} has {len(g['rows'])} point; "
                                      f"a stiffness fit needs >= 2 (use about 5)", row=g["rows"][0])
        out.append(Replicate(specimen=specimen, replicate=replicate, t_inner_m=specimen_t[specimen][0],
                             length_m=g["dims"]["length"], width_m=g["dims"]["width"],
                             thickness_m=g["dims"]["thickness"], displacement_m=np.array(g["w"]),
                             load_N=np.array(g["P"]), rows=tuple(g["rows"])))
    return tuple(out)
