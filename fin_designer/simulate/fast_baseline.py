"""FROZEN BASELINE (do not edit): the fast path as it was before the SIMD lane kernel (:mod:`.lanes`),
kept so benchmarks/bench_simulate.py can time the old kernel against the new one in the same
process, and tests can check the new kernel reproduces it. Imported only by the benchmark and
tests; the package itself uses :mod:`.fast` and :mod:`.lanes`.

Fast path: a linearly implicit 2-stage Rosenbrock-W step (ROS2), batched over designs with numba.

Scheme (Verwer, Spee, Blom & Hundsdorfer 1999, "ROS2"): with gamma = 1 - 1/sqrt(2),

    (I - gamma dt J) k1 = f(t, y)
    (I - gamma dt J) k2 = f(t + dt, y + dt k1) - 2 k1
    y+ = y + dt (3/2 k1 + 1/2 k2)

It is second order for ANY matrix J (a W-method) and L-stable when J is exact (both roots
gamma = 1 -+ 1/sqrt(2) of gamma^2 - 2 gamma + 1/2 = 0 are; the smaller has the smaller error
constant: measured 10x smaller speed error at 60 steps per beat), so J only has to hold the
stiff part: the joint springs and dampers and the kinematic q' = dq. For that J the
linear system collapses onto the speeds as

    (M + gamma dt C + gamma^2 dt^2 K) k_z = M r_z - gamma dt K r_q,   k_q = r_q + gamma dt k_z[q]

which is the "M + dt C + dt^2 K" of implicit structural dynamics: stiff short fins (natural
frequencies ~ 5,000 rad/s) stay stable at steps tied to the beat, dt = 1 / (F steps_per_period).
Window integrals (power, F_T V_C^T, F_T) use the velocity-only form of
:func:`dynamics.wake_quantities` on accepted steps: evaluating the power from pointwise
accelerations would amplify the stiff modes' position error by omega^2 (measured: first-order
convergence of the power on short stiff fins).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fin_designer.simulate import dynamics as dy
from fin_designer.simulate import evaluate as ev
from fin_designer.simulate import params as pa
from fin_designer.simulate import settings as st
from fin_designer.simulate import threads  # noqa: F401  (fixes numba's threading layer first)
from fin_designer.simulate.trig import sincos

GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
N_REC_FIXED = 8  # record columns before the joint angles: t, X, Y, psi, P, Fx, Fy, P_shaft


@njit(cache=True, error_model="numpy")
def step_plan(freq, sv):
    """(n_pre, dt_pre, n_win, dt_win): steps before and inside the window, tied to the beat."""
    dt0 = min(1.0 / (freq * sv[st.S_SPP]), sv[st.S_MAX_STEP])
    pre = sv[st.S_DURATION] - sv[st.S_WINDOW]
    n_pre = int(math.ceil(pre / dt0 - 1e-9)) if pre > 0.0 else 0
    n_win = max(1, int(math.ceil(sv[st.S_WINDOW] / dt0 - 1e-9)))
    dt_pre = pre / n_pre if n_pre > 0 else 0.0
    return n_pre, dt_pre, n_win, sv[st.S_WINDOW] / n_win


@njit(cache=True, error_model="numpy")
def _accelerations(t, y, p, n_seg, M, Mc, G, AF, F0, aP, zd, outputs, wk, no_wake):
    """zdot = M^-1 G at (t, y); returns (ok, P, Fx, Fy) (NaN unless ``outputs``). Leaves M, G."""
    nz = 3 + n_seg
    p0 = dy.assemble(t, y, p, n_seg, M, G, AF, F0, aP, outputs, no_wake, wk)
    Mc[:, :] = M
    if not dy.cholesky(Mc, nz):
        return False, math.nan, math.nan, math.nan
    dy.cholesky_solve(Mc, nz, G, zd)
    if not outputs:
        return True, math.nan, math.nan, math.nan
    power = p0
    fx = F0[0]
    fy = F0[1]
    for r in range(nz):
        power += aP[r] * zd[r]
        fx += AF[0, r] * zd[r]
        fy += AF[1, r] * zd[r]
    return True, power, fx, fy


@njit(cache=True, error_model="numpy")
def integrate_one(genes, rv, sv, y0, rec):
    """Swim one design from state ``y0``; returns the raw row (evaluate.RAW_* layout).

    genes : (6,) SI genes; rv : robot vector; sv : settings vector; y0 : (6 + 2N,) initial state.
    rec : (n_rec, 8 + N) series buffer filled with t, X, Y, psi, P, Fx, Fy, P_shaft, q_1..q_N at every
        step (n_rec = total steps + 1), or shape (0, 7 + N) for no series.
    The window integrals use the velocity-only form of dynamics.wake_quantities between
    accepted steps (trapezoid, plus exact differences of E_a and Pi).
    """
    n_seg = int(rv[pa.R_N])
    nz = 3 + n_seg
    ny = 6 + 2 * n_seg
    p = pa.design_params(genes, rv)
    n_pre, dt_pre, n_win, dt_win = step_plan(genes[1], sv)
    t_win = sv[st.S_DURATION] - sv[st.S_WINDOW]
    fold = sv[st.S_FOLD]
    kq = p[dy.I_K]
    cq = p[dy.I_C]

    M = np.empty((nz, nz))
    Ms = np.empty((nz, nz))
    Mc = np.empty((nz, nz))
    W = np.empty((nz, nz))
    G = np.empty(nz)
    Gs = np.empty(nz)
    AF = np.empty((2, nz))
    F0 = np.empty(2)
    aP = np.empty(nz)
    zd = np.empty(nz)
    zds = np.empty(nz)
    rhs = np.empty(nz)
    k1 = np.empty(ny)
    k2 = np.empty(ny)
    wq0 = np.empty(dy.N_WQ)
    wq1 = np.empty(dy.N_WQ)
    wk = dy.workspace(n_seg)
    no_wake = np.zeros(0)
    y = y0.copy()
    ys = np.empty(ny)

    raw = np.zeros(ev.N_RAW)
    ps0 = 0.0  # shaft power at the previous accepted window step, W
    n_mid = n_pre + n_win // 2
    qmax = 0.0
    for k in range(n_seg):
        qmax = max(qmax, abs(y[3 + k]))
    recording = rec.shape[0] > 0
    t = 0.0
    status = ev.STATUS_OK
    joint = 0
    n_total = n_pre + n_win
    steps = 0
    vx0 = 0.0
    vy0 = 0.0
    # The servo state at the step's start: stage 2 of step n is evaluated at the start of step
    # n + 1 (the same grid time), so each step computes the servo once.
    th0, dth0, ddth0 = dy.servo(0.0, p)
    for n in range(n_total):
        in_window = n >= n_pre
        dt = dt_win if in_window else dt_pre
        t = (n - n_pre) * dt_win + t_win if in_window else n * dt_pre
        t_next = (n + 1 - n_pre) * dt_win + t_win if n + 1 >= n_pre else (n + 1) * dt_pre
        if n == n_pre:
            raw[ev.RAW_X0] = y[0]
            raw[ev.RAW_Y0] = y[1]
            raw[ev.RAW_PSI0] = y[2]
        if n == n_mid:
            raw[ev.RAW_XM] = y[0]
            raw[ev.RAW_YM] = y[1]
            raw[ev.RAW_TMID] = t
        if recording:
            ok, pw, fx, fy = _accelerations(t, y, p, n_seg, M, Mc, G, AF, F0, aP, zd, True, wk, no_wake)
            _record(rec, n, t, y, pw, fx, fy, n_seg, p)
        # Stage 1 at (t, y): only M and G are needed (and, in the window, the wake quantities
        # at this accepted state, from the same trigonometry).
        sp, cp = sincos(y[2])
        vx1 = y[3 + n_seg] * cp - y[4 + n_seg] * sp
        vy1 = y[3 + n_seg] * sp + y[4 + n_seg] * cp
        if in_window:
            dy.assemble_body(th0, dth0, ddth0, y, p, n_seg, M, G, AF, F0, aP, False, wq1, wk)
            dy.to_world(cp, sp, AF, F0, wq1, False)
            ps1 = _shaft_sample(raw, y, p, n_seg, dth0)
            if n > n_pre:
                _window_increment(raw, dt_win, wq0, wq1, vx0, vy0, vx1, vy1)
                _shaft_increment(raw, dt_win, ps0, ps1)
            ps0 = ps1
            for k in range(dy.N_WQ):
                wq0[k] = wq1[k]
            vx0 = vx1
            vy0 = vy1
        else:
            dy.assemble_body(th0, dth0, ddth0, y, p, n_seg, M, G, AF, F0, aP, False, no_wake, wk)
        gdt = GAMMA * dt
        for r in range(nz):
            for c in range(nz):
                W[r, c] = M[r, c]
        for k in range(n_seg):
            W[3 + k, 3 + k] += gdt * cq + gdt * gdt * kq
        if not dy.cholesky(W, nz):
            status = ev.STATUS_NONFINITE
            break
        for r in range(nz):
            rhs[r] = G[r]
        for k in range(n_seg):
            rhs[3 + k] -= gdt * kq * y[3 + nz + k]
        dy.cholesky_solve_at(W, nz, rhs, k1, 3 + n_seg)
        k1[0] = vx1
        k1[1] = vy1
        k1[2] = y[5 + n_seg]
        for k in range(n_seg):
            k1[3 + k] = y[3 + nz + k] + gdt * k1[3 + nz + k]
        for i in range(ny):
            ys[i] = y[i] + dt * k1[i]
        # Stage 2 at (t + dt, y + dt k1): zdot = Ms^-1 Gs (Ms factorised in place, not kept).
        th0, dth0, ddth0 = dy.servo(t_next, p)
        dy.assemble_body(th0, dth0, ddth0, ys, p, n_seg, Ms, Gs, AF, F0, aP, False, no_wake, wk)
        if not dy.cholesky(Ms, nz):
            status = ev.STATUS_NONFINITE
            break
        dy.cholesky_solve(Ms, nz, Gs, zds)
        sp, cp = sincos(ys[2])
        k2[0] = ys[3 + n_seg] * cp - ys[4 + n_seg] * sp - 2.0 * k1[0]
        k2[1] = ys[3 + n_seg] * sp + ys[4 + n_seg] * cp - 2.0 * k1[1]
        k2[2] = ys[5 + n_seg] - 2.0 * k1[2]
        for k in range(n_seg):
            k2[3 + k] = ys[3 + nz + k] - 2.0 * k1[3 + k]
        for r in range(nz):
            zds[r] -= 2.0 * k1[3 + n_seg + r]
        for r in range(nz):
            acc = 0.0
            for c in range(nz):
                acc += M[r, c] * zds[c]
            rhs[r] = acc
        for k in range(n_seg):
            rhs[3 + k] -= gdt * kq * k2[3 + k]
        dy.cholesky_solve_at(W, nz, rhs, k2, 3 + n_seg)
        for k in range(n_seg):
            k2[3 + k] += gdt * k2[3 + nz + k]
        finite = True
        for i in range(ny):
            y[i] += dt * (1.5 * k1[i] + 0.5 * k2[i])
            if not math.isfinite(y[i]):
                finite = False
        steps += 1
        t = t_next
        if not finite:
            status = ev.STATUS_NONFINITE
            break
        for k in range(n_seg):
            aq = abs(y[3 + k])
            if aq > qmax:
                qmax = aq
            if aq > fold and status == ev.STATUS_OK:
                status = ev.STATUS_FOLDED
                joint = k + 1
        if status != ev.STATUS_OK:
            break
    if status == ev.STATUS_OK:
        t = sv[st.S_DURATION]
        dy.wake_quantities(t, y, p, n_seg, wq1)
        vx1, vy1 = dy.body_world_velocity(y, n_seg)
        _window_increment(raw, dt_win, wq0, wq1, vx0, vy0, vx1, vy1)
        _shaft_increment(raw, dt_win, ps0, _shaft_sample(raw, y, p, n_seg, dy.servo(t, p)[1]))
        if recording:
            ok, pw, fx, fy = _accelerations(t, y, p, n_seg, M, Mc, G, AF, F0, aP, zd, True, wk, no_wake)
            _record(rec, n_total, t, y, pw, fx, fy, n_seg, p)
    raw[ev.RAW_STATUS] = status
    raw[ev.RAW_T_END] = t
    raw[ev.RAW_X1] = y[0]
    raw[ev.RAW_Y1] = y[1]
    raw[ev.RAW_PSI1] = y[2]
    raw[ev.RAW_QMAX] = qmax
    raw[ev.RAW_NSTEPS] = steps
    raw[ev.RAW_JOINT] = joint
    return raw


@njit(cache=True, error_model="numpy")
def _window_increment(raw, dt, wq0, wq1, vx0, vy0, vx1, vy1):
    """Add one step's share of the window integrals (velocity-only form, second order)."""
    h = 0.5 * dt
    dpx = wq1[dy.WQ_PIX] - wq0[dy.WQ_PIX]
    dpy = wq1[dy.WQ_PIY] - wq0[dy.WQ_PIY]
    mvx = 0.5 * (vx0 + vx1)
    mvy = 0.5 * (vy0 + vy1)
    raw[ev.RAW_EP] += wq1[dy.WQ_EA] - wq0[dy.WQ_EA] + h * (wq0[dy.WQ_PV] + wq1[dy.WQ_PV])
    raw[ev.RAW_TXX] += -dpx * mvx + h * (wq0[dy.WQ_FX] * vx0 + wq1[dy.WQ_FX] * vx1)
    raw[ev.RAW_TXY] += -dpx * mvy + h * (wq0[dy.WQ_FX] * vy0 + wq1[dy.WQ_FX] * vy1)
    raw[ev.RAW_TYX] += -dpy * mvx + h * (wq0[dy.WQ_FY] * vx0 + wq1[dy.WQ_FY] * vx1)
    raw[ev.RAW_TYY] += -dpy * mvy + h * (wq0[dy.WQ_FY] * vy0 + wq1[dy.WQ_FY] * vy1)
    raw[ev.RAW_FX] += -dpx + h * (wq0[dy.WQ_FX] + wq1[dy.WQ_FX])
    raw[ev.RAW_FY] += -dpy + h * (wq0[dy.WQ_FY] + wq1[dy.WQ_FY])


