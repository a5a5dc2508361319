"""The study runner: known front recovered, exact resume after a kill, executors agree, errors."""

from __future__ import annotations

import numpy as np
import pytest

from fin_designer.errors import StudyError
from fin_designer.optimize.runner import run_study
from fin_designer.optimize.store import StudyStore
from fin_designer.optimize.testproblems import zdt1, zdt1_hypervolume

TRAP = {"calls_left": None}
SMALL = dict(population=16, generations=6, replicates=2, seed=7, progress=False)


def trapped_zdt1(genes, robot=None):
    """zdt1, but raises KeyboardInterrupt on the n-th call when armed (simulates Ctrl-C / a kill)."""
    if TRAP["calls_left"] is not None:
        TRAP["calls_left"] -= 1
        if TRAP["calls_left"] == 0:
            TRAP["calls_left"] = None
            raise KeyboardInterrupt
    return zdt1(genes, robot)


def final_state(study_dir):
    store = StudyStore.open(study_dir)
    try:
        pops = [store.population(r) for r in range(store.meta()["settings"]["replicates"])]
        every = store.individuals()
    finally:
        store.close()
    return pops, every


# Bit for bit: both sides computed in this test, on this machine (legitimate; never against another machine's numbers)
def assert_same_study(a, b):
    pops_a, all_a = final_state(a)
    pops_b, all_b = final_state(b)
    for pa, pb in zip(pops_a, pops_b):
        np.testing.assert_array_equal(pa["X"], pb["X"])
        np.testing.assert_array_equal(pa["F"], pb["F"])
        assert pa["rank"] == pb["rank"] and pa["crowding"] == pb["crowding"]
    for key in ("replicate", "generation", "amplitude_rad", "modulus_Pa", "f1", "f2", "g_geometry", "cv"):
        np.testing.assert_array_equal(all_a[key], all_b[key])


def test_recovers_the_constrained_zdt1_front(in_tmp_root):
    # the analytic answer assumes a 1 mW limit, so pin it rather than follow the shipped profile
    info = run_study(in_tmp_root / "zdt", population=40, generations=60, replicates=1, seed=3, workers=1,
                     evaluate=zdt1, progress=False, max_power_W=1e-3)
    exact = zdt1_hypervolume(f1_max=0.5)
    assert info.complete and info.generations_done == 60
    assert info.hypervolume == pytest.approx(exact, rel=0.02)
    # The power limit (2 mW * f1 <= 1 mW) is active: no feasible design beyond f1 = 0.5.
    assert info.best_speed_m_s == pytest.approx(1.1, abs=1e-3)
    assert info.hypervolume < exact * (1 + 1e-9)


def test_killed_then_resumed_equals_uninterrupted(in_tmp_root):
    straight = in_tmp_root / "straight"
    run_study(straight, workers=1, evaluate=trapped_zdt1, **SMALL)
    killed = in_tmp_root / "killed"
    TRAP["calls_left"] = 4  # generations 0..2 commit, the 4th evaluation (generation 3) is interrupted
    with pytest.raises(KeyboardInterrupt):
        run_study(killed, workers=1, evaluate=trapped_zdt1, **SMALL)
    store = StudyStore.open(killed)
    assert store.last_generation() == 2
    store.close()
    info = run_study(killed, resume=True, workers=1, evaluate=trapped_zdt1, progress=False)
    assert info.resumed_from == 2 and info.complete
    assert_same_study(straight, killed)


def test_extending_generations_on_resume_equals_one_long_run(in_tmp_root):
    run_study(in_tmp_root / "long", workers=1, evaluate=zdt1, **SMALL)
    short = dict(SMALL, generations=3)
    run_study(in_tmp_root / "ext", workers=1, evaluate=zdt1, **short)
    run_study(in_tmp_root / "ext", resume=True, generations=6, workers=1, evaluate=zdt1, progress=False)
    assert_same_study(in_tmp_root / "long", in_tmp_root / "ext")


def test_serial_pool_and_dask_give_identical_studies(in_tmp_root, dask_client):
    run_study(in_tmp_root / "serial", workers=1, evaluate=zdt1, **SMALL)
    run_study(in_tmp_root / "pool", workers=2, evaluate=zdt1, **SMALL)
    run_study(in_tmp_root / "dask", scheduler=dask_client, evaluate=zdt1, **SMALL)
    assert_same_study(in_tmp_root / "serial", in_tmp_root / "pool")
    assert_same_study(in_tmp_root / "serial", in_tmp_root / "dask")


