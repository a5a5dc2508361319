"""What the optimiser asks of an evaluator, and how a batch of designs is evaluated anywhere.

An *evaluator* is a function ``f(genes, robot) -> result`` with ``genes`` of shape (n, 6), SI, in
:data:`fin_designer.design.GENE_NAMES` order. ``result`` is an object or a mapping with float
arrays of shape (n,): ``speed_m_s``, ``efficiency``, ``power_W`` and ``violation`` (>= 0, 0 iff the
design is valid), NaN where a design is invalid; optional :data:`EXTRA_FIELDS` (NaN when left
out, except ``cost_of_transport``, which :func:`evaluate_batch` derives from power, speed and the
robot's body mass). The real study
uses ``fin_designer.simulate:swim_batch`` (signature ``(genes, robot=None, settings=None)``).

A batch may swim each row on its own robot (tolerance samples): ``robot`` is then a
:class:`fin_designer.robot.RobotRows`. An evaluator that says it takes one (``f.robot_rows =
True``, as ``swim_batch``) gets it in one call; any other is called once per robot of the table
(:func:`evaluate_with`), so every evaluator works with it.

Evaluators are named by a dotted path ``"package.module:function"`` so worker processes and Dask
workers can import them: a path pickles where a closure would not, and it is recorded in the
study so a resumed run evaluates with the same function.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable
from dataclasses import make_dataclass

import numpy as np

from fin_designer.design import check_genes
from fin_designer.errors import StudyError
from fin_designer.robot import RobotProfile, RobotRows, load_robot

DEFAULT_EVALUATOR = "fin_designer.simulate:swim_batch"
REQUIRED_FIELDS = ("speed_m_s", "efficiency", "power_W", "violation")
EXTRA_FIELDS = ("effective_power_W", "froude_efficiency", "fin_power_W", "wake_power_W",
                "shaft_power_positive_W", "shaft_power_signed_W", "peak_torque_N_m", "peak_shaft_speed_rad_s",
                "window_speed_change", "cost_of_transport", "servo_envelope_use", "thrust_N", "heading_drift_rad",
                "max_joint_angle_rad")
FIELDS = REQUIRED_FIELDS + EXTRA_FIELDS


def evaluator_path(evaluate: str | Callable | None) -> str:
    """The dotted path ``module:qualname`` of an evaluator (a path is returned unchanged)."""
    if evaluate is None:
        return DEFAULT_EVALUATOR
    if isinstance(evaluate, str):
        if ":" not in evaluate:
            raise StudyError(f"evaluator {evaluate!r} must look like 'package.module:function'")
        return evaluate
    module = getattr(evaluate, "__module__", None)
    name = getattr(evaluate, "__qualname__", "")
    if not module or "<" in name:
        raise StudyError("the evaluator is not a module-level function (lambdas and closures cannot "
                         "be sent to workers or recorded); define it in a module")
    return f"{module}:{name}"


def resolve(path: str) -> Callable:
    """Import the evaluator named by ``path`` (``package.module:function``)."""
    module_name, _, attr = path.partition(":")
    try:
        obj = importlib.import_module(module_name)
    except ImportError as exc:
        raise StudyError(f"cannot import evaluator module {module_name!r} ({exc}); install it or fix the path") from None
    for part in attr.split("."):
        obj = getattr(obj, part, None)
        if obj is None:
            raise StudyError(f"module {module_name!r} has no {attr!r}; fix the evaluator path")
    return obj


class _EvaluationMethods:
    def __len__(self) -> int:
        return len(self.speed_m_s)

    @property
    def valid(self) -> np.ndarray:
        """Designs the evaluator accepted: zero violation and finite speed and efficiency."""
        return (self.violation <= 0) & np.isfinite(self.speed_m_s) & np.isfinite(self.efficiency)

    def as_dict(self) -> dict[str, np.ndarray]:
        return {f: getattr(self, f) for f in FIELDS}

    def take(self, index) -> Evaluation:
        return Evaluation(**{f: v[index] for f, v in self.as_dict().items()})

    @staticmethod
    def concat(parts: list[Evaluation]) -> Evaluation:
        return Evaluation(**{f: np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS})


Evaluation = make_dataclass("Evaluation", [(f, np.ndarray) for f in FIELDS], bases=(_EvaluationMethods,),
                            frozen=True, namespace={"__module__": __name__})
Evaluation.__doc__ = ("Per-design results of one batch: a frozen dataclass, one float array of shape (n,) per name of "
                      "FIELDS, in that order (the one declaration of its fields); NaN = unknown.")


def to_evaluation(result, n: int) -> Evaluation:
    """Check an evaluator's result (object or mapping) and copy it into an :class:`Evaluation`."""
    values = {}
    for name in FIELDS:
        raw = _returned(result, name)
        if raw is None:
            if name in REQUIRED_FIELDS:
                raise StudyError(f"the evaluator returned no {name!r}; it must return {', '.join(REQUIRED_FIELDS)}")
            raw = np.full(n, np.nan)
        arr = np.array(raw, dtype=float).reshape(-1)
        if arr.shape != (n,):
            raise StudyError(f"the evaluator returned {name} of shape {arr.shape} for {n} designs; fix the evaluator")
        values[name] = arr
    # Unknown violation on a non-finite row must still make the design infeasible.
    bad = ~np.isfinite(values["violation"])
    values["violation"][bad] = 1.0
    if np.any(values["violation"] < 0):
        raise StudyError("the evaluator returned a negative violation; return violations >= 0 (0: feasible)")
    return Evaluation(**values)