@njit(cache=True, error_model="numpy")
def _shaft_sample(raw, y, p, n_seg, dth):
    """Shaft power tau dtheta0/dt at an accepted window state (W); updates the peaks."""
    tau = dy.shaft_torque(y, p, n_seg)
    if abs(tau) > raw[ev.RAW_TAU_PEAK]:
        raw[ev.RAW_TAU_PEAK] = abs(tau)
    if abs(dth) > raw[ev.RAW_OM_PEAK]:
        raw[ev.RAW_OM_PEAK] = abs(dth)
    return tau * dth


@njit(cache=True, error_model="numpy")
def _shaft_increment(raw, dt, ps0, ps1):
    """Trapezoid share of int P_s dt and of int max(P_s, 0) dt, the positive part of the linear
    interpolant integrated exactly where the power changes sign within the step."""
    raw[ev.RAW_SHAFT] += 0.5 * dt * (ps0 + ps1)
    if ps0 >= 0.0 and ps1 >= 0.0:
        raw[ev.RAW_SHAFT_POS] += 0.5 * dt * (ps0 + ps1)
    elif ps0 > 0.0 or ps1 > 0.0:
        hi = max(ps0, ps1)
        raw[ev.RAW_SHAFT_POS] += 0.5 * dt * hi * hi / (abs(ps0) + abs(ps1))


