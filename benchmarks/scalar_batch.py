"""The previous batch kernel, for the benchmarks: one design at a time per thread, the scalar kernel.

Before the SIMD lanes (:mod:`fin_designer.simulate.lanes`), the fast path swam a batch as a
``prange`` loop over designs, each integrated by the scalar kernel :func:`fin_designer.simulate.fast.integrate_one`.
That loop is kept here, outside the package, as the benchmarks' baseline: the package has one
scalar kernel and one batch kernel, and ``tests/test_simulate_lanes.py`` holds the two bitwise
equal. ``swim_batch`` is the package's ``swim_batch`` with this loop in place of the lanes (same
input checks and metrics), also usable as a study evaluator (``baseline_evaluator.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from fin_designer.robot import RobotProfile, load_robot
from fin_designer.simulate import BatchResult, SwimSettings, _check_batch_genes, _metrics, fast, params, threads
from fin_designer.simulate import evaluate as ev
from fin_designer.simulate.result import SCALARS


@njit(cache=True, parallel=True, error_model="numpy")
def _loop(genes, rv, sv):
    n = genes.shape[0]
    n_seg = int(rv[params.R_N])
    out = np.empty((n, ev.N_RAW))
    for i in prange(n):
        y0 = np.zeros(6 + 2 * n_seg)
        rec = np.zeros((0, fast.N_REC_FIXED + n_seg))
        out[i, :] = fast.integrate_one(genes[i], rv, sv, y0, rec)
    return out


def integrate_batch(genes, rv, sv) -> np.ndarray:
    """Raw rows (n, N_RAW), one design per prange iteration with the scalar kernel."""
    with threads.launching():
        return _loop(np.ascontiguousarray(genes, dtype=np.float64), rv, sv)


def swim_batch(genes, robot: RobotProfile | None = None, settings: SwimSettings | None = None) -> BatchResult:
    robot = load_robot() if robot is None else robot
    arr = _check_batch_genes(genes, robot.n_segments)
    settings = SwimSettings() if settings is None else settings
    raw = integrate_batch(arr, params.robot_vector(robot), settings.vector())
    m = _metrics(raw, robot, settings)
    return BatchResult(**{k: m[k] for k in SCALARS}, failure_code=m["status"], t_end_s=m["t_end_s"])
