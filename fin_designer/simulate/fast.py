"""Fast path: a linearly implicit 2-stage Rosenbrock-W step (ROS2), with numba.

:func:`step` is written once on the :mod:`.simd` helpers: :func:`integrate_one`, the scalar
kernel (series, initial states), runs it on floats for one design, and the batch kernel
(:mod:`.lanes`) on lane vectors for eight designs at once, operation for operation, so a design's
batch result is bitwise what this kernel gives it from rest (tested).

Scheme (Verwer, Spee, Blom & Hundsdorfer 1999, "ROS2"): with gamma = 1 - 1/sqrt(2),

    (I - gamma dt J) k1 = f(t, y)
    (I - gamma dt J) k2 = f(t + dt, y + dt k1) - 2 k1
    y+ = y + dt (3/2 k1 + 1/2 k2)

second order for ANY J (a W-method), L-stable for the exact J, so J holds only the stiff part
(joint springs and dampers, q' = dq) and the linear system collapses onto the speeds as

    (M + gamma dt C + gamma^2 dt^2 K) k_z = M r_z - gamma dt K r_q,   k_q = r_q + gamma dt k_z[q]

so stiff short fins stay stable at steps tied to the beat, dt = 1 / (F steps_per_period).
Window integrals use the velocity-only form of :func:`dynamics.wake_quantities` on accepted
steps (pointwise accelerations would amplify the stiff modes' position error by omega^2).
docs/model.md section 4 has the choice of gamma and the measurements.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fin_designer.simulate import dynamics as dy
from fin_designer.simulate import evaluate as ev
from fin_designer.simulate import params as pa
from fin_designer.simulate import settings as st
from fin_designer.simulate import simd as v
from fin_designer.simulate.trig import sincos

GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
N_REC_FIXED = 8  # record columns before the joint angles: t, X, Y, psi, P, Fx, Fy, P_shaft

# A design's bookkeeping between steps (the entries of ``s``): the servo state at the step's
# start, the previous window sample (shaft power, V_C), the largest joint angle, status, folded
# joint, accepted steps, step counter and the step plan, and the time the integration reached.
(S_TH, S_DTH, S_DDTH, S_PS0, S_VX0, S_VY0, S_QMAX, S_STATUS, S_JOINT, S_STEPS, S_N, S_NPRE, S_NTOT,
 S_NMID, S_DTP, S_DTW, S_TEND) = range(17)
N_S = 17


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
def begin(genes, heights, rv, sv, d, s):
    """One design's parameter vector (returned; ``heights``: params.design_params), its constants
    ``d`` (dynamics.constants_size(N),) and its bookkeeping ``s`` (N_S,) at rest before the first step."""
    p = pa.design_params(genes, rv, heights)
    dy.constants(p, d)
    n_pre, dt_pre, n_win, dt_win = step_plan(genes[1], sv)
    s[:] = 0.0
    th0, dth0, ddth0 = dy.servo(0.0, p)
    s[S_TH] = th0
    s[S_DTH] = dth0
    s[S_DDTH] = ddth0
    s[S_NPRE] = n_pre
    s[S_NTOT] = n_pre + n_win
    s[S_NMID] = n_pre + n_win // 2
    s[S_DTP] = dt_pre
    s[S_DTW] = dt_win
    return p


@njit(cache=True, error_model="numpy")
def grid_time(n, s, sv):
    """Time (s) of step n's start: the pre-window grid, then the window's (n a float)."""
    npre = v.load(s, S_NPRE)
    t_win = sv[st.S_DURATION] - sv[st.S_WINDOW]
    return v.select(n >= npre, (n - npre) * v.load(s, S_DTW) + t_win, n * v.load(s, S_DTP))


@njit(cache=True, error_model="numpy")
def _add_where(m, a, k, x):
    """a[k] += x where m (a lane mask, or a bool)."""
    e = v.load(a, k)
    v.store(a, k, v.select(m, e + x, e))


@njit(cache=True, error_model="numpy")
def _set_where(m, a, k, x):
    """a[k] = x where m."""
    v.store(a, k, v.select(m, x, v.load(a, k)))


@njit(cache=True, error_model="numpy")
def _max_where(m, a, k, x):
    """a[k] = x where m and x > a[k]."""
    e = v.load(a, k)
    v.store(a, k, v.select(m & (x > e), x, e))


@njit(cache=True, error_model="numpy")
def accumulate(raw, s, wq0, wq1, vx1, vy1, tau, dth, dt, in_win, inc):
    """The window's bookkeeping at an accepted state, where ``in_win``: the peaks of |tau| and
    |dtheta0/dt|, and, where ``inc``, one step's share of the window integrals between the previous
    sample (wq0 and s's V_C and shaft power) and this one (wq1, world frame; V_C = (vx1, vy1);
    shaft power tau dth): the velocity-only form of the power, F_T V_C^T and F_T (trapezoid plus
    exact differences of E_a and Pi, second order), int P_s dt and int max(P_s, 0) dt, the positive
    part of the linear interpolant integrated exactly where the power changes sign within the step.
    This sample then becomes the previous one."""
    _max_where(in_win, raw, ev.RAW_TAU_PEAK, v.fabs(tau))
    _max_where(in_win, raw, ev.RAW_OM_PEAK, v.fabs(dth))
    ps1 = tau * dth
    if v.any_(inc):
        vx0 = v.load(s, S_VX0)
        vy0 = v.load(s, S_VY0)
        h = 0.5 * dt
        dpx = v.load(wq1, dy.WQ_PIX) - v.load(wq0, dy.WQ_PIX)
        dpy = v.load(wq1, dy.WQ_PIY) - v.load(wq0, dy.WQ_PIY)
        mvx = 0.5 * (vx0 + vx1)
        mvy = 0.5 * (vy0 + vy1)
        fx0 = v.load(wq0, dy.WQ_FX)
        fx1 = v.load(wq1, dy.WQ_FX)
        fy0 = v.load(wq0, dy.WQ_FY)
        fy1 = v.load(wq1, dy.WQ_FY)
        _add_where(inc, raw, ev.RAW_EP, v.load(wq1, dy.WQ_EA) - v.load(wq0, dy.WQ_EA)
                   + h * (v.load(wq0, dy.WQ_PV) + v.load(wq1, dy.WQ_PV)))
        _add_where(inc, raw, ev.RAW_TXX, -dpx * mvx + h * (fx0 * vx0 + fx1 * vx1))
        _add_where(inc, raw, ev.RAW_TXY, -dpx * mvy + h * (fx0 * vy0 + fx1 * vy1))
        _add_where(inc, raw, ev.RAW_TYX, -dpy * mvx + h * (fy0 * vx0 + fy1 * vx1))
        _add_where(inc, raw, ev.RAW_TYY, -dpy * mvy + h * (fy0 * vy0 + fy1 * vy1))
        _add_where(inc, raw, ev.RAW_FX, -dpx + h * (fx0 + fx1))
        _add_where(inc, raw, ev.RAW_FY, -dpy + h * (fy0 + fy1))
        ps0 = v.load(s, S_PS0)
        both = (ps0 >= 0.0) & (ps1 >= 0.0)
        some = v.not_(both) & ((ps0 > 0.0) | (ps1 > 0.0))
        trap = 0.5 * dt * (ps0 + ps1)
        _add_where(inc, raw, ev.RAW_SHAFT, trap)
        hi = v.select(ps1 > ps0, ps1, ps0)  # max(ps0, ps1) as numba computes it
        e = v.load(raw, ev.RAW_SHAFT_POS)
        pos = v.select(both, e + trap, v.select(some, e + 0.5 * dt * hi * hi / (v.fabs(ps0) + v.fabs(ps1)), e))
        v.store(raw, ev.RAW_SHAFT_POS, v.select(inc, pos, e))
    _set_where(in_win, s, S_PS0, ps1)
    for k in range(dy.N_WQ):
        _set_where(in_win, wq0, k, v.load(wq1, k))
    _set_where(in_win, s, S_VX0, vx1)
    _set_where(in_win, s, S_VY0, vy1)


@njit(cache=True, error_model="numpy")
def step(sv, n_seg, P, D, S, Y, RAW, WQ0, M, Ms, Wm, G, Gs, RHS, K1, K2, YS, ZDS, WQ1, WK):
    """One ROS2 step from the state Y at the step counter S[S_N] (floats: one design; lane vectors:
    every lane). Returns where the integration ends with this step (last step, fold, non-finite),
    with the status and end time in S. M, Ms, Wm (nz * nz), G, Gs, RHS, ZDS (nz), K1, K2, YS (ny),
    WQ1 (N_WQ) and WK (dynamics.workspace) are scratch; RAW the raw row, WQ0 the last window sample."""
    nz = 3 + n_seg
    ny = 6 + 2 * n_seg
    fold = sv[st.S_FOLD]
    nf = v.load(S, S_N)
    npre = v.load(S, S_NPRE)
    in_win = nf >= npre
    dt = v.select(in_win, v.load(S, S_DTW), v.load(S, S_DTP))
    t = grid_time(nf, S, sv)
    n1 = nf + 1.0
    t_next = grid_time(n1, S, sv)
    y0 = v.load(Y, 0)
    y1 = v.load(Y, 1)
    y2 = v.load(Y, 2)
    at_start = nf == npre  # the window's first state
    _set_where(at_start, RAW, ev.RAW_X0, y0)
    _set_where(at_start, RAW, ev.RAW_Y0, y1)
    _set_where(at_start, RAW, ev.RAW_PSI0, y2)
    at_mid = nf == v.load(S, S_NMID)
    _set_where(at_mid, RAW, ev.RAW_XM, y0)
    _set_where(at_mid, RAW, ev.RAW_YM, y1)
    _set_where(at_mid, RAW, ev.RAW_TMID, t)

    # Stage 1 at (t, y): M and G, and, in the window, the wake quantities at this accepted state
    # from the same trigonometry (the fin outputs are not needed: G stands in for their arrays).
    sp, cp = sincos(y2)
    u = v.load(Y, 3 + n_seg)
    vv = v.load(Y, 4 + n_seg)
    vx1 = u * cp - vv * sp
    vy1 = u * sp + vv * cp
    th0 = v.load(S, S_TH)
    dth0 = v.load(S, S_DTH)
    ddth0 = v.load(S, S_DDTH)
    dy.equations(th0, dth0, ddth0, Y, P, D, n_seg, M, G, WK, WQ1, v.any_(in_win), G, G, G, False)
    if v.any_(in_win):
        dy.rotate(cp, sp, WQ1, dy.WQ_PIX, dy.WQ_PIY)
        dy.rotate(cp, sp, WQ1, dy.WQ_FX, dy.WQ_FY)
        accumulate(RAW, S, WQ0, WQ1, vx1, vy1, dy.shaft_torque(Y, P, n_seg), dth0, v.load(S, S_DTW),
                   in_win, nf > npre)

    gdt = GAMMA * dt
    for r in range(nz * nz):
        v.store(Wm, r, v.load(M, r))
    for k in range(n_seg):
        idx = (3 + k) * nz + 3 + k
        jac = dy.joint_jacobian(gdt, v.load(P, dy.I_KJ + k), v.load(P, dy.I_KJ + n_seg + k))
        v.store(Wm, idx, v.load(Wm, idx) + jac)
    fail = dy.cholesky(Wm, nz)
    for r in range(nz):
        v.store(RHS, r, v.load(G, r))
    for k in range(n_seg):
        gk = gdt * v.load(P, dy.I_KJ + k)
        v.store(RHS, 3 + k, v.load(RHS, 3 + k) - gk * v.load(Y, 3 + nz + k))
    dy.cholesky_solve_at(Wm, nz, RHS, K1, 3 + n_seg)
    v.store(K1, 0, vx1)
    v.store(K1, 1, vy1)
    v.store(K1, 2, v.load(Y, 5 + n_seg))
    for k in range(n_seg):
        v.store(K1, 3 + k, v.load(Y, 3 + nz + k) + gdt * v.load(K1, 3 + nz + k))
    for i in range(ny):
        v.store(YS, i, v.load(Y, i) + dt * v.load(K1, i))

    # Stage 2 at (t + dt, y + dt k1); its servo state is the next step's start (the same grid time).
    th0, dth0, ddth0 = dy.servo(t_next, P)
    v.store(S, S_TH, th0)
    v.store(S, S_DTH, dth0)
    v.store(S, S_DDTH, ddth0)
    dy.equations(th0, dth0, ddth0, YS, P, D, n_seg, Ms, Gs, WK, WQ1, False, Gs, Gs, Gs, False)
    fail = fail | dy.cholesky(Ms, nz)
    dy.cholesky_solve_at(Ms, nz, Gs, ZDS, 0)
    sp, cp = sincos(v.load(YS, 2))
    us = v.load(YS, 3 + n_seg)
    vs = v.load(YS, 4 + n_seg)
    v.store(K2, 0, us * cp - vs * sp - 2.0 * v.load(K1, 0))
    v.store(K2, 1, us * sp + vs * cp - 2.0 * v.load(K1, 1))
    v.store(K2, 2, v.load(YS, 5 + n_seg) - 2.0 * v.load(K1, 2))
    for k in range(n_seg):
        v.store(K2, 3 + k, v.load(YS, 3 + nz + k) - 2.0 * v.load(K1, 3 + k))
    for r in range(nz):
        v.store(ZDS, r, v.load(ZDS, r) - 2.0 * v.load(K1, 3 + n_seg + r))
    for r in range(nz):
        acc = v.fill(t, 0.0)
        for c in range(nz):
            acc = acc + v.load(M, r * nz + c) * v.load(ZDS, c)
        v.store(RHS, r, acc)
    for k in range(n_seg):
        gk = gdt * v.load(P, dy.I_KJ + k)
        v.store(RHS, 3 + k, v.load(RHS, 3 + k) - gk * v.load(K2, 3 + k))
    dy.cholesky_solve_at(Wm, nz, RHS, K2, 3 + n_seg)
    for k in range(n_seg):
        v.store(K2, 3 + k, v.load(K2, 3 + k) + gdt * v.load(K2, 3 + nz + k))

    # Commit where both factorisations succeeded; then the finite and fold checks.
    ok = v.not_(fail)
    finite = ok
    for i in range(ny):
        yi = v.load(Y, i)
        yn = yi + dt * (1.5 * v.load(K1, i) + 0.5 * v.load(K2, i))
        finite = finite & (v.fabs(yn) < math.inf)
        v.store(Y, i, v.select(ok, yn, yi))
    _add_where(ok, S, S_STEPS, 1.0)
    v.store(S, S_TEND, v.select(ok, t_next, t))
    status = v.select(ok & v.not_(finite), float(ev.STATUS_NONFINITE),
                      v.select(fail, float(ev.STATUS_NONFINITE), 0.0))
    qmax = v.load(S, S_QMAX)
    joint = v.load(S, S_JOINT)
    for k in range(n_seg):
        aq = v.fabs(v.load(Y, 3 + k))
        qmax = v.select(finite & (aq > qmax), aq, qmax)
        newfold = finite & (aq > fold) & (status == 0.0)
        joint = v.select(newfold, float(k + 1), joint)
        status = v.select(newfold, float(ev.STATUS_FOLDED), status)
    v.store(S, S_QMAX, qmax)
    v.store(S, S_JOINT, joint)
    v.store(S, S_STATUS, status)
    v.store(S, S_N, n1)
    return (status != 0.0) | (n1 >= v.load(S, S_NTOT))


@njit(cache=True, error_model="numpy")
def finish(p, sv, s, y, raw, wq0, n_seg):
    """Complete one design's raw row after its last step: the window's last sample at the end
    time (world-frame dynamics.wake_quantities) and the bookkeeping of ``s``."""
    status = int(s[S_STATUS])
    t = s[S_TEND]
    if status == ev.STATUS_OK:
        t = sv[st.S_DURATION]
        wq1 = np.empty(dy.N_WQ)
        dy.wake_quantities(t, y, p, n_seg, wq1)
        sp, cp = sincos(y[2])  # V_C in the world frame
        u = y[3 + n_seg]
        vv = y[4 + n_seg]
        accumulate(raw, s, wq0, wq1, u * cp - vv * sp, u * sp + vv * cp, dy.shaft_torque(y, p, n_seg),
                   dy.servo(t, p)[1], s[S_DTW], True, True)
    raw[ev.RAW_STATUS] = status
    raw[ev.RAW_T_END] = t
    raw[ev.RAW_X1] = y[0]
    raw[ev.RAW_Y1] = y[1]
    raw[ev.RAW_PSI1] = y[2]
    raw[ev.RAW_QMAX] = s[S_QMAX]
    raw[ev.RAW_NSTEPS] = s[S_STEPS]
    raw[ev.RAW_JOINT] = s[S_JOINT]


@njit(cache=True, error_model="numpy")
def integrate_one(genes, rv, sv, y0, rec, heights=None):
    """Swim one design from state ``y0``; returns the raw row (evaluate.RAW_* layout).

    genes : (6,) SI genes, or a graded row (width genome.Layout(N).width); rv : robot vector; sv : settings vector; y0 : (6 + 2N,) initial state.
    heights : (N,) a planform's segment heights, m, or None (params.design_params).
    rec : (n_rec, 8 + N) series buffer filled with t, X, Y, psi, P, Fx, Fy, P_shaft, q_1..q_N at every
        step (n_rec = total steps + 1), or shape (0, 8 + N) for no series.
    """
    n_seg = int(rv[pa.R_N])
    nz = 3 + n_seg
    ny = 6 + 2 * n_seg
    d = np.empty(dy.constants_size(n_seg))
    s = np.empty(N_S)
    p = begin(genes, heights, rv, sv, d, s)
    y = y0.copy()
    for k in range(n_seg):
        s[S_QMAX] = max(s[S_QMAX], abs(y[3 + k]))
    raw = np.zeros(ev.N_RAW)
    wq0 = np.zeros(dy.N_WQ)
    M, Ms, Wm = np.empty(nz * nz), np.empty(nz * nz), np.empty(nz * nz)
    G, Gs, rhs, zds = np.empty(nz), np.empty(nz), np.empty(nz), np.empty(nz)
    k1, k2, ys = np.empty(ny), np.empty(ny), np.empty(ny)
    wq1 = np.empty(dy.N_WQ)
    wk = dy.workspace(n_seg)
    n = 0
    done = False
    while not done:
        _record(rec, n, grid_time(float(n), s, sv), y, p, n_seg)
        done = step(sv, n_seg, p, d, s, y, raw, wq0, M, Ms, Wm, G, Gs, rhs, k1, k2, ys, zds, wq1, wk)
        n += 1
    finish(p, sv, s, y, raw, wq0, n_seg)
    if raw[ev.RAW_STATUS] == ev.STATUS_OK:
        _record(rec, n, sv[st.S_DURATION], y, p, n_seg)
    return raw


@njit(cache=True, error_model="numpy")
def _record(rec, n, t, y, p, n_seg):
    """Row n of the series at (t, y), if rec has one: t, X, Y, psi, the rate of working in the
    frame translating with C (P_abs + F_T . V_C, evaluate.py docstring), F_T, P_shaft, q."""
    if n >= rec.shape[0]:
        return
    nz = 3 + n_seg
    M, G, AF, F0, aP = dy.outputs_arrays(n_seg)
    power = dy.assemble(t, y, p, n_seg, M, G, AF, F0, aP, True, np.zeros(0), dy.workspace(n_seg))
    fx = F0[0]
    fy = F0[1]
    zd = np.empty(nz)
    if dy.cholesky(M.reshape(nz * nz), nz):
        power, fx, fy = math.nan, math.nan, math.nan
    else:
        dy.cholesky_solve_at(M.reshape(nz * nz), nz, G, zd, 0)
        for r in range(nz):
            power += aP[r] * zd[r]
            fx += AF[0, r] * zd[r]
            fy += AF[1, r] * zd[r]
    rec[n, 0] = t
    rec[n, 1] = y[0]
    rec[n, 2] = y[1]
    rec[n, 3] = y[2]
    u = y[3 + n_seg]
    vv = y[4 + n_seg]
    c = math.cos(y[2])
    sn = math.sin(y[2])
    rec[n, 4] = power + fx * (u * c - vv * sn) + fy * (u * sn + vv * c)
    rec[n, 5] = fx
    rec[n, 6] = fy
    rec[n, 7] = dy.shaft_torque(y, p, n_seg) * dy.servo(t, p)[1]
    for k in range(n_seg):
        rec[n, N_REC_FIXED + k] = y[3 + k]


def n_steps(freq_Hz: float, sv: np.ndarray) -> int:
    """Total fast-path steps for a beat frequency (for sizing series buffers)."""
    n_pre, _, n_win, _ = step_plan(float(freq_Hz), sv)
    return n_pre + n_win
