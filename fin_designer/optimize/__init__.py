"""The design study: NSGA-II over the fin genome (docs/study.md), stored, resumable, distributed.

Public entry points (import the submodules lazily in CLIs: pymoo is not light):

* :func:`fin_designer.optimize.runner.run_study` -> :class:`~fin_designer.optimize.runner.StudyInfo`
* :func:`fin_designer.optimize.front.combined_front` -> :class:`~fin_designer.optimize.front.Front`
* :func:`fin_designer.optimize.front.write_front_outputs`
* :func:`fin_designer.optimize.select.select_solutions` -> :class:`fin_designer.optimize.solutions.SolutionSet`
"""

from __future__ import annotations

__all__ = ["run_study", "combined_front", "write_front_outputs", "select_solutions"]


#: The submodule of each entry point, imported on first use.
_MODULE = {"run_study": "runner", "combined_front": "front", "write_front_outputs": "front", "select_solutions": "select"}


def __getattr__(name):
    if name not in _MODULE:
        raise AttributeError(name)
    import importlib

    return getattr(importlib.import_module(f"fin_designer.optimize.{_MODULE[name]}"), name)
