"""The SIMD lane kernel (fin_designer.simulate.lanes): bitwise the previous kernel, and a design's
result bitwise the same whatever batch, lane, order, chunk or process it is evaluated in."""

from __future__ import annotations

import io
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import fields

import numba
import numpy as np
import pytest

from fin_designer.design import GENE_LOWER, GENE_UPPER, FinDesign
from fin_designer.robot import RobotProfile
from fin_designer.simulate import BatchResult, SwimSettings, compiling, fast_baseline, lanes, params, simd, swim, swim_batch

ROBOT = RobotProfile()
SHORT = SwimSettings(duration_s=2.0, window_s=1.0)
FOLDING = [0.5, 1.0, 0.15, 0.05, 0.1e9, 0.02]  # folds within the first beat
AT_REST = [0.0, 1.0, 0.1, 0.03, 0.5e9, 0.1]
CORNERS = [
    [0.5, 3.0, 0.03, 0.01, 3.0e9, 0.02],
    [0.08, 0.5, 0.03, 0.01, 3.0e9, 0.5],
    [0.5, 0.5, 0.15, 0.05, 0.1e9, 0.5],
    [0.15, 3.0, 0.15, 0.05, 0.1e9, 0.5],
]


def _genes(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    g = GENE_LOWER + rng.random((n, 6)) * (GENE_UPPER - GENE_LOWER)
    return np.vstack([g, CORNERS, FOLDING, AT_REST])


def _assert_rows_equal(a: BatchResult, ia, b: BatchResult, ib, what: str) -> None:
    for f in fields(BatchResult):
        x, y = getattr(a, f.name)[ia], getattr(b, f.name)[ib]
        assert np.array_equal(x, y, equal_nan=True), f"{what}: {f.name} differs"


@pytest.mark.parametrize("settings", [SHORT, SwimSettings(duration_s=1.0, window_s=1.0, steps_per_period=12),
                                      SwimSettings(duration_s=3.0, window_s=1.3, steps_per_period=7, max_step_s=0.05)],
                         ids=["short", "all-window", "coarse"])
def test_lane_kernel_reproduces_the_previous_kernel_bit_for_bit(settings):
    genes = _genes(41, seed=11)
    rv, sv = params.robot_vector(ROBOT), settings.vector()
    new = lanes.integrate_batch(genes, rv, sv)
    old = fast_baseline.integrate_batch(genes, rv, sv)
    assert np.array_equal(new, old, equal_nan=True)
    assert set(new[:, 0].astype(int)) >= {0, 1}  # valid and folded designs were both in it


@pytest.mark.parametrize("n_segments", [1, 3, 8])
def test_lane_kernel_reproduces_the_previous_kernel_for_other_fin_segmentations(n_segments):
    robot = RobotProfile(n_segments=n_segments)
    genes = _genes(12, seed=n_segments)
    rv, sv = params.robot_vector(robot), SHORT.vector()
    assert np.array_equal(lanes.integrate_batch(genes, rv, sv), fast_baseline.integrate_batch(genes, rv, sv),
                          equal_nan=True)


# Bit for bit: both sides computed in this test, on this machine (legitimate; never against another machine's numbers)
def test_a_designs_result_is_bitwise_the_same_in_any_batch_order_lane_and_thread_count():
    genes = _genes(31, seed=5)  # 37 designs: not a whole number of lane groups
    n = len(genes)
    whole = swim_batch(genes, ROBOT, SHORT)
    rng = np.random.default_rng(0)
    perm = rng.permutation(n)
    shuffled = swim_batch(genes[perm], ROBOT, SHORT)
    _assert_rows_equal(whole, perm, shuffled, np.arange(n), "shuffled batch")
    rev = swim_batch(genes[::-1], ROBOT, SHORT)
    _assert_rows_equal(whole, np.arange(n)[::-1], rev, np.arange(n), "reversed batch")
    # pieces of every size around the lane width, starting anywhere (so a design sits in another
    # lane, with other neighbours, in a chunk of another size, and alone)
    start = 0
    for size in (1, 2, 7, 8, 9, 3, 6, 1):  # 37 in all
        idx = np.arange(start, min(start + size, n))
        part = swim_batch(genes[idx], ROBOT, SHORT)
        _assert_rows_equal(whole, idx, part, np.arange(len(idx)), f"piece {idx[0]}..{idx[-1]}")
        start += size
    # the same design eight times, and next to designs of every other kind
    for i in (0, n - 2, n - 1):
        same = swim_batch(np.repeat(genes[i:i + 1], 8, axis=0), ROBOT, SHORT)
        _assert_rows_equal(whole, np.full(8, i), same, np.arange(8), f"design {i} in every lane")
        mixed = swim_batch(np.vstack([genes[rng.permutation(n)[:5]], genes[i:i + 1], genes[:3]]), ROBOT, SHORT)
        _assert_rows_equal(whole, [i], mixed, [5], f"design {i} among others")
    # one thread (one chunk) vs all of them
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = swim_batch(genes, ROBOT, SHORT)
    finally:
        numba.set_num_threads(threads)
    _assert_rows_equal(whole, np.arange(n), one, np.arange(n), "one thread")
    # and swim() of a single design
    for i in (3, n - 1):
        r = swim(FinDesign.from_genes(genes[i]), ROBOT, SHORT)
        assert r.violation == whole.violation[i]
        assert np.array_equal(r.speed_m_s, whole.speed_m_s[i], equal_nan=True)
        assert np.array_equal(r.efficiency, whole.efficiency[i], equal_nan=True)


def _in_a_worker(genes):
    numba.set_num_threads(1)  # as the study's pool workers run
    r = swim_batch(genes, RobotProfile(), SwimSettings(duration_s=2.0, window_s=1.0))
    return {f.name: getattr(r, f.name) for f in fields(BatchResult)}


def test_a_spawned_single_threaded_worker_gives_the_same_bits_as_this_process():
    genes = _genes(13, seed=2)
    here = swim_batch(genes, ROBOT, SHORT)
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        there = pool.submit(_in_a_worker, genes).result(timeout=600)
    for name, arr in there.items():
        assert np.array_equal(getattr(here, name), arr, equal_nan=True), name


def test_simd_vectors_in_pure_python_mode_follow_numpy():
    a = np.arange(simd.W, dtype=float) - 3.0
    assert np.array_equal(simd.select(a > 0.0, a, -a), np.abs(a))
    assert simd.lane(simd.put(a, 2, 7.0), 2) == 7.0 and a[2] == -1.0
    assert simd.any_(a > 3.5) and not simd.all_(a > -2.5)


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_compilation_is_announced_once_per_kernel_on_a_terminal_and_never_elsewhere(monkeypatch):
    monkeypatch.setattr(compiling, "_said", set())

    def fresh():
        @numba.njit
        def f(x):
            return x + 1

        return f

    quiet = io.StringIO()
    monkeypatch.setattr("sys.stderr", quiet)
    with compiling.announced("batch"):
        fresh()(1)
    assert quiet.getvalue() == ""
    term = _Terminal()
    monkeypatch.setattr("sys.stderr", term)
    with compiling.announced("batch"):
        fresh()(1)
    with compiling.announced("batch"):
        fresh()(2)
    with compiling.announced("scalar"):
        fresh()(3)
    lines = term.getvalue().splitlines()
    assert lines[0] == compiling.message("batch") and lines[1].startswith("compiled in ")
    assert lines[2] == compiling.message("scalar") and lines[3].startswith("compiled in ") and len(lines) == 4
    assert f"~{compiling.ESTIMATE_S['batch']} s" in lines[0]
