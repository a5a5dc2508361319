"""The design problem of docs/study.md ("The problem") as one vectorised pymoo ``Problem``.

Variables: the six SI genes (:data:`fin_designer.design.GENE_NAMES`), box-bounded by Table I
with the modulus range replaced by the printable range of the active calibration when given.
Objectives: any two or more of the registered :data:`OBJECTIVES` (default ``speed`` and
``efficiency``, paper Eq. 5; ``cost_of_transport``, minimised, is the alternative to efficiency;
the fitting script of MAX_POWER uses ``power``). pymoo minimises, so a maximised objective is
stored negated: ``F = sign * value``.
Constraints, g <= 0, each made dimensionless because pymoo's constraint violation is their sum:

* geometry (paper Eq. 3): 3 d - L <= 0, written ``3 d / L - 1``;
* power (paper Eq. 4): P - MAX_POWER <= 0, written ``P / MAX_POWER - 1`` (dropped when no limit);
* validity [choice, docs/study.md "The problem"]: the simulator's graded violation, 0 iff valid;
* servo (only when the robot's ``[servo] envelope_constraint`` is true): the torque-speed
  envelope use minus 1;
* settled (only with ``max_speed_change``): |window speed change| / limit - 1, so a design whose
  speed still changes between the window's halves cannot reach the front.
* margin (only with ``max_joint_angle_rad``; a new study's default): largest joint angle / limit - 1,
  the margin from the fold cliff (:mod:`fin_designer.optimize.margin`).
* robust (only with ``robust_samples`` K > 0, ``optimize --robust K``): the fraction of the design's K
  tolerance samples that is invalid; the objectives are then robust statistics
  (:mod:`fin_designer.optimize.robust`, which fills this column in).

Stiffness (docs/study.md "Printable cores", "Graded fins"): how E is searched is the study's
strategy (:mod:`fin_designer.stiffness`, built from ``cores`` and ``graded_segments`` by
:attr:`ProblemSpec.stiffness`): a continuous modulus, a printable core (its index, rounded by
:class:`CoreRounding`), or graded cores (a root core and a root-to-tip step). The strategy maps
pymoo's variables to the SI genes that are evaluated and stored (its `stiffness.to_genes`) and
back (`stiffness.to_variables`, exact, so a resume rebuilds pymoo's population from the
stored genes). A graded study needs printable cores: its steps are cores the printer makes.

Damping (studies before the printable cores): with a damping calibration the damping ratio is not searched. ``damping_table`` lists,
for every core the printer may make, its achieved modulus and its measured damping ratio; each
design's damping is that of the core its modulus snaps to (the nearest achieved modulus, the
rule of the export), written into the damping column before evaluation
(:meth:`fin_designer.stiffness.ContinuousModulus.to_genes`).
The search space is then the other five genes.

Invalid designs have NaN objectives; NaN would poison non-dominated sorting and crowding, so
their objectives are replaced by fixed per-design values worse than any working fin (each
objective's ``fallback``: no speed, no efficiency, 1 W, cost of transport 10): fixed rather than "worst in the batch" so the result of a design never
depends on which other designs share its batch. They are infeasible anyway, and pymoo ranks
infeasible designs by constraint violation alone.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pymoo.core.problem import Problem
from pymoo.core.repair import Repair

from fin_designer.checks import largest_height_m
from fin_designer.design import GENE_LOWER, GENE_NAMES, GENE_UPPER, N_GENES, gene_index
from fin_designer.errors import InputError
from fin_designer.evaluation import Evaluation
from fin_designer.optimize.objectives import (DEFAULT_OBJECTIVES, OBJECTIVES, Objective, _check_objectives,  # noqa: F401
                                              hypervolume_unit, objectives_of, parse_objectives)
from fin_designer.optimize.robust import MAX_ROBUST_SAMPLES
from fin_designer.schema import Section, count, load, quantity
from fin_designer.stiffness import MAX_GRADED_SEGMENTS, ContinuousModulus, stiffness_for

_L, _D, _E, _Z = (gene_index(n) for n in ("length_m", "height_m", "modulus_Pa", "damping_ratio"))


@dataclass(frozen=True)
class ProblemSpec:
    """Bounds (SI, shape (6,)), power limit (W, ``None`` = no power constraint) and objectives.

    The power limit has no number of its own: it is the robot profile's ``max_power_W``
    (:meth:`for_robot`, what a study uses) or given explicitly; the bare default is no limit."""

    lower: tuple[float, ...] = tuple(GENE_LOWER.tolist())
    upper: tuple[float, ...] = tuple(GENE_UPPER.tolist())
    max_power_W: float | None = None
    objectives: tuple[str, ...] = DEFAULT_OBJECTIVES
    damping_table: tuple[tuple[float, float], ...] | None = None
    servo_envelope: bool = False
    max_speed_change: float | None = None
    max_joint_angle_rad: float | None = None
    robust_samples: int = 0
    robust_tolerances: dict | None = field(default=None, hash=False)
    cores: tuple[tuple[int, float, float | None], ...] | None = None
    graded_segments: int = 0
    planform_segments: int = 0  #: N >= 2: a tapered planform over N segments (stiffness.TaperedPlanform); 0: rectangle

    def __post_init__(self):
        lo, hi = np.asarray(self.lower, float), np.asarray(self.upper, float)
        if lo.shape != (N_GENES,) or hi.shape != (N_GENES,):
            raise InputError(f"bounds must have {N_GENES} entries, one per gene {GENE_NAMES}")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
            raise InputError("a lower bound is not finite or not below its upper bound; fix the bounds")
        object.__setattr__(self, "lower", tuple(lo.tolist()))
        object.__setattr__(self, "upper", tuple(hi.tolist()))
        if self.max_power_W is not None and not (np.isfinite(self.max_power_W) and self.max_power_W > 0):
            raise InputError(f"max power {self.max_power_W} is not a positive number of watts; give one")
        if self.damping_table is not None:
            table = np.asarray(self.damping_table, dtype=float)
            if table.ndim != 2 or table.shape[1] != 2 or len(table) < 1 or not np.all(np.isfinite(table)) \
                    or np.any(table <= 0) or np.any(np.diff(table[:, 0]) <= 0):
                raise InputError("damping_table is not (modulus_Pa, damping_ratio) pairs, positive, "
                                 "in increasing modulus")
            object.__setattr__(self, "damping_table", tuple(map(tuple, table.tolist())))
        if self.cores is not None:
            object.__setattr__(self, "cores", _check_cores(self.cores))
        stiffness_for(self.cores, self.graded_segments, None, self.planform_segments)  # InputError on a bad combination
        object.__setattr__(self, "graded_segments", int(self.graded_segments))
        object.__setattr__(self, "planform_segments", int(self.planform_segments))
        if self.max_speed_change is not None and not (np.isfinite(self.max_speed_change) and self.max_speed_change > 0):
            raise InputError(f"max_speed_change {self.max_speed_change} is not a positive fraction; give e.g. 0.05")
        if self.max_joint_angle_rad is not None and not (np.isfinite(self.max_joint_angle_rad)
                                                         and 0 < self.max_joint_angle_rad < np.pi):
            raise InputError(f"the joint-angle margin {self.max_joint_angle_rad} rad is outside (0, pi); give e.g. 1.2")
        object.__setattr__(self, "objectives", tuple(self.objectives))
        _check_objectives(self.objectives)
        if self.robust_samples:
            from fin_designer.optimize.robust import check_robust

            check_robust(self.robust_samples, self.objectives)
            if not isinstance(self.robust_tolerances, dict):
                raise InputError("a robust study needs its tolerances (robust_tolerances)")
            object.__setattr__(self, "robust_samples", int(self.robust_samples))

    @classmethod
    def with_modulus_bounds(cls, modulus_bounds_Pa=None, *, damping_bounds=None, **kw) -> ProblemSpec:
        """Table I bounds with E bounded by ``(low_Pa, high_Pa)`` (e.g. a calibration's printable
        range) and the damping gene by ``damping_bounds``; with a ``damping_table`` the damping
        column spans the table's values (it is derived, not searched)."""
        lo, hi = GENE_LOWER.copy(), GENE_UPPER.copy()
        if modulus_bounds_Pa is not None:
            e_lo, e_hi = (float(v) for v in modulus_bounds_Pa)
            if not 0 < e_lo < e_hi:
                raise InputError(f"modulus bounds must satisfy 0 < low < high, got ({e_lo}, {e_hi}) Pa")
            lo[_E], hi[_E] = e_lo, e_hi
        if damping_bounds is not None:
            lo[_Z], hi[_Z] = (float(v) for v in damping_bounds)
        cores = kw.get("cores")
        if cores is not None:
            cores = _check_cores(cores)
            lo[_E], hi[_E] = cores[0][1], cores[-1][1]
            if lo[_E] == hi[_E]:  # one core: any width keeps the stored bounds sane
                lo[_E], hi[_E] = lo[_E] * (1 - 1e-6), hi[_E] * (1 + 1e-6)
        table = kw.get("damping_table")
        if cores is not None and all(z is not None for _, _, z in cores):
            table = [(e, z) for _, e, z in cores]
        if table is not None:
            zetas = [float(z) for _, z in table]
            lo[_Z], hi[_Z] = min(zetas), max(zetas)
            if not lo[_Z] < hi[_Z]:  # one damping for every core: any width keeps pymoo's operators sane
                lo[_Z], hi[_Z] = lo[_Z] * (1 - 1e-6), hi[_Z] * (1 + 1e-6)
        return cls(tuple(lo.tolist()), tuple(hi.tolist()), **kw)

    @classmethod
    def for_robot(cls, robot, modulus_bounds_Pa=None, **kw) -> ProblemSpec:
        """:meth:`with_modulus_bounds` with the power limit of ``robot`` (a RobotProfile) unless
        ``max_power_W`` is given (``None`` given: no power constraint)."""
        kw.setdefault("max_power_W", robot.max_power_W)
        kw.setdefault("servo_envelope", robot.servo_envelope_constraint)
        return cls.with_modulus_bounds(modulus_bounds_Pa, **kw)

    @property
    def constraint_names(self) -> tuple[str, ...]:
        names = ["geometry"] + (["power"] if self.max_power_W is not None else []) + ["validity"]
        if self.servo_envelope:
            names.append("servo")
        if self.max_speed_change is not None:
            names.append("settled")
        if self.max_joint_angle_rad is not None:
            names.append("margin")
        if self.robust_samples:
            names.append("robust")
        return tuple(names)

    @property
    def damping_derived(self) -> bool:
        """True when the damping ratio follows from the modulus (a damping calibration)."""
        return self.damping_table is not None or (self.cores is not None and self.cores[0][2] is not None)

    @functools.cached_property
    def stiffness(self) -> ContinuousModulus:
        """How this study searches the stiffness (:mod:`fin_designer.stiffness`)."""
        return stiffness_for(self.cores, self.graded_segments, self.damping_table, self.planform_segments)

    @property
    def printable(self) -> bool:
        """True when the stiffness variable is a printable core (see the module doc)."""
        return self.cores is not None

    def as_dict(self) -> dict:
        return {"lower": list(self.lower), "upper": list(self.upper), "max_power_W": self.max_power_W,
                "objectives": list(self.objectives),
                "damping_table": None if self.damping_table is None else [list(r) for r in self.damping_table],
                "servo_envelope": self.servo_envelope, "max_speed_change": self.max_speed_change,
                **({"max_joint_angle_rad": self.max_joint_angle_rad} if self.max_joint_angle_rad is not None else {}),
                **({"robust_samples": self.robust_samples, "robust_tolerances": self.robust_tolerances}
                   if self.robust_samples else {}),
                **self.stiffness.settings()}

    @classmethod
    def from_dict(cls, d: dict, where: str = "the study settings") -> ProblemSpec:
        """Inverse of :meth:`as_dict`, read through :class:`ProblemRecord` (keys added after the
        first studies take their defaults; an unknown key, a wrong type or an implausible number is
        one :class:`~fin_designer.errors.DataFileError` on ``where``, naming it as ``[problem] key``)."""
        r = load(where, {"problem": d}, _ProblemInSettings).problem
        return cls(tuple(r.lower), tuple(r.upper), r.max_power_W, tuple(r.objectives),
                   None if r.damping_table is None else tuple(map(tuple, r.damping_table)), r.servo_envelope,
                   r.max_speed_change, r.max_joint_angle_rad, r.robust_samples, r.robust_tolerances,
                   None if r.cores is None else tuple(_core_row(c) for c in r.cores), r.graded_segments,
                   r.planform_segments)


