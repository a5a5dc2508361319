"""Cantilever bending tests: a strict reader for the load-cell CSV (every failure names row/column),
the fit of each loading ramp (paper Eq. 7) and the per-specimen means.

One row per load/displacement point; lines starting with ``#`` are comments; blank lines are
skipped. Columns (any order, unit in every numeric name)::

    specimen, t_inner_mm, replicate, length_mm, width_mm, thickness_mm, displacement_mm, load_N

Lengths in m, cm, mm, um or in, loads in N, mN, kN or lbf, converted to SI; another unit, no unit
or an unknown column is refused with the expected name (``note*``/``comment*`` columns are
ignored). Row numbers in messages are file lines as an editor shows them (1-based).

Checks (:func:`read_groups`, shared with the ring-down CSV): numbers finite, the coupon's size
and core as measured; load and displacement strictly increasing within a replicate (a loading
ramp); >= 2 points per replicate.

Per replicate (:func:`fit_replicate`): P = k w + c by least squares (the intercept c absorbs
preload and zero offset), R^2, E = L^3 k / (3 I) (paper Eq. 7). Per specimen
(:func:`summarize`): mean and sample std (ddof = 1) of E over its replicates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fin_designer.calibration.beam import cantilever_modulus_Pa
from fin_designer.calibration.model import SpecimenSummary
from fin_designer.csvunits import LENGTH_UNITS, convert_row, data_lines, parse_header, split_row
from fin_designer.errors import DataFileError
from fin_designer.fileio import read_text
from fin_designer.quantities import factors

FORCE_UNITS = factors("N", "mN", "kN", "lbf")
LABELS = ("specimen", "replicate")
#: The quantities of every specimen CSV (load-cell and ring-down: the same coupons):
#: quantity -> (unit table, canonical column name).
SPECIMEN_QUANTITIES = {
    "t_inner": (LENGTH_UNITS, "t_inner_mm"),
    "length": (LENGTH_UNITS, "length_mm"),
    "width": (LENGTH_UNITS, "width_mm"),
    "thickness": (LENGTH_UNITS, "thickness_mm"),
}


def specimen_format(extra: dict, order=None, short=()):
    """A specimen CSV with its own quantities ``extra`` (as :data:`SPECIMEN_QUANTITIES`; their
    columns in ``order``, default as given) -> (canonical column names, header parser: names ->
    quantity or label -> :class:`fin_designer.csvunits.Column`)."""
    quantities = {**SPECIMEN_QUANTITIES, **extra}
    own = tuple(order or extra)
    canonical = ("specimen", "t_inner_mm", "replicate", "length_mm", "width_mm", "thickness_mm",
                 *(extra[q][1] for q in own))
    required = ("specimen", "t_inner", "replicate", "length", "width", "thickness", *own)

    def parse(path, names: list[str], row: int):
        return parse_header(path, names, row, quantities=quantities, labels=LABELS, expected=canonical,
                            unknown_hint=f"expected columns: {', '.join(canonical)}", required=required,
                            header_hint=", ".join(canonical), short=short)
    return canonical, parse


CANONICAL, _parse_header = specimen_format({"displacement": (LENGTH_UNITS, "displacement_mm"),
                                            "load": (FORCE_UNITS, "load_N")})


@dataclass(frozen=True, eq=False)
class Coupon:
    """One group of rows of a specimen CSV (a replicate, a record) and its specimen's size, SI."""

    specimen: str
    replicate: str
    t_inner_m: float
    length_m: float
    width_m: float
    thickness_m: float


@dataclass(frozen=True, eq=False)
class Replicate(Coupon):
    """One loading ramp of one specimen, SI. ``rows`` are the file lines of its points."""

    displacement_m: np.ndarray
    load_N: np.ndarray
    rows: tuple[int, ...]


