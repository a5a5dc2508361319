"""The fin design a genome encodes (paper section II-B, Table I).

Genes are six floats in SI, in the order of :data:`GENE_NAMES`; a graded fin (docs/model.md
"Graded fins") has one modulus and one damping ratio per segment, its row the six genes (segment
1's in ``modulus_Pa`` and ``damping_ratio``) followed by ``modulus_2_Pa .. modulus_N_Pa,
damping_ratio_2 .. damping_ratio_N``. Which column is which, the bounds, units and display
columns are the genome layout's (:mod:`fin_designer.genome`); this module is the design object on
it. A graded row whose segments are all equal simulates bit-identically to its six genes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np

from fin_designer.errors import InputError
from fin_designer.genome import (DAMPING, DISPLAY_UNITS, FAMILIES, GENE_LABELS, GENE_LOWER,  # noqa: F401
                                 GENE_NAMES, GENE_UPPER, HEIGHT, MODULUS, N_GENES, Layout,
                                 families_of, gene_index)


def gene_range_text(name: str, lower=None, upper=None) -> str:
    """A gene's bounds in display units, e.g. ``3-15`` for length_m (Table I by default)."""
    j, u = gene_index(name), DISPLAY_UNITS[name]
    lo = GENE_LOWER[j] if lower is None else lower[j]
    hi = GENE_UPPER[j] if upper is None else upper[j]
    return f"{u.show(lo):.4g}-{u.show(hi):.4g}"