class StoredCore(Section):
    """One printable core as a study stores it (``settings.problem.cores``)."""

    layers: count(ge=1, le=10_000)
    modulus_Pa: quantity("Pa", ge=1e3, le=1e12)
    damping_ratio: quantity("", ge=1e-6, le=10.0) | None


class ProblemRecord(Section, kw_only=True):
    """``settings.problem`` in a study's meta table (:mod:`fin_designer.schema`): what
    :meth:`ProblemSpec.as_dict` writes. Keys added since the first stores (servo_envelope ...
    cores) have defaults, so @2 and @3 stores read; older stores hold a core as a
    ``[layers, modulus_Pa, damping_ratio]`` list. The finer checks (bounds below their upper
    bounds, increasing cores, known objectives) stay in :class:`ProblemSpec`, shared with flags."""

    lower: list[float]
    upper: list[float]
    max_power_W: quantity("W", ge=1e-12, le=1e4) | None  # 1 pW: "nothing feasible" in tests
    objectives: list[str]
    damping_table: list[list[float]] | None = None
    servo_envelope: bool = False
    max_speed_change: quantity("", ge=1e-6, le=10.0) | None = None
    max_joint_angle_rad: quantity("rad", ge=1e-3, lt=math.pi) | None = None
    robust_samples: count(ge=0, le=MAX_ROBUST_SAMPLES) = 0
    robust_tolerances: dict[str, Any] | None = None
    cores: list[StoredCore | list[float | None]] | None = None
    graded_segments: count(ge=0, le=MAX_GRADED_SEGMENTS) = 0
    planform: Literal["rectangle", "taper"] = "rectangle"
    planform_segments: count(ge=0, le=MAX_GRADED_SEGMENTS) = 0


