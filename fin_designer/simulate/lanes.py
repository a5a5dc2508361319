"""The batch kernel: the fast path's ROS2 step for ``simd.W`` designs at once, one per SIMD lane.

This runs :func:`fast.step`, the scalar kernel's step, on :mod:`.simd` vectors, every operation
in the scalar kernel's order, so a lane computes bit for bit what :func:`fast.integrate_one`
computes for its design (tested with ``np.array_equal``), whatever the other lanes hold.
Branches are lane-wise selects; what cannot be a vector operation (libm atan2, sincos beyond
1e5 rad, a design's start and end: :func:`fast.begin`, :func:`fast.finish`) runs lane by lane
with the scalar code. Lanes do not wait for each other: a lane whose design is done takes the
next design of its chunk at once; the batch is cut into chunks (one per worker thread) with the
same mix of beat frequencies, each run longest first. docs/model.md section 4 has the details.

Each design reads its robot from a table (one row per robot, ``robot_index`` per design: the
tolerance samples of :mod:`fin_designer.robustness` swim in one batch); one robot is the table
of one row, and a design reads the same numbers either way.
"""

from __future__ import annotations

import numpy as np
from numba import get_num_threads, njit, prange

from fin_designer.simulate import dynamics as dy
from fin_designer.simulate import evaluate as ev
from fin_designer.simulate import fast
from fin_designer.simulate import params as pa
from fin_designer.simulate import simd as v
from fin_designer.simulate import threads

W = v.W


@njit(cache=True, error_model="numpy")
def _start(l, genes, heights, rv, sv, P, D, S, Y, RAW, WQ0):
    """Put a design into lane l: parameters, constants, step plan, rest state, empty accumulators."""
    d = np.empty(D.shape[0])
    s = np.empty(fast.N_S)
    p = fast.begin(genes, heights, rv, sv, d, s)
    P[:, l] = p
    D[:, l] = d
    S[:, l] = s
    Y[:, l] = 0.0
    RAW[:, l] = 0.0
    WQ0[:, l] = 0.0


@njit(cache=True, error_model="numpy")
def integrate_chunk(genes, heights, order, rt, ri, sv, out):
    """Raw rows out[order[j]] for designs genes[order[j]] (segment heights heights[order[j]], or
    shape (n, 0): the height gene's rectangles) on robots rt[ri[order[j]]], j = 0..,
    W lanes at a time (rt: a table of robot vectors, one row per robot, all of one N)."""
    n = order.shape[0]
    if n == 0:
        return
    n_seg = int(rt[0, pa.R_N])
    nz = 3 + n_seg
    ny = 6 + 2 * n_seg
    P = np.zeros((dy.params_size(n_seg), W))  # design_params' layout, one design a column
    D = np.zeros((dy.constants_size(n_seg), W))
    S = np.zeros((fast.N_S, W))
    Y = np.zeros((ny, W))
    RAW = np.zeros((ev.N_RAW, W))
    WQ0 = np.zeros((dy.N_WQ, W))
    WQ1 = np.zeros((dy.N_WQ, W))
    M = np.zeros((nz * nz, W))
    Ms = np.zeros((nz * nz, W))
    Wm = np.zeros((nz * nz, W))
    G = np.zeros((nz, W))
    Gs = np.zeros((nz, W))
    RHS = np.zeros((nz, W))
    K1 = np.zeros((ny, W))
    K2 = np.zeros((ny, W))
    YS = np.zeros((ny, W))
    ZDS = np.zeros((nz, W))
    WK = np.zeros((5 * nz, W))
    design = np.full(W, -1)  # design index per lane; -1 = idle (recomputes its last design)
    nxt = 0
    for l in range(W):
        j = order[min(nxt, n - 1)]
        _start(l, genes[j], heights[j], rt[ri[j]], sv, P, D, S, Y, RAW, WQ0)
        if nxt < n:
            design[l] = order[nxt]
            nxt += 1
    busy = min(n, W)
    while busy > 0:
        done = fast.step(sv, n_seg, P, D, S, Y, RAW, WQ0, M, Ms, Wm, G, Gs, RHS, K1, K2, YS, ZDS, WQ1, WK)
        if v.any_(done):
            for l in range(W):
                if v.lane(v.select(done, 1.0, 0.0), l) == 0.0:
                    continue
                d = design[l]
                if d >= 0:  # its raw row: fast.finish on the lane's copy
                    out[d] = RAW[:, l]
                    fast.finish(pa.design_params(genes[d], rt[ri[d]], heights[d]), sv, S[:, l].copy(),
                                Y[:, l].copy(), out[d], WQ0[:, l].copy(), n_seg)
                    busy -= 1
                    design[l] = -1
                if nxt < n:
                    j = order[nxt]
                    design[l] = j
                    _start(l, genes[j], heights[j], rt[ri[j]], sv, P, D, S, Y, RAW, WQ0)
                    nxt += 1
                    busy += 1
                else:
                    j = order[n - 1]
                    _start(l, genes[j], heights[j], rt[ri[j]], sv, P, D, S, Y, RAW, WQ0)


