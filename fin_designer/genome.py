"""The genome layout: the one place that says which column of a genes row is which gene.

A genes row is the six base genes of :data:`GENE_NAMES` (paper Table I, SI) followed by the
columns of its *segment families*: a family is a base gene that may change from segment to
segment (``modulus_Pa`` and ``damping_ratio`` for a graded core), stored for segments 2..N after
the base genes, family by family (segment 1's value is the base gene). A :class:`Layout` is the
number N of segments that carry their own values and the families that do; ``Layout()`` (N = 1)
is the paper's uniform fin, six columns. Everything that names, bounds, shows, stores or slices
the genes asks the layout: width, names, index, per-segment values, bounds, display columns and
the store's and front.csv's gene columns. A new gene family (e.g. a planform's per-segment
heights) is a new :class:`SegmentFamily` here, the stiffness or planform strategy that fills it,
and the simulator's parameter packing (:func:`fin_designer.simulate.params.design_params`).
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass

import numpy as np

from fin_designer.errors import InputError
from fin_designer.quantities import GENES, Quantity

GENE_NAMES: tuple[str, ...] = (
    "amplitude_rad",
    "frequency_Hz",
    "length_m",
    "height_m",
    "modulus_Pa",
    "damping_ratio",
)
N_GENES = len(GENE_NAMES)
#: The most segments a fin may have (a robot profile's, a table's columns): a swim's cost grows with
#: it (1,000 segments ran one simulate for 10 minutes); the paper's fin has 5.
MAX_SEGMENTS = 50
_GENE_INDEX = {name: i for i, name in enumerate(GENE_NAMES)}

#: Table I of the paper, in SI (the range of each gene in fin_designer.quantities.GENES).
GENE_LOWER = np.array([GENES[g].low for g in GENE_NAMES])
GENE_UPPER = np.array([GENES[g].high for g in GENE_NAMES])


def gene_index(name: str) -> int:
    """The column of base gene ``name`` in every genes array (the one way to index a gene by name)."""
    try:
        return _GENE_INDEX[name]
    except KeyError:
        raise InputError(f"unknown gene {name!r}; genes are {', '.join(GENE_NAMES)}") from None


#: How each gene is shown to people (column, factor, unit, symbol): fin_designer.quantities.GENES,
#: in GENE_NAMES order.
DISPLAY_UNITS: dict[str, Quantity] = {g: GENES[g] for g in GENE_NAMES}
GENE_LABELS: tuple[str, ...] = tuple(DISPLAY_UNITS[g].label for g in GENE_NAMES)


@dataclass(frozen=True)
class SegmentFamily:
    """A base gene that may take one value per segment; segment i >= 2 is stored as
    ``column.format(i=i)`` (SI) and shown as ``display.format(i=i)``."""

    gene: str      #: the base gene that holds segment 1's value
    column: str    #: SI column of segment i, e.g. ``modulus_{i}_Pa``
    display: str   #: display column of segment i, e.g. ``modulus_{i}_GPa``
    positive: bool  #: every value > 0 (else >= 0)
    field: str     #: its per-segment list's key in a design's JSON, e.g. ``segment_moduli_Pa``
    card: str | None = None  #: the report card's key for its per-segment list in display units (None: none)

    def names(self, n_segments: int) -> tuple[str, ...]:
        return tuple(self.column.format(i=i) for i in range(2, int(n_segments) + 1))

    def segment(self, name: str, display: bool = False) -> int | None:
        """The segment that column ``name`` (SI, or ``display``) of this family holds, else None."""
        m = re.fullmatch(re.escape(self.display if display else self.column).replace(r"\{i\}", r"(\d+)"), name)
        return int(m[1]) if m else None


MODULUS = SegmentFamily("modulus_Pa", "modulus_{i}_Pa", "modulus_{i}_GPa", True, "segment_moduli_Pa", "segment_modulus_GPa")
DAMPING = SegmentFamily("damping_ratio", "damping_ratio_{i}", "damping_ratio_{i}", False, "segment_damping_ratios")
#: The families a graded core fills, in their column order.
CORE_FAMILIES = (MODULUS, DAMPING)
#: A planform's per-segment heights (docs/model.md "Planforms"): segment 1's is the height gene.
HEIGHT = SegmentFamily("height_m", "height_{i}_m", "height_{i}_cm", True, "segment_heights_m")
#: The families that vary together (a graded core's two, a planform's heights), in column order.
FAMILY_GROUPS = (CORE_FAMILIES, (HEIGHT,))
#: Every family, in column order.
FAMILIES = tuple(f for group in FAMILY_GROUPS for f in group)


def families_of(present) -> tuple[SegmentFamily, ...]:
    """The families of every group that holds one of ``present``, in column order (a graded core
    brings both its families)."""
    return tuple(f for group in FAMILY_GROUPS if any(f in present for f in group) for f in group)


@dataclass(frozen=True)
class Layout:
    """The columns of genes rows: the base genes, then each family's segments 2..N.

    ``n_segments`` = 1 (the default) is the paper's six genes: every segment shares the base
    genes. A row of this layout is ``width`` floats in the order of ``names``."""

    n_segments: int = 1
    families: tuple[SegmentFamily, ...] = CORE_FAMILIES

    def __post_init__(self):
        if isinstance(self.n_segments, bool) or not isinstance(self.n_segments, (int, np.integer)) \
                or self.n_segments < 1:
            raise InputError(f"a genome's segments must be a whole number >= 1, got {self.n_segments!r}")
        object.__setattr__(self, "n_segments", int(self.n_segments))

    def varies(self, family: SegmentFamily) -> bool:
        """True when ``family`` takes its own value in each segment of this layout's rows."""
        return self.n_segments > 1 and family in self.families

    @property
    def extra_names(self) -> tuple[str, ...]:
        """The columns after the base genes (empty for the six-gene layout)."""
        return tuple(name for f in self.families for name in f.names(self.n_segments))

    @property
    def names(self) -> tuple[str, ...]:
        return GENE_NAMES + self.extra_names

    @property
    def layer_columns(self) -> tuple[str, ...]:
        """The stored core layers of rows of this layout: ``core_layers`` (segment 1's), and
        ``core_layers_2`` .. ``_N`` when the core varies along the fin."""
        return ("core_layers",) + tuple(f"core_layers_{i}" for i in range(2, self.n_segments + 1)
                                        if self.varies(MODULUS))

    @property
    def width(self) -> int:
        return N_GENES + len(self.families) * (self.n_segments - 1)

    def family_slice(self, family: SegmentFamily) -> slice:
        """The columns of ``family``'s segments 2..N."""
        start = N_GENES + self.families.index(family) * (self.n_segments - 1)
        return slice(start, start + self.n_segments - 1)

    def family_columns(self, family: SegmentFamily) -> list[int]:
        """The columns holding ``family``'s values: its base gene's (segment 1), then segments 2..N
        (the base gene's alone when it does not vary)."""
        if not self.varies(family):
            return [gene_index(family.gene)]
        return [gene_index(family.gene), *range(self.width)[self.family_slice(family)]]

    def base_of(self, name: str) -> str:
        """The base gene whose bounds and unit column ``name`` shares."""
        return next((f.gene for f in self.families if f.segment(name)), name)

    def display_name(self, name: str) -> str:
        """The display column of column ``name`` (``modulus_3_Pa`` -> ``modulus_3_GPa``)."""
        return dict(zip(self.names, self.columns(display=True)))[name]

    def check(self, genes) -> np.ndarray:
        """``genes`` as a float (n, width) array (one row allowed); InputError otherwise."""
        arr = np.asarray(genes, dtype=float)
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != self.width:
            raise InputError(f"genes must have shape (n_designs, {self.width}), got {arr.shape}")
        return arr

    def segment_values(self, genes, family: SegmentFamily, n_segments: int | None = None) -> np.ndarray:
        """(n, N) value of ``family`` in each segment of genes rows of this layout (N =
        ``n_segments``, default this layout's; a six-gene row repeats its one value)."""
        arr = self.check(genes)
        n = self.n_segments if n_segments is None else int(n_segments)
        base = arr[:, gene_index(family.gene)][:, None]
        if not self.varies(family):
            return np.repeat(base, n, axis=1)
        if n != self.n_segments:
            raise InputError(f"genes of {self.n_segments} segments on a fin of {n}")
        return np.concatenate([base, arr[:, self.family_slice(family)]], axis=1)

    def pack(self, base, segments: dict[SegmentFamily, np.ndarray]) -> np.ndarray:
        """Rows of this layout from (n, 6) base genes and each family's (n, N) segment values
        (segment 1's is the base column, so only columns 2..N are read)."""
        base = np.asarray(base, dtype=float)
        parts = [base] + [np.asarray(segments[f], dtype=float)[:, 1:self.n_segments] for f in self.families]
        return np.column_stack(parts).reshape(len(base), self.width)

    def widen(self, genes) -> np.ndarray:
        """Rows of any narrower layout (e.g. six genes) as rows of this one, each family's base
        value repeated in every segment (which simulates bitwise like the narrow row)."""
        rows = np.atleast_2d(np.asarray(genes, dtype=float))
        narrow = Layout.of_row(rows.shape[-1], self.n_segments)
        return self.pack(rows[:, :N_GENES], {f: narrow.segment_values(rows, f, self.n_segments)
                                             for f in self.families})

    def split(self, genes, family: SegmentFamily) -> tuple[np.ndarray, np.ndarray | None]:
        """Rows of this layout without ``family``'s columns (the six genes when no family is left)
        and its (n, N) values (None when it does not vary)."""
        arr = self.check(genes)
        if not self.varies(family):
            return arr, None
        others = tuple(f for f in self.families if f != family)
        rest = Layout(self.n_segments, others) if others else Layout()
        return rest.pack(arr[:, :N_GENES], {f: self.segment_values(arr, f) for f in rest.families}), \
            self.segment_values(arr, family)

    def bounds(self, lower=GENE_LOWER, upper=GENE_UPPER) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of every column: a segment column has its base gene's bounds."""
        j = [gene_index(self.base_of(n)) for n in self.names]
        return np.asarray(lower, float)[j], np.asarray(upper, float)[j]

    def rule(self, name: str) -> str:
        """What the simulator asks of column ``name``'s values besides being finite: "" (the
        amplitude), ">= 0" (a damping ratio) or "> 0" (every other gene, in every segment)."""
        base = self.base_of(name)
        return "" if base == "amplitude_rad" else ">= 0" if base == "damping_ratio" else "> 0"

    def invalid(self, genes) -> np.ndarray:
        """(n, width) mask of values the simulator refuses (:meth:`rule`): non-finite, a frequency,
        length, height or (any segment's) modulus <= 0, a damping ratio < 0."""
        arr = self.check(genes)
        rule = np.array([self.rule(n) for n in self.names])
        return ~np.isfinite(arr) | ((rule == "> 0") & (arr <= 0)) | ((rule == ">= 0") & (arr < 0))

    def display(self, row) -> dict[str, float]:
        """One row in user units (cm, GPa), keyed by display columns."""
        values = dict(zip(self.names, np.asarray(row, float).reshape(-1).tolist()))
        out = {DISPLAY_UNITS[g].column: DISPLAY_UNITS[g].show(values[g]) for g in GENE_NAMES}
        for i in range(2, self.n_segments + 1):  # segment by segment, each family's value
            for f in self.families:
                out[f.display.format(i=i)] = DISPLAY_UNITS[f.gene].show(values[f.column.format(i=i)])
        return out

    def core_text(self, row) -> str:
        """E and damping for a line of text, every segment's ("graded, " first) when the core varies."""
        e, z = (self.segment_values(row, f)[0] for f in (MODULUS, DAMPING))
        return ("graded, " if self.varies(MODULUS) else "") + (f"E {'/'.join(f'{v / 1e9:.4g}' for v in e)} GPa, "
                                                             f"damping {'/'.join(f'{v:.4g}' for v in z)}")

    def segments_text(self, row) -> str:
        """The lines the per-segment genes of ``row`` add to a design's summary ("" when every
        segment shares them)."""
        out = ""
        if self.varies(MODULUS):
            e, z = (self.segment_values(row, f)[0] for f in (MODULUS, DAMPING))
            out += ("\n  graded fin, root to tip: E " + ", ".join(f"{v * 1e-9:.3g}" for v in e) + " GPa; zeta "
                    + ", ".join(f"{v:.3g}" for v in z))
        if self.varies(HEIGHT):
            out += "\n  planform, root to tip: d " + ", ".join(f"{v * 100:.3g}" for v in self.segment_values(row, HEIGHT)[0]) + " cm"
        return out

    def card_lists(self, columns: dict) -> dict[str, list]:
        """The report card's per-segment lists of table ``columns`` (display units, root first; None
        for a row without them), one per family with a :attr:`SegmentFamily.card` key that varies."""
        out = {}
        for f in self.families:
            if f.card and self.varies(f):
                rows = np.column_stack([columns[self.names[j]] for j in self.family_columns(f)])
                factor = DISPLAY_UNITS[f.gene].factor
                out[f.card] = [[float(v) * factor for v in r] if np.all(np.isfinite(r)) else None for r in rows]
        return out

    @classmethod
    def on(cls, n_segments: int) -> list[Layout]:
        """Every layout of rows on a fin of ``n_segments`` (each combination of the family groups;
        the six genes first): their widths differ, so a row's width on a known fin names its layout."""
        if n_segments < 2:
            return [cls()]
        combos = [sum((g for j, g in enumerate(FAMILY_GROUPS) if k >> j & 1), ())
                  for k in range(1, 2 ** len(FAMILY_GROUPS))]
        return [cls()] + [cls(n_segments, fams) for fams in combos]

    @classmethod
    def of_row(cls, width: int, n_segments: int) -> Layout:
        """The layout of rows of ``width`` columns on a fin of ``n_segments`` (InputError when none)."""
        for layout in cls.on(n_segments):
            if layout.width == int(width):
                return layout
        raise InputError(f"a genes row of {width} values fits no genome on a fin of {n_segments} segments; "
                         f"give one of {', '.join(str(lay.width) for lay in cls.on(n_segments))} values")

    @classmethod
    def of_table(cls, columns, display: bool = False) -> Layout:
        """The layout a table's column names name, unchecked (:meth:`of_names` checks it): N is the
        highest segment any family's column names (1 when none), the families those its columns
        name (a graded core brings both of its own). ``display``: the columns are display columns
        (``modulus_2_GPa``, ``height_2_cm``), else SI (``modulus_2_Pa``)."""
        found = [(f, i) for name in columns for f in FAMILIES if (i := f.segment(name, display)) is not None]
        n = max((i for _, i in found), default=1)
        return cls(n, families_of([f for f, _ in found])) if n > 1 else cls()

    def columns(self, display: bool = False) -> tuple[str, ...]:
        """The table columns of this layout's genes: :attr:`names` (SI), or in display units
        (``length_cm`` .., ``modulus_2_GPa`` ..), in the same order."""
        if not display:
            return self.names
        return tuple(DISPLAY_UNITS[g].column for g in GENE_NAMES) + tuple(
            f.display.format(i=i) for f in self.families for i in range(2, self.n_segments + 1))

    @classmethod
    def of_names(cls, names, fix: str = "", *, display: bool = False) -> Layout:
        """The layout of a table's gene columns ``names`` (SI, or ``display`` columns), checked: every
        column of its genes there (the base genes, and each family's segments 2..N, which come
        together), none naming a segment outside 2..:data:`MAX_SEGMENTS`. Otherwise one InputError
        names the columns at fault (a misspelt one, or the fin of one segment fewer that the others
        describe) and ends with ``fix``: the one check of a table's gene columns (design tables,
        front.csv, solutions files)."""
        names = [str(n) for n in names]
        fix = f"; {fix}" if fix else ""
        odd = [(c, i) for c in names for f in FAMILIES if (i := f.segment(c, display)) is not None
               and not 2 <= i <= MAX_SEGMENTS]
        if odd:
            c, i = odd[0]
            raise InputError(f"column {c} names segment {i}: segments 2-{MAX_SEGMENTS} have their own columns "
                             f"(segment 1's is the base gene's){fix}")
        layout = cls.of_table(names, display)
        absent = [c for c in layout.columns(display) if c not in names]
        if absent:
            n, notes = layout.n_segments, []
            if n > 1:
                notes.append(f"segments 2..{n} come together")
                if n > 2 and set(Layout(n - 1, layout.families).columns(display)) <= set(names):
                    stray = [c for c in names if any(f.segment(c, display) == n for f in layout.families)]
                    notes.append(f"or did you mean a fin of {n - 1} segments, without {', '.join(stray)}?")
            others = [c for c in names if c not in Layout(MAX_SEGMENTS, FAMILIES).columns(display)]
            notes += [f"is '{c}' a misspelling of {absent[0]}?"
                      for c in difflib.get_close_matches(absent[0], others, n=1, cutoff=0.8)]
            raise InputError(f"missing column(s) {', '.join(absent)}" + (f" of a fin of {n} segments" if n > 1 else "")
                             + (f" ({'; '.join(notes)})" if notes else "") + fix)
        return layout

    @staticmethod
    def given(values: dict) -> dict:
        """A row's values without the segment columns it leaves empty (NaN: a uniform row in a
        table of graded ones)."""
        return {k: v for k, v in values.items() if Layout(1, FAMILIES).base_of(k) == k or not math.isnan(v)}
