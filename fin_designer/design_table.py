"""Design tables (CSV) in and out of the simulator: ``fin-designer simulate --designs IN --out OUT``.

Input columns (README.md, "Graded fins"; extra columns are carried through unchanged): the six
genes in user units (``FinDesign.display()``'s names: ``length_cm``, ``modulus_GPa`` ..), or in SI
as a study's ``front.csv`` names them (a table naming every SI gene column is read in SI), and for
a graded or planform fin each family's segments 2..N (``modulus_2_GPa``, ``height_2_cm`` ..; the six
hold segment 1's), all of them: the genome layout's one check
(:meth:`fin_designer.genome.Layout.of_names`). A row whose per-segment cells are all empty is a fin
whose segments share the six genes; a row with some empty is refused.

The output repeats every input column and adds the results in SI (:data:`RESULT_COLUMNS`);
objectives of invalid designs are written as ``nan`` and ``failure`` names the reason.
``feasible`` is the optimiser's test (valid, L >= 3 d, power within the robot's limit) and
``power_fraction_of_limit`` the power over that limit. Lines are read as every unit-named CSV is
(:func:`fin_designer.csvunits.data_lines`: ``#`` comments and blank lines skipped); a header with an
unnamed or repeated column, or a row with more or fewer cells than the header, is refused (the
reader cannot know which cell was meant). With ``--robustness N`` each row gains the robustness
statistics, so this module sits above :mod:`fin_designer.robustness` (docs/architecture.md, the
layers), not inside ``simulate/``.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from fin_designer.checks import feasible as feasible_of
from fin_designer.csvunits import data_lines, not_a_number, split_row
from fin_designer.design import DISPLAY_UNITS, GENE_NAMES
from fin_designer.errors import DataFileError, ExportError, InputError
from fin_designer.fileio import atomic_write_text, read_text
from fin_designer.genome import N_GENES, Layout
from fin_designer.ownership import Kind, Outputs, csv_header
from fin_designer.progress import progress
from fin_designer.robot import RobotProfile, load_robot
from fin_designer.robustness import KEYS, robustness_batch
from fin_designer.simulate import swim_batch
from fin_designer.simulate.result import SCALARS
from fin_designer.simulate.settings import SwimSettings

#: The metrics (``SCALARS``: every window metric, then valid and violation) and what the table derives.
RESULT_COLUMNS: tuple[str, ...] = (*SCALARS, "failure", "feasible", "power_fraction_of_limit")
_DERIVED = ("failure", "feasible", "power_fraction_of_limit")
#: The output kind of the table (fin_designer/ownership.py): recognised by its header.
SIMULATED_TABLE = Kind("simulated-table", "a table of simulated designs", csv_header(required=("valid", *_DERIVED)))
#: With ``--robustness N``: the tolerance statistics of each design (fin_designer.robustness.KEYS, SI)
ROBUST_COLUMNS: tuple[str, ...] = tuple(f"robust_{k}" for k in KEYS)
_FAILURES = {0: "", 1: "joint folded", 2: "state non-finite", 3: "power balance outside the model"}
CHUNK = 256  # designs per swim_batch call between progress updates (results do not depend on it)


def read_designs(path: str | Path) -> tuple[list[str], list[dict[str, str]], np.ndarray, Layout]:
    """Read a design table; returns (header, rows as read, genes SI, their genome layout): genes
    (n, layout.width) in the layout's order (a row whose per-segment cells are empty written with
    every segment equal, which simulates bitwise as the six genes).

    Every problem is one :class:`DataFileError` naming the row (as a text editor numbers it,
    the header being row 1) and the column.
    """
    path = Path(path)
    top, header, lines = data_lines(path, read_text(path, "design table", "UTF-8 CSV"),
                                  "no designs in the table; add a header and one row per design under it")
    header = [h.strip() for h in header]
    for j, name in enumerate(header, start=1):
        if not name:
            raise DataFileError(path, f"column {j} has no name; name every column (or delete the empty one)", row=top)
        if header.index(name) != j - 1:
            raise DataFileError(path, f"column '{name}' appears twice (columns {header.index(name) + 1} and {j}); "
                                "keep one of them", row=top, column=name)
    display = not set(GENE_NAMES) <= set(header)  # front.csv's SI gene columns, else the display ones
    try:
        layout = Layout.of_names(header, "the header must name " + ", ".join(Layout().columns(display)) +
                                 " and, for a graded or planform fin, every segment's columns", display=display)
    except InputError as exc:
        raise DataFileError(path, str(exc), row=top) from None
    spec = [(c, layout.base_of(n), layout.rule(n)) for c, n in zip(layout.columns(display), layout.names)]
    rows, genes = [], []
    for row_no, line in lines:
        row = dict(zip(header, split_row(path, line, row_no, len(header),
                                         "give every row one cell per column of the header")))
        if not any(v.strip() for v in row.values()):
            continue  # a row of empty cells (a spreadsheet's trailing rows)
        cells = [row[c].strip() for c, _, _ in spec]
        n = len(cells) if any(cells[N_GENES:]) else N_GENES  # no per-segment cell: the six genes' fin
        values = [_value(path, cell, row_no, *spec[j], display, j >= N_GENES) for j, cell in enumerate(cells[:n])]
        rows.append(row)
        genes.append(values if n == len(cells) else layout.widen(values)[0])
    if not genes:
        raise DataFileError(path, "no designs in the table; add one row per design under the header")
    return header, rows, np.array(genes, dtype=float), layout


def _value(path, cell: str, row_no: int, column: str, base: str, rule: str, display: bool, segment: bool) -> float:
    """One gene cell in SI (from its ``display`` unit), refused as the simulator refuses it (``rule``)."""
    if segment and not cell:
        raise DataFileError(path, "empty cell among the per-segment columns; give every segment's value (or leave "
                            "them all empty for a fin whose segments share the six genes)", row=row_no, column=column)
    try:
        value = float(cell)
    except ValueError:
        raise not_a_number(path, cell, row_no, column) from None
    if not math.isfinite(value) or (rule == "> 0" and value <= 0) or (rule == ">= 0" and value < 0):
        raise DataFileError(path, f"{value} is not allowed (not {rule or 'finite'}); fix the value", row=row_no,
                            column=column)
    return DISPLAY_UNITS[base].si(value) if display else value


def simulate_table(designs_csv: str | Path, out_csv: str | Path | None = None, *,
                   robot: RobotProfile | None = None, settings: SwimSettings | None = None,
                   show_progress: bool | None = None, inputs=(), force: bool = False, robustness_samples: int = 0,
                   calibration=None) -> tuple[str, int, int, int]:
    """Simulate every design of a CSV table (fast path) and write the table with results added.

    ``robustness_samples`` N > 0: also swim every design at N deterministic tolerance samples
    (:func:`fin_designer.robustness.robustness_batch`, the tolerances of the robot and of
    ``calibration``) and add one ``robust_<statistic>`` column per statistic
    (:data:`ROBUST_COLUMNS`), as ``simulate --robustness`` reports for one design.

    Returns (CSV text, number of designs, number valid, number feasible). The output file, if given, is written
    atomically and only after every design is read and simulated; ``None`` writes nothing. It is
    checked first (:class:`fin_designer.ownership.Outputs`): never ``designs_csv`` or another of
    ``inputs``, and an existing file only when it is a simulated table (or ``force``).
    """
    header, rows, genes, layout = read_designs(designs_csv)
    robot = robot if robot is not None else load_robot()
    if layout.n_segments not in (1, robot.n_segments):
        raise DataFileError(Path(designs_csv), f"the table's per-segment columns are for {layout.n_segments} segments; "
                            f"the robot has {robot.n_segments} (give segments 2..{robot.n_segments}, or another "
                            "--robot)", row=1)
    if out_csv is not None:  # say so before simulating a long table (the name's length first)
        Outputs((designs_csv, *inputs), force).file(out_csv, SIMULATED_TABLE)
        if Path(out_csv).is_dir():
            raise ExportError(f"cannot write {out_csv}: it is a directory; give a file name")
    parts = []
    with progress(len(genes), "simulate", enabled=show_progress if len(genes) > CHUNK else False,
                  unit="design") as bar:
        for start in range(0, len(genes), CHUNK):
            parts.append(swim_batch(genes[start:start + CHUNK], robot, settings))
            bar.update(min(CHUNK, len(genes) - start))
    results = {name: np.concatenate([getattr(p, name) for p in parts])
               for name in RESULT_COLUMNS if name not in _DERIVED}
    codes = np.concatenate([p.failure_code for p in parts])
    limit = robot.max_power_W
    results["feasible"] = feasible_of(genes, results["valid"], results["power_W"], limit, layout)
    results["power_fraction_of_limit"] = results["power_W"] / limit
    extra = list(RESULT_COLUMNS)
    if robustness_samples:
        robs = robustness_batch(genes, robot, samples=int(robustness_samples),
                                calibration=calibration, settings=settings)
        for key in KEYS:
            results[f"robust_{key}"] = np.array([getattr(r, key) for r in robs], float)
        extra += list(ROBUST_COLUMNS)
    columns = header + [c for c in extra if c not in header]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    for i, row in enumerate(rows):
        out = dict(row)
        for name, values in results.items():
            out[name] = (str(bool(values[i])).lower() if name in ("valid", "feasible")
                         else str(int(values[i])) if name in ("robust_samples", "robust_seed")
                         else repr(float(values[i])))
        out["failure"] = _FAILURES.get(int(codes[i]), "invalid")
        writer.writerow(out)
    text = buf.getvalue()
    if out_csv is not None:
        atomic_write_text(out_csv, text)
    return text, len(rows), int(results["valid"].sum()), int(results["feasible"].sum())