def integrate_batch(genes, rv, sv, robot_index=None, heights=None):
    """Raw rows (n, N_RAW) for genes (n, 6) or graded rows (n, 6 + 2 (N - 1)), each design integrated independently from rest,
    W designs at a time in SIMD lanes, one chunk of the batch per numba thread; bitwise equal
    to :func:`fast.integrate_one` design by design (and independent of the batch and thread count).

    rv : one robot vector (params.robot_vector), or a table of them (n_robots, N_ROBOT), one N;
    robot_index : (n,) the table row of each design (required with a table of more than one row).
    heights : (n, N) each design's segment heights, m (a planform; params.design_params), or None."""
    genes = np.ascontiguousarray(genes, dtype=np.float64)
    heights = np.empty((len(genes), 0)) if heights is None else np.ascontiguousarray(heights, dtype=np.float64)
    rt = np.ascontiguousarray(np.atleast_2d(rv), dtype=np.float64)
    if robot_index is None:
        if rt.shape[0] != 1:
            raise ValueError("a table of several robots needs robot_index")
        ri = np.zeros(len(genes), dtype=np.int64)
    else:
        ri = np.ascontiguousarray(robot_index, dtype=np.int64)
        if ri.shape != (len(genes),) or (ri.size and (ri.min() < 0 or ri.max() >= rt.shape[0])):
            raise ValueError("robot_index must give a row of the robot table for every design")
    if rt.shape[0] > 1 and np.any(rt[:, pa.R_N] != rt[0, pa.R_N]):
        raise ValueError("every robot of one batch must have the same number of segments")
    if heights.shape[1] not in (0, int(rt[0, pa.R_N])) or heights.shape[0] != len(genes):
        raise ValueError("heights must have one row per design and one height per segment")
    with threads.launching():  # workqueue: one parallel launch at a time per process
        return integrate_chunks(genes, heights, rt, ri, sv, max(1, min(len(genes), get_num_threads())))


@njit(cache=True, parallel=True, error_model="numpy")
def integrate_chunks(genes, heights, rt, ri, sv, n_chunks):
    """:func:`integrate_batch` in ``n_chunks`` chunks, one per prange iteration (numba gives each
    thread one contiguous block of iterations, so one chunk per thread leaves one tail each)."""
    n = genes.shape[0]
    out = np.empty((n, ev.N_RAW))
    if n == 0:
        return out
    steps = np.empty(n)
    for i in range(n):
        n_pre, _, n_win, _ = fast.step_plan(genes[i, 1], sv)
        steps[i] = n_pre + n_win
    by_steps = np.argsort(-steps, kind="mergesort")  # longest first, ties in batch order
    for c in prange(n_chunks):
        # chunk c takes every n_chunks-th design of the sorted list: the same mix in every chunk
        order = by_steps[c::n_chunks].copy()
        integrate_chunk(genes, heights, order, rt, ri, sv, out)
    return out