def read_groups(path: Path, what: str, canonical, parse, no_rows_hint: str, *, series, increasing, group: str,
                meaning: str, disorder) -> dict[tuple[str, str], dict]:
    """A specimen CSV's rows grouped by (specimen, replicate), the reading the load-cell and
    ring-down files share (same coupons, same columns). Every row: length, width, thickness > 0;
    0 <= t_inner <= thickness; one t_inner per specimen. Every group (``group``, ``meaning`` word
    the error: "replicate", "one replicate is one ...") keeps its first row's length, width and
    thickness, and each quantity of ``increasing`` strictly increases within it (``disorder(key,
    rec)``: what to say when one does not). -> (specimen, replicate) -> {"dims", "rows",
    "t_inner", and a list per quantity of ``series``}."""
    text = read_text(path, what)
    header_row, names, body = data_lines(
        path, text, f"no header and no data; the first non-comment line is the header: {','.join(canonical)}")
    columns = parse(path, names, header_row)
    if not body:
        raise DataFileError(path, f"header but no data rows; {no_rows_hint}")
    col = {key: c.name for key, c in columns.items()}
    groups: dict[tuple[str, str], dict] = {}
    specimen_t: dict[str, tuple[float, int]] = {}  # specimen -> (t_inner, first row)
    for row, line in body:
        rec = convert_row(path, split_row(path, line, row, len(names)), row, columns, LABELS)
        for key in ("length", "width", "thickness"):
            if rec[key] <= 0:
                raise DataFileError(path, f"{key} must be > 0; measure the specimen", row=row, column=col[key])
        if not 0 <= rec["t_inner"] <= rec["thickness"]:
            raise DataFileError(path, "t_inner must be between 0 and the specimen thickness; check the design value",
                                row=row, column=col["t_inner"])
        seen = specimen_t.setdefault(rec["specimen"], (rec["t_inner"], row))
        if not math.isclose(seen[0], rec["t_inner"], rel_tol=1e-9):
            raise DataFileError(path, f"specimen {rec['specimen']!r} has t_inner {seen[0] * 1e3:.4g} mm on row "
                                      f"{seen[1]}; use one t_inner per specimen (or rename the specimen)",
                                row=row, column=col["t_inner"])
        g = groups.setdefault((rec["specimen"], rec["replicate"]),
                              {"dims": {k: rec[k] for k in ("length", "width", "thickness")}, "rows": [],
                               **{k: [] for k in series}})
        for key, first in g["dims"].items() if g["rows"] else ():
            if not math.isclose(first, rec[key], rel_tol=1e-9):
                raise DataFileError(path, f"{key} differs from the {group}'s first row {g['rows'][0]}; {meaning}, "
                                          f"keep its dimensions equal", row=row, column=col[key])
        for key in increasing:
            if g[key] and rec[key] <= g[key][-1]:
                raise DataFileError(path, disorder(key, rec), row=row, column=col[key])
        for key in series:
            g[key].append(rec[key])
        g["rows"].append(row)
    for (specimen, _), g in groups.items():
        g["t_inner"] = specimen_t[specimen][0]
    return groups


def read_loadcell(path: str | Path) -> tuple[Replicate, ...]:
    """Read and validate a load-cell CSV; replicates in order of first appearance."""
    path = Path(path)
    groups = read_groups(path, "load-cell CSV", CANONICAL, _parse_header, "add one row per load/displacement point",
                         series=("displacement", "load"), increasing=("displacement", "load"), group="replicate",
                         meaning="one replicate is one specimen measurement",
                         disorder=lambda key, rec: f"{key} does not increase within replicate {rec['replicate']!r} of "
                                                   f"specimen {rec['specimen']!r}; list each loading ramp in increasing order")
    out = []
    for (specimen, replicate), g in groups.items():
        if len(g["rows"]) < 2:
            raise DataFileError(path, f"replicate {replicate!r} of specimen {specimen!r} has {len(g['rows'])} point; "
                                      f"a stiffness fit needs >= 2 (use about 5)", row=g["rows"][0])
        out.append(Replicate(specimen=specimen, replicate=replicate, t_inner_m=g["t_inner"],
                             length_m=g["dims"]["length"], width_m=g["dims"]["width"],
                             thickness_m=g["dims"]["thickness"], displacement_m=np.array(g["displacement"]),
                             load_N=np.array(g["load"]), rows=tuple(g["rows"])))
    return tuple(out)


@dataclass(frozen=True)
class ReplicateFit:
    """Fit of one loading ramp. SI: stiffness N/m, intercept N, modulus Pa; deflection_ratio = max w / L."""

    specimen: str
    replicate: str
    first_row: int
    n_points: int
    stiffness_N_m: float
    intercept_N: float
    r2: float
    modulus_Pa: float
    deflection_ratio: float


def fit_replicate(rep: Replicate) -> ReplicateFit:
    """Least-squares line through (w, P) and Eq. 7 for E."""
    w, P = rep.displacement_m, rep.load_N
    dw, dP = w - w.mean(), P - P.mean()
    k = float(dw @ dP / (dw @ dw))
    c = float(P.mean() - k * w.mean())
    ss_res = float(np.sum((P - (k * w + c)) ** 2))
    ss_tot = float(dP @ dP)
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0
    E = float(cantilever_modulus_Pa(k, rep.length_m, rep.width_m, rep.thickness_m))
    return ReplicateFit(rep.specimen, rep.replicate, rep.rows[0], len(w), k, c, r2, E,
                        float(np.max(np.abs(w)) / rep.length_m))


def per_specimen(fits) -> dict[str, list[int]]:
    """The indices of ``fits`` (of replicates, of records) by specimen, in order of first appearance."""
    order: dict[str, list[int]] = {}
    for i, f in enumerate(fits):
        order.setdefault(f.specimen, []).append(i)
    return order


def sample_sd(values) -> float:
    """Sample standard deviation (ddof = 1); 0 for one value."""
    return float(np.std(values, ddof=1)) if len(values) > 1 else 0.0


def summarize(reps: tuple[Replicate, ...], fits: tuple[ReplicateFit, ...]) -> tuple[SpecimenSummary, ...]:
    """Per-specimen mean/std of E, in order of first appearance."""
    out = []
    for name, idx in per_specimen(fits).items():
        E = np.array([fits[i].modulus_Pa for i in idx])
        out.append(SpecimenSummary(
            specimen=name, t_inner_m=reps[idx[0]].t_inner_m,
            thickness_m=float(np.mean([reps[i].thickness_m for i in idx])),
            E_Pa=float(E.mean()), E_std_Pa=sample_sd(E), replicates=len(idx), r2_min=float(min(fits[i].r2 for i in idx))))
    return tuple(out)
