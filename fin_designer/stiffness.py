"""How a study searches the fin's stiffness: one strategy object per kind (docs/study.md).

* :class:`ContinuousModulus`: E is a real gene over Table I's range (the paper's setting, no
  calibration); with a ``damping_table`` the damping follows from the core E snaps to.
* :class:`PrintableCores`: the stiffness variable is one of the calibration's printable cores
  (its *index* in the modulus column, rounded by :meth:`repair`); every design is a part the
  printer makes.
* :class:`GradedCores`: printable cores that change along the fin, a root core and a root-to-tip
  step (a seventh variable), one core per segment on the straight line between them.

Each strategy knows its pymoo variables and their bounds, the genes they map to (the genome
:class:`~fin_designer.genome.Layout` of its rows) and back, its repair, the core layers of its
stored genes (the store's and front.csv's ``core_layers`` columns), the extra axes that tell two
of its parts apart, and the one line that names it. :func:`stiffness_for` builds the one a study's
settings describe. No other module asks whether a study is graded: it asks its strategy.
"""

from __future__ import annotations

import numpy as np

from fin_designer.errors import InputError
from fin_designer.genome import DAMPING, GENE_LABELS, HEIGHT, MODULUS, N_GENES, Layout, gene_index

_D, _E, _Z = gene_index("height_m"), gene_index("modulus_Pa"), gene_index("damping_ratio")
#: The most segments a graded study may have (the robot's ``[fin] segments`` bound).
MAX_GRADED_SEGMENTS = 50
#: The ``--stiffness`` kinds.
KINDS = ("uniform", "graded")
#: The study store's schema of a uniform study (@4: core layers) and of a graded one (@5:
#: per-segment genes and core layers).
STUDY_SCHEMA, GRADED_STUDY_SCHEMA = "fin-designer/study@4", "fin-designer/study@5"
#: The ``--planform`` kinds, and the store's schema of a planform study (@6: per-segment heights).
PLANFORMS, PLANFORM_STUDY_SCHEMA = ("rectangle", "taper"), "fin-designer/study@6"


def nearest(moduli, E) -> np.ndarray:
    """Index of the entry of increasing ``moduli`` nearest each E (the lower one of a tie)."""
    return np.argmin(np.abs(np.asarray(E, float)[:, None] - np.asarray(moduli, float)[None, :]), axis=1)


class ContinuousModulus:
    """E a real gene; the damping searched, or derived from a damping table (module doc)."""

    kind, schema, layout = "uniform", STUDY_SCHEMA, Layout()
    n_var = N_GENES  #: pymoo's variables: the six genes (and a strategy's own after them)
    csv_layer_columns: tuple[str, ...] = ()  #: front.csv's core-layer columns (none: no cores)
    compared: tuple[str, ...] = ()  #: guidelines.json ``stiffness`` keys ``optimize compare`` reports
    figures: dict[str, str] = {}  #: figures a study of this strategy adds to Figs. 7-10 (name: file)

    def __init__(self, damping_table=None):
        self.damping_table = damping_table

    @property
    def mode(self) -> str:
        return "continuous E (Table I, the paper's setting; no calibration)"

    def front_summary(self, columns: dict, genes) -> dict:
        """guidelines.json's ``stiffness`` section for a front's columns and genes."""
        return {"mode": "continuous_modulus", "description": self.mode}

    def variable_bounds(self, lower, upper) -> tuple[np.ndarray, np.ndarray]:
        return np.array(lower), np.array(upper)

    def to_genes(self, X) -> np.ndarray:
        """The damping column set from each modulus's snapped core when the damping is calibrated
        (the nearest achieved modulus, the rule of the export); a copy otherwise."""
        out = np.array(X, dtype=float, copy=True)
        if self.damping_table is not None:
            table = np.asarray(self.damping_table)
            out[:, _Z] = table[nearest(table[:, 0], out[:, _E]), 1]
        return out

    def to_variables(self, genes) -> np.ndarray:
        return np.array(np.asarray(genes, float)[:, :N_GENES], dtype=float, copy=True)

    def repair(self, X) -> np.ndarray:
        return X

    def layers(self, genes) -> np.ndarray:
        """(n, len(:attr:`layer_columns`)) core layers of stored genes (NaN without cores)."""
        return np.full((len(genes), len(self.layout.layer_columns)), np.nan)

    def part_axes(self, genes) -> np.ndarray:
        """(n, k) columns beyond the six genes that tell two parts apart (a graded fin's tip E)."""
        return np.zeros((len(np.asarray(genes)), 0))

    def part_cores(self, row) -> dict:
        """The ``[solutions.part]`` keys of one stored genes row beyond ``core_layers``."""
        return {}


