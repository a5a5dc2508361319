"""The swimming simulator: Lighthill large-amplitude fin on a Wang-Tan rigid body (docs/model.md).

Public API::

    swim(design, robot=None, settings=None, *, series=False, method="fast") -> SwimResult
    swim_batch(genes, robot=None, settings=None) -> BatchResult      # genes (n, 6) SI, or graded
                                                                      # (n, genome.Layout(N).width);
                                                                      # robot: one, or RobotRows

``method="fast"`` is the numba Rosenbrock-W path (:mod:`.fast`, batches in SIMD lanes by
:mod:`.lanes`); ``"reference"`` the scipy Radau oracle (:mod:`.reference`). ``robot=None`` loads the shipped profile. Both paths share the
equations (:mod:`.dynamics`) and the window metrics (:mod:`.evaluate`).
"""

from __future__ import annotations

import numpy as np

from fin_designer.design import FinDesign, check_genes
from fin_designer.genome import HEIGHT, Layout
from fin_designer.errors import InputError
from fin_designer.robot import RobotProfile, RobotRows, load_robot
from fin_designer.simulate import evaluate as ev
from fin_designer.simulate.result import SCALARS, BatchResult, SwimResult, SwimSeries
from fin_designer.simulate.settings import SwimSettings

__all__ = ["swim", "swim_batch", "warm", "SwimSettings", "SwimResult", "BatchResult", "SwimSeries", "state_size"]

METHODS = ("fast", "reference")


def state_size(robot: RobotProfile) -> int:
    """Length of the state vector X, Y, psi, q_1..q_N, u, v, w, dq_1..dq_N."""
    return 6 + 2 * robot.n_segments


def _check_batch_genes(genes, n_segments: int | None = None) -> np.ndarray:
    """Genes as a C-contiguous float array, (n, 6) or, given the robot's ``n_segments``, also graded
    rows (n, 6 + 2 (N - 1)); one InputError line naming the first bad design and column."""
    arr = np.ascontiguousarray(check_genes(genes, n_segments), dtype=np.float64)
    layout = Layout.of_row(arr.shape[1], n_segments or 1)
    names, bad = layout.names, layout.invalid(arr)
    if bad.any():
        i, j = map(int, np.argwhere(bad)[0])
        raise InputError(f"design {i}: {names[j]} = {arr[i, j]} is not allowed; "
                         "give frequency, length, height and (every segment's) modulus > 0, damping >= 0, "
                         "all finite")
    return arr


def swim_batch(genes, robot: RobotProfile | RobotRows | None = None,
               settings: SwimSettings | None = None, *, heights_m=None) -> BatchResult:
    """Evaluate many designs with the fast path, in parallel over designs (numba prange).

    genes : (n, 6) SI genes in GENE_NAMES order, or graded fins (n, Layout(N).width) with
        N = robot.n_segments (:class:`fin_designer.genome.Layout`'s columns; docs/model.md "Graded
        fins"). A graded row whose segments are all equal gives bitwise the uniform row's results.
        Each design is integrated independently from rest, so results are bitwise identical
        whatever the batch size or chunking.
    robot : one RobotProfile for every row, or a :class:`~fin_designer.robot.RobotRows` (a robot
        per row: tolerance samples, perturbed coefficients). A row's result is bitwise the same
        whether its robot is the batch's only one or one row of a table.
        Rows of a layout with the planform family (``genome.HEIGHT``) carry their heights.
    heights_m : optional (n, N) segment heights, m, of planform fins (docs/model.md "Planforms"),
        in place of the height gene; None swims the rows' own (the height gene's rectangles).
    """
    from fin_designer.simulate import params

    robot = load_robot() if robot is None else robot
    arr = _check_batch_genes(genes, robot.n_segments)
    settings = SwimSettings() if settings is None else settings
    arr, heights = Layout.of_row(arr.shape[1], robot.n_segments).split(arr, HEIGHT)
    if heights is not None:
        if heights_m is not None:
            raise InputError("these genes rows carry their heights; drop heights_m")
        heights_m = heights
    if heights_m is not None:
        heights_m = np.ascontiguousarray(heights_m, dtype=np.float64)
        if heights_m.shape != (len(arr), robot.n_segments) or not np.all(np.isfinite(heights_m) & (heights_m > 0)):
            raise InputError(f"heights_m is not ({len(arr)}, {robot.n_segments}) finite heights > 0; "
                             "give one height per segment per design, in m")
    if isinstance(robot, RobotRows):
        if len(robot) != len(arr):
            raise InputError(f"RobotRows has {len(robot)} rows for {len(arr)} designs; give one robot per design")
        table = np.array([params.robot_vector(r) for r in robot.robots]).reshape(-1, params.N_ROBOT)
        raw = _integrate_batch(arr, table, settings.vector(), robot.index, heights_m)
    else:
        raw = _integrate_batch(arr, params.robot_vector(robot), settings.vector(), heights=heights_m)
    m = _metrics(raw, robot, settings)
    return BatchResult(**{k: m[k] for k in SCALARS}, failure_code=m["status"], t_end_s=m["t_end_s"])


