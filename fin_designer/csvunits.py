"""The shared parts of the strict readers of unit-named CSV files (load cell, ring-down, tank trials).

Each of those formats is a CSV whose numeric columns carry their unit in the name
(``length_mm``, ``t_s``, ``speed_cm_s``); ``#`` lines are comments and blank lines are skipped;
``note*``/``comment*`` columns are ignored; row numbers in messages are file lines as an editor
shows them (1-based). What they share lives here, parameterised by each format's table of
quantities (docs/architecture.md, "One reader for unit-named CSV files"); every format-specific
check (dimensions, ramps, kinds of trials file) stays in its reader. A format's quantity table
maps a quantity to ``(unit table, canonical column name)``; a unit table maps a unit as written in
the column name to its factor to SI.
"""

from __future__ import annotations

import csv
import difflib
import io
import math
import re
from dataclasses import dataclass
from collections.abc import Iterable, Mapping, Sequence

from fin_designer.errors import DataFileError
from fin_designer.quantities import factors

#: Lengths as most formats accept them (factor to m).
LENGTH_UNITS = factors("m", "cm", "mm", "um", "in")

#: The message of a quantity given by two columns; ``{first}`` and ``{name}`` are the two column
#: names, ``{key}`` the quantity.
REPEAT = "column '{name}' repeats {key}; keep one of them"


@dataclass(frozen=True)
class Column:
    """One recognised column: its index in the row, the factor to SI, the unit and the name as written."""

    index: int
    factor: float
    unit: str
    name: str


_SEPARATORS = {";": "semicolons", "\t": "tabs", "|": "vertical bars"}
_DECIMAL_COMMA = re.compile(r"(?<![\d.])[+-]?\d+,\d+(?![\d.,])")


def check_form(path, header_line: str, row: int, data: Iterable[str] = ()) -> None:
    """Refuse a table that is not comma-separated (semicolons, tabs: what a spreadsheet set to a
    decimal-comma locale writes) with a message that says so, and name a decimal comma."""
    if "," in header_line:
        return
    for sep, name in _SEPARATORS.items():
        if sep in header_line:
            comma = any(_DECIMAL_COMMA.search(line) for line in data)
            raise DataFileError(path, f"the columns are separated by {name}, not commas"
                                + (", and the numbers have decimal commas" if comma else "")
                                + "; save it as CSV with commas between columns and a decimal point (1.5, not 1,5)",
                                row=row)


def not_a_number(path, cell: str, row: int, column: str) -> DataFileError:
    """The error for a cell that is not a number; a decimal comma is named as one."""
    if _DECIMAL_COMMA.fullmatch(cell):
        return DataFileError(path, f"{cell!r} has a decimal comma; write a decimal point ({cell.replace(',', '.')})",
                             row=row, column=column)
    return DataFileError(path, f"{cell!r} is not a number; write a plain decimal number", row=row, column=column)


def synthetic_mark(text: str) -> bool:
    """True when a comment line above the header contains SYNTHETIC (a BOM and blank lines before
    it are allowed: the mark must not depend on how an editor saved the file)."""
    for line in text.lstrip("\ufeff").splitlines():
        stripped = line.strip().lstrip("\ufeff")
        if not stripped:
            continue
        if not stripped.startswith("#"):
            return False
        if "SYNTHETIC" in stripped:
            return True
    return False


def data_lines(path, text: str, empty_message: str) -> tuple[int, list[str], list[tuple[int, str]]]:
    """(header row number, header names, [(row number, data line)]) of a CSV text.

    Comment (``#``) and blank lines are dropped; row numbers are the file's 1-based lines. A text
    with no header raises ``empty_message``. Data lines are split by :func:`split_row`, so a reader
    decides whether a field-count error comes before or after its own checks of earlier rows."""
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise DataFileError(path, empty_message)
    header_row, header_line = lines[0]
    check_form(path, header_line, header_row, (line for _, line in lines[1:6]))
    return header_row, next(csv.reader(io.StringIO(header_line))), lines[1:]


def split_row(path, line: str, row: int, n_fields: int, fix: str = "fix the commas") -> list[str]:
    """The cells of one data line; refused when their number differs from the header's (more cells
    that look like a decimal comma are named as one)."""
    cells = next(csv.reader(io.StringIO(line)))
    if len(cells) != n_fields:
        comma = len(cells) > n_fields and _DECIMAL_COMMA.search(line)
        comma = " (a decimal comma? write 1.5, not 1,5)" if comma else ""
        raise DataFileError(path, f"{len(cells)} fields but the header has {n_fields}; {fix}{comma}", row=row)
    return cells