class PrintableCores(ContinuousModulus):
    """The stiffness variable is a printable core: ``cores`` lists (layers, achieved modulus Pa,
    calibrated damping ratio or ``None``) thinnest first. pymoo searches the core index over
    [-0.5, n - 0.5] (every core the same share of the random initial population); :meth:`repair`
    rounds it to a whole core after every operator, and with calibrated damping sets the damping
    variable to that core's, so variables and stored genes map onto each other exactly."""

    def __init__(self, cores):
        super().__init__(None)
        self.cores = cores
        self.E = np.array([c[1] for c in cores])
        self.Z = None if cores[0][2] is None else np.array([c[2] for c in cores])
        self.layer_counts = np.array([float(c[0]) for c in cores])

    @property
    def mode(self) -> str:
        lay = [c[0] for c in self.cores]
        return (f"printable cores ({len(lay)} cores of {lay[0]}-{lay[-1]} layers, E "
                f"{self.cores[0][1] / 1e9:.4g}-{self.cores[-1][1] / 1e9:.4g} GPa)")

    @property
    def csv_layer_columns(self):
        return self.layout.layer_columns

    def front_summary(self, columns, genes):
        layers, counts = np.unique(columns["core_layers"].astype(int), return_counts=True)
        return {"mode": "printable_cores", "description": self.mode,
                "front_core_layers": {str(int(n)): int(k) for n, k in zip(layers, counts)}}

    def variable_bounds(self, lower, upper):
        xl, xu = np.array(lower), np.array(upper)
        xl[_E], xu[_E] = -0.5, len(self.cores) - 0.5
        return xl, xu

    def core_index(self, x) -> np.ndarray:
        """Whole core indices of pymoo's modulus-column values ``x`` (round half up, clipped)."""
        return np.clip(np.floor(np.asarray(x, float) + 0.5), 0, len(self.cores) - 1).astype(int)

    def nearest_core(self, E) -> np.ndarray:
        """Index of the core whose modulus is nearest each E (a value read back maps exactly)."""
        return nearest(self.E, E).astype(float)

    def to_genes(self, X):
        genes = np.array(X, dtype=float, copy=True)
        k = self.core_index(genes[:, _E])
        genes[:, _E] = self.E[k]
        if self.Z is not None:
            genes[:, _Z] = self.Z[k]
        return genes

    def to_variables(self, genes):
        X = super().to_variables(genes)
        X[:, _E] = self.nearest_core(X[:, _E])
        return X

    def repair(self, X):
        X = np.array(X, dtype=float, copy=True)
        k = self.core_index(X[:, _E])
        X[:, _E] = k
        if self.Z is not None:  # the calibrated damping is the core's: pymoo's copy says so too
            X[:, _Z] = self.Z[k]
        return X

    def layers(self, genes):
        E = self.layout.segment_values(genes, MODULUS)
        return self.layer_counts[self.nearest_core(E.reshape(-1)).astype(int)].reshape(E.shape)