def _limit_threads() -> None:
    """One numba/BLAS thread per worker: several processes share the cores already.

    Before numba is imported (a fresh worker process) the environment says so; once numba is
    loaded its environment variable must never change again (numba re-reads it at every compile
    and refuses a value different from its running pool's), so only the calling thread's thread
    count is lowered (``numba.set_num_threads`` is per thread: right for Dask's thread workers).
    """
    numba = sys.modules.get("numba")
    if numba is None:
        os.environ["NUMBA_NUM_THREADS"] = "1"
        os.environ.setdefault("OMP_NUM_THREADS", "1")
    else:
        numba.set_num_threads(1)


def evaluate_batch(path: str, robot: RobotProfile | RobotRows | None, genes: np.ndarray,
                   single_thread: bool = False) -> Evaluation:
    """Evaluate one batch of designs with the evaluator at ``path`` (runs in any process)."""
    if single_thread:
        _limit_threads()
    return evaluate_with(resolve(path), robot, genes)


def evaluate_with(fn: Callable, robot: RobotProfile | RobotRows | None, genes: np.ndarray) -> Evaluation:
    """``fn(genes, robot)`` as an :class:`Evaluation`, the cost of transport derived when ``fn``
    leaves it out. A :class:`RobotRows` goes to ``fn`` whole when ``fn.robot_rows``, else one
    call per robot of the table (its rows), the results put back in row order."""
    known = robot if robot is not None else load_robot()
    genes = check_genes(genes, known.n_segments)
    if isinstance(robot, RobotRows):
        if len(robot) != len(genes):
            raise StudyError(f"internal: {len(robot)} robot rows for {len(genes)} designs")
        if not getattr(fn, "robot_rows", False):
            out = {f: np.empty(len(genes)) for f in FIELDS}
            for rob, rows in robot.groups():
                ev = evaluate_with(fn, rob, genes[rows])
                for f in FIELDS:
                    out[f][rows] = getattr(ev, f)
            return Evaluation(**out)
    result = fn(genes, robot)
    ev = to_evaluation(result, len(genes))
    if _returned(result, "cost_of_transport") is None:
        # An evaluator that knows speed and power but not the robot's mass: derive it here.
        from fin_designer.simulate.evaluate import cost_of_transport

        mass = known.column("body_mass_kg") if isinstance(known, RobotRows) else known.body_mass_kg
        cot = cost_of_transport(ev.power_W, ev.speed_m_s, mass)
        ev = Evaluation(**{**ev.as_dict(), "cost_of_transport": np.where(ev.valid, cot, np.nan)})
    return ev


def batch_robots(robot: RobotProfile | RobotRows | None, batches: list[np.ndarray]) -> list:
    """The robot of each of ``batches`` (consecutive rows of one batch): ``robot`` itself, or a
    :class:`RobotRows`' rows of each (what the executors send with each batch)."""
    if not isinstance(robot, RobotRows):
        return [robot] * len(batches)
    out, lo = [], 0
    for b in batches:
        out.append(robot.take(slice(lo, lo + len(b))))
        lo += len(b)
    if lo != len(robot):
        raise StudyError(f"internal: {len(robot)} robot rows for {lo} designs")
    return out


def _returned(result, name: str):
    """Field ``name`` of an evaluator's result (an object or a mapping), ``None`` when it has none."""
    return result.get(name) if isinstance(result, dict) else getattr(result, name, None)
