"""The pymoo adapter: the version it was written for is checked, and it is the only module that
touches pymoo's internals."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import numpy as np
import pytest

from fin_designer.errors import StudyError
from fin_designer.optimize import pymoo_adapter

PACKAGE = Path(pymoo_adapter.__file__).resolve().parents[1]


@pytest.mark.parametrize("version", ["0.6.1", "0.6.2", "0.6.1.3", "0.6.9rc1"])
def test_supported_versions_pass(version):
    assert pymoo_adapter.check_pymoo_version(version)[:2] == (0, 6)


@pytest.mark.parametrize("version", ["0.6.0", "0.5.0", "0.7.0", "1.0", "unknown", ""])
def test_other_versions_are_refused_with_the_fix(version):
    with pytest.raises(StudyError, match=r"pymoo>=0\.6\.1,<0\.7") as info:
        pymoo_adapter.check_pymoo_version(version)
    assert "\n" not in str(info.value)


def test_the_check_runs_at_import_and_matches_pyproject(monkeypatch):
    import pymoo

    assert pymoo_adapter.PYMOO_VERSION == pymoo_adapter.check_pymoo_version(pymoo.__version__)
    text = (PACKAGE.parent / "pyproject.toml").read_text(encoding="utf-8")
    assert '"pymoo>=0.6.1,<0.7"' in text  # the pin and SUPPORTED_PYMOO say the same
    assert pymoo_adapter.SUPPORTED_PYMOO == ((0, 6, 1), (0, 7, 0))
    monkeypatch.setattr(pymoo, "__version__", "0.7.1")
    try:
        with pytest.raises(StudyError, match="pymoo 0.7.1 is installed"):
            importlib.reload(pymoo_adapter)
    finally:
        monkeypatch.undo()
        importlib.reload(pymoo_adapter)


def test_no_other_module_touches_pymoo_internals():
    private = re.compile(r"_set_optimum|\.is_initialized|\.n_iter\b|\.start_time|\.random_state\b|"
                         r"\.evaluated\b|\.termination\b|from pymoo\.core\.termination")
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        if path.name == "pymoo_adapter.py":
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if private.search(line):
                offenders.append(f"{path.relative_to(PACKAGE.parent)}:{n}: {line.strip()}")
    assert not offenders, "\n".join(offenders)


def test_restore_continues_as_the_uninterrupted_algorithm():
    """Two generations run, or one run and the survivors handed to a fresh algorithm: the next
    offspring are the same bits."""
    from fin_designer.optimize.operators import make_algorithm
    from fin_designer.optimize.problem import FinProblem, ProblemSpec, objectives_and_constraints
    from fin_designer.optimize.testproblems import zdt1
    from fin_designer.evaluation import to_evaluation

    spec = ProblemSpec(max_power_W=1e-3)
    problem = FinProblem(spec, lambda genes: to_evaluation(zdt1(genes), len(genes)))

    def evaluate(pop):
        genes = pop.get("X")
        F, G = objectives_and_constraints(spec, genes, to_evaluation(zdt1(genes), len(genes)))
        pymoo_adapter.set_evaluated(pop, F, G)

    def step(alg, gen):
        pymoo_adapter.set_generation_rng(alg, np.random.default_rng([9, 0, gen]))
        off = alg.ask()
        evaluate(off)
        alg.tell(infills=off)

    a = make_algorithm(12)
    a.setup(problem, seed=9)
    for gen in (0, 1):
        step(a, gen)
    b = make_algorithm(12)
    b.setup(problem, seed=9)
    survivors = pymoo_adapter.new_population(a.pop.get("X"))
    evaluate(survivors)
    for ind, old in zip(survivors, a.pop):
        ind.set("rank", old.get("rank"))
        ind.set("crowding", old.get("crowding"))
    pymoo_adapter.restore(b, survivors, 1)
    assert b.n_iter == a.n_iter and b.is_initialized
    for alg in (a, b):
        pymoo_adapter.set_generation_rng(alg, np.random.default_rng([9, 0, 2]))
    np.testing.assert_array_equal(a.ask().get("X"), b.ask().get("X"))
    assert a.termination.__class__.__name__ == "NoTermination"
