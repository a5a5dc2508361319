"""The design study: NSGA-II over the fin genome (docs/study.md), stored, resumable, distributed.

Public entry points (import the submodules lazily in CLIs: pymoo is not light):

* :func:`fin_designer.optimize.runner.run_study` -> :class:`~fin_designer.optimize.runner.StudyInfo`
* :func:`fin_designer.optimize.front.combined_front` -> :class:`~fin_designer.optimize.front.Front`
* :func:`fin_designer.optimize.front.write_front_outputs`
* :func:`fin_designer.optimize.select.select_solutions` -> :class:`fin_designer.optimize.solutions.SolutionSet`
"""

from __future__ import annotations

__all__ = ["run_study", "combined_front", "write_front_outputs", "select_solutions"]


def __getattr__(name):
    if name == "run_study":
        from fin_designer.optimize.runner import run_study
        return run_study
    if name in ("combined_front", "write_front_outputs"):
        from fin_designer.optimize import front
        return getattr(front, name)
    if name == "select_solutions":
        from fin_designer.optimize.select import select_solutions
        return select_solutions
    raise AttributeError(name)