class GradedCores(PrintableCores):
    """Printable cores that change along the fin's ``n_segments``: segment i (root first) takes
    the core of index ``round(k_root + (k_tip - k_root) (i - 1) / (N - 1))`` (round half up), a
    straight line in core index. pymoo searches the root core's index in the modulus column and
    the *step* ``k_tip - k_root`` over [-(n - 1) - 0.5, n - 1 + 0.5], rounded and clipped to the
    cores that exist. A step of 0 is the uniform fin, so the graded space holds every uniform
    design, and a mutation of the root alone keeps a fin's gradient."""

    kind, schema, n_var = "graded", GRADED_STUDY_SCHEMA, N_GENES + 1  # the seventh: the root-to-tip step
    figures, compared = {"gradient": "gradient.png"}, ("gradient",)

    def __init__(self, cores, n_segments: int):
        super().__init__(cores)
        self.layout = Layout(n_segments)

    @property
    def n_segments(self) -> int:
        return self.layout.n_segments

    @property
    def mode(self) -> str:
        return f"graded ({self.n_segments} segments, root core and root-to-tip step), " + super().mode

    def front_summary(self, columns, genes):
        """Adds how the front grades its cores: root and tip layer counts, the share of fins
        stiffer at the root than at the tip (and the reverse, and uniform), and the median
        root-to-tip ratio of the bending stiffness K_1 / K_N (the modulus ratio: d, h and l are
        shared)."""
        root = columns["core_layers"].astype(int)
        tip = columns[self.layout.layer_columns[-1]].astype(int)
        E = self.layout.segment_values(genes, MODULUS)
        ratio = E[:, 0] / E[:, -1]
        diff = root - tip

        def share(mask):
            return float(np.mean(mask)) if len(mask) else 0.0

        def stats(values):
            q1, med, q3 = np.percentile(values, [25, 50, 75])
            return {"min": float(np.min(values)), "q1": float(q1), "median": float(med), "q3": float(q3),
                    "max": float(np.max(values))}

        gradient = {"segments": self.n_segments, "root_core_layers": stats(root), "tip_core_layers": stats(tip),
                    "root_minus_tip_layers": stats(diff),
                    "share_stiffer_root": share(diff > 0), "share_uniform": share(diff == 0),
                    "share_stiffer_tip": share(diff < 0),
                    "stiffness_ratio_root_to_tip": stats(ratio)}
        return {**super().front_summary(columns, genes), "gradient": gradient}

    def variable_bounds(self, lower, upper):
        xl, xu = super().variable_bounds(lower, upper)
        n = len(self.cores)
        return np.append(xl, -(n - 1) - 0.5), np.append(xu, n - 1 + 0.5)

    def core_step(self, k_root, x) -> np.ndarray:
        """Whole root-to-tip core steps of pymoo's step values ``x`` (round half up), clipped so the
        tip is a core that exists (``-k_root .. n - 1 - k_root``)."""
        k_root = np.asarray(k_root, int)
        step = np.floor(np.asarray(x, float) + 0.5).astype(int)
        return np.clip(step, -k_root, len(self.cores) - 1 - k_root)

    def segment_core_index(self, k_root, k_tip) -> np.ndarray:
        """(n, N) core index of each segment of fins with root and tip core indices."""
        frac = np.arange(self.n_segments) / (self.n_segments - 1)
        k0 = np.asarray(k_root, float)[:, None]
        k1 = np.asarray(k_tip, float)[:, None]
        return np.floor(k0 + (k1 - k0) * frac[None, :] + 0.5).astype(int)

    def to_genes(self, X):
        genes = super().to_genes(X)
        k = self.core_index(np.asarray(X, float)[:, _E])
        seg = self.segment_core_index(k, k + self.core_step(k, genes[:, N_GENES]))
        zeta = self.Z[seg] if self.Z is not None else np.repeat(genes[:, _Z:_Z + 1], seg.shape[1], axis=1)
        return self.layout.pack(genes[:, :N_GENES], {MODULUS: self.E[seg], DAMPING: zeta})

    def to_variables(self, genes):
        X = super().to_variables(genes)
        tip = self.nearest_core(self.part_axes(genes)[:, 0])
        return np.column_stack([X, tip - X[:, _E]])

    def repair(self, X):
        X = super().repair(X)
        X[:, N_GENES] = self.core_step(X[:, _E].astype(int), X[:, N_GENES])
        return X

    def part_axes(self, genes):
        return self.layout.segment_values(genes, MODULUS)[:, -1:]  # the tip's E

    def part_cores(self, row):
        return {"segment_core_layers": [int(v) for v in self.layers(np.atleast_2d(row))[0]]}


