"""Reader for tank-trial files (strict; every failure is one line naming the row and column).

Two layouts, told apart by their columns (the file format in full, its units and comments:
docs/validation.md, "The trials file")::

    speeds:  fin, trial, speed_cm_s [, power_W]            one row per trial
    tracks:  fin, trial, t_s, x_mm, y_mm [, power_W]       one row per video frame

A ``fin`` is a name in the solutions file, unless the file also gives its six genes in the columns
of ``fin-designer simulate --designs``. A fin swum at another gait (``amplitude_rad`` and
``frequency_Hz`` beside ``fin``, or all six genes) is a trial condition of its own: a fin's trials
at its design gait keep its name, others are named :func:`gait_name` (``Fin1@0.3rad/1.5Hz``);
Table II and ``--fit`` take one row per condition.

Tracks are reduced to a speed with the model's window (docs/model.md): the net displacement of
the tracked point between ``duration - window`` and ``duration`` seconds after the fin started
beating from rest (``t_s = 0``), over ``window``. Positions at the window's ends are interpolated
linearly; frames may be irregular or missing as long as no gap exceeds :data:`MAX_GAP_S`. A power
column in a tracks file holds samples, averaged over the window (trapezoid rule).
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fin_designer.csvunits import data_lines, label, parse_header, split_row, to_si
from fin_designer.design import GENE_NAMES, FinDesign, stack_genes
from fin_designer.errors import DataFileError, InputError, NotFoundError
from fin_designer.fileio import read_text, sha256_file
from fin_designer.genome import FAMILIES
from fin_designer.quantities import factors

#: Longest stretch of a track without a position, s (about 15 missed frames at 30 fps).
MAX_GAP_S = 0.5

LENGTH_UNITS = factors("m", "cm", "mm")
UNITS = {
    "speed": (factors("m_s", "cm_s", "mm_s"), "speed_cm_s"),
    "power": (factors("W", "mW"), "power_W"),
    "t": (factors("s", "ms"), "t_s"),
    "x": (LENGTH_UNITS, "x_mm"),
    "y": (LENGTH_UNITS, "y_mm"),
    "amplitude": (factors("rad"), "amplitude_rad"),
    "frequency": (factors("Hz"), "frequency_Hz"),
    "length": (LENGTH_UNITS, "length_cm"),
    "height": (LENGTH_UNITS, "height_cm"),
    "modulus": (factors("GPa", "MPa", "Pa"), "modulus_GPa"),
    "damping": (factors("ratio"), "damping_ratio"),
}
GENE_QUANTITIES = ("amplitude", "frequency", "length", "height", "modulus", "damping")
GAIT_QUANTITIES = ("amplitude", "frequency")
LABELS = ("fin", "trial")
SPEEDS_HEADER = "fin,trial,speed_cm_s[,power_W]"
TRACKS_HEADER = "fin,trial,t_s,x_mm,y_mm[,power_W]"


@dataclass(frozen=True, eq=False)
class FinTrials:
    """The trials of one fin, SI. ``speeds_m_s`` and ``trials`` per trial; ``power_W`` holds the
    trials that measured a power (may be empty)."""

    name: str
    design: FinDesign
    trials: tuple[str, ...]
    speeds_m_s: np.ndarray
    power_W: np.ndarray
    fin: str  #: the printed fin's name (``name`` is the trial condition's: the fin at a gait)

    @property
    def n(self) -> int:
        return len(self.trials)

    @property
    def mean_m_s(self) -> float:
        return float(np.mean(self.speeds_m_s))

    @property
    def sd_m_s(self) -> float:
        """Sample standard deviation of the trials (NaN for one trial)."""
        return float(np.std(self.speeds_m_s, ddof=1)) if self.n > 1 else math.nan


@dataclass(frozen=True, eq=False)
class Trials:
    """A whole trials file: fins in order of first appearance."""

    path: Path
    kind: str  # "speeds" or "tracks"
    fins: tuple[FinTrials, ...]
    synthetic: bool
    sha256: str
    window_s: float
    duration_s: float
    solutions: object = None  # the SolutionSet fin names were looked up in (None: genes in the file)

    def names(self) -> list[str]:
        return [f.name for f in self.fins]

    def genes(self, n_segments: int) -> np.ndarray:
        """The trial conditions' genes rows in file order, for a robot of ``n_segments``: six genes,
        or the widest layout among the fins (:func:`fin_designer.design.stack_genes`: a graded fin's
        cores, a planform's heights). InputError naming a fin whose segments are another count."""
        for f in self.fins:
            lay = f.design.layout
            if lay.n_segments not in (1, n_segments):
                raise InputError(f"fin {f.fin!r} has per-segment {', '.join(x.gene for x in lay.families)} "
                                 f"for {lay.n_segments} segments; the robot has {n_segments} (compare it on a robot "
                                 f"with [fin] segments = {lay.n_segments})")
        return stack_genes([f.design for f in self.fins])


def _parse_header(path, names: list[str], row: int):
    """quantity or label -> :class:`fin_designer.csvunits.Column` (index, factor to SI, unit as written).
    A segment family's column (``height_2_cm``) is refused: such fins are named in a solutions file."""
    for name in (n.strip() for n in names):
        if any(re.match(re.escape(f.display.split("{i}")[0]) + r"\d+(_|$)", name) for f in FAMILIES):
            raise DataFileError(path, "a per-segment gene (a planform's or graded fin's); a trials file gives at most "
                                      "a fin's six genes: name that fin in a solutions file (--solutions FILE) and "
                                      "drop its gene columns", row=row, column=name)
    found = parse_header(path, names, row, quantities=UNITS, labels=LABELS,
                         expected=[*LABELS, *(c for _, c in UNITS.values())],
                         unknown_hint=f"a trials file has columns {SPEEDS_HEADER} or {TRACKS_HEADER}",
                         repeat="columns '{first}' and '{name}' both give {key} (mixed units); keep one")
    if "x" in found and "y" in found and found["x"].unit != found["y"].unit:
        raise DataFileError(path, f"x is in {found['x'].unit} but y in {found['y'].unit} (mixed units); "
                                  f"give both positions in one unit, e.g. x_mm and y_mm", row=row)
    return found


def _kind(path, columns: dict, names: list[str], row: int) -> str:
    present = [n.strip() for n in names]
    for label in LABELS:
        if label not in columns:
            raise DataFileError(path, f"missing column '{label}'; the header must start {SPEEDS_HEADER} "
                                      f"or {TRACKS_HEADER}", row=row)
    track_cols = [k for k in ("t", "x", "y") if k in columns]
    if "speed" in columns and track_cols:
        raise DataFileError(path, "both a speed column and track columns (t, x, y); a trials file holds "
                                  "speeds or tracks, not both: split it", row=row)
    if "speed" in columns:
        return "speeds"
    if track_cols:
        missing = [UNITS[k][1] for k in ("t", "x", "y") if k not in columns]
        if missing:
            raise DataFileError(path, f"missing column '{missing[0]}'; a tracks file needs {TRACKS_HEADER}", row=row)
        return "tracks"
    close = difflib.get_close_matches("speed_cm_s", present, n=1, cutoff=0.6)
    hint = f"; is '{close[0]}' a misspelling of it?" if close else f" (speeds: {SPEEDS_HEADER}; tracks: {TRACKS_HEADER})"
    raise DataFileError(path, f"missing column 'speed_cm_s'{hint}", row=row)


def read_trials(path: str | Path, solutions=None, *, duration_s: float = 10.0, window_s: float = 5.0) -> Trials:
    """Read and validate a trials file (speeds or tracks) into per-fin speeds, SI.

    solutions : a :class:`fin_designer.optimize.solutions.SolutionSet` to look fin names up in (loaded
        lazily from the default file only when a fin has no gene columns).
    duration_s, window_s : the swim and its final window the tracks are reduced with (s).
    """
    path = Path(path)
    text = read_text(path, "trials file", "UTF-8 CSV")
    synthetic = any(line.lstrip().startswith("#") and "SYNTHETIC" in line for line in text.splitlines())
    header_row, names, lines = data_lines(
        path, text, f"no header and no data; the first non-comment line is the header, {SPEEDS_HEADER} or {TRACKS_HEADER}")
    body = [(row, split_row(path, line, row, len(names))) for row, line in lines]  # field counts before the names
    if not body:
        raise DataFileError(path, "header but no data rows; add one row per trial (speeds) or per frame (tracks)")
    columns = _parse_header(path, names, header_row)
    kind = _kind(path, columns, names, header_row)
    genes_given = [q for q in GENE_QUANTITIES if q in columns]
    if genes_given and len(genes_given) != len(GENE_QUANTITIES) and set(genes_given) != set(GAIT_QUANTITIES):
        missing = [UNITS[q][1] for q in GENE_QUANTITIES if q not in columns]
        raise DataFileError(path, f"missing gene column(s) {', '.join(missing)}; give all six genes, only the gait "
                                  f"(amplitude_rad, frequency_Hz: the named fin's part at that gait) or none "
                                  f"(then the fin names are looked up in the solutions file)", row=header_row)
    allowed = {*LABELS, "power", *GENE_QUANTITIES, *(("speed",) if kind == "speeds" else ("t", "x", "y"))}
    for key, c in columns.items():
        if key not in allowed:
            raise DataFileError(path, f"column '{c.name}' does not belong in a {kind} file; "
                                      f"remove it or prefix it with note_", row=header_row, column=c.name)
    records = []
    for row, cells in body:
        rec = {"row": row}
        for key, c in columns.items():
            col = c.name
            cell = cells[c.index].strip()
            if key in LABELS:
                rec[key] = label(path, cell, row, col, key)
            elif not cell and key in ("x", "y", "power"):
                rec[key] = None  # a missed frame or an unmeasured power
            else:
                rec[key] = to_si(path, cell, row, col, c.factor, finite_fix="remove the row or measure it again",
                                 unit_in_cell=True)
                if key in ("speed", "power") and rec[key] < 0:
                    raise DataFileError(path, f"negative {key} {cell}; a {key} is >= 0 (a fish swimming backwards "
                                              f"is a failed trial: drop the row)", row=row, column=col)
        if kind == "tracks" and (rec["x"] is None) != (rec["y"] is None):
            raise DataFileError(path, "x or y is empty but not both; leave both empty for a missed frame",
                                row=row)
        records.append(rec)
    designs, solutions = _designs(path, records, columns, solutions, genes_given)
    if kind == "tracks":
        records = _tracks(path, records, duration_s, window_s, columns["t"].name)
    fins = _speeds(path, records, designs, columns)
    return Trials(path=path, kind=kind, fins=fins, synthetic=synthetic, sha256=sha256_file(path),
                  window_s=window_s, duration_s=duration_s, solutions=solutions)


def _one_spelling(path, records, column: str) -> None:
    """Refuse two fin names that differ only in case (``Fin1`` and ``fin1`` would be two fins)."""
    spelt: dict[str, tuple[str, int]] = {}
    for rec in records:
        first = spelt.setdefault(rec["fin"].casefold(), (rec["fin"], rec["row"]))
        if first[0] != rec["fin"]:
            raise DataFileError(path, f"fin {rec['fin']!r} differs from {first[0]!r} (row {first[1]}) only in case; "
                                      f"did you mean {first[0]!r}? one fin has one spelling", row=rec["row"],
                                column=column)


def gait_name(fin: str, amplitude_rad: float, frequency_Hz: float) -> str:
    """The name of a fin's trials at a gait other than its design gait (Table II and the fit's rows)."""
    return f"{fin}@{amplitude_rad:.4g}rad/{frequency_Hz:.4g}Hz"


def same_gait(gait, other) -> bool:
    """Two (amplitude_rad, frequency_Hz) gaits are one gait: equal to 1e-9 (a file's cells are read to 15 digits)."""
    return all(math.isclose(a, b, rel_tol=1e-9, abs_tol=0.0) for a, b in zip(gait, other))


def _conditions(records, designs: dict[str, FinDesign], given: dict[str, FinDesign] | None) -> dict[str, FinDesign]:
    """Name each record's trial condition (``rec["cond"]``) and return condition -> design. A fin swum at
    one gait keeps its name; a fin swum at several is one condition per gait, named by :func:`gait_name`
    except at its design gait (``given``: the named fins' own designs; None when the file gives genes),
    where it swims that design itself (the file's gait cells, read to 15 digits, match it to 1e-9)."""
    gaits: dict[str, list[tuple[float, float]]] = {}
    for rec in records:
        d = designs[rec["fin"]] if "amplitude" not in rec else None
        g = (d.amplitude_rad, d.frequency_Hz) if d is not None else (rec["amplitude"], rec["frequency"])
        rec["_gait"] = g
        seen = gaits.setdefault(rec["fin"], [])
        if not any(same_gait(g, s) for s in seen):
            seen.append(g)
    out: dict[str, FinDesign] = {}
    for rec in records:
        fin, (a, f) = rec["fin"], rec["_gait"]
        own = given[fin] if given is not None else None
        at_own = own is not None and same_gait((own.amplitude_rad, own.frequency_Hz), (a, f))
        cond = fin if at_own or len(gaits[fin]) == 1 else gait_name(fin, a, f)
        rec["cond"] = cond
        if cond not in out:
            out[cond] = own if at_own else replace(designs[fin], amplitude_rad=a, frequency_Hz=f)
    return out


def _designs(path, records, columns, solutions, genes_given) -> tuple[dict[str, FinDesign], object]:
    """The designs of the trial conditions (a fin at a gait: :func:`_conditions`), and the SolutionSet
    their names were looked up in (None if not used)."""
    designs: dict[str, FinDesign] = {}
    first_row: dict[str, int] = {}
    _one_spelling(path, records, columns["fin"].name)
    if len(genes_given) == len(GENE_QUANTITIES):
        for rec in records:
            genes = [rec[q] for q in GENE_QUANTITIES]
            try:
                design = FinDesign(**dict(zip(GENE_NAMES, genes)))
            except InputError as exc:
                raise DataFileError(path, f"{exc}; fix the fin's genes", row=rec["row"]) from None
            seen = designs.setdefault(rec["fin"], design)
            first_row.setdefault(rec["fin"], rec["row"])
            # the same part on every row of a fin; its gait may change (a trial at another gait)
            if not np.allclose(seen.to_genes()[2:], design.to_genes()[2:], rtol=1e-9, atol=0):
                raise DataFileError(path, f"fin {rec['fin']!r} has another part (length, height, modulus or "
                                          f"damping) than on row {first_row[rec['fin']]}; one name is one printed "
                                          f"fin (rename the other fin)", row=rec["row"])
        return _conditions(records, designs, None), None
    if solutions is None:
        from fin_designer.optimize.solutions import load_solutions

        solutions = load_solutions()
    from fin_designer.optimize.printed import printed_design

    for rec in records:
        if rec["fin"] in designs:
            continue
        try:
            sol = solutions.get(rec["fin"])
            if sol.name != rec["fin"]:  # names match exactly: the report and the fit name the solution's fin
                raise DataFileError(path, f"unknown fin {rec['fin']!r}: did you mean {sol.name!r}? names match the "
                                          f"solutions file exactly (case too); write {sol.name!r}",
                                    row=rec["row"], column=columns["fin"].name)
            designs[rec["fin"]] = printed_design(sol)  # the part that was printed
        except NotFoundError:
            where = f" in {solutions.path}" if solutions.path else ""
            raise DataFileError(path, f"unknown fin {rec['fin']!r}: no solution of that name{where} "
                                      f"(known: {', '.join(solutions.names())}); fix the name, pass --solutions "
                                      f"FILE, or give the fin's genes in columns amplitude_rad, frequency_Hz, "
                                      f"length_cm, height_cm, modulus_GPa, damping_ratio",
                                row=rec["row"], column=columns["fin"].name) from None
    if genes_given:  # amplitude_rad, frequency_Hz only: the named fin's part at that gait
        for rec in records:
            try:
                replace(designs[rec["fin"]], amplitude_rad=rec["amplitude"], frequency_Hz=rec["frequency"])
            except InputError as exc:
                raise DataFileError(path, f"{exc}; fix the trial's gait", row=rec["row"]) from None
    return _conditions(records, designs, dict(designs)), solutions


def _speeds(path, records, designs, columns) -> tuple[FinTrials, ...]:
    """The trial conditions' trials: one record per trial (a speeds file's rows, or :func:`_tracks`')."""
    groups: dict[str, dict] = {}
    for rec in records:
        g = groups.setdefault(rec["cond"], {"trials": [], "v": [], "p": [], "rows": [], "fin": rec["fin"]})
        if rec["trial"] in g["trials"]:
            other = g["rows"][g["trials"].index(rec["trial"])]
            raise DataFileError(path, f"trial {rec['trial']!r} of fin {rec['cond']!r} already given on row {other}; "
                                      f"number each trial once", row=rec["row"],
                                column=columns["trial"].name)
        g["trials"].append(rec["trial"])
        g["v"].append(rec["speed"])
        if rec.get("power") is not None:
            g["p"].append(rec["power"])
        g["rows"].append(rec["row"])
    return tuple(FinTrials(name, designs[name], tuple(g["trials"]), np.array(g["v"]), np.array(g["p"]), g["fin"])
                 for name, g in groups.items())


def window_speed(t_s, x_m, y_m, duration_s: float, window_s: float):
    """Speed over [duration - window, duration] of one track, m/s, and the problem if it has one.

    t_s strictly increasing; x_m, y_m positions (NaN for missed frames). Returns
    (speed_m_s, None) or (nan, reason) where reason is a phrase for an error message.
    """
    t = np.asarray(t_s, dtype=float)
    x = np.asarray(x_m, dtype=float)
    y = np.asarray(y_m, dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    t, x, y = t[keep], x[keep], y[keep]
    t0, t1 = duration_s - window_s, duration_s
    if t.size < 2 or t[0] > t0 + 1e-9 or t[-1] < t1 - 1e-9:
        span = f"{t[0]:g}-{t[-1]:g} s" if t.size else "no positions"
        return math.nan, (f"is too short: it covers {span} but the window is {t0:g}-{t1:g} s after the start "
                          f"from rest (t_s = 0); track the whole swim")
    lo = int(np.searchsorted(t, t0 + 1e-9, side="right")) - 1   # last position at or before t0
    hi = int(np.searchsorted(t, t1 - 1e-9, side="left"))        # first position at or after t1
    seg = t[lo:hi + 1]
    gaps = np.diff(seg)
    if gaps.size and gaps.max() > MAX_GAP_S:
        k = int(np.argmax(gaps))
        return math.nan, (f"has no position between t = {seg[k]:.4g} and {seg[k + 1]:.4g} s (frames missing); "
                          f"at most {MAX_GAP_S:g} s may be missing inside the window")
    dx = np.interp(t1, t, x) - np.interp(t0, t, x)
    dy = np.interp(t1, t, y) - np.interp(t0, t, y)
    return float(math.hypot(dx, dy) / window_s), None


def window_mean(t_s, values, duration_s: float, window_s: float) -> float:
    """Time average of samples over [duration - window, duration] (trapezoid; NaN if none)."""
    t = np.asarray(t_s, dtype=float)
    v = np.asarray(values, dtype=float)
    keep = np.isfinite(v)
    t, v = t[keep], v[keep]
    t0, t1 = duration_s - window_s, duration_s
    if t.size < 2 or t[0] > t0 + 1e-9 or t[-1] < t1 - 1e-9:
        return math.nan
    inner = (t > t0) & (t < t1)
    tt = np.concatenate([[t0], t[inner], [t1]])
    vv = np.concatenate([[np.interp(t0, t, v)], v[inner], [np.interp(t1, t, v)]])
    return float(np.sum(0.5 * (vv[1:] + vv[:-1]) * np.diff(tt)) / window_s)


def _tracks(path, records, duration_s, window_s, t_column: str) -> list[dict]:
    """One record per track (fin and trial) of a tracks file's frames: the speed over the window and
    the window's mean power (None when no frame of it has a power)."""
    tracks: dict[tuple[str, str], list[dict]] = {}
    for rec in records:
        track = tracks.setdefault((rec["cond"], rec["trial"]), [])
        if track and rec["t"] <= track[-1]["t"]:
            raise DataFileError(path, f"time {rec['t']:g} s does not increase (previous frame of fin {rec['cond']!r} "
                                      f"trial {rec['trial']!r} is at {track[-1]['t']:g} s on row {track[-1]['row']}); "
                                      f"list each track's frames in time order", row=rec["row"], column=t_column)
        track.append(rec)
    out = []
    for (fin, trial), track in tracks.items():
        t = np.array([r["t"] for r in track])
        nan = math.nan
        x = np.array([nan if r["x"] is None else r["x"] for r in track])
        y = np.array([nan if r["y"] is None else r["y"] for r in track])
        speed, problem = window_speed(t, x, y, duration_s, window_s)
        if problem:
            raise DataFileError(path, f"track of fin {fin!r} trial {trial!r} (rows {track[0]['row']}-"
                                      f"{track[-1]['row']}) {problem}", row=track[0]["row"])
        power = None
        if any(r.get("power") is not None for r in track):
            p = window_mean(t, [nan if r.get("power") is None else r["power"] for r in track], duration_s, window_s)
            power = p if math.isfinite(p) else None
        out.append({"cond": fin, "fin": track[0]["fin"], "trial": trial, "speed": speed, "power": power,
                    "row": track[0]["row"]})
    return out
