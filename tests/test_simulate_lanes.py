"""The SIMD lane kernel (fin_designer.simulate.lanes): bitwise the scalar kernel (fast.integrate_one)
design by design, on uniform and graded rows and robot tables, and a design's result bitwise the
same whatever batch, lane, order, chunk or process it is evaluated in. Every bit-for-bit
comparison here has both sides computed in the test, on this machine (legitimate; never against
another machine's numbers: tests/test_simulate_golden.py pins today's numbers at a tolerance)."""

from __future__ import annotations

import io
import os
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import fields

import numba
import numpy as np
import pytest

from fin_designer.design import GENE_LOWER, GENE_UPPER, FinDesign
from fin_designer.robot import RobotProfile
from fin_designer.simulate import BatchResult, SwimSettings, compiling, fast, lanes, params, simd, swim, swim_batch
from fin_designer.simulate import evaluate as ev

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


def scalar_rows(genes, rv, sv) -> np.ndarray:
    """Raw rows of the scalar kernel, one design at a time (rv one robot vector or a table row per design)."""
    rows = []
    for i, g in enumerate(np.ascontiguousarray(genes, dtype=np.float64)):
        r = rv if rv.ndim == 1 else rv[i]
        n_seg = int(r[params.R_N])
        rows.append(fast.integrate_one(np.ascontiguousarray(g), r, sv, np.zeros(6 + 2 * n_seg),
                                       np.zeros((0, fast.N_REC_FIXED + n_seg))))
    return np.array(rows)


def test_recording_a_series_leaves_the_scalar_kernels_row_as_it_is():
    # the scalar kernel runs the step written for both kernels; its time series is read beside it
    rv, sv = params.robot_vector(ROBOT), SHORT.vector()
    n_seg = ROBOT.n_segments
    genes = _genes(2, seed=4)
    plain = scalar_rows(genes, rv, sv)
    for g, want in zip(genes, plain):
        rec = np.zeros((fast.n_steps(g[1], sv) + 1, fast.N_REC_FIXED + n_seg))
        got = fast.integrate_one(np.ascontiguousarray(g), rv, sv, np.zeros(6 + 2 * n_seg), rec)
        assert np.array_equal(got, want, equal_nan=True)
        # a row before every step taken, and the end state's row after a swim that ran to the end
        filled = int(got[ev.RAW_NSTEPS]) + (got[ev.RAW_STATUS] == ev.STATUS_OK)
        assert rec[0, 0] == 0.0 and np.all(np.diff(rec[:filled, 0]) > 0) and not rec[filled:].any()


def _graded(genes, n_segments: int, seed: int) -> np.ndarray:
    """Graded rows: segment 1 the uniform genes, segments 2..N moduli and damping drawn in the box."""
    rng = np.random.default_rng(seed)
    n = len(genes)
    e = GENE_LOWER[4] + rng.random((n, n_segments - 1)) * (GENE_UPPER[4] - GENE_LOWER[4])
    z = GENE_LOWER[5] + rng.random((n, n_segments - 1)) * (GENE_UPPER[5] - GENE_LOWER[5])
    return np.hstack([genes, e, z])


@pytest.mark.parametrize("settings", [SHORT, SwimSettings(duration_s=1.0, window_s=1.0, steps_per_period=12),
                                      SwimSettings(duration_s=3.0, window_s=1.3, steps_per_period=7, max_step_s=0.05)],
                         ids=["short", "all-window", "coarse"])
def test_lane_kernel_reproduces_the_scalar_kernel_bit_for_bit(settings):
    genes = _genes(41, seed=11)
    rv, sv = params.robot_vector(ROBOT), settings.vector()
    new = lanes.integrate_batch(genes, rv, sv)
    assert np.array_equal(new, scalar_rows(genes, rv, sv), equal_nan=True)
    assert set(new[:, 0].astype(int)) >= {0, 1}  # valid and folded designs were both in it


@pytest.mark.parametrize("n_segments", [1, 3, 8])
def test_lane_kernel_reproduces_the_scalar_kernel_for_other_fin_segmentations(n_segments):
    robot = RobotProfile(n_segments=n_segments)
    genes = _genes(12, seed=n_segments)
    rv, sv = params.robot_vector(robot), SHORT.vector()
    assert np.array_equal(lanes.integrate_batch(genes, rv, sv), scalar_rows(genes, rv, sv), equal_nan=True)


