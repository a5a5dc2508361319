"""Design tables (CSV) in and out of the simulator: ``fin-designer simulate --designs IN --out OUT``.

Input columns (user units, one design a row, extra columns are carried through unchanged)::

    amplitude_rad, frequency_Hz, length_cm, height_cm, modulus_GPa, damping_ratio

The output repeats every input column and adds the results in SI (:data:`RESULT_COLUMNS`);
objectives of invalid designs are written as ``nan`` and ``failure`` names the reason.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from fin_designer.design import DISPLAY_UNITS, GENE_NAMES
from fin_designer.errors import DataFileError
from fin_designer.fileio import atomic_write_text, read_text
from fin_designer.robot import RobotProfile
from fin_designer.simulate.settings import SwimSettings

INPUT_COLUMNS: tuple[str, ...] = tuple(DISPLAY_UNITS[g][0] for g in GENE_NAMES)
#: Factor from the column's unit to SI, as multiplications (1.94 * 1e9 is exactly 1.94e9, while
#: 1.94 / 1e-9 is not), the same conversion the CLI flags use.
TO_SI: tuple[float, ...] = (1.0, 1.0, 1e-2, 1e-2, 1e9, 1.0)
RESULT_COLUMNS: tuple[str, ...] = (
    "speed_m_s",
    "efficiency",
    "power_W",
    "valid",
    "effective_power_W",
    "wake_power_W",
    "thrust_N",
    "heading_drift_rad",
    "max_joint_angle_rad",
    "violation",
    "failure",
)
_FAILURES = {0: "", 1: "joint folded", 2: "state non-finite", 3: "power balance outside the model"}
CHUNK = 256  # designs per swim_batch call between progress updates (results do not depend on it)


def read_designs(path: str | Path) -> tuple[list[str], list[dict[str, str]], np.ndarray]:
    """Read a design table; returns (header, rows as read, genes (n, 6) SI).

    Every problem is one :class:`DataFileError` naming the row (as a text editor numbers it,
    the header being row 1) and the column.
    """
    path = Path(path)
    text = read_text(path, "design table", "UTF-8 CSV")
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in (reader.fieldnames or [])]
    reader.fieldnames = header
    missing = [c for c in INPUT_COLUMNS if c not in header]
    if missing:
        raise DataFileError(path, f"missing column(s) {', '.join(missing)}; the header must name "
                            f"{', '.join(INPUT_COLUMNS)}", row=1)
    rows, genes = [], []
    for row_no, row in enumerate(reader, start=2):
        if not any((v or "").strip() for v in row.values() if isinstance(v, str)):
            continue  # blank line
        values = []
        for gene, col, to_si in zip(GENE_NAMES, INPUT_COLUMNS, TO_SI):
            cell = (row.get(col) or "").strip()
            try:
                value = float(cell)
            except ValueError:
                raise DataFileError(path, f"{cell!r} is not a number; write a plain decimal number",
                                    row=row_no, column=col) from None
            bad = (not math.isfinite(value) or (value <= 0 and gene not in ("amplitude_rad", "damping_ratio"))
                   or (value < 0 and gene == "damping_ratio"))
            if bad:
                need = ">= 0" if gene == "damping_ratio" else "finite" if gene == "amplitude_rad" else "> 0"
                raise DataFileError(path, f"{value} is not allowed; the value must be {need}", row=row_no, column=col)
            values.append(value * to_si)
        rows.append({k: (v if isinstance(v, str) else "") for k, v in row.items() if k is not None})
        genes.append(values)
    if not genes:
        raise DataFileError(path, "no designs in the table; add one row per design under the header")
    return header, rows, np.array(genes, dtype=float)


def simulate_table(designs_csv: str | Path, out_csv: str | Path | None = None, *,
                   robot: RobotProfile | None = None, settings: SwimSettings | None = None,
                   show_progress: bool | None = None) -> tuple[str, int, int]:
    """Simulate every design of a CSV table (fast path) and write the table with results added.

    Returns (CSV text, number of designs, number valid). The output file, if given, is written
    atomically and only after every design is read and simulated; ``None`` writes nothing.
    """
    from fin_designer.progress import progress
    from fin_designer.simulate import swim_batch

    header, rows, genes = read_designs(designs_csv)
    parts = []
    with progress(len(genes), "simulate", enabled=show_progress if len(genes) > CHUNK else False,
                  unit="design") as bar:
        for start in range(0, len(genes), CHUNK):
            parts.append(swim_batch(genes[start:start + CHUNK], robot, settings))
            bar.update(min(CHUNK, len(genes) - start))
    results = {name: np.concatenate([getattr(p, name) for p in parts])
               for name in RESULT_COLUMNS if name != "failure"}
    codes = np.concatenate([p.failure_code for p in parts])
    columns = header + [c for c in RESULT_COLUMNS if c not in header]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    for i, row in enumerate(rows):
        out = dict(row)
        for name, values in results.items():
            out[name] = str(bool(values[i])).lower() if name == "valid" else repr(float(values[i]))
        out["failure"] = _FAILURES.get(int(codes[i]), "invalid")
        writer.writerow(out)
    text = buf.getvalue()
    if out_csv is not None:
        atomic_write_text(out_csv, text)
    return text, len(rows), int(results["valid"].sum())
