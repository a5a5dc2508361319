"""Fit robot-profile coefficients to tank trials (bounded nonlinear least squares on the fast path).

Residuals, one per fin and measured quantity, in units of the measurement's standard error::

    r_speed,i = (v_sim,i(c) - mean v_i) / (s_i / sqrt(n_i))
    r_power,i = (P_sim,i(c) - mean P_i) / (s_P,i / sqrt(n_P,i))     (fins with a measured power_W)

s_i is the fin's trial-to-trial standard deviation, or the pooled one of all fins when the fin has
one trial (or identical trials). Coefficients are fitted as theta = ln(c / c_start) within a factor
:data:`BOUND_FACTOR` either way, with :func:`scipy.optimize.least_squares` (trust region
reflective) over :func:`fin_designer.simulate.swim_batch`; the Jacobian by forward differences
during the search and by central differences at the solution. cov(theta) = (J^T J)^-1 s2,
s2 = max(1, chi2 / dof) when dof > 0, else 1 (a fit worse than the trial scatter widens the
errors, never narrows them); se(c) = c se(theta) (delta method). The refusals (a coefficient not
identifiable from these trials, a near-singular Jacobian, ...) and leave-one-fin-out:
docs/validation.md, "Fitting the robot".
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import msgspec
import numpy as np

from fin_designer.errors import InputError
from fin_designer.robot import RobotProfile, RobotRows
from fin_designer.simulate import swim_batch
from fin_designer.validate.compare import settings_for
from fin_designer.validate.trials import Trials

BOUND_FACTOR = 1e3
MAX_CONDITION = 1e5
STEP = 1e-4  # finite-difference step in theta (a relative change of the coefficient)
PENALTY = 1e3  # residual of a fin the model calls invalid at a trial point (in standard errors)


class FitError(InputError):
    """The requested fit is underdetermined or cannot be estimated from these trials."""


@dataclass(frozen=True)
class Coefficient:
    name: str        # table.key in the profile file
    field: str       # RobotProfile field
    start: float
    value: float
    se: float
    at_bound: bool


@dataclass(frozen=True)
class LeaveOneOut:
    name: str
    predicted_m_s: float
    measured_m_s: float
    error_m_s: float
    problem: str | None


@dataclass(frozen=True)
class FitResult:
    coefficients: tuple[Coefficient, ...]
    correlation: np.ndarray
    chi2: float
    dof: int
    scale: float
    fins: tuple[str, ...]
    speed_residuals_m_s: np.ndarray   # simulated - measured mean, fitted profile
    power_residuals_W: np.ndarray     # NaN where no power was measured
    used_power: bool
    pooled_sd: bool
    condition: float
    lofo: tuple[LeaveOneOut, ...]
    lofo_rms_m_s: float
    robot: RobotProfile
    n_swims: int
    message: str

    def as_dict(self) -> dict:
        return {
            "coefficients": [asdict(c) for c in self.coefficients],
            "correlation": self.correlation.tolist(), "chi2": self.chi2, "dof": self.dof, "scale": self.scale,
            "fins": list(self.fins), "speed_residuals_m_s": self.speed_residuals_m_s.tolist(),
            "power_residuals_W": self.power_residuals_W.tolist(), "used_power": self.used_power,
            "pooled_sd": self.pooled_sd, "condition": self.condition,
            "leave_one_out": [asdict(r) for r in self.lofo], "leave_one_out_rms_m_s": self.lofo_rms_m_s,
            "n_swims": self.n_swims, "message": self.message,
        }


def _sigmas(samples: list[np.ndarray]) -> tuple[np.ndarray, bool]:
    """Standard error of each fin's mean; pooled sd where a fin has one trial. (sigmas, pooled used)."""
    multi = [s for s in samples if s.size > 1 and np.std(s, ddof=1) > 0]
    pooled = math.sqrt(sum(np.var(s, ddof=1) * (s.size - 1) for s in multi) / sum(s.size - 1 for s in multi)) \
        if multi else math.nan
    out, used = [], False
    for s in samples:
        sd = float(np.std(s, ddof=1)) if s.size > 1 else 0.0
        if sd <= 0:
            sd, used = pooled, True
        out.append(sd / math.sqrt(s.size))
    return np.array(out), used