class _ProblemInSettings(Section):
    problem: ProblemRecord


def _core_row(c) -> tuple:
    """One stored core, ``{"layers", "modulus_Pa", "damping_ratio"}`` (or a (layers, E, zeta) row)."""
    if isinstance(c, StoredCore):
        return c.layers, c.modulus_Pa, c.damping_ratio
    if len(c) != 3:
        raise InputError(f"a stored core must be [layers, modulus_Pa, damping_ratio], got {c!r}")
    return tuple(c)


def _check_cores(cores) -> tuple[tuple[int, float, float | None], ...]:
    """``cores`` as (layers int, modulus_Pa float, damping ratio float or None), checked: at least
    one, increasing layers and moduli, positive; all zeta given or none."""
    try:
        rows = tuple((int(n), float(e), None if z is None else float(z)) for n, e, z in cores)
    except (TypeError, ValueError):
        raise InputError("cores are not (layers, modulus_Pa, damping_ratio or None) rows; give one row per core") from None
    if not rows or any(n < 1 or not (np.isfinite(e) and e > 0) for n, e, _ in rows) \
            or any(a[0] >= b[0] or a[1] >= b[1] for a, b in zip(rows, rows[1:])):
        raise InputError("cores are not positive, in increasing layers and increasing modulus; sort and fix them")
    zetas = [z for _, _, z in rows]
    if any(z is None for z in zetas) and not all(z is None for z in zetas):
        raise InputError("cores must give a damping ratio for every core or for none")
    if any(z is not None and not (np.isfinite(z) and z > 0) for z in zetas):
        raise InputError("a core's damping ratio is not positive; give a ratio > 0 or none")
    return rows