class TaperedPlanform:
    """A planform axis composed with any stiffness strategy ``inner`` (docs/study.md "Planforms"):
    the height gene is the root segment's height and one more pymoo variable, after the inner
    strategy's, is the tip segment's height (Table I's height bounds); segment i (root first)
    takes ``d_root + (d_tip - d_root) (i - 1) / (N - 1)``, a straight span through the segments'
    heights (each segment one height, stepping at the joints as a graded core does). A tip equal
    to the root is the rectangle, bitwise. Everything else is the inner strategy's, on the rows
    without the heights."""

    schema, compared = PLANFORM_STUDY_SCHEMA, ("planform",)  # compared: what `compare` reads of a study's guidelines

    def __init__(self, inner: ContinuousModulus, n_segments: int):
        self.inner, self.n_segments = inner, int(n_segments)
        core = inner.layout.families if inner.layout.n_segments > 1 else ()
        self.layout = Layout(self.n_segments, (*core, HEIGHT))
        self.n_var = inner.n_var + 1

    def __getattr__(self, name):  # kind (what a resume compares with --stiffness), figures, cores ...: the inner's
        return getattr(self.__dict__["inner"], name) if "inner" in self.__dict__ else super().__getattribute__(name)

    @property
    def mode(self) -> str:
        return f"{self.inner.mode}; tapered planform ({self.n_segments} segments, root and tip heights)"

    def _split(self, genes):
        return self.layout.split(np.atleast_2d(np.asarray(genes, float)), HEIGHT)

    def front_summary(self, columns, genes):
        rows, d = self._split(genes)
        ratio = d[:, -1] / d[:, 0]
        return {**self.inner.front_summary(columns, rows),
                "planform": {"kind": "taper", "segments": self.n_segments,
                             "median_tip_to_root_height": float(np.median(ratio)) if len(ratio) else None,
                             "share_expanding": float(np.mean(ratio > 1)) if len(ratio) else 0.0}}

    def variable_bounds(self, lower, upper):
        xl, xu = self.inner.variable_bounds(lower, upper)
        return np.append(xl, lower[_D]), np.append(xu, upper[_D])

    def heights(self, root, tip) -> np.ndarray:
        """(n, N) segment heights of fins with root and tip heights (m); the ends are exact."""
        frac = np.arange(self.n_segments) / (self.n_segments - 1)
        root, tip = np.asarray(root, float)[:, None], np.asarray(tip, float)[:, None]
        d = root + (tip - root) * frac[None, :]
        d[:, :1], d[:, -1:] = root, tip
        return d

    def to_genes(self, X):
        X = np.asarray(X, float)
        rows = self.inner.to_genes(X[:, :-1])
        inner = self.inner.layout
        return self.layout.pack(rows[:, :N_GENES], {**{f: inner.segment_values(rows, f, self.n_segments)
                                                       for f in self.layout.families if f is not HEIGHT},
                                                    HEIGHT: self.heights(rows[:, _D], X[:, -1])})

    def to_variables(self, genes):
        rows, d = self._split(genes)
        return np.column_stack([self.inner.to_variables(rows), d[:, -1]])

    def repair(self, X):
        X = np.asarray(X, float)
        return np.column_stack([self.inner.repair(X[:, :-1].copy()), X[:, -1]])

    def layers(self, genes):
        return self.inner.layers(self._split(genes)[0])

    def part_axes(self, genes):
        rows, d = self._split(genes)
        return np.column_stack([self.inner.part_axes(rows), d[:, -1]])

    def part_cores(self, row):
        return self.inner.part_cores(self._split(row)[0][0])