class _Problem:
    """Residuals and Jacobian of a fit to a subset of the fins (indices ``idx``)."""

    def __init__(self, trials: Trials, robot: RobotProfile, fields: list[str], idx: list[int]):
        self.robot, self.fields = robot, fields
        self.settings = settings_for(trials)
        self.genes = trials.genes(robot.n_segments)[idx]
        fins = [trials.fins[i] for i in idx]
        self.fin_names = [f.name for f in fins]
        self.start = np.array([getattr(robot, f) for f in fields], dtype=float)
        self.v = np.array([f.mean_m_s for f in fins])
        self.sv, pooled_v = _sigmas([f.speeds_m_s for f in fins])
        self.has_p = np.array([f.power_W.size > 0 for f in fins])
        self.used_power = bool(self.has_p.any())
        self.p = np.array([np.mean(f.power_W) if f.power_W.size else math.nan for f in fins])
        sp, pooled_p = _sigmas([f.power_W for f in fins if f.power_W.size]) if self.used_power else (np.array([]), False)
        self.sp = np.full(len(fins), math.nan)
        self.sp[self.has_p] = sp
        self.pooled = pooled_v or pooled_p
        if not np.all(np.isfinite(self.sv)) or (self.used_power and not np.all(np.isfinite(sp))):
            what = "speed" if not np.all(np.isfinite(self.sv)) else "power"
            raise FitError(f"no fin has two different {what} trials, so the trial-to-trial scatter is unknown "
                           f"and no fit uncertainty can be given; swim each fin at least twice")
        self.n_swims = 0
        self._cache: dict[bytes, np.ndarray] = {}

    def robot_at(self, theta) -> RobotProfile:
        return robot_at(self.robot, self.fields, self.start, theta)

    def simulate(self, theta, genes=None):
        batch = swim_batch(self.genes if genes is None else genes, self.robot_at(theta), self.settings)
        self.n_swims += len(batch)
        return batch.speed_m_s, batch.power_W

    def residuals(self, theta) -> np.ndarray:
        return self._evaluate(theta)[0]

    def _key(self, theta) -> bytes:
        return np.asarray(theta, dtype=float).tobytes()

    def _store(self, theta, v, p) -> None:
        r = (v - self.v) / self.sv
        if self.used_power:
            r = np.concatenate([r, ((p - self.p) / self.sp)[self.has_p]])
        self._cache[self._key(theta)] = (np.where(np.isfinite(r), r, PENALTY), np.isfinite(v))

    def prefetch(self, thetas) -> None:
        """Swim every point of ``thetas`` not yet known in one batch, each point's fins on its own
        robot (the same numbers as one :meth:`simulate` per point)."""
        todo, seen = [], set()
        for t in thetas:
            t = np.asarray(t, dtype=float)
            if self._key(t) not in self._cache and self._key(t) not in seen:
                seen.add(self._key(t))
                todo.append(t)
        if len(todo) < 2:
            return
        m = len(self.genes)
        batch = swim_batch(np.concatenate([self.genes] * len(todo)),
                           RobotRows.stacked([self.robot_at(t) for t in todo], m), self.settings)
        self.n_swims += len(batch)
        for k, t in enumerate(todo):
            self._store(t, batch.speed_m_s[k * m:(k + 1) * m], batch.power_W[k * m:(k + 1) * m])

    def _evaluate(self, theta) -> tuple[np.ndarray, np.ndarray]:
        """(residuals, valid per fin) at ``theta``; an invalid fin's residuals are :data:`PENALTY`."""
        key = self._key(theta)
        if key not in self._cache:
            self._store(theta, *self.simulate(theta))
        return self._cache[key]

    def _steps(self, theta, central: bool, with_theta: bool = True) -> list[list[np.ndarray]]:
        """The finite-difference points of each coefficient, swum together first (with
        ``theta`` itself unless ``with_theta`` is False)."""
        out = _step_points(theta, central)
        self.prefetch(([theta] if with_theta else []) + [pt for pts in out for pt in pts])
        return out

    def unidentifiable(self, theta, central: bool = False) -> dict[int, str]:
        """Coefficients whose finite-difference step cannot measure a slope, index -> why: the step
        changes which fins the model calls valid (a cliff, read as a slope it would be a penalty
        over a step), or changes no residual at all."""
        theta = np.asarray(theta, dtype=float)
        steps = self._steps(theta, central)
        r0, ok0 = self._evaluate(theta)
        out = {}
        for j, points in enumerate(steps):
            flips = set()
            moved = False
            for pt in points:
                r, ok = self._evaluate(pt)
                flips |= {int(i) for i in np.flatnonzero(ok != ok0)}
                moved |= bool(np.any(r != r0))
            if flips:
                out[j] = (f"a {STEP:.0e} relative step changes whether the model calls "
                          f"{', '.join(self.fin_names[i] for i in sorted(flips))} valid (a fold cliff inside the step)")
            elif not moved:
                out[j] = f"it does not change the simulated speed or power of these fins (a {STEP:.0e} relative step)"
        return out

    def jacobian(self, theta, central: bool = False) -> np.ndarray:
        theta = np.asarray(theta, dtype=float)
        cols = []
        for points in self._steps(theta, central, with_theta=not central):
            if central:
                cols.append((self.residuals(points[0]) - self.residuals(points[1])) / (2 * STEP))
            else:
                cols.append((self.residuals(points[0]) - self.residuals(theta)) / STEP)
        return np.column_stack(cols)


