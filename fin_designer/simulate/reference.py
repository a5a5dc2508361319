"""Reference path: the same equations integrated by scipy ``solve_ivp(method="Radau")``.

This is the oracle the fast path is tested against (model.md section 6). It is deliberately plain:
an adaptive, stiffly accurate implicit Runge-Kutta method at tight tolerances, ``numpy.linalg``
for the accelerations, and the window integrals carried as seven extra ODE states so the power
integral is as accurate as the trajectory. It shares only :func:`dynamics.assemble` (the
equations) and :mod:`evaluate` (the metrics) with the fast path, not the time stepping.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from fin_designer.simulate import dynamics as dy
from fin_designer.simulate import evaluate as ev
from fin_designer.simulate import params as pa
from fin_designer.simulate.fast import N_REC_FIXED

N_ACC = 9  # int P, int F_T V_C^T (xx, xy, yx, yy), int F_T (x, y), int P_shaft, int max(P_shaft, 0)


class _System:
    """Right-hand side of state + window integrals for one design (SI)."""

    def __init__(self, genes, rv, heights_m=None):
        self.n_seg = int(rv[pa.R_N])
        heights = None if heights_m is None else np.ascontiguousarray(heights_m, dtype=np.float64)
        self.p = pa.design_params(np.asarray(genes, dtype=np.float64), rv, heights)
        self.ny = 6 + 2 * self.n_seg
        self.M, self.G, self.AF, self.F0, self.aP = dy.outputs_arrays(self.n_seg)
        self.no_wake = np.zeros(0)
        self.work = dy.workspace(self.n_seg)

    def outputs(self, t, y):
        """(zdot, power_W, F_T (2,), V_C (2,)) at time t (s) and state y."""
        n = self.n_seg
        p0 = dy.assemble(float(t), np.ascontiguousarray(y, dtype=np.float64), self.p, n,
                         self.M, self.G, self.AF, self.F0, self.aP, True, self.no_wake, self.work)
        zd = np.linalg.solve(self.M, self.G)
        power = p0 + self.aP @ zd
        force = self.F0 + self.AF @ zd
        c, s = math.cos(y[2]), math.sin(y[2])
        u, v = y[3 + n], y[4 + n]
        return zd, power, force, np.array([u * c - v * s, u * s + v * c])

    def rhs(self, t, state):
        n, ny = self.n_seg, self.ny
        y = state[:ny]
        zd, power, force, vel = self.outputs(t, y)
        out = np.empty(ny + N_ACC)
        out[0:2] = vel
        out[2] = y[5 + n]
        out[3:3 + n] = y[6 + n:ny]
        out[3 + n:ny] = zd
        out[ny] = power
        out[ny + 1:ny + 5] = np.outer(force, vel).ravel()
        out[ny + 5:ny + 7] = force
        shaft = self.shaft_power(t, y)
        out[ny + 7] = shaft
        out[ny + 8] = max(shaft, 0.0)
        return out

    def shaft_power(self, t, y):
        """Servo shaft power tau dtheta0/dt (W) at time t and state y."""
        y = np.ascontiguousarray(y[:self.ny], dtype=np.float64)
        return dy.shaft_torque(y, self.p, self.n_seg) * dy.servo(float(t), self.p)[1]


def integrate_reference(genes, rv, settings, y0=None, series: bool = False, heights_m=None):
    """Raw row (evaluate.RAW_* layout) for one design, and the series array or None.

    genes : (6,) SI, or a graded row (width genome.Layout(N).width); rv : robot vector (params.robot_vector); settings : SwimSettings.
    y0 : optional initial state (6 + 2N,), default rest. heights_m : (N,) a planform's segment
    heights, m, or None (params.design_params). The series has the fast path's columns
    (t, X, Y, psi, P, Fx, Fy, P_shaft, q_1..q_N) at the solver's own steps.
    """
    sysm = _System(genes, rv, heights_m)
    n, ny = sysm.n_seg, sysm.ny
    fold = settings.fold_limit_rad
    t_win = settings.duration_s - settings.window_s
    state = np.zeros(ny + N_ACC)
    if y0 is not None:
        state[:ny] = y0

    def folded(t, s):
        return fold - np.max(np.abs(s[3:3 + n]))

    folded.terminal = True
    raw = np.zeros(ev.N_RAW)
    pieces = []
    status = ev.STATUS_OK
    t_end = settings.duration_s
    t_mid = t_win + 0.5 * settings.window_s
    for t0, t1 in ((0.0, t_win), (t_win, t_mid), (t_mid, settings.duration_s)):
        if t1 <= t0:
            continue
        if t0 == t_win:
            raw[ev.RAW_X0], raw[ev.RAW_Y0], raw[ev.RAW_PSI0] = state[0], state[1], state[2]
            state[ny:] = 0.0
        if t0 == t_mid:
            raw[ev.RAW_XM], raw[ev.RAW_YM], raw[ev.RAW_TMID] = state[0], state[1], t_mid
        with np.errstate(all="ignore"):
            sol = solve_ivp(sysm.rhs, (t0, t1), state, method="Radau", rtol=settings.reference_rtol,
                            atol=settings.reference_atol, events=folded)
        pieces.append((sol.t, sol.y))
        state = sol.y[:, -1].copy()
        if sol.status == 1:
            status, t_end = ev.STATUS_FOLDED, float(sol.t_events[0][0])
            state = sol.y_events[0][0].copy()
            break
        if sol.status != 0 or not np.all(np.isfinite(state)):
            status, t_end = ev.STATUS_NONFINITE, float(sol.t[-1])
            break
    qs = np.concatenate([np.abs(y[3:3 + n]) for _, y in pieces], axis=1)
    raw[ev.RAW_STATUS] = status
    raw[ev.RAW_T_END] = t_end
    raw[ev.RAW_X1], raw[ev.RAW_Y1], raw[ev.RAW_PSI1] = state[0], state[1], state[2]
    raw[ev.RAW_EP:ev.RAW_FY + 1] = state[ny:ny + 7]
    raw[ev.RAW_SHAFT], raw[ev.RAW_SHAFT_POS] = state[ny + 7], state[ny + 8]
    for t, y in pieces:  # peaks at the solver's steps inside the window
        for tk, yk in zip(t[t >= t_win], y.T[t >= t_win]):
            raw[ev.RAW_TAU_PEAK] = max(raw[ev.RAW_TAU_PEAK], abs(dy.shaft_torque(
                np.ascontiguousarray(yk[:ny]), sysm.p, n)))
            raw[ev.RAW_OM_PEAK] = max(raw[ev.RAW_OM_PEAK], abs(dy.servo(float(tk), sysm.p)[1]))
    raw[ev.RAW_QMAX] = float(np.nanmax(qs)) if qs.size else 0.0
    raw[ev.RAW_NSTEPS] = sum(len(t) - 1 for t, _ in pieces)
    if status == ev.STATUS_FOLDED:
        raw[ev.RAW_QMAX] = max(raw[ev.RAW_QMAX], float(np.max(np.abs(state[3:3 + n]))))
        raw[ev.RAW_JOINT] = 1 + int(np.argmax(np.abs(state[3:3 + n])))
    rec = None
    if series:
        t_all = np.concatenate([t if i == 0 else t[1:] for i, (t, _) in enumerate(pieces)])
        y_all = np.concatenate([y if i == 0 else y[:, 1:] for i, (_, y) in enumerate(pieces)], axis=1)
        rec = np.empty((t_all.size, N_REC_FIXED + n))
        for j, (t, y) in enumerate(zip(t_all, y_all.T)):
            _, power, force, vel = sysm.outputs(t, y[:ny])
            rec[j, :4] = t, y[0], y[1], y[2]
            rec[j, 4], rec[j, 5:7] = power + force @ vel, force  # rate of working, frame of C
            rec[j, 7] = sysm.shaft_power(t, y)
            rec[j, N_REC_FIXED:] = y[3:3 + n]
    return raw, rec


def trajectory(genes, rv, y0, t_end_s: float, *, rtol: float = 1e-10, atol: float = 1e-12, n_out: int = 50,
               heights_m=None):
    """The full state (n_out, 6 + 2N) at n_out times in [0, t_end_s] from ``y0`` (Radau).

    For invariant tests (energy) that need every state component, not just the metrics.
    """
    sysm = _System(genes, rv, heights_m)
    ny = sysm.ny

    def rhs(t, y):
        return sysm.rhs(t, np.concatenate([y, np.zeros(N_ACC)]))[:ny]

    t_eval = np.linspace(0.0, t_end_s, n_out)
    sol = solve_ivp(rhs, (0.0, t_end_s), np.asarray(y0, dtype=np.float64), method="Radau", rtol=rtol,
                    atol=atol, t_eval=t_eval)
    return sol.t, sol.y.T