def gene_axes(layout: Layout, genes, lower, upper) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Fig. 10's axes of genes rows of ``layout``: (n, k) values, their lower and upper bounds (of the
    six genes) and labels: the six genes, then a graded core's tip E and a planform's tip height
    (the modulus and height axes then the root's)."""
    genes = np.asarray(genes, float)
    values, lo, hi, labels = [genes[:, :N_GENES]], list(lower), list(upper), list(GENE_LABELS)
    for family, j, root, tip in ((MODULUS, _E, "E root (GPa)", "E tip (GPa)"), (HEIGHT, _D, "d root (cm)", "d tip (cm)")):
        if layout.varies(family):
            values.append(layout.segment_values(genes, family)[:, -1:])
            lo, hi, labels[j] = lo + [lower[j]], hi + [upper[j]], root
            labels.append(tip)
    return np.column_stack(values), np.array(lo, float), np.array(hi, float), labels


def stiffness_for(cores=None, graded_segments: int = 0, damping_table=None,
                  planform_segments: int = 0) -> ContinuousModulus | TaperedPlanform:
    """The strategy a study's settings describe (``cores`` checked rows or ``None``;
    ``graded_segments`` N >= 2 for a graded study, 0 otherwise; ``planform_segments`` N >= 2 for
    a tapered planform, composed with the stiffness strategy, 0 for the rectangle). Both counts come
    from :class:`~fin_designer.optimize.problem.ProblemSpec`, whose schema holds them to whole
    numbers 0-:data:`MAX_GRADED_SEGMENTS`; what it cannot say (a fin of one segment, two
    different counts) is refused here."""
    if planform_segments:
        if graded_segments and graded_segments != planform_segments or planform_segments == 1:
            raise InputError(f"planform_segments must be 2-{MAX_GRADED_SEGMENTS} and equal graded_segments, got "
                             f"{planform_segments!r}")
        return TaperedPlanform(stiffness_for(cores, graded_segments, damping_table), planform_segments)
    if graded_segments == 1:
        raise InputError(f"graded_segments must be 0 (uniform) or 2-{MAX_GRADED_SEGMENTS} segments, "
                         f"got {graded_segments!r}")
    if graded_segments and cores is None:
        raise InputError("a graded fin's steps are printable cores: --stiffness graded needs a calibration "
                         "(drop --no-calibration, or use --stiffness uniform)")
    if graded_segments:
        return GradedCores(cores, int(graded_segments))
    return ContinuousModulus(damping_table) if cores is None else PrintableCores(cores)


def strategy_class(layout: Layout) -> type[ContinuousModulus] | type[TaperedPlanform]:
    """The kind of strategy whose rows have ``layout`` (the store reads its schema from it before
    any settings are checked)."""
    return TaperedPlanform if layout.varies(HEIGHT) else GradedCores if layout.varies(MODULUS) else ContinuousModulus


def stored_layout(problem: dict) -> Layout:
    """The genome layout of a study's stored ``settings.problem`` (a uniform rectangle's, or
    settings that name no valid segments, the six genes): the store reads its gene and core-layer
    columns from it."""
    def segments(key):
        n = problem.get(key, 0)
        return n if isinstance(n, int) and not isinstance(n, bool) and n >= 2 else 0

    graded, planform = segments("graded_segments"), segments("planform_segments")
    families = (*(Layout(graded).families if graded else ()), *((HEIGHT,) if planform else ()))
    return Layout(max(graded, planform), families) if families else Layout()


def segments_of_kind(kind: str | None, robot_segments: int) -> int:
    """A new study's ``graded_segments`` for ``--stiffness kind`` (or ``planform_segments`` for
    ``--planform kind``) on a robot of ``robot_segments``."""
    return robot_segments if kind in (GradedCores.kind, "taper") else 0