@dataclass(frozen=True)
class FinDesign:
    """One caudal-fin design, SI units.

    amplitude_rad : servo amplitude A of theta0(t) = A sin(2 pi F t), rad.
    frequency_Hz : servo frequency F, Hz.
    length_m : fin length L (root to trailing edge, hydrodynamic part only), m.
    height_m : fin height d (vertical span), m.
    modulus_Pa : effective Young's modulus E of the fin plate, Pa.
    damping_ratio : zeta, joint damping as a fraction of critical (docs/model.md section 2).
    per_segment : the values of each segment family that varies along the fin (a graded fin's
        ``modulus_Pa`` and ``damping_ratio``: :data:`fin_designer.genome.CORE_FAMILIES`), a mapping
        of the family's base gene to one value per segment, root first; empty for the paper's
        uniform fin. Segment 1's must equal the base gene. Held as ``(gene, values)`` pairs in the
        layout's family order; :attr:`segment_moduli_Pa` and :attr:`segment_damping_ratios` read it.
    """

    amplitude_rad: float
    frequency_Hz: float
    length_m: float
    height_m: float
    modulus_Pa: float
    damping_ratio: float
    per_segment: Mapping[str, Sequence[float]] | tuple[tuple[str, tuple[float, ...]], ...] = ()

    def __post_init__(self):
        for f in fields(self)[:N_GENES]:
            value = getattr(self, f.name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise InputError(f"{f.name} {value!r} is not a number; give a plain decimal number") from None
            if not math.isfinite(value):
                raise InputError(f"{f.name} {value} is not finite; give a finite number")
            object.__setattr__(self, f.name, value)
        for name in ("frequency_Hz", "length_m", "height_m", "modulus_Pa"):
            if getattr(self, name) <= 0:
                raise InputError(f"{name} {getattr(self, name)} is not positive; give a value > 0")
        if self.damping_ratio < 0:
            raise InputError(f"damping_ratio {self.damping_ratio} is negative; give a value >= 0")
        self._check_segments()

    def _check_segments(self):
        given = dict(self.per_segment)
        if not given:
            object.__setattr__(self, "per_segment", ())
            return
        unknown = sorted(set(given) - {f.gene for f in FAMILIES})
        if unknown:
            raise InputError(f"{', '.join(map(str, unknown))} cannot vary along the fin; per-segment genes are "
                             f"{', '.join(f.gene for f in FAMILIES)}")
        families = families_of([f for f in FAMILIES if f.gene in given])
        missing = [f.field for f in families if f.gene not in given]
        if missing:
            raise InputError(f"this fin's per-segment genes need {', '.join(missing)} too (one value per segment)")
        try:
            values = {f: tuple(float(v) for v in given[f.gene]) for f in families}
        except (TypeError, ValueError):
            raise InputError("per-segment values are not all numbers; give one number per segment") from None
        counts = [len(v) for v in values.values()]
        if len(set(counts)) != 1 or counts[0] < 2:
            raise InputError(f"a fin's per-segment genes need one value per segment (>= 2 segments) each, "
                             f"got {' and '.join(map(str, counts))}")
        if not all(math.isfinite(v) and (v > 0 if f.positive else v >= 0) for f in families for v in values[f]):
            raise InputError("per-segment values are not all finite and > 0 (damping ratios >= 0); fix them")
        if any(values[f][0] != getattr(self, f.gene) for f in families):
            raise InputError(f"segment 1's {', '.join(f.gene for f in families)} must equal the base gene(s)")
        object.__setattr__(self, "per_segment", tuple((f.gene, values[f]) for f in families))

    @property
    def segment_moduli_Pa(self) -> tuple[float, ...] | None:
        """Each segment's modulus, root first (None for a uniform fin)."""
        return dict(self.per_segment).get(MODULUS.gene)

    @property
    def segment_damping_ratios(self) -> tuple[float, ...] | None:
        """Each segment's damping ratio, root first (None for a uniform fin)."""
        return dict(self.per_segment).get(DAMPING.gene)

    @property
    def segment_heights_m(self) -> tuple[float, ...] | None:
        """Each segment's height, root first (None for a rectangle)."""
        return dict(self.per_segment).get(HEIGHT.gene)

    @property
    def layout(self) -> Layout:
        """The genome layout of :meth:`to_genes` (its segments: 1 for a uniform fin)."""
        present = [f for f in FAMILIES if f.gene in dict(self.per_segment)]
        n = max((len(v) for _, v in self.per_segment), default=1)
        return Layout(n, tuple(present)) if present else Layout()

    @property
    def graded(self) -> bool:
        """True for a fin whose core changes along its length."""
        return self.layout.varies(MODULUS)

    @property
    def gene_names(self) -> tuple[str, ...]:
        """The names of :meth:`to_genes`'s entries."""
        return self.layout.names

    def segments(self, n_segments: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Modulus (Pa) and damping ratio of each of ``n_segments`` segments, root first."""
        layout = self.layout
        if layout.n_segments not in (1, n_segments):
            raise InputError(f"this fin's per-segment genes are for {layout.n_segments} segments; the robot has "
                             f"{n_segments} (set [fin] segments = {layout.n_segments})")
        genes = self.to_genes()
        return tuple(tuple(layout.segment_values(genes, f, n_segments)[0].tolist()) for f in (MODULUS, DAMPING))

    def segment_fields(self) -> dict[str, list[float]]:
        """The per-segment values that are set (a graded fin's), as lists keyed by each family's
        :attr:`~fin_designer.genome.SegmentFamily.field` (``segment_moduli_Pa``, ..)."""
        return {f.field: list(v) for f in self.layout.families for g, v in self.per_segment if g == f.gene}

    def with_segments(self, values) -> FinDesign:
        """This fin with each stored segment's value of the families in ``values`` (a mapping of
        :class:`~fin_designer.genome.SegmentFamily` to values, root first; a family that does not
        vary takes the first) replaced."""
        genes = self.to_genes()
        for f, v in values.items():
            cols = self.layout.family_columns(f)
            genes[cols] = np.asarray(v, float)[:len(cols)]
        return FinDesign.from_genes(genes, self.layout)

    @classmethod
    def from_genes(cls, genes, layout: Layout = Layout()) -> FinDesign:
        """Build a design from one row of SI genes of ``layout`` (default: the six genes; a row of
        another width is refused, never guessed: a planform's and a graded fin's can be as wide)."""
        genes = layout.check(np.asarray(genes, dtype=float).reshape(-1))[0]
        return cls(*genes[:N_GENES].tolist(), per_segment={f.gene: tuple(layout.segment_values(genes, f)[0].tolist())
                                                           for f in layout.families if layout.varies(f)})

    @classmethod
    def from_dict(cls, values: dict) -> FinDesign:
        """Build from a flat SI dict keyed by gene names (:meth:`as_dict`'s form, graded keys allowed)."""
        layout = Layout.of_names(values)
        if layout.width == N_GENES:
            return cls(**{g: values[g] for g in GENE_NAMES})
        return cls.from_genes([float(values[g]) for g in layout.names], layout)

    def to_genes(self) -> np.ndarray:
        """The SI genes in the order of :attr:`gene_names`."""
        base = np.array([[getattr(self, n) for n in GENE_NAMES]], dtype=float)
        given = dict(self.per_segment)
        return self.layout.pack(base, {f: [given.get(f.gene, ())] for f in self.layout.families})[0]

    def as_dict(self) -> dict[str, float]:
        """Flat SI dict keyed by :attr:`gene_names` (a graded fin's per-segment genes included)."""
        return dict(zip(self.gene_names, self.to_genes().tolist()))

    def display(self) -> dict[str, float]:
        """The genes in user units (cm, GPa), keyed by display names."""
        return self.layout.display(self.to_genes())

    @classmethod
    def from_display(cls, **values: float) -> FinDesign:
        """Build from user units: amplitude_rad, frequency_Hz, length_cm, height_cm, modulus_GPa,
        damping_ratio."""
        kw = {}
        for name in GENE_NAMES:
            unit = DISPLAY_UNITS[name]
            if unit.column not in values:
                raise InputError(f"missing {unit.column}")
            kw[name] = unit.si(float(values[unit.column]))
        return cls(**kw)


def stack_genes(designs) -> np.ndarray:
    """Genes rows of several :class:`FinDesign` in one array of the widest layout among them, a
    narrower fin's one core repeated in every segment (:meth:`Layout.widen`, which simulates
    bitwise like its six genes)."""
    designs = list(designs)
    n = max((d.layout.n_segments for d in designs), default=1)
    families = families_of({f for d in designs for f in d.layout.families if d.layout.varies(f)})
    layout = Layout(n, families) if families else Layout()
    return np.array([layout.widen(d.to_genes())[0] for d in designs], dtype=float).reshape(len(designs), layout.width)


def check_genes(genes, n_segments: int | None = None) -> np.ndarray:
    """Validate and return a float array of genes with shape (n_designs, 6), or, given the robot's
    ``n_segments``, also the width of any other layout on it (graded, planform: ``Layout.on``)."""
    arr = np.asarray(genes, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    widths = dict.fromkeys(lay.width for lay in Layout.on(n_segments or 1))
    if arr.ndim != 2 or arr.shape[1] not in widths:
        want = " or ".join(f"(n_designs, {w})" for w in widths)
        raise InputError(f"genes must have shape {want}, got {arr.shape}")
    return arr