swim_batch.robot_rows = True  #: takes a RobotRows (fin_designer.evaluation: other evaluators get one robot a call)


def swim(design: FinDesign, robot: RobotProfile | None = None, settings: SwimSettings | None = None,
         *, series: bool = False, method: str = "fast", initial_state=None) -> SwimResult:
    """Evaluate one design (model.md section 3).

    method : "fast" (numba, the one the optimiser uses) or "reference" (scipy Radau oracle).
    series : also return the time series (t, X, Y, psi, q, power, thrust). Without series or
        initial_state the fast path runs the batch kernel, bitwise equal to :func:`swim_batch`;
        with them, the single-design kernel (equal to the last bits of rounding).
    initial_state : optional state vector (length :func:`state_size`) to start from instead of
        rest, SI: X, Y (m), psi, q_1..q_N (rad), u, v (m/s), w, dq_1..dq_N (rad/s).
    """
    from fin_designer.simulate import compiling, fast, params, reference

    if not isinstance(design, FinDesign):
        raise InputError(f"swim() needs a FinDesign, got {type(design).__name__}; use FinDesign.from_genes")
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    robot = load_robot() if robot is None else robot
    settings = SwimSettings() if settings is None else settings
    n_seg = robot.n_segments
    design.segments(n_seg)  # a graded fin must have the robot's number of segments (InputError)
    y0 = np.zeros(state_size(robot))
    if initial_state is not None:
        given = np.asarray(initial_state, dtype=np.float64).reshape(-1)
        if given.shape != y0.shape or not np.all(np.isfinite(given)):
            raise InputError(f"initial_state is not {y0.size} finite numbers; give X, Y, psi, q, u, v, w, dq")
        y0 = given.copy()
    rows, heights = design.layout.split(design.to_genes(), HEIGHT)  # a planform's heights: the kernel's own argument
    genes = np.ascontiguousarray(rows[0], dtype=np.float64)
    heights = None if heights is None else np.ascontiguousarray(heights, dtype=np.float64)
    rv = params.robot_vector(robot)
    if method == "fast" and not series and initial_state is None:
        # The batch kernel itself, so swim() and swim_batch() agree bitwise (the standalone
        # kernel may round differently in the last bit when compiled outside the parallel loop).
        raw = _integrate_batch(genes[None, :], rv, settings.vector(), heights=heights)[0]
        rec = None
    elif method == "fast":
        sv = settings.vector()
        n_rec = fast.n_steps(design.frequency_Hz, sv) + 1 if series else 0
        rec = np.zeros((n_rec, fast.N_REC_FIXED + n_seg))
        with compiling.announced("scalar"):
            # heights left out for a rectangle: the specialisation simulate.warm compiles
            raw = fast.integrate_one(genes, rv, sv, y0, rec, *(() if heights is None else (heights[0],)))
        if series:
            rec = rec[: int(raw[ev.RAW_NSTEPS]) + (1 if raw[ev.RAW_STATUS] == ev.STATUS_OK else 0)]
    else:
        raw, rec = reference.integrate_reference(genes, rv, settings, y0, series=series,
                                                 heights_m=None if heights is None else heights[0])
    m = _metrics(raw[None, :], robot, settings)
    scalars = {k: (bool(m[k][0]) if k == "valid" else float(m[k][0])) for k in SCALARS}
    failure = ev.failure_text(int(m["status"][0]), float(raw[ev.RAW_T_END]), int(raw[ev.RAW_JOINT]),
                              settings.fold_limit_rad, float(m["unmasked_efficiency"][0]),
                              float(m["unmasked_power_W"][0]))
    return SwimResult(**scalars, failure=failure, design=design, robot=robot, settings=settings,
                      method=method, n_steps=int(raw[ev.RAW_NSTEPS]),
                      series=_series(rec, raw, n_seg) if series else None)


