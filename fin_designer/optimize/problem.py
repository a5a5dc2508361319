"""The design problem of docs/study.md ("The problem", which states it in full) as one vectorised pymoo ``Problem``.

Variables: the SI genes (:data:`fin_designer.design.GENE_NAMES`), box-bounded by Table I; how the
stiffness is searched (a continuous modulus, a printable core's index rounded by
:class:`CoreRounding`, graded cores) is the study's strategy (:mod:`fin_designer.stiffness`,
:attr:`ProblemSpec.stiffness`), which maps pymoo's variables to the evaluated and stored genes and
back exactly (so a resume rebuilds pymoo's population from the stored genes).
Objectives: two or more of :data:`OBJECTIVES`; pymoo minimises, so ``F = sign * value``.
Constraints, g <= 0, each dimensionless because pymoo's constraint violation is their sum
(:attr:`ProblemSpec.constraint_names`, in this order): geometry (paper Eq. 3) ``3 d / L - 1``;
power (Eq. 4) ``P / MAX_POWER - 1`` (none without a limit); validity, the simulator's graded
violation; servo ``envelope use - 1``; settled ``|window speed change| / limit - 1``; margin
``largest joint angle / limit - 1`` (:mod:`fin_designer.optimize.margin`); robust, the invalid
fraction of the tolerance samples (filled in by :mod:`fin_designer.optimize.robust`).

Invalid designs have NaN objectives, which would poison non-dominated sorting and crowding, so
they get each objective's fixed ``fallback`` (worse than any working fin): fixed rather than
"worst in the batch" so the result of a design never depends on which designs share its batch.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable
from typing import Any, Literal

import msgspec
import numpy as np
from pymoo.core.problem import Problem
from pymoo.core.repair import Repair

from fin_designer.checks import largest_height_m
from fin_designer.design import GENE_LOWER, GENE_NAMES, GENE_UPPER, N_GENES, gene_index
from fin_designer.errors import InputError, require
from fin_designer.evaluation import Evaluation
from fin_designer.optimize.objectives import (DEFAULT_OBJECTIVES, OBJECTIVES, Objective, _check_objectives,  # noqa: F401
                                              hypervolume_unit, objectives_of, parse_objectives)
from fin_designer.optimize.robust import MAX_ROBUST_SAMPLES, STATISTICS
from fin_designer.schema import Model, Section, count, load, quantity
from fin_designer.stiffness import MAX_GRADED_SEGMENTS, ContinuousModulus, stiffness_for

_L, _E, _Z = (gene_index(n) for n in ("length_m", "modulus_Pa", "damping_ratio"))


#: A stored core's keys (``settings.problem.cores``: one table per core; older stores: a list).
CORE_KEYS = ("layers", "modulus_Pa", "damping_ratio")
#: The ``settings.problem`` keys every store holds; the later ones are written only when set.
_ALWAYS_STORED = ("lower", "upper", "max_power_W", "objectives", "damping_table", "servo_envelope", "max_speed_change")


class ProblemSpec(Model, frozen=True, kw_only=True, dict=True):
    """Bounds (SI, one per gene), power limit (W, ``None`` = no power constraint) and objectives:
    the runtime model and ``settings.problem`` of a study's meta table at once (:mod:`fin_designer.schema`;
    keys added since the first stores have defaults, so @2..@6 stores read).

    The power limit has no number of its own: it is the robot profile's ``max_power_W``
    (:meth:`for_robot`, what a study uses) or given explicitly; the bare default is no limit.
    ``cores``: (layers, modulus_Pa, damping_ratio or None) per printable core, thinnest first."""

    __owner__ = "[problem]"

    lower: tuple[float, ...] = tuple(GENE_LOWER.tolist())
    upper: tuple[float, ...] = tuple(GENE_UPPER.tolist())
    max_power_W: quantity("W", ge=1e-12, le=1e4) | None = None  # 1 pW: "nothing feasible" in tests
    objectives: tuple[str, ...] = DEFAULT_OBJECTIVES
    damping_table: tuple[tuple[float, float], ...] | None = None  #: (modulus_Pa, damping_ratio) per core
    servo_envelope: bool = False
    max_speed_change: quantity("", ge=1e-6, le=10.0) | None = None
    max_joint_angle_rad: quantity("rad", ge=1e-3, lt=math.pi) | None = None
    robust_samples: count(ge=0, le=MAX_ROBUST_SAMPLES) = 0
    robust_tolerances: dict[str, Any] | None = None
    cores: tuple[tuple[count(ge=1, le=10_000), quantity("Pa", ge=1e3, le=1e12),
                       quantity("", ge=1e-6, le=10.0) | None], ...] | None = None
    graded_segments: count(ge=0, le=MAX_GRADED_SEGMENTS) = 0
    planform: Literal["rectangle", "taper"] = "rectangle"  #: follows planform_segments (stored for readers)
    planform_segments: count(ge=0, le=MAX_GRADED_SEGMENTS) = 0  #: N >= 2: a tapered planform; 0: rectangle

    def __post_init__(self):
        msgspec.structs.force_setattr(self, "robust_samples", integral(self.robust_samples))
        if isinstance(self.cores, (tuple, list)):  # a library caller's 10.0 layers
            msgspec.structs.force_setattr(self, "cores", tuple((integral(c[0]), *c[1:]) if isinstance(c, (tuple, list))
                                                               and c else c for c in self.cores))
        super().__post_init__()

    def check(self):
        if self.cores is not None:
            rows = self.cores
            require(len(rows) >= 1 and all(a[0] < b[0] and a[1] < b[1] for a, b in zip(rows, rows[1:])), "cores",
                    "in increasing layers and increasing modulus", rows, "sort and fix them")
            require(len({z is None for _, _, z in rows}) == 1, "cores", "all with a damping ratio or all without", rows)
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
        require(lo.shape == hi.shape == (N_GENES,), "the bounds", f"{N_GENES} numbers, one per gene {GENE_NAMES}",
                (len(lo), len(hi)))
        require(bool(np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)), "each lower bound",
                "finite and below its upper bound", self.lower, "fix the bounds")
        if self.damping_table is not None:
            table = np.asarray(self.damping_table)
            require(len(table) >= 1 and bool(np.all(np.isfinite(table)) and np.all(table > 0)
                                             and np.all(np.diff(table[:, 0]) > 0)),
                    "damping_table", "positive (modulus_Pa, damping_ratio) pairs in increasing modulus", self.damping_table)
        stiffness_for(self.cores, self.graded_segments, None, self.planform_segments)  # InputError on a bad combination
        msgspec.structs.force_setattr(self, "planform", "taper" if self.planform_segments else "rectangle")
        _check_objectives(self.objectives)
        if self.robust_samples:
            if set(self.objectives) - set(STATISTICS):
                raise InputError(f"--robust optimises {', '.join(f'{k} as its {v}' for k, v in STATISTICS.items())}; "
                                 f"use --objectives speed,efficiency with it")
            require(isinstance(self.robust_tolerances, dict), "a robust study", "given its tolerances (robust_tolerances)",
                    self.robust_tolerances)

    @classmethod
    def with_modulus_bounds(cls, modulus_bounds_Pa=None, *, damping_bounds=None, **kw) -> ProblemSpec:
        """Table I bounds with E bounded by ``(low_Pa, high_Pa)`` (e.g. a calibration's printable
        range) and the damping gene by ``damping_bounds``; with a ``damping_table`` the damping
        column spans the table's values (it is derived, not searched)."""
        lo, hi = GENE_LOWER.copy(), GENE_UPPER.copy()
        if modulus_bounds_Pa is not None:
            e_lo, e_hi = (float(v) for v in modulus_bounds_Pa)
            require(0 < e_lo < e_hi, "the modulus bounds", "0 < low < high (Pa)", (e_lo, e_hi))
            lo[_E], hi[_E] = e_lo, e_hi
        if damping_bounds is not None:
            lo[_Z], hi[_Z] = (float(v) for v in damping_bounds)
        cores = kw.get("cores")
        if cores:  # checked by the model below
            lo[_E], hi[_E] = float(cores[0][1]), float(cores[-1][1])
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
        return cls(lower=tuple(lo.tolist()), upper=tuple(hi.tolist()), **kw)

    @classmethod
    def for_robot(cls, robot, modulus_bounds_Pa=None, **kw) -> ProblemSpec:
        """:meth:`with_modulus_bounds` with the power limit of ``robot`` (a RobotProfile) unless
        ``max_power_W`` is given (``None`` given: no power constraint)."""
        kw.setdefault("max_power_W", robot.max_power_W)
        kw.setdefault("servo_envelope", robot.servo_envelope_constraint)
        return cls.with_modulus_bounds(modulus_bounds_Pa, **kw)

    @property
    def constraint_names(self) -> tuple[str, ...]:
        used = {"geometry": True, "power": self.max_power_W is not None, "validity": True,
                "servo": self.servo_envelope, "settled": self.max_speed_change is not None,
                "margin": self.max_joint_angle_rad is not None, "robust": bool(self.robust_samples)}
        return tuple(name for name, on in used.items() if on)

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
        """``settings.problem`` as a store holds it: the keys of the first stores always, each later
        one only when set, a core as a table of :data:`CORE_KEYS`."""
        defaults = {f.name: f.default for f in msgspec.structs.fields(self)}
        out = {k: v for k, v in json.loads(json.dumps(msgspec.to_builtins(self))).items()
               if k in _ALWAYS_STORED or getattr(self, k) != defaults[k]}
        if "cores" in out:
            out["cores"] = [dict(zip(CORE_KEYS, c)) for c in out["cores"]]
        return out

    @classmethod
    def from_dict(cls, d: dict, where: str = "the study settings") -> ProblemSpec:
        """Inverse of :meth:`as_dict` (an unknown key, a wrong type or an implausible number is one
        :class:`~fin_designer.errors.DataFileError` on ``where``, naming it as ``[problem] key``)."""
        return load(where, {"problem": with_core_rows(d)}, _ProblemInSettings).problem