def test_existing_study_is_not_overwritten(in_tmp_root):
    run_study(in_tmp_root / "s", workers=1, evaluate=zdt1, **dict(SMALL, generations=1))
    with pytest.raises(StudyError, match="--resume"):
        run_study(in_tmp_root / "s", workers=1, evaluate=zdt1, **dict(SMALL, generations=1))


@pytest.mark.parametrize("change", [dict(population=20), dict(seed=8), dict(replicates=3), dict(generations=0),
                                    dict(max_power_W=2e-3), dict(modulus_bounds_Pa=(0.2e9, 2e9))])
def test_resume_with_different_settings_is_refused(in_tmp_root, change):
    run_study(in_tmp_root / "s", workers=1, evaluate=zdt1, **dict(SMALL, generations=1))
    kw = dict(SMALL, generations=1, **change) if "generations" not in change else dict(SMALL, **change)
    with pytest.raises(StudyError, match="was created with"):
        run_study(in_tmp_root / "s", resume=True, workers=1, evaluate=zdt1, **kw)


def test_lambda_evaluator_is_refused_with_a_clear_message(in_tmp_root):
    with pytest.raises(StudyError, match="module-level function"):
        run_study(in_tmp_root / "s", workers=1, evaluate=lambda g, r: zdt1(g), **SMALL)


def test_resume_at_20_percent_of_a_200_generation_study_runs_to_the_end(in_tmp_root):
    # Long enough for pymoo's default convergence test to fire (it did, and crashed the resumed
    # run in Algorithm.result on a start_time of None): interrupt at generation 40 of 200.
    long = dict(population=12, generations=200, replicates=1, seed=11, progress=False)
    straight = in_tmp_root / "straight"
    run_study(straight, workers=1, evaluate=trapped_zdt1, **long)
    killed = in_tmp_root / "killed"
    TRAP["calls_left"] = 42  # generations 0..40 commit; generation 41's evaluation is interrupted
    with pytest.raises(KeyboardInterrupt):
        run_study(killed, workers=1, evaluate=trapped_zdt1, **long)
    info = run_study(killed, resume=True, workers=1, evaluate=trapped_zdt1, progress=False)
    assert info.resumed_from == 40 and info.complete and info.generations_done == 200
    assert_same_study(straight, killed)


def test_the_runner_alone_decides_when_a_study_stops(in_tmp_root):
    # pymoo's NSGA2 swaps in its convergence test; when that fired in a resumed run, pymoo called
    # Algorithm.result(), which subtracts a start_time that only a fresh run sets.
    from pymoo.core.termination import NoTermination

    from fin_designer.optimize.operators import make_algorithm
    from fin_designer.optimize.runner import _algorithms
    from fin_designer.optimize.state import StudyRequest, open_or_create

    assert isinstance(make_algorithm(10).termination, NoTermination)
    run_study(in_tmp_root / "s", workers=1, evaluate=zdt1, **SMALL)
    store, settings, _, start = open_or_create(in_tmp_root / "s", StudyRequest(), True, {})
    try:
        for alg in _algorithms(settings, store, start):
            assert isinstance(alg.termination, NoTermination)
            assert alg.result().exec_time >= 0  # what pymoo runs when a termination fires
    finally:
        store.close()


def test_a_damping_calibration_sets_each_designs_damping_from_its_snapped_core(in_tmp_root):
    table = ((0.2e9, 0.12), (0.8e9, 0.08), (1.4e9, 0.05))  # (achieved E, measured zeta) per core
    run_study(in_tmp_root / "d", workers=1, evaluate=zdt1, damping_table=table, **SMALL)
    store = StudyStore.open(in_tmp_root / "d")
    try:
        every = store.individuals()
        spec = store.meta()["settings"]["problem"]
    finally:
        store.close()
    E, zeta = every["modulus_Pa"], every["damping_ratio"]
    nearest = np.argmin(np.abs(E[:, None] - np.array([t[0] for t in table])[None, :]), axis=1)
    np.testing.assert_array_equal(zeta, np.array([t[1] for t in table])[nearest])
    assert len(set(zeta)) > 1 and spec["damping_table"] == [list(t) for t in table]
    with pytest.raises(StudyError, match="damping calibration"):
        run_study(in_tmp_root / "d", resume=True, workers=1, evaluate=zdt1, progress=False,
                  damping_table=((0.2e9, 0.1), (1.4e9, 0.05)))
