"""The fin genome and the fin design it encodes (paper section II-B, Table I).

Genes are six floats in SI, in the order of :data:`GENE_NAMES`. Arrays of genes have shape
``(n_designs, 6)``; the optimiser, the batched simulator and the study store all use this order.
User-facing units (cm, GPa) appear only in :data:`DISPLAY_UNITS` and at the CLI.

Graded fins (docs/model.md "Graded fins"): a fin whose core changes along its length has one
modulus and one damping ratio per segment. Its genes are the six above, with ``modulus_Pa`` and
``damping_ratio`` those of segment 1 (the root), followed by :func:`graded_gene_names`:
``modulus_2_Pa .. modulus_N_Pa, damping_ratio_2 .. damping_ratio_N`` (N = the robot's
``n_segments``), width ``6 + 2 (N - 1)``. A uniform fin is the six genes alone; a graded row whose
segments are all equal simulates bit-identically to it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import NamedTuple

import numpy as np

from fin_designer.errors import InputError

GENE_NAMES: tuple[str, ...] = (
    "amplitude_rad",
    "frequency_Hz",
    "length_m",
    "height_m",
    "modulus_Pa",
    "damping_ratio",
)
N_GENES = len(GENE_NAMES)
_GENE_INDEX = {name: i for i, name in enumerate(GENE_NAMES)}


def graded_gene_names(n_segments: int) -> tuple[str, ...]:
    """Names of the genes a graded fin adds to :data:`GENE_NAMES`: the moduli of segments 2..N,
    then their damping ratios (segment 1's are ``modulus_Pa`` and ``damping_ratio``)."""
    n = int(n_segments)
    return (tuple(f"modulus_{i}_Pa" for i in range(2, n + 1))
            + tuple(f"damping_ratio_{i}" for i in range(2, n + 1)))


def graded_width(n_segments: int) -> int:
    """Width of a graded genes row: 6 + 2 (N - 1)."""
    return N_GENES + 2 * (int(n_segments) - 1)


def segment_values(genes, n_segments: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-segment modulus (Pa) and damping ratio of genes rows, each of shape (n_designs, N).

    Works for uniform rows (width 6: every segment has the row's modulus and damping) and graded
    rows (width :func:`graded_width`)."""
    arr = np.asarray(genes, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    n = int(n_segments)
    if arr.shape[1] == N_GENES:
        return np.repeat(arr[:, 4:5], n, axis=1), np.repeat(arr[:, 5:6], n, axis=1)
    if arr.shape[1] != graded_width(n):
        raise InputError(f"genes must have {N_GENES} (uniform) or {graded_width(n)} (graded, {n} segments) "
                         f"columns, got {arr.shape[1]}")
    e = np.concatenate([arr[:, 4:5], arr[:, 6:6 + n - 1]], axis=1)
    z = np.concatenate([arr[:, 5:6], arr[:, 6 + n - 1:]], axis=1)
    return e, z


def gene_index(name: str) -> int:
    """The column of gene ``name`` in every genes array (the one way to index a gene by name)."""
    try:
        return _GENE_INDEX[name]
    except KeyError:
        raise InputError(f"unknown gene {name!r}; genes are {', '.join(GENE_NAMES)}") from None


#: Table I of the paper, in SI. The damping-ratio range is a project choice (the paper evolves a
#: damping coefficient with no stated range); see docs/model.md section 2.
GENE_LOWER = np.array([0.08, 0.5, 0.03, 0.01, 0.1e9, 0.02])
GENE_UPPER = np.array([0.50, 3.0, 0.15, 0.05, 3.0e9, 0.50])

class GeneUnit(NamedTuple):
    """How a gene is shown to people: the one place a gene's display unit is written."""

    column: str   #: display name with its unit, e.g. ``length_cm`` (tables, flags, JSON)
    factor: float  #: SI value * factor = display value (1, 100 or 1e-9)
    unit: str     #: unit text, e.g. ``cm`` ("" when dimensionless)
    symbol: str   #: the paper's symbol, e.g. ``L``

    def si(self, display_value: float) -> float:
        """The SI value of a display value, with one correctly rounded operation by an exact
        integer: 7 cm / 100 is the float nearest 0.07 and 1.94 GPa * 1e9 the one nearest 1.94e9
        (7 * 0.01 and 1.94 / 1e-9 are not, as 0.01 and 1e-9 are inexact in binary)."""
        if self.factor >= 1:
            return display_value / self.factor
        return display_value * round(1.0 / self.factor)

    @property
    def label(self) -> str:
        """Axis label, e.g. ``L (cm)``; the bare symbol when dimensionless."""
        return f"{self.symbol} ({self.unit})" if self.unit else self.symbol

    def show(self, si_value: float) -> float:
        return si_value * self.factor


#: How each gene is shown to people (GeneUnit: column, factor, unit, symbol).
DISPLAY_UNITS: dict[str, GeneUnit] = {
    "amplitude_rad": GeneUnit("amplitude_rad", 1.0, "rad", "A"),
    "frequency_Hz": GeneUnit("frequency_Hz", 1.0, "Hz", "F"),
    "length_m": GeneUnit("length_cm", 100.0, "cm", "L"),
    "height_m": GeneUnit("height_cm", 100.0, "cm", "d"),
    "modulus_Pa": GeneUnit("modulus_GPa", 1e-9, "GPa", "E"),
    "damping_ratio": GeneUnit("damping_ratio", 1.0, "", "zeta"),
}
GENE_LABELS: tuple[str, ...] = tuple(DISPLAY_UNITS[g].label for g in GENE_NAMES)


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
    segment_moduli_Pa, segment_damping_ratios : a graded fin's modulus and damping ratio of each
        segment, root first (``None`` for the paper's uniform fin). Segment 1's must equal
        ``modulus_Pa`` and ``damping_ratio``.
    """

    amplitude_rad: float
    frequency_Hz: float
    length_m: float
    height_m: float
    modulus_Pa: float
    damping_ratio: float
    segment_moduli_Pa: tuple[float, ...] | None = None
    segment_damping_ratios: tuple[float, ...] | None = None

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
        e, z = self.segment_moduli_Pa, self.segment_damping_ratios
        if e is None and z is None:
            return
        if e is None or z is None:
            raise InputError("a graded fin needs both segment_moduli_Pa and segment_damping_ratios")
        try:
            e = tuple(float(v) for v in e)
            z = tuple(float(v) for v in z)
        except (TypeError, ValueError):
            raise InputError("segment moduli and damping ratios are not all numbers; give one number per segment") from None
        if len(e) != len(z) or len(e) < 2:
            raise InputError(f"a graded fin needs one modulus and one damping ratio per segment (>= 2), "
                             f"got {len(e)} and {len(z)}")
        if not all(math.isfinite(v) and v > 0 for v in e) or not all(math.isfinite(v) and v >= 0 for v in z):
            raise InputError("segment moduli are not all finite and > 0, or damping ratios not all finite and >= 0; fix them")
        if e[0] != self.modulus_Pa or z[0] != self.damping_ratio:
            raise InputError("segment 1's modulus and damping must equal modulus_Pa and damping_ratio")
        object.__setattr__(self, "segment_moduli_Pa", e)
        object.__setattr__(self, "segment_damping_ratios", z)

    @property
    def graded(self) -> bool:
        """True for a fin whose core changes along its length."""
        return self.segment_moduli_Pa is not None

    @property
    def gene_names(self) -> tuple[str, ...]:
        """The names of :meth:`to_genes`'s entries."""
        if not self.graded:
            return GENE_NAMES
        return GENE_NAMES + graded_gene_names(len(self.segment_moduli_Pa))

    def segments(self, n_segments: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Modulus (Pa) and damping ratio of each of ``n_segments`` segments, root first."""
        if not self.graded:
            return (self.modulus_Pa,) * n_segments, (self.damping_ratio,) * n_segments
        if len(self.segment_moduli_Pa) != n_segments:
            raise InputError(f"this graded fin has {len(self.segment_moduli_Pa)} segments; the robot has "
                             f"{n_segments} (set [fin] segments = {len(self.segment_moduli_Pa)})")
        return self.segment_moduli_Pa, self.segment_damping_ratios

    @classmethod
    def from_genes(cls, genes) -> FinDesign:
        """Build a design from one row of SI genes: six (order :data:`GENE_NAMES`), or a graded row
        of ``6 + 2 (N - 1)`` (:func:`graded_gene_names`)."""
        genes = np.asarray(genes, dtype=float).reshape(-1)
        if genes.shape == (N_GENES,):
            return cls(*genes.tolist())
        extra = genes.size - N_GENES
        if extra < 2 or extra % 2:
            raise InputError(f"a genome has {N_GENES} genes {GENE_NAMES} (or 6 + 2 (N - 1) for a graded fin "
                             f"of N segments), got {genes.size} values")
        n = extra // 2 + 1
        e, z = segment_values(genes, n)
        return cls(*genes[:N_GENES].tolist(), segment_moduli_Pa=tuple(e[0].tolist()),
                   segment_damping_ratios=tuple(z[0].tolist()))

    @classmethod
    def from_dict(cls, values: dict) -> FinDesign:
        """Build from a flat SI dict keyed by gene names (:meth:`as_dict`'s form, graded keys allowed)."""
        missing = [g for g in GENE_NAMES if g not in values]
        if missing:
            raise InputError(f"missing gene(s) {', '.join(missing)}")
        n_extra = sum(1 for k in values if k.startswith("modulus_") and k[8:-3].isdigit() and k.endswith("_Pa"))
        if not n_extra:
            return cls(**{g: values[g] for g in GENE_NAMES})
        names = GENE_NAMES + graded_gene_names(n_extra + 1)
        absent = [g for g in names if g not in values]
        if absent:
            raise InputError(f"a graded fin of {n_extra + 1} segments needs {', '.join(absent)}")
        return cls.from_genes([float(values[g]) for g in names])

    def to_genes(self) -> np.ndarray:
        """The SI genes: shape (6,) for a uniform fin, (6 + 2 (N - 1),) for a graded one."""
        base = [getattr(self, n) for n in GENE_NAMES]
        if self.graded:
            base += list(self.segment_moduli_Pa[1:]) + list(self.segment_damping_ratios[1:])
        return np.array(base, dtype=float)

    def as_dict(self) -> dict[str, float]:
        """Flat SI dict keyed by :attr:`gene_names` (a graded fin's per-segment genes included)."""
        return dict(zip(self.gene_names, self.to_genes().tolist()))

    def display(self) -> dict[str, float]:
        """The genes in user units (cm, GPa), keyed by display names."""
        out = {DISPLAY_UNITS[n].column: DISPLAY_UNITS[n].show(getattr(self, n)) for n in GENE_NAMES}
        if self.graded:
            for i, (e, z) in enumerate(zip(self.segment_moduli_Pa, self.segment_damping_ratios), 1):
                if i > 1:
                    out[f"modulus_{i}_GPa"] = e * 1e-9
                    out[f"damping_ratio_{i}"] = z
        return out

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

    def out_of_bounds(self, lower=GENE_LOWER, upper=GENE_UPPER) -> list[str]:
        """Names of genes outside [lower, upper] (empty when inside the genome box)."""
        g = self.to_genes()
        out = [n for n, v, lo, hi in zip(GENE_NAMES, g, lower, upper) if not lo <= v <= hi]
        if self.graded:
            n = len(self.segment_moduli_Pa)
            for name, v in zip(graded_gene_names(n), g[N_GENES:]):
                j = 4 if name.startswith("modulus") else 5
                if not lower[j] <= v <= upper[j]:
                    out.append(name)
        return out


def stack_genes(designs) -> np.ndarray:
    """Genes rows of several :class:`FinDesign` in one array: (n, 6) when all are uniform, else
    (n, 6 + 2 (N - 1)) with each uniform fin's one core repeated in every segment (which
    simulates bitwise like its six genes)."""
    rows = [d.to_genes() for d in designs]
    width = max((len(r) for r in rows), default=N_GENES)
    n1 = (width - N_GENES) // 2
    return np.array([r if len(r) == width else np.concatenate([r, np.repeat(r[4], n1), np.repeat(r[5], n1)])
                     for r in rows], dtype=float).reshape(len(rows), width)


def check_genes(genes, n_segments: int | None = None) -> np.ndarray:
    """Validate and return a float array of genes with shape (n_designs, 6), or, given the robot's
    ``n_segments``, also (n_designs, 6 + 2 (N - 1)) for graded fins."""
    arr = np.asarray(genes, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    widths = (N_GENES,) if n_segments is None else (N_GENES, graded_width(n_segments))
    if arr.ndim != 2 or arr.shape[1] not in widths:
        want = " or ".join(f"(n_designs, {w})" for w in dict.fromkeys(widths))
        raise InputError(f"genes must have shape {want}, got {arr.shape}")
    return arr
