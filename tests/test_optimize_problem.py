"""The pymoo problem: g <= 0 forms, invalid designs, vectorised == row by row, store round trip."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fin_designer.design import GENE_LOWER, GENE_UPPER, N_GENES, gene_index
from fin_designer.errors import InputError, StudyError
from fin_designer.evaluation import evaluate_batch, to_evaluation
from fin_designer.optimize.operators import make_algorithm
from fin_designer.optimize.problem import FinProblem, ProblemSpec, objectives_and_constraints
from fin_designer.optimize.testproblems import zdt1
from fin_designer.robot import RobotProfile

PATH = "fin_designer.optimize.testproblems:zdt1"


def genes_from_unit(u):
    return GENE_LOWER + np.asarray(u) * (GENE_UPPER - GENE_LOWER)


def ev_of(speed, eff, power, violation):
    n = len(speed)
    return to_evaluation({"speed_m_s": speed, "efficiency": eff, "power_W": power, "violation": violation}, n)


def test_constraints_are_g_le_0_with_the_paper_meaning():
    spec = ProblemSpec(max_power_W=1e-3)
    genes = genes_from_unit(np.full((3, 6), 0.5))
    genes[:, gene_index("length_m")] = [0.09, 0.06, 0.12]  # L
    genes[:, gene_index("height_m")] = [0.03, 0.03, 0.03]  # d: 3d = 9 cm -> boundary, violated, satisfied
    ev = ev_of([0.05, 0.04, 0.03], [0.4, 0.3, 0.2], [1e-3, 0.5e-3, 2e-3], [0.0, 0.0, 0.0])
    F, G = objectives_and_constraints(spec, genes, ev)
    np.testing.assert_allclose(F, [[-0.05, -0.4], [-0.04, -0.3], [-0.03, -0.2]])
    np.testing.assert_allclose(G[:, 0], [0.0, 0.5, -0.25], atol=1e-12)   # 3d/L - 1
    np.testing.assert_allclose(G[:, 1], [0.0, -0.5, 1.0], atol=1e-12)    # P/MAX - 1
    np.testing.assert_array_equal(G[:, 2], [0.0, 0.0, 0.0])


def test_invalid_designs_get_fixed_finite_objectives_and_a_violation():
    spec = ProblemSpec(max_power_W=1e-3)
    genes = genes_from_unit(np.full((2, 6), 0.1))
    ev = ev_of([np.nan, 0.05], [np.nan, 0.3], [np.nan, 1e-4], [2.5, 0.0])
    F, G = objectives_and_constraints(spec, genes, ev)
    assert np.all(np.isfinite(F)) and np.all(np.isfinite(G))
    np.testing.assert_array_equal(F[0], [0.0, 0.0])       # no speed, no efficiency
    assert G[0, 2] == 2.5 and G[0, 1] == 0.0              # power unknown: left to the validity term
    # Valid designs always beat the stand-in values of an invalid one.
    assert np.all(F[1] < F[0])


def test_evaluator_claiming_valid_but_returning_nan_is_made_infeasible():
    F, G = objectives_and_constraints(ProblemSpec(max_power_W=1e-3), genes_from_unit(np.full((1, 6), 0.2)),
                                      ev_of([np.nan], [0.2], [1e-4], [0.0]))
    assert G[0, 2] >= 1.0


def test_power_constraint_can_be_dropped_and_power_minimised():
    spec = ProblemSpec(max_power_W=None, objectives=("speed", "power"))
    assert spec.constraint_names == ("geometry", "validity")
    F, G = objectives_and_constraints(spec, genes_from_unit(np.full((1, 6), 0.2)), ev_of([0.05], [0.3], [2e-3], [0.0]))
    np.testing.assert_allclose(F, [[-0.05, 2e-3]])
    assert G.shape == (1, 2)


@pytest.mark.parametrize("bad", [dict(max_power_W=-1.0), dict(objectives=("speed",)), dict(objectives=("speed", "x"))])
def test_bad_problem_settings_are_input_errors(bad):
    with pytest.raises(InputError):
        ProblemSpec(**bad)


def test_modulus_bounds_replace_table_i_only_for_e():
    spec = ProblemSpec.with_modulus_bounds((0.3e9, 2.2e9))
    E = gene_index("modulus_Pa")
    assert spec.lower[E] == 0.3e9 and spec.upper[E] == 2.2e9
    others = [i for i in range(N_GENES) if i != E]
    assert [spec.lower[i] for i in others] == [GENE_LOWER[i] for i in others]
    assert [spec.upper[i] for i in others] == [GENE_UPPER[i] for i in others]
    with pytest.raises(InputError, match="modulus bounds"):
        ProblemSpec.with_modulus_bounds((2e9, 1e9))


# Bit for bit: both sides computed in this test, on this machine (legitimate; never against another machine's numbers)
@settings(max_examples=25, deadline=None)
@given(st.lists(st.lists(st.floats(0, 1), min_size=6, max_size=6), min_size=1, max_size=12))
def test_vectorised_evaluation_equals_row_by_row(units):
    genes = genes_from_unit(units)
    robot = RobotProfile()
    problem = FinProblem(ProblemSpec(max_power_W=1e-3), lambda x: evaluate_batch(PATH, robot, x))
    out = problem.evaluate(genes, return_as_dictionary=True)
    for i, row in enumerate(genes):
        one = problem.evaluate(row[None, :], return_as_dictionary=True)
        np.testing.assert_array_equal(one["F"][0], out["F"][i])
        np.testing.assert_array_equal(one["G"][0], out["G"][i])


def test_operators_are_the_papers():
    alg = make_algorithm(200)
    mut, cx = alg.mating.mutation, alg.mating.crossover
    assert (cx.prob.value, cx.eta.value) == (0.9, 10.0)
    assert (mut.prob.value, mut.prob_var.value, mut.eta.value) == (1.0, 0.33, 10.0)
    assert alg.pop_size == 200


def test_evaluator_results_are_checked():
    with pytest.raises(StudyError, match="violation"):
        to_evaluation({"speed_m_s": [1.0], "efficiency": [1.0], "power_W": [1.0]}, 1)
    with pytest.raises(StudyError, match="shape"):
        to_evaluation({"speed_m_s": [1.0, 2.0], "efficiency": [1.0], "power_W": [1.0], "violation": [0.0]}, 1)
    with pytest.raises(StudyError, match="cannot import"):
        evaluate_batch("no_such_module_xyz:f", RobotProfile(), np.zeros((1, 6)))
    assert zdt1(genes_from_unit(np.zeros((1, 6))))["violation"][0] == 0.0


# Bit for bit: both sides computed in this test, on this machine (legitimate; never against another machine's numbers)
def test_real_simulator_vectorised_equals_row_by_row():
    """The real simulator as evaluator: the batch gives, bit for bit, what one design at a time gives."""
    robot = RobotProfile()
    genes = genes_from_unit(np.random.default_rng(0).random((3, 6)))
    problem = FinProblem(ProblemSpec(max_power_W=1e-3), lambda x: evaluate_batch("fin_designer.simulate:swim_batch", robot, x))
    out = problem.evaluate(genes, return_as_dictionary=True)
    assert np.all(np.isfinite(out["F"])) and np.all(np.isfinite(out["G"]))
    for i, row in enumerate(genes):
        one = problem.evaluate(row[None, :], return_as_dictionary=True)
        np.testing.assert_array_equal(one["F"][0], out["F"][i])
        np.testing.assert_array_equal(one["G"][0], out["G"][i])


def test_calibrated_bounds_intersect_table_i():
    from fin_designer.errors import CalibrationError
    from fin_designer.optimize.bounds import calibrated_modulus_bounds, printable_modulus_bounds

    assert printable_modulus_bounds((0.038e9, 1.577e9)) == (0.1e9, 1.577e9)
    assert printable_modulus_bounds((0.5e9, 5e9)) == (0.5e9, 3e9)
    with pytest.raises(CalibrationError, match="outside Table I"):
        printable_modulus_bounds((0.01e9, 0.05e9))
    low, high = calibrated_modulus_bounds()  # the shipped calibration
    assert 0.1e9 <= low < high <= 3e9
    # issue 10: the upper bound is E at the thickest allowed core (3-layer skins: 34 of 40 layers)
    from fin_designer.calibration import load_calibration

    cal = load_calibration()
    assert high == pytest.approx(float(cal.modulus_at(34 * 30e-6)), rel=1e-12)
    assert high < cal.calibrated_range_Pa[1]
    assert calibrated_modulus_bounds(printer=5)[1] == pytest.approx(float(cal.modulus_at(30 * 30e-6)), rel=1e-12)


def test_limiting_threads_never_touches_numba_env_once_numba_is_loaded(monkeypatch):
    # numba re-reads NUMBA_NUM_THREADS at every compile and refuses a change after its pool has
    # started: that broke a cold-cache CI run. Once loaded, only set_num_threads may be used.
    import os

    import numba

    from fin_designer import evaluation

    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    before = numba.get_num_threads()
    try:
        evaluation._limit_threads()
        assert "NUMBA_NUM_THREADS" not in os.environ
        assert numba.get_num_threads() == 1
    finally:
        numba.set_num_threads(before)


def test_stored_problem_reads_both_core_layouts_through_the_schema_and_refuses_unknown_keys():
    """settings.problem as a store holds it (ProblemSpec is its model): cores as {"layers", "modulus_Pa",
    "damping_ratio"} tables, or as [layers, E, zeta] lists in older stores; a misspelt key is refused."""
    from fin_designer.errors import DataFileError

    spec = ProblemSpec.with_modulus_bounds((2e8, 1.4e9), cores=[(10, 3e8, 0.1), (12, 5e8, 0.12)])
    d = spec.as_dict()
    assert d["cores"][0] == {"layers": 10, "modulus_Pa": 3e8, "damping_ratio": 0.1}
    assert ProblemSpec.from_dict(d) == spec
    assert ProblemSpec.from_dict({**d, "cores": [[10, 3e8, 0.1], [12, 5e8, 0.12]]}) == spec
    assert isinstance(ProblemSpec.from_dict({**d, "cores": [[10, 3e8, 0.1], [12, 5e8, 0.12]]}).cores[0][0], int)
    old = {k: v for k, v in ProblemSpec().as_dict().items() if k in ("lower", "upper", "max_power_W", "objectives")}
    assert ProblemSpec.from_dict(old) == ProblemSpec()  # a store from before servo_envelope and the rest
    with pytest.raises(DataFileError, match=r"unknown key damping_tabel in \[problem\]; did you mean 'damping_table'"):
        ProblemSpec.from_dict({**d, "damping_tabel": None})


def test_a_library_callers_numbers_are_taken_as_before_and_a_fraction_is_one_line():
    """The settings are the store's models, yet a library caller's 8.0, numpy integers and arrays
    are the numbers they hold, as when the settings were dataclasses; the stored form is the same."""
    from fin_designer.optimize.state import StudySettings

    table = np.array([(1e8, 0.03), (2e8, 0.031)])
    spec = ProblemSpec(lower=GENE_LOWER, upper=GENE_UPPER, damping_table=table, max_power_W=np.float64(2e-3))
    assert spec == ProblemSpec(damping_table=((1e8, 0.03), (2e8, 0.031)), max_power_W=2e-3)
    s = StudySettings(8.0, np.int64(2), np.int32(2), 3.0, "fin_designer.simulate:swim_batch", spec)
    assert [type(v) for v in (s.population, s.generations, s.replicates, s.seed)] == [int] * 4
    assert StudySettings.from_dict(s.as_dict()) == s
    cores = ProblemSpec.with_modulus_bounds(cores=[(10.0, 3e8, 0.1), (np.int64(12), 5e8, 0.12)]).cores
    assert cores == ((10, 3e8, 0.1), (12, 5e8, 0.12)) and all(type(n) is int for n, _, _ in cores)
    with pytest.raises(StudyError, match=r"^study population must be a whole number >= 2 \(e.g. 200\), got 8.5$"):
        StudySettings(8.5, 2, 2, 3, "fin_designer.simulate:swim_batch", spec)
    with pytest.raises(InputError, match=r"^cores must be in increasing layers and increasing modulus, got .*; sort"):
        ProblemSpec.with_modulus_bounds(cores=[(12, 5e8, 0.12), (10, 3e8, 0.1)])
