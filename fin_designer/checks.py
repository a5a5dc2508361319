"""Checks of a design against the region where the model and the printer can be trusted.

The optimiser never leaves the genome box (Table I, the modulus narrowed to the printable range)
and never keeps a design that breaks the slender-fin rule L >= 3 d (paper Eq. 3) or the power
limit. Designs typed by hand or read from a table can; these functions say so, one line a
problem, so ``simulate`` can warn and ``export`` can refuse. Each reads rows of the genome
``layout`` its caller knows (default: the six genes); a row of another width is refused, never
guessed (a planform's row can be as wide as a graded fin's).
"""

from __future__ import annotations

import numpy as np

from fin_designer.design import DISPLAY_UNITS, GENE_NAMES
from fin_designer.genome import HEIGHT, MODULUS, Layout

_L = GENE_NAMES.index("length_m")
#: L >= 3 d is tested with this relative slack, so the genome's own corner (15 cm x 5 cm, where
#: 3 * 0.05 is 0.15000000000000002 in binary) counts as slender.
SLENDER_RTOL = 1e-12


def largest_height_m(genes, layout: Layout = Layout()) -> np.ndarray:
    """(n,) the largest segment height of each row (the height gene on a rectangle): L >= 3 x it
    keeps the elongated-body assumption at every station of a planform (docs/study.md)."""
    g = np.atleast_2d(np.asarray(genes, dtype=float))
    return layout.segment_values(g, HEIGHT).max(axis=1)


def _shown(name: str, value: float) -> str:
    u = DISPLAY_UNITS[name]
    return f"{u.show(value):.4g} {u.unit}" if u.unit else f"{u.show(value):.4g}"


def genome_problems(genes, layout: Layout = Layout()) -> list[str]:
    """One line per gene outside the genome box of Table I (display units); a graded row's
    segments 2..N are held to the modulus and damping bounds too (columns modulus_i_GPa,
    damping_ratio_i)."""
    g = layout.check(np.asarray(genes, dtype=float).reshape(-1))[0]
    return [f"{layout.display_name(name)} = {_shown(base, v)} lies outside the genome {_shown(base, lo)} to "
            f"{_shown(base, hi)} (Table I); the model was not checked there"
            for name, v, lo, hi in zip(layout.names, g, *layout.bounds())
            if not lo <= v <= hi and (base := layout.base_of(name))]


def slender_problem(genes, layout: Layout = Layout()) -> str | None:
    """The line for a fin shorter than three times its (largest) height (paper Eq. 3), else ``None``."""
    g = np.asarray(genes, dtype=float).reshape(-1)
    d = largest_height_m(g, layout)[0]
    if g[_L] < 3 * d * (1 - SLENDER_RTOL):
        return (f"L = {g[_L] * 100:.4g} cm is below 3 d = {3 * d * 100:.4g} cm: the elongated-body "
                "model assumes a slender fin (paper Eq. 3, L >= 3 d)")
    return None


def printable_problem(genes, printable_range_Pa, source: str = "the calibration",
                      layout: Layout = Layout()) -> str | None:
    """The line for a modulus outside the printable range (Pa), else ``None`` (a graded row: the
    first segment whose modulus is outside, named E_i)."""
    g = np.asarray(genes, dtype=float).reshape(-1)
    moduli = layout.segment_values(g, MODULUS)[0]  # the stored segments' moduli
    lo, hi = printable_range_Pa
    for i, e in enumerate(moduli.tolist(), start=1):
        if lo <= e <= hi:
            continue
        symbol = "E" if moduli.size == 1 else f"E_{i}"
        return (f"{symbol} = {e * 1e-9:.4g} GPa is outside the printable {lo * 1e-9:.4g}-{hi * 1e-9:.4g} GPa "
                f"of {source}; such a fin cannot be printed")
    return None


def design_problems(genes, printable_range_Pa=None, source: str = "the calibration",
                    layout: Layout = Layout()) -> list[str]:
    """Every problem of one design: genome box, slenderness, printability (when a range is given)."""
    printable = None if printable_range_Pa is None else printable_problem(genes, printable_range_Pa, source, layout)
    return genome_problems(genes, layout) + [p for p in (slender_problem(genes, layout), printable) if p]


def table_problems(genes, printable_range_Pa=None, source: str = "the calibration",
                   layout: Layout = Layout()) -> list[str]:
    """One line per kind of problem among a table's designs (rows of genome ``layout``;
    :func:`design_problems`), naming the first few rows (1-based)."""
    kinds = {"genes outside the genome (Table I)": lambda g: genome_problems(g, layout),
             "L < 3 d (the model's slender-fin rule, paper Eq. 3)": lambda g: slender_problem(g, layout)}
    if printable_range_Pa is not None:
        kinds[f"E outside the printable range of {source}"] = lambda g: printable_problem(g, printable_range_Pa, source,
                                                                                          layout)
    out = []
    for what, test in kinds.items():
        rows = [i + 1 for i, g in enumerate(genes) if test(g)]
        if rows:
            shown = ", ".join(map(str, rows[:5])) + (", ..." if len(rows) > 5 else "")
            out.append(f"{len(rows)} design(s) with {what}: design(s) {shown}; "
                       "their results are outside what the model or the printer supports")
    return out


def feasible(genes: np.ndarray, valid: np.ndarray, power_W: np.ndarray, max_power_W: float | None,
             layout: Layout = Layout()) -> np.ndarray:
    """The optimiser's feasibility for many designs: valid, L >= 3 d (the largest d) and power <= the limit."""
    genes = np.atleast_2d(np.asarray(genes, dtype=float))
    ok = np.asarray(valid, dtype=bool) & (genes[:, _L] >= 3 * largest_height_m(genes, layout) * (1 - SLENDER_RTOL))
    if max_power_W is not None:
        with np.errstate(invalid="ignore"):
            ok &= np.asarray(power_W, dtype=float) <= max_power_W
    return ok


def infeasibility(genes, valid: bool, power_W: float, max_power_W: float | None, failure: str = "",
                  layout: Layout = Layout()) -> list[str]:
    """Why one design fails :func:`feasible`, one short line per failed constraint, with by how much
    (display units); empty when it is feasible."""
    g = np.asarray(genes, dtype=float).reshape(-1)
    out = []
    if not valid:
        out.append(f"invalid swim ({failure or 'outside the model'})")
    d = largest_height_m(g, layout)[0]
    if g[_L] < 3 * d * (1 - SLENDER_RTOL):
        short = 3 * d - g[_L]
        out.append(f"L < 3 d: L {g[_L] * 100:.4g} cm is {short * 100:.3g} cm short of 3 d = {3 * d * 100:.4g} cm")
    if max_power_W is not None and valid and np.isfinite(power_W) and power_W > max_power_W:
        over = power_W - max_power_W
        out.append(f"power {power_W * 1e3:.4g} mW is {over * 1e3:.3g} mW ({over / max_power_W:.0%}) above the "
                   f"{max_power_W * 1e3:.4g} mW limit")
    return out