def integral(value):
    """A library caller's 8.0 as the whole number it is; anything else as it is, for the schema to judge."""
    return int(value) if isinstance(value, float) and value.is_integer() else value


class _ProblemInSettings(Section):
    problem: ProblemSpec


def with_core_rows(problem):
    """A stored ``settings.problem`` with each core table as its (layers, modulus_Pa, damping_ratio)
    row (older stores hold the rows themselves); anything else as it is, for the schema to refuse."""
    cores = problem.get("cores") if isinstance(problem, dict) else None
    if not isinstance(cores, list):
        return problem
    return {**problem, "cores": [[c[k] for k in CORE_KEYS] if isinstance(c, dict) and set(c) == set(CORE_KEYS) else c
                                 for c in cores]}


def objectives_and_constraints(spec: ProblemSpec, genes: np.ndarray, ev: Evaluation) -> tuple[np.ndarray, np.ndarray]:
    """pymoo's ``F`` (n, n_obj) and ``G`` (n, n_constr) for evaluated designs; see the module doc."""
    genes = np.asarray(genes, dtype=float)
    objectives = objectives_of(spec.objectives)
    values = [getattr(ev, o.field) for o in objectives]
    finite = np.logical_and.reduce([np.isfinite(v) for v in values])
    ok = finite & (ev.violation <= 0)
    F = np.column_stack([np.where(ok, o.sign * v, o.sign * o.fallback) for o, v in zip(objectives, values)])
    # An unknown power, envelope use, speed change or joint angle counts as met: the validity
    # constraint refuses such a design rather than an invented number.
    known = lambda g: np.where(np.isfinite(g), g, 0.0)  # noqa: E731
    columns = {
        "geometry": lambda: 3.0 * largest_height_m(genes, spec.stiffness.layout) / genes[:, _L] - 1.0,
        "power": lambda: known(ev.power_W / spec.max_power_W - 1.0),
        # An evaluator that reports a design as valid but gives no number still made it unusable.
        "validity": lambda: np.where(finite, ev.violation, np.maximum(ev.violation, 1.0)),
        "servo": lambda: known(ev.servo_envelope_use - 1.0),
        "settled": lambda: known(np.abs(ev.window_speed_change) / spec.max_speed_change - 1.0),
        "margin": lambda: known(np.asarray(ev.max_joint_angle_rad, dtype=float) / spec.max_joint_angle_rad - 1.0),
        "robust": lambda: np.zeros(len(ev)),  # the invalid fraction of the samples: optimize.robust.apply_robust
    }
    return F, np.column_stack([columns[name]() for name in spec.constraint_names])


class CoreRounding(Repair):
    """pymoo repair: the core variable of a printable-cores problem rounded to a whole core, and
    with calibrated damping the damping variable set to that core's, so pymoo's variables and the
    stored genes map onto each other exactly (`stiffness.to_variables`; a resume rebuilds
    the population from the store). A no-op for other problems, so the studies before the
    printable cores evolve as before."""

    def _do(self, problem, X, **kwargs):
        return problem.spec.stiffness.repair(X)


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