@njit(cache=True, error_model="numpy")
def _record(rec, n, t, y, power, fx, fy, n_seg, p):
    if n >= rec.shape[0]:
        return
    rec[n, 0] = t
    rec[n, 1] = y[0]
    rec[n, 2] = y[1]
    rec[n, 3] = y[2]
    # rate of working in the frame translating with C: P_abs + F_T . V_C (evaluate.py docstring)
    u = y[3 + n_seg]
    v = y[4 + n_seg]
    c = math.cos(y[2])
    s = math.sin(y[2])
    rec[n, 4] = power + fx * (u * c - v * s) + fy * (u * s + v * c)
    rec[n, 5] = fx
    rec[n, 6] = fy
    rec[n, 7] = dy.shaft_torque(y, p, n_seg) * dy.servo(t, p)[1]
    for k in range(n_seg):
        rec[n, N_REC_FIXED + k] = y[3 + k]


@njit(cache=True, parallel=True, error_model="numpy")
def integrate_batch(genes, rv, sv):
    """Raw rows (n, N_RAW) for genes (n, 6), each design integrated independently from rest."""
    n = genes.shape[0]
    n_seg = int(rv[pa.R_N])
    out = np.empty((n, ev.N_RAW))
    for i in prange(n):
        y0 = np.zeros(6 + 2 * n_seg)
        rec = np.zeros((0, N_REC_FIXED + n_seg))
        out[i, :] = integrate_one(genes[i], rv, sv, y0, rec)
    return out


def n_steps(freq_Hz: float, sv: np.ndarray) -> int:
    """Total fast-path steps for a beat frequency (for sizing series buffers)."""
    n_pre, _, n_win, _ = step_plan(float(freq_Hz), sv)
    return n_pre + n_win
