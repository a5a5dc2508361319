"""NSGA-II configured as in the paper (section II-C; docs/study.md "Operators"), not subclassed.

SBX crossover, probability 0.9, distribution index eta = 10; polynomial mutation with eta = 10
applied to every offspring (prob = 1.0) and to each variable with probability 0.33 (plain
``PM(prob=...)`` mutates only ~1/n_var of the variables: far less than the paper). Duplicate
elimination keeps the population from collapsing onto copies. A printable core's index is searched
by the same operators and rounded by a repair (:class:`~fin_designer.optimize.problem.CoreRounding`),
pymoo's documented way for integer variables (why, in docs/study.md "The problem"); the rounding
is a no-op on studies without cores, which therefore evolve exactly as before.
"""

from __future__ import annotations

from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.sampling.rnd import FloatRandomSampling

from fin_designer.optimize.pymoo_adapter import make_nsga2
from fin_designer.optimize.problem import CoreRounding

CROSSOVER_PROB = 0.9
CROSSOVER_ETA = 10.0
MUTATION_PROB_VAR = 0.33
MUTATION_ETA = 10.0


def make_algorithm(population: int):
    """A fresh NSGA-II with the paper's operators that never stops by itself
    (:func:`fin_designer.optimize.pymoo_adapter.make_nsga2`); the caller drives it with ask/tell."""
    return make_nsga2(
        pop_size=population,
        sampling=FloatRandomSampling(),
        crossover=SBX(prob=CROSSOVER_PROB, eta=CROSSOVER_ETA),
        mutation=PM(prob=1.0, prob_var=MUTATION_PROB_VAR, eta=MUTATION_ETA),
        eliminate_duplicates=True,
        repair=CoreRounding(),
    )


def operator_settings() -> dict:
    """The operator settings recorded in every study."""
    return {"crossover": "SBX", "crossover_prob": CROSSOVER_PROB, "crossover_eta": CROSSOVER_ETA,
            "mutation": "PM", "mutation_prob": 1.0, "mutation_prob_var": MUTATION_PROB_VAR,
            "mutation_eta": MUTATION_ETA, "selection": "binary tournament (pymoo NSGA2 default)",
            "survival": "rank and crowding", "eliminate_duplicates": True,
            "core": "printable core index: SBX and PM as above, then rounded to a whole core (CoreRounding)"}