def objectives_and_constraints(spec: ProblemSpec, genes: np.ndarray, ev: Evaluation) -> tuple[np.ndarray, np.ndarray]:
    """pymoo's ``F`` (n, n_obj) and ``G`` (n, n_constr) for evaluated designs; see the module doc."""
    genes = np.asarray(genes, dtype=float)
    finite = np.ones(len(ev), dtype=bool)
    objectives = objectives_of(spec.objectives)
    for o in objectives:
        finite &= np.isfinite(getattr(ev, o.field))
    ok = finite & (ev.violation <= 0)
    F = np.empty((len(ev), len(objectives)))
    for j, o in enumerate(objectives):
        F[:, j] = np.where(ok, o.sign * getattr(ev, o.field), o.sign * o.fallback)
    columns = [3.0 * largest_height_m(genes, spec.stiffness.layout) / genes[:, _L] - 1.0]
    if spec.max_power_W is not None:
        ratio = ev.power_W / spec.max_power_W - 1.0
        # Unknown power: leave it to the validity constraint rather than invent a number.
        columns.append(np.where(np.isfinite(ratio), ratio, 0.0))
    # An evaluator that reports a design as valid but gives no number still made it unusable.
    columns.append(np.where(finite, ev.violation, np.maximum(ev.violation, 1.0)))
    if spec.servo_envelope:
        use = ev.servo_envelope_use - 1.0
        columns.append(np.where(np.isfinite(use), use, 0.0))
    if spec.max_speed_change is not None:
        change = np.abs(ev.window_speed_change) / spec.max_speed_change - 1.0
        columns.append(np.where(np.isfinite(change), change, 0.0))
    if spec.max_joint_angle_rad is not None:
        from fin_designer.optimize.margin import margin_column

        columns.append(margin_column(ev.max_joint_angle_rad, spec.max_joint_angle_rad))
    if spec.robust_samples:
        columns.append(np.zeros(len(ev)))  # the invalid fraction of the samples: optimize.robust.apply_robust
    return F, np.column_stack(columns)