def _step_points(theta: np.ndarray, central: bool) -> list[list[np.ndarray]]:
    """Each coefficient's finite-difference points: theta +- :data:`STEP` along it (central), or theta + STEP."""
    out = []
    for j in range(theta.size):
        e = np.zeros_like(theta)
        e[j] = STEP
        out.append([theta + e, theta - e] if central else [theta + e])
    return out


def robot_at(robot: RobotProfile, fields, start, theta) -> RobotProfile:
    """``robot`` with coefficients ``fields`` at ``start * exp(theta)``: the fit's parametrisation
    theta = ln(c / c_start)."""
    values = np.asarray(start, dtype=float) * np.exp(np.asarray(theta, dtype=float))
    return msgspec.structs.replace(robot, **{f: float(c) for f, c in zip(fields, values)})


@dataclass(frozen=True)
class Sensitivities:
    """Speed and power of genes rows and their slopes in theta = ln(c / c_start), the fit's Jacobian
    before its division by the measurement's standard error. ``ok``: the model calls the row valid
    at the point and at every step, so its slopes are measured (not a fold cliff inside the step)."""

    speed_m_s: np.ndarray      # (n,)
    power_W: np.ndarray        # (n,)
    efficiency: np.ndarray     # (n,)
    d_speed: np.ndarray        # (n, k) d v / d theta_j, m/s
    d_power: np.ndarray        # (n, k) d P / d theta_j, W
    d_efficiency: np.ndarray   # (n, k)
    ok: np.ndarray             # (n,) bool
    n_swims: int
    servo_envelope_use: np.ndarray  # (n,) at the point (> 1: beyond the servo's torque-speed envelope)


