"""The registered objectives: the one table every stage reads (problem, store, front, select,
figures, report, CLI). Light to import (no pymoo), so the CLI can build its help from it;
:mod:`fin_designer.optimize.problem` re-exports it.

An objective is a metric the evaluator returns (:data:`fin_designer.simulate.evaluate.METRIC_NAMES`),
maximised or minimised; its display name, unit and scale are the metric's
(:data:`fin_designer.simulate.evaluate.METRIC_DISPLAY`). To add one: a metric, then one line in
:data:`OBJECTIVES`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fin_designer.errors import InputError
from fin_designer.simulate.evaluate import METRIC_DISPLAY, metric_label


@dataclass(frozen=True)
class Objective:
    """One registered objective: the evaluator ``field`` it reads (SI), its ``sense`` ("max" or
    "min"), the ``fallback`` value (SI) an invalid design gets, also the hypervolume's reference
    (worse than any working fin), and how it is shown (``display``, ``unit``,
    ``scale`` from SI; from :data:`fin_designer.simulate.evaluate.METRIC_DISPLAY`)."""

    name: str
    field: str
    sense: str
    fallback: float
    si_unit: str  # of ``field``: "" when dimensionless

    @property
    def sign(self) -> float:
        """Factor applied so pymoo minimises: -1 for a maximised objective, +1 for a minimised one."""
        return -1.0 if self.sense == "max" else 1.0

    @property
    def display(self) -> str:
        return METRIC_DISPLAY[self.field][0]

    @property
    def scale(self) -> float:
        return METRIC_DISPLAY[self.field][1]

    @property
    def unit(self) -> str:
        return METRIC_DISPLAY[self.field][2]

    @property
    def label(self) -> str:
        """Axis label, e.g. ``speed (cm/s)``."""
        return metric_label(self.field)


#: Fallbacks: no speed, no efficiency, 1 W, a cost of transport of 10 (ten times
#: the weight lifted at the swimming speed; slower, costlier fins do not count in the hypervolume).
OBJECTIVES: dict[str, Objective] = {o.name: o for o in (
    Objective("speed", "speed_m_s", "max", 0.0, "m/s"),
    Objective("efficiency", "efficiency", "max", 0.0, ""),
    Objective("power", "power_W", "min", 1.0, "W"),
    Objective("cost_of_transport", "cost_of_transport", "min", 10.0, ""),
)}
DEFAULT_OBJECTIVES: tuple[str, ...] = ("speed", "efficiency")


def objectives_of(names) -> tuple[Objective, ...]:
    """The registered :class:`Objective` of each name, in order."""
    return tuple(OBJECTIVES[n] for n in names)


def hypervolume_unit(names) -> str:
    """The SI unit of a hypervolume over objectives ``names``: the product of their units
    ("m/s" for speed x efficiency; "1" when every objective is dimensionless)."""
    units = [OBJECTIVES[n].si_unit for n in names if OBJECTIVES[n].si_unit]
    return " ".join(units) if units else "1"


def parse_objectives(text: str) -> tuple[str, ...]:
    """``"speed,cost_of_transport"`` -> a checked tuple of registered names (one clear error)."""
    names = tuple(t.strip() for t in str(text).split(",") if t.strip())
    _check_objectives(names)
    return names


def _check_objectives(names) -> None:
    unknown = [o for o in names if o not in OBJECTIVES]
    if unknown or len(names) < 2 or len(set(names)) != len(names):
        what = f"unknown objective(s) {', '.join(unknown)}" if unknown else f"objectives {', '.join(names) or '(none)'}"
        raise InputError(f"{what}: give two or more distinct names of {', '.join(OBJECTIVES)}, "
                         "e.g. speed,efficiency")
