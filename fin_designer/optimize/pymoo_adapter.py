"""Every use of pymoo's internals, in one module written for pymoo 0.6.1-0.6.x.

The study runner drives NSGA-II with pymoo's public ask/tell interface, but an exact resume and
the lockstep evaluation need a few things pymoo does not expose publicly. They are all here, so a
pymoo upgrade is checked and fixed in one file:

* :func:`make_nsga2`: pymoo 0.6's ``NSGA2.__init__`` replaces the ``termination`` it is given with
  its default convergence test, which fires after a few hundred generations of a long study; the
  no-op termination is put back after construction (``algorithm.termination``).
* :func:`set_generation_rng`: the generator of one (replicate, generation)
  (``algorithm.random_state``, read by the operators on ``ask``).
* :func:`set_evaluated`: objectives and constraints computed outside pymoo's evaluator are
  marked evaluated on each individual (``Individual.evaluated``), or pymoo would evaluate again.
* :func:`restore`: a resumed algorithm gets its stored survivors and continues as if it had
  run: ``pop``, ``is_initialized``, ``n_iter`` (pymoo counts the initial population as
  iteration 1, so after generation g it is g + 2), ``start_time`` (set by ``_initialize``, which
  a resume skips) and ``_set_optimum()``.

The installed version is checked when this module is imported: outside
:data:`SUPPORTED_PYMOO` the import fails with one line saying which version to install
(``pyproject.toml`` pins the same range).
"""

from __future__ import annotations

import re
import time

import numpy as np
import pymoo

from fin_designer.errors import StudyError

#: The pymoo versions this adapter was written and tested for: [low, high).
SUPPORTED_PYMOO = ((0, 6, 1), (0, 7, 0))


def check_pymoo_version(version: str) -> tuple[int, int, int]:
    """The (major, minor, patch) of ``version``; a :class:`StudyError` when it is outside
    :data:`SUPPORTED_PYMOO` or cannot be read."""
    low, high = SUPPORTED_PYMOO
    wanted = f"pymoo>={'.'.join(map(str, low))},<{'.'.join(map(str, high))}"
    m = re.match(r"(\d+)\.(\d+)(?:\.(\d+))?", str(version))
    if m is None:
        raise StudyError(f"cannot read the pymoo version {version!r}; install {wanted!r}")
    parsed = (int(m.group(1)), int(m.group(2)), int(m.group(3) or 0))
    if not low <= parsed < high:
        raise StudyError(f"pymoo {version} is installed, but fin-designer's optimiser is written for {wanted}; "
                         f"run `pip install '{wanted}'`")
    return parsed


PYMOO_VERSION = check_pymoo_version(getattr(pymoo, "__version__", "unknown"))


def make_nsga2(**kwargs):
    """``NSGA2(**kwargs)`` that never stops by itself: the study runner decides when to stop."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.termination import NoTermination

    alg = NSGA2(termination=NoTermination(), output=None, **kwargs)
    alg.termination = NoTermination()  # NSGA2.__init__ replaced it with its default convergence test
    return alg


def set_generation_rng(alg, rng: np.random.Generator) -> None:
    """Make ``alg`` draw this generation's offspring from ``rng``."""
    alg.random_state = rng


def new_population(X: np.ndarray):
    """A pymoo Population of the design rows ``X``."""
    from pymoo.core.population import Population

    return Population.new("X", np.asarray(X, dtype=float))


def set_evaluated(pop, F: np.ndarray, G: np.ndarray) -> None:
    """Give ``pop`` its objectives ``F`` and inequality constraints ``G`` (no equality ones) and
    mark them evaluated, so pymoo takes them as they are."""
    pop.set("F", F, "G", G, "H", np.zeros((len(pop), 0)))
    for ind in pop:
        ind.evaluated.update({"F", "G", "H"})


def restore(alg, pop, last_generation: int) -> None:
    """Continue ``alg`` (after pymoo's public ``alg.setup``) from the survivors ``pop`` of ``last_generation``."""
    alg.pop = pop
    alg.is_initialized = True
    alg.n_iter = last_generation + 2
    alg.start_time = time.time()
    alg._set_optimum()


def hypervolume_indicator(F: np.ndarray, ref: np.ndarray) -> float:
    """Hypervolume of minimised rows ``F`` against the reference point ``ref``."""
    from pymoo.indicators.hv import HV

    return float(HV(ref_point=np.asarray(ref, dtype=float)).do(np.asarray(F, dtype=float)))


def first_front(F: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of ``F`` (minimisation), pymoo's sorting."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    return np.asarray(NonDominatedSorting().do(np.asarray(F, dtype=float), only_non_dominated_front=True), dtype=int)