def parse_header(path, names: Sequence[str], row: int, *, quantities: Mapping[str, tuple[Mapping[str, float], str]],
                 labels: Sequence[str], expected: Sequence[str], unknown_hint: str, repeat: str = REPEAT,
                 required: Iterable[str] = (), header_hint: str = "",
                 short: Iterable[str] = ()) -> dict[str, Column]:
    """Map each quantity or label of a header to its :class:`Column`.

    quantities : quantity -> (unit table, canonical column name); a column named ``quantity_unit``
        gives that quantity (the longest quantity that matches wins).
    labels : text columns, named exactly (e.g. ``specimen``).
    expected : the names an unknown column is compared with for a "did you mean" hint;
        ``unknown_hint`` is said instead when none is close.
    repeat : the message when two columns give one quantity (see :data:`REPEAT`).
    required : quantities and labels the file has to have; a missing one is refused with the
        closest present name or ``header_hint`` (the full header, for "add it").
    short : quantities whose names are so short that a misspelt column may start with them
        (``t`` in ``t_iner_mm``): for them a unit containing ``_`` marks the column unknown.
    """
    found: dict[str, Column] = {}
    by_length = sorted(quantities, key=len, reverse=True)
    short = frozenset(short)
    for i, raw in enumerate(names):
        name = raw.strip()
        if name.lower().startswith(("note", "comment")):
            continue
        if name in labels:
            key, factor, unit = name, 1.0, ""
        else:
            key = next((q for q in by_length if name == q or name.startswith(q + "_")), None)
            unit = name[len(key) + 1:] if key else ""
            if key in short and "_" in unit:
                key = None
            if key is None:
                close = difflib.get_close_matches(name, expected, n=1, cutoff=0.6)
                hint = f"did you mean '{close[0]}'?" if close else unknown_hint
                raise DataFileError(path, f"unknown column '{name}'; {hint} (or prefix it with note_ to keep it)",
                                    row=row, column=name)
            units, canonical = quantities[key]
            if not unit:
                raise DataFileError(path, f"column '{name}' has no unit; name it '{canonical}'", row=row, column=name)
            if unit not in units:
                raise DataFileError(path, f"unit '{unit}' of column '{name}' is not understood; use '{canonical}' "
                                          f"(or {key}_ + one of {', '.join(units)})", row=row, column=name)
            factor = units[unit]
        if key in found:
            raise DataFileError(path, repeat.format(first=found[key].name, name=name, key=key), row=row, column=name)
        found[key] = Column(i, factor, unit, name)
    for key in required:
        if key not in found:
            canonical = key if key in labels else quantities[key][1]
            present = [n.strip() for n in names]
            close = difflib.get_close_matches(canonical, present, n=1, cutoff=0.6)
            hint = f"; is '{close[0]}' a misspelling of it?" if close else f"; add it (header: {header_hint})"
            raise DataFileError(path, f"missing column '{canonical}'{hint}", row=row)
    return found


def label(path, text: str, row: int, column: str, key: str) -> str:
    """A label cell, stripped; an empty one is refused."""
    value = text.strip()
    if not value:
        raise DataFileError(path, f"empty {key} label; give every row its {key}", row=row, column=column)
    return value


def to_si(path, text: str, row: int, column: str, factor: float, *,
          finite_fix: str = "remove the point or measure it again", unit_in_cell: bool = False) -> float:
    """A number cell times the column's unit factor, in SI.

    The text is parsed as given (Python's ``float`` allows surrounding spaces); messages show it
    stripped. ``unit_in_cell``: a cell with letters and digits ("12 cm") is named as a unit in the
    cell rather than as not a number. ``finite_fix`` is the fix said for inf/NaN."""
    cell = text.strip()
    try:
        value = float(text)
    except ValueError:
        if unit_in_cell and cell and any(ch.isalpha() for ch in cell) and any(ch.isdigit() for ch in cell):
            raise DataFileError(path, f"{cell!r} carries a unit in the cell (mixed units); write the plain "
                                      f"number in the unit of the column name", row=row, column=column) from None
        raise not_a_number(path, cell, row, column) from None
    if not math.isfinite(value):
        raise DataFileError(path, f"{cell!r} is not a finite number; {finite_fix}", row=row, column=column)
    # 15 significant digits drop the binary noise of the unit factor (1.05 * 1e-3 -> 0.00105)
    return float(f"{value * factor:.15g}")


def convert_row(path, cells: Sequence[str], row: int, columns: Mapping[str, Column],
                labels: Sequence[str]) -> dict[str, str | float]:
    """One data row as {quantity or label: SI number or label}, the columns in header order."""
    rec: dict[str, str | float] = {}
    for key, col in columns.items():
        if key in labels:
            rec[key] = label(path, cells[col.index], row, col.name, key)
        else:
            rec[key] = to_si(path, cells[col.index], row, col.name, col.factor)
    return rec