def sensitivities(genes, robot: RobotProfile, fields, settings=None, central: bool = True) -> Sensitivities:
    """The slopes ``--fit`` uses at the profile's own values (theta = 0; step :data:`STEP`, central
    differences as at the solution), for any genes rows: one :func:`swim_batch` call for the point
    and every step (a robot per row block, :class:`fin_designer.robot.RobotRows`)."""
    from fin_designer.simulate import SwimSettings

    settings = SwimSettings() if settings is None else settings
    genes = np.asarray(genes, dtype=float)
    start = np.array([getattr(robot, f) for f in fields], dtype=float)
    theta = np.zeros(len(fields))
    n = len(genes)
    points = [theta] + [pt for pts in _step_points(theta, central) for pt in pts]
    # every step's robot is a row block of one batch (RobotRows): one swim_batch call in all,
    # each row bitwise what a call per step gives
    robots = [robot_at(robot, fields, start, pt) for pt in points]
    allb = swim_batch(np.concatenate([genes] * len(points)), RobotRows.stacked(robots, n), settings)
    v, p, e = (np.asarray(getattr(allb, k)).reshape(len(points), n) for k in ("speed_m_s", "power_W", "efficiency"))
    ok = np.all(np.isfinite(v) & np.isfinite(p), axis=0)  # valid at the point and at every step
    # each coefficient's points after the point itself: + and - (central), or + against the point
    up, down = (slice(1, None, 2), slice(2, None, 2)) if central else (slice(1, None), slice(0, 1))
    h = (2 if central else 1) * STEP
    dv, dp, de = ((x[up] - x[down]).T / h for x in (v, p, e))
    return Sensitivities(v[0], p[0], e[0], dv, dp, de, ok, n * len(points), np.asarray(allb.servo_envelope_use)[:n])


def _check_jacobian(J: np.ndarray, names: list[str], where: str) -> float:
    """Condition number of the column-scaled Jacobian; FitError when a column is zero or it is near-singular."""
    norms = np.linalg.norm(J, axis=0)
    for name, nrm in zip(names, norms):
        if not nrm > 0:
            raise FitError(f"{name} does not change the simulated speed (or power) of these fins {where}; "
                           f"drop it from --fit")
    s, vt = np.linalg.svd(J / norms, compute_uv=True)[1:]
    cond = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    if cond > MAX_CONDITION:
        null = np.abs(vt[-1])
        involved = [names[k] for k in range(len(names)) if null[k] >= 0.3 * null.max()]
        pair = ", ".join(involved[:-1]) + " and " + involved[-1] if len(involved) > 1 else involved[0]
        raise FitError(f"the fit is near-singular {where}: {pair} change the simulated results almost alike "
                       f"(condition number {cond:.2g} > {MAX_CONDITION:.0e}); fit fewer coefficients, or add fins "
                       f"(or power measurements) that tell them apart")
    return cond


def _check_identifiable(prob: _Problem, names: list[str], theta, where: str, central: bool = False) -> None:
    """FitError naming every coefficient whose slope cannot be measured here (:meth:`_Problem.unidentifiable`):
    it is not identifiable from these trials, so no value and no standard error is given for it."""
    bad = prob.unidentifiable(theta, central)
    if bad:
        raise FitError("; ".join(f"{names[j]} is not identifiable from these trials {where}: {why}"
                                 for j, why in bad.items())
                       + "; drop it from --fit (no standard error can be given for it)")


def _solve(prob: _Problem, names: list[str], theta0):
    from scipy.optimize import least_squares

    lim = math.log(BOUND_FACTOR)
    _check_identifiable(prob, names, np.asarray(theta0, dtype=float), "at the starting profile")
    _check_jacobian(prob.jacobian(np.zeros(len(names))), names, "at the starting profile")
    return least_squares(prob.residuals, np.asarray(theta0, dtype=float), jac=prob.jacobian, bounds=(-lim, lim),
                         method="trf", x_scale=1.0, xtol=1e-10, ftol=1e-12, gtol=1e-12, max_nfev=60)