class CoreRounding(Repair):
    """pymoo repair: the core variable of a printable-cores problem rounded to a whole core, and
    with calibrated damping the damping variable set to that core's, so pymoo's variables and the
    stored genes map onto each other exactly (`stiffness.to_variables`; a resume rebuilds
    the population from the store). A no-op for other problems, so the studies before the
    printable cores evolve as before."""

    def _do(self, problem, X, **kwargs):
        spec = getattr(problem, "spec", None)
        return X if spec is None else spec.stiffness.repair(X)


class FinProblem(Problem):
    """pymoo adapter: ``_evaluate`` sends the whole population to ``evaluate`` (genes -> Evaluation)."""

    def __init__(self, spec: ProblemSpec, evaluate: Callable[[np.ndarray], Evaluation]):
        xl, xu = spec.stiffness.variable_bounds(spec.lower, spec.upper)
        super().__init__(n_var=spec.stiffness.n_var, n_obj=len(spec.objectives), n_ieq_constr=len(spec.constraint_names),
                         xl=xl, xu=xu)
        self.spec = spec
        self._evaluate_genes = evaluate

    def _evaluate(self, x, out, *args, **kwargs):
        genes = self.spec.stiffness.to_genes(x)
        ev = self._evaluate_genes(genes)
        out["F"], out["G"] = objectives_and_constraints(self.spec, genes, ev)