@pytest.mark.parametrize("n_segments", [2, 5])
def test_lane_kernel_reproduces_the_scalar_kernel_on_graded_rows(n_segments):
    """The per-joint K_i, c_i (graded fins): the lanes' Jacobian against the scalar kernel's."""
    robot = RobotProfile(n_segments=n_segments)
    genes = _graded(_genes(14, seed=20 + n_segments), n_segments, seed=n_segments)
    rv, sv = params.robot_vector(robot), SHORT.vector()
    new = lanes.integrate_batch(genes, rv, sv)
    assert np.array_equal(new, scalar_rows(genes, rv, sv), equal_nan=True)
    assert (new[:, 0] == 0).any()  # some graded designs swam to the end


def test_lane_kernel_reproduces_the_scalar_kernel_with_a_robot_per_row():
    robots = [ROBOT, RobotProfile(drag_coefficient=0.6, water_density_kg_m3=997.0)]
    genes = _genes(9, seed=3)
    idx = np.arange(len(genes)) % 2
    table = np.vstack([params.robot_vector(r) for r in robots])
    sv = SHORT.vector()
    new = lanes.integrate_batch(genes, table, sv, idx)
    assert np.array_equal(new, scalar_rows(genes, table[idx], sv), equal_nan=True)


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
    assert simd.any_(a > 3.5) and not simd.any_(a > 4.5)
    # on floats the same helpers are the scalar operations (the scalar kernel's build of the step)
    assert simd.select(False, 1.0, 2.0) == 2.0 and simd.lane(simd.put(1.5, 0, 7.0), 0) == 7.0
    assert simd.width(a) == simd.W and simd.width(1.5) == 1 and simd.fill(1.5, 0.0) == 0.0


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


def test_kernels_compiled_together_are_announced_in_one_line(monkeypatch):
    monkeypatch.setattr(compiling, "_said", set())
    term = _Terminal()
    monkeypatch.setattr("sys.stderr", term)

    @numba.njit
    def f(x):
        return x + 2

    with compiling.announced("scalar", "batch"):
        f(1)
    with compiling.announced("batch"):  # already announced with the other: nothing more
        numba.njit(lambda x: x * 3)(2)
    lines = term.getvalue().splitlines()
    assert len(lines) == 2 and lines[0] == compiling.message("scalar", "batch") and lines[1].startswith("compiled in ")
    total = compiling.ESTIMATE_S["scalar"] + compiling.ESTIMATE_S["batch"]
    assert "time-series kernel" in lines[0] and f"~{total} s" in lines[0]


@pytest.mark.slow
def test_warm_compiles_both_kernels_so_the_swims_after_it_compile_nothing(tmp_path):
    """On an empty numba cache (a fresh process), simulate.warm compiles both kernels, and a series
    swim and a batch swim of other designs afterwards compile nothing more: the specialisations
    warm makes are the ones the commands use."""
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent("""
        from numba.core import event
        from fin_designer.design import FinDesign
        from fin_designer.simulate import SwimSettings, swim, swim_batch, warm
        n = [0]
        class Count(event.Listener):
            def on_start(self, ev):
                n[0] += 1
            def on_end(self, ev):
                pass
        with event.install_listener("numba:compile", Count()):
            warm("scalar", "batch")
            during = n[0]
            short = SwimSettings(duration_s=2.0, window_s=1.0)
            swim(FinDesign.from_genes([0.3, 1.5, 0.12, 0.04, 0.8e9, 0.1]), settings=short, series=True)
            swim_batch([[0.3, 1.5, 0.12, 0.04, 0.8e9, 0.1]], settings=short)
        print(during, n[0] - during)
    """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-2000:]
    during, after = map(int, proc.stdout.split()[-2:])
    assert during > 0 and after == 0


def test_warm_refuses_an_unknown_kernel():
    from fin_designer.errors import InputError
    from fin_designer.simulate import warm

    with pytest.raises(InputError, match="unknown kernel"):
        warm("gpu")