def fit_profile(trials: Trials, robot: RobotProfile, coefficients: list[tuple[str, str]], *,
                leave_one_out: bool = True) -> FitResult:
    """Fit the named profile coefficients ((name, field) pairs) to the trials; see the module doc."""
    names = [n for n, _ in coefficients]
    fields = [f for _, f in coefficients]
    n_fins = len(trials.fins)
    if len(names) > n_fins:
        raise FitError(f"fitting {len(names)} coefficients to {n_fins} distinct fin(s) is underdetermined; "
                       f"fit at most {n_fins}, or swim more distinct fins")
    for name, field in coefficients:
        if not getattr(robot, field) > 0:
            raise FitError(f"{name} is 0 in the starting profile; the fit scales it, so give it a positive "
                           f"starting value in the --robot file")
    prob = _Problem(trials, robot, fields, list(range(n_fins)))
    v0, _ = prob.simulate(np.zeros(len(names)))
    bad = [fin.name for fin, v in zip(trials.fins, v0) if not math.isfinite(v)]
    if bad:
        raise FitError(f"the model calls {', '.join(bad)} invalid on the starting profile; remove it from the "
                       f"trials or start from another --robot")
    sol = _solve(prob, names, np.zeros(len(names)))
    theta = sol.x
    _check_identifiable(prob, names, theta, "at the fitted values", central=True)
    J = prob.jacobian(theta, central=True)
    cond = _check_jacobian(J, names, "at the fitted values")
    r = prob.residuals(theta)
    chi2 = float(r @ r)
    dof = r.size - theta.size
    scale = max(1.0, chi2 / dof) if dof > 0 else 1.0
    cov = np.linalg.inv(J.T @ J) * scale
    se_theta = np.sqrt(np.diag(cov))
    corr = cov / np.outer(se_theta, se_theta)
    values = prob.start * np.exp(theta)
    lim = math.log(BOUND_FACTOR)
    coefs = tuple(Coefficient(n, f, float(s), float(v), float(v * e), bool(abs(t) > lim * (1 - 1e-6)))
                  for n, f, s, v, e, t in zip(names, fields, prob.start, values, se_theta, theta))
    # The fitted coefficients' covariance in their own SI units (delta method: cov(c) = c c^T cov(theta)),
    # written as the profile's [fit] table so robustness samples the fitted coefficients.
    cov_c = cov * np.outer(values, values)
    fitted = msgspec.structs.replace(prob.robot_at(theta), name=f"{robot.name}-fitted",
                                     fit_coefficients=tuple(names), fit_covariance=tuple(map(tuple, cov_c.tolist())))
    v, p = prob.simulate(theta)
    lofo, lofo_swims = _leave_one_out(trials, robot, fields, names, theta) if leave_one_out else ((), 0)
    errs = np.array([x.error_m_s for x in lofo if x.problem is None])
    return FitResult(
        coefficients=coefs, correlation=corr, chi2=chi2, dof=dof, scale=scale, fins=tuple(trials.names()),
        speed_residuals_m_s=v - prob.v, power_residuals_W=p - prob.p, used_power=prob.used_power,
        pooled_sd=prob.pooled, condition=cond, lofo=lofo,
        lofo_rms_m_s=float(np.sqrt(np.mean(errs ** 2))) if errs.size else math.nan,
        robot=fitted, n_swims=prob.n_swims + lofo_swims, message=str(sol.message))


def _leave_one_out(trials, robot, fields, names, theta_full) -> tuple[tuple[LeaveOneOut, ...], int]:
    out, swims = [], 0
    n = len(trials.fins)
    for k in range(n):
        fin = trials.fins[k]
        rest = [i for i in range(n) if i != k]
        problem, pred = None, math.nan
        if len(names) > len(rest):
            problem = f"needs more than {len(names)} other fins"
        else:
            try:
                prob = _Problem(trials, robot, fields, rest)
                sol = _solve(prob, names, theta_full)
                v, _ = prob.simulate(sol.x, trials.genes(robot.n_segments)[[k]])
                pred = float(v[0])
                swims += prob.n_swims
                if not math.isfinite(pred):
                    problem = "the model calls the fin invalid on that fit"
            except FitError as exc:
                problem = str(exc)
        out.append(LeaveOneOut(fin.name, pred, fin.mean_m_s, pred - fin.mean_m_s, problem))
    return tuple(out), swims