def warm(*kernels: str) -> None:
    """Compile ``kernels`` ("batch": the lane kernel of :func:`swim_batch`; "scalar": the time-series
    kernel of ``swim(..., series=True)``) now, together, under one announcement on a terminal: a
    command that will reach both pays one compile line, not two pauses. Runs a 0.1 s swim of one
    design on each; a kernel already compiled (or cached) costs about nothing."""
    from fin_designer.simulate import compiling, fast, params

    robot = load_robot()
    genes = np.array([[0.2, 1.0, 0.1, 0.03, 0.5e9, 0.05]])
    settings = SwimSettings(duration_s=0.2, window_s=0.2)
    rv, sv = params.robot_vector(robot), settings.vector()
    y0 = np.zeros(state_size(robot))
    with compiling.announced(*kernels), np.errstate(all="ignore"):
        for k in kernels:
            if k == "batch":
                _integrate_batch(genes, rv, sv)
            elif k == "scalar":
                fast.integrate_one(genes[0], rv, sv, y0, np.zeros((fast.n_steps(1.0, sv) + 1,
                                                                     fast.N_REC_FIXED + robot.n_segments)))
            else:
                raise InputError(f"unknown kernel {k!r}; use 'batch' or 'scalar'")


def _integrate_batch(genes: np.ndarray, rv: np.ndarray, sv: np.ndarray, robot_index=None, heights=None) -> np.ndarray:
    """The lane kernel, announcing on stderr the one-off numba compilation of a fresh install.
    rv: one robot vector, or a table of them with each row's ``robot_index``; heights: (n, N) or None."""
    from fin_designer.simulate import compiling, lanes

    with compiling.announced("batch"), np.errstate(all="ignore"):  # NaN lanes are normal (pure-Python mode)
        return lanes.integrate_batch(genes, rv, sv, robot_index, heights)


def _robot_value(robot, name: str):
    """A robot field for the metrics: one value, or per row when the rows' robots differ in it."""
    if not isinstance(robot, RobotRows):
        return getattr(robot, name)
    values = {getattr(r, name) for r in robot.robots}
    return next(iter(values)) if len(values) == 1 else robot.column(name)


def _metrics(raw: np.ndarray, robot: RobotProfile | RobotRows, settings: SwimSettings) -> dict[str, np.ndarray]:
    """Window metrics by the robot's servo accounting, plus its torque-speed envelope use."""
    m = ev.metrics(raw, settings.window_s, settings.duration_s, settings.fold_limit_rad,
                   regenerative=_robot_value(robot, "servo_regenerative"),
                   body_mass_kg=_robot_value(robot, "body_mass_kg"))
    m["servo_envelope_use"] = ev.envelope_use(m["peak_torque_N_m"], m["peak_shaft_speed_rad_s"],
                                              _robot_value(robot, "servo_stall_torque_N_m"),
                                              _robot_value(robot, "servo_no_load_speed_rad_s"))
    return m


def _series(rec: np.ndarray, raw: np.ndarray, n_seg: int) -> SwimSeries:
    dx, dy = raw[ev.RAW_X1] - raw[ev.RAW_X0], raw[ev.RAW_Y1] - raw[ev.RAW_Y0]
    dist = float(np.hypot(dx, dy))
    ux, uy = (dx / dist, dy / dist) if dist > 0 else (np.cos(raw[ev.RAW_PSI1]), np.sin(raw[ev.RAW_PSI1]))
    return SwimSeries(t_s=rec[:, 0].copy(), x_m=rec[:, 1].copy(), y_m=rec[:, 2].copy(), psi_rad=rec[:, 3].copy(),
                      q_rad=rec[:, 8:8 + n_seg].copy(), power_W=rec[:, 4].copy(),
                      thrust_N=rec[:, 5] * ux + rec[:, 6] * uy, shaft_power_W=rec[:, 7].copy())
