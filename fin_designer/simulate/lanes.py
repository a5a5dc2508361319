"""The batch kernel: the fast path's ROS2 step for ``simd.W`` designs at once, one per SIMD lane.

This is :func:`fast.integrate_one` (from rest, no series) written on :mod:`.simd` vectors: each
lane holds one design, and every arithmetic operation of the scalar kernel is done, in the same
order, on all lanes in one vector instruction. No operation is reordered, fused or reassociated,
so a lane computes bit for bit what the scalar kernel computes for its design (tested against
the scalar kernel, :func:`fast.integrate_one`, design by design with ``np.array_equal``), whatever the other
lanes hold and wherever the design sits in the batch.

Branches of the scalar kernel become lane-wise selects: both sides are computed and each lane
keeps its own (the resistive integrals' split at a sign change of v_perp, the sincos quadrant,
the window's accumulations, the shaft power's positive part). What cannot be a vector operation
is done lane by lane with the scalar code: atan2 (libm), sincos beyond |x| = 1e5 (libm, as
:func:`trig.sincos`), and a design's start and end (step plan, parameters, the final window
increment).

Lanes do not wait for each other: every lane has its own step counter, step sizes and phase
(before or inside the window), and a lane whose design is done (all steps, folded or
non-finite) takes the next design of its chunk at once, so lanes stay busy whatever the mix of
step counts. The batch is cut into chunks (one per worker thread and a few more), each with the
same mix of beat frequencies, and each chunk runs its designs longest first. None of this
changes a design's result: a design's arithmetic never reads another lane.

Each design reads its robot from a table (one row per robot, ``robot_index`` per design: the
tolerance samples of :mod:`fin_designer.robustness`, each with its own water and thickness, swim
in one batch); one robot is the table of one row, and a design reads the same numbers either way.
"""

from __future__ import annotations

import math

import numpy as np
from numba import get_num_threads, njit, prange

from fin_designer.simulate import dynamics as dy
from fin_designer.simulate import evaluate as ev
from fin_designer.simulate import fast
from fin_designer.simulate import params as pa
from fin_designer.simulate import settings as st
from fin_designer.simulate import simd as v
from fin_designer.simulate import threads
from fin_designer.simulate import trig as tg

W = v.W
GAMMA = fast.GAMMA

# Per-design constants (rows of the lane array D), computed once per design with the scalar
# kernel's expressions so every later use is bitwise the same.
(D_L2, D_L3, D_CGG, D_CSS, D_CTT, D_HALF, D_MT, D_HRS, D_SEG3) = range(9)
N_D = 9
# Per-lane bookkeeping (rows of the lane array S).
(S_TH, S_DTH, S_DDTH, S_PS0, S_VX0, S_VY0, S_QMAX, S_STATUS, S_JOINT, S_STEPS, S_N, S_NPRE, S_NTOT,
 S_NMID, S_DTP, S_DTW, S_TEND) = range(17)
N_S = 17
_LIMIT = tg._LIMIT


@njit(cache=True, error_model="numpy")
def vsincos(x):
    """(sin x, cos x) lane-wise: :func:`trig.sincos`'s arithmetic, the quadrant chosen by selects."""
    k = v.floor(x * tg._TWO_OVER_PI + 0.5)
    r = (x - k * tg._PIO2_HI) - k * tg._PIO2_LO
    z = r * r
    s = r + r * z * (tg._S1 + z * (tg._S2 + z * (tg._S3 + z * (tg._S4 + z * (tg._S5 + z * (tg._S6 + z * (
        tg._S7 + z * tg._S8)))))))
    c = 1.0 + z * (tg._C1 + z * (tg._C2 + z * (tg._C3 + z * (tg._C4 + z * (tg._C5 + z * (tg._C6 + z * (
        tg._C7 + z * tg._C8)))))))
    q = k - 4.0 * v.floor(k * 0.25)  # quadrant 0..3 (as int(k) & 3), NaN for non-finite x
    odd = (q == 1.0) | (q == 3.0)
    s1 = v.select(odd, c, s)
    c1 = v.select(odd, s, c)
    s1 = v.select(q >= 2.0, -s1, s1)
    c1 = v.select((q == 1.0) | (q == 2.0), -c1, c1)
    big = ~(v.fabs(x) <= _LIMIT)
    if v.any_(big):  # libm beyond the reduction's range, and for non-finite angles
        for l in range(W):
            xl = v.lane(x, l)
            if not abs(xl) <= _LIMIT:
                s1 = v.put(s1, l, math.sin(xl))
                c1 = v.put(c1, l, math.cos(xl))
    return s1, c1


@njit(cache=True, error_model="numpy")
def vservo(t, amp, om):
    s, c = vsincos(om * t)
    return amp * s, amp * om * c, -amp * om * om * s


@njit(cache=True, error_model="numpy")
def _vone_sign(g0, g1, lo, hi):
    sg = v.select(g0 + g1 >= 0.0, 1.0, -1.0)
    d = hi - lo
    sq = d * (g0 * g0 + g0 * g1 + g1 * g1) / 3.0
    i1 = lo * sq + d * d * (g0 * g0 + 2.0 * g0 * g1 + 3.0 * g1 * g1) / 12.0
    i3 = d * (g0 + g1) * (g0 * g0 + g1 * g1) / 4.0
    return sg * sq, sg * i1, sg * i3


@njit(cache=True, error_model="numpy")
def vresistive(alpha, beta, length):
    """:func:`dynamics.resistive_integrals` lane-wise (both cases computed, each lane keeps its own)."""
    zero = v.splat(0.0)
    g_end = alpha + beta * length
    split = ((alpha > 0.0) & (g_end < 0.0)) | ((alpha < 0.0) & (g_end > 0.0))
    root = -alpha / beta
    a0, a1, a3 = _vone_sign(alpha, zero, zero, root)
    b0, b1, b3 = _vone_sign(zero, g_end, root, length)
    c0, c1, c3 = _vone_sign(alpha, g_end, zero, length)
    return (v.select(split, a0 + b0, c0), v.select(split, a1 + b1, c1), v.select(split, a3 + b3, c3))


@njit(cache=True, error_model="numpy")
def vassemble(th, dth, ddth, Y, P, D, n_seg, M, G, WQ, wake, WK):
    """:func:`dynamics.assemble_body` lane-wise, without the fin outputs (the batch needs M, G and,
    when ``wake``, the wake quantities, body frame, rows of WQ). M is (nz * nz, W) row-major,
    G (nz, W), WK (5 * nz, W) scratch."""
    nz = 3 + n_seg
    u = v.load(Y, 3 + n_seg)
    vv = v.load(Y, 4 + n_seg)
    w = v.load(Y, 5 + n_seg)
    a = v.load(P, dy.I_A)
    m1 = v.load(P, dy.I_M1)
    m2 = v.load(P, dy.I_M2)
    mu = v.load(P, dy.I_MU)
    mv = v.load(P, dy.I_MV)
    kr = v.load(P, dy.I_KR)
    seg = v.load(P, dy.I_L)
    mt = v.load(D, D_MT)
    l1 = seg
    l2 = v.load(D, D_L2)
    l3 = v.load(D, D_L3)
    c_gg = v.load(D, D_CGG)
    c_ss = v.load(D, D_CSS)
    c_tt = v.load(D, D_CTT)
    half_seg = v.load(D, D_HALF)
    zero = v.splat(0.0)

    for r in range(nz * nz):
        v.store(M, r, zero)
    v.store(M, 0, m1)
    v.store(M, nz + 1, m2)
    v.store(M, 2 * nz + 2, v.load(P, dy.I_J3))
    speed = v.sqrt(u * u + vv * vv)
    alpha = zero
    for l in range(W):
        if v.lane(speed, l) > 0.0:
            alpha = v.put(alpha, l, math.atan2(v.lane(vv, l), v.lane(u, l)))
    half_rho_s = v.load(D, D_HRS)
    cd = v.load(P, dy.I_CD)
    cl = v.load(P, dy.I_CL)
    v.store(G, 0, m2 * vv * w - half_rho_s * cd * speed * u + half_rho_s * cl * speed * alpha * vv)
    v.store(G, 1, -m1 * u * w - half_rho_s * cd * speed * vv - half_rho_s * cl * speed * alpha * u)
    v.store(G, 2, (m1 - m2) * u * vv - v.load(P, dy.I_CM) * w * v.fabs(w))
    for r in range(3, nz):
        v.store(G, r, zero)

    # wk rows: jx = k, jy = nz + k, jn = 2 nz + k, jt = 3 nz + k, g = 4 nz + k
    for k in range(nz):
        v.store(WK, k, zero)
        v.store(WK, nz + k, zero)
    v.store(WK, 0, v.splat(1.0))
    v.store(WK, nz + 1, v.splat(1.0))
    v.store(WK, nz + 2, -a)
    vrx = u
    vry = vv - a * w
    brx = -vv * w + a * w * w
    bry = u * w

    phi = th
    om = w + dth
    if wake:
        for k in range(dy.N_WQ):
            v.store(WQ, k, zero)
    for i in range(n_seg):
        phi = phi + v.load(Y, 3 + i)
        om = om + v.load(Y, 6 + n_seg + i)
        sphi, cphi = vsincos(phi)
        tx = -cphi
        ty = -sphi
        nx = sphi
        ny = -cphi
        na = 4 + i
        for k in range(na):
            jx = v.load(WK, k)
            jy = v.load(WK, nz + k)
            jn = jx * nx + jy * ny
            v.store(WK, 2 * nz + k, jn)
            v.store(WK, 3 * nz + k, jx * tx + jy * ty)
            v.store(WK, 4 * nz + k, jn + (half_seg if k >= 2 else zero))
        vn = vrx * nx + vry * ny
        vt = vrx * tx + vry * ty
        nb = brx * nx + bry * ny
        tb = brx * tx + bry * ty

        for r in range(na):
            gr = c_gg * v.load(WK, 4 * nz + r)
            tr = c_tt * v.load(WK, 3 * nz + r)
            extra = c_ss if r >= 2 else zero
            for q in range(r, na):
                idx = r * nz + q
                v.store(M, idx, v.load(M, idx) + (gr * v.load(WK, 4 * nz + q) + tr * v.load(WK, 3 * nz + q) + extra))

        i_nb = nb * l1 + ddth * l2
        i_snb = nb * l2 + ddth * l3
        i_tb = tb * l1 - om * om * l2
        i_vn = vn * l1 + om * l2
        r0, r1, r3 = vresistive(vn, om, seg)

        cn = -mt * i_nb + mv * om * vt * l1 - kr * r0
        cs = -mt * i_snb + mv * om * vt * l2 - kr * r1
        ct = -mu * i_tb + mv * om * i_vn
        vtip = zero
        if i == n_seg - 1:
            vtip = vn + om * seg
            fl_t = -0.5 * mv * vtip * vtip
            fl_n = mv * vtip * vt
            cn = cn + fl_n
            ct = ct + fl_t
            cs = cs + seg * fl_n
        for r in range(2):
            v.store(G, r, v.load(G, r) + (cn * v.load(WK, 2 * nz + r) + ct * v.load(WK, 3 * nz + r)))
        for r in range(2, na):
            v.store(G, r, v.load(G, r) + (cn * v.load(WK, 2 * nz + r) + ct * v.load(WK, 3 * nz + r) + cs))

        if wake:
            seg3 = v.load(D, D_SEG3)
            wi_vn = vn * seg + om * seg * seg / 2.0
            v.store(WQ, dy.WQ_EA, v.load(WQ, dy.WQ_EA)
                    + 0.5 * mv * (vn * vn * seg + vn * om * seg * seg + om * om * seg3 / 3.0))
            v.store(WQ, dy.WQ_PIX, v.load(WQ, dy.WQ_PIX) + mv * wi_vn * nx)
            v.store(WQ, dy.WQ_PIY, v.load(WQ, dy.WQ_PIY) + mv * wi_vn * ny)
            v.store(WQ, dy.WQ_PV, v.load(WQ, dy.WQ_PV) + (-mv * om * vt * wi_vn + kr * r3))
            v.store(WQ, dy.WQ_FX, v.load(WQ, dy.WQ_FX) + -kr * r0 * nx)
            v.store(WQ, dy.WQ_FY, v.load(WQ, dy.WQ_FY) + -kr * r0 * ny)
            if i == n_seg - 1:
                w_fl_t = -0.5 * mv * vtip * vtip
                w_fl_n = mv * vtip * vt
                v.store(WQ, dy.WQ_FX, v.load(WQ, dy.WQ_FX) + (w_fl_n * nx + w_fl_t * tx))
                v.store(WQ, dy.WQ_FY, v.load(WQ, dy.WQ_FY) + (w_fl_n * ny + w_fl_t * ty))
                v.store(WQ, dy.WQ_PV, v.load(WQ, dy.WQ_PV) + -0.5 * mv * vtip * vtip * vt)

        snx = seg * nx
        sny = seg * ny
        for k in range(2, na):
            v.store(WK, k, v.load(WK, k) + snx)
            v.store(WK, nz + k, v.load(WK, nz + k) + sny)
        vrx = vrx + seg * om * nx
        vry = vry + seg * om * ny
        brx = brx + seg * (ddth * nx - om * om * tx)
        bry = bry + seg * (ddth * ny - om * om * ty)

    for r in range(nz):
        for q in range(r + 1, nz):
            v.store(M, q * nz + r, v.load(M, r * nz + q))
    for k in range(n_seg):
        kq = v.load(P, dy.I_KJ + k)
        cq = v.load(P, dy.I_KJ + n_seg + k)
        v.store(G, 3 + k, v.load(G, 3 + k) + (-kq * v.load(Y, 3 + k) - cq * v.load(Y, 6 + n_seg + k)))


@njit(cache=True, error_model="numpy")
def vcholesky(A, n):
    """:func:`dynamics.cholesky` lane-wise on A (n * n, W); returns the mask of lanes that failed
    (a pivot <= 0 or NaN); their factor is garbage."""
    fail = v.splat(0.0) != v.splat(0.0)
    for j in range(n):
        d = v.load(A, j * n + j)
        for k in range(j):
            d = d - v.load(A, j * n + k) * v.load(A, k * n + j)
        fail = fail | ~(d > 0.0)
        inv = 1.0 / d
        for i in range(j + 1, n):
            x = v.load(A, i * n + j)
            for k in range(j):
                x = x - v.load(A, i * n + k) * v.load(A, k * n + j)
            v.store(A, j * n + i, x)
            v.store(A, i * n + j, x * inv)
        v.store(A, j * n + j, d)
    for j in range(n):
        v.store(A, j * n + j, 1.0 / v.load(A, j * n + j))
    return fail


@njit(cache=True, error_model="numpy")
def vsolve_at(L, n, b, x, off):
    """:func:`dynamics.cholesky_solve_at` lane-wise: solve into rows off..off+n-1 of x."""
    for i in range(n):
        s = v.load(b, i)
        for k in range(i):
            s = s - v.load(L, i * n + k) * v.load(x, off + k)
        v.store(x, off + i, s)
    for i in range(n):
        v.store(x, off + i, v.load(x, off + i) * v.load(L, i * n + i))
    for i in range(n - 1, -1, -1):
        s = v.load(x, off + i)
        for k in range(i + 1, n):
            s = s - v.load(L, k * n + i) * v.load(x, off + k)
        v.store(x, off + i, s)


@njit(cache=True, error_model="numpy")
def _start(l, genes, rv, sv, P, D, S, Y, RAW, WQ0, n_seg):
    """Put a design into lane l: parameters, step plan, rest state, empty accumulators."""
    p = pa.design_params(genes, rv)
    for k in range(p.shape[0]):
        P[k, l] = p[k]
    seg = p[dy.I_L]
    mt = p[dy.I_MU] + p[dy.I_MV]
    D[D_L2, l] = seg * seg / 2.0
    D[D_L3, l] = seg**3 / 3.0
    D[D_CGG, l] = mt * seg
    D[D_CSS, l] = mt * seg**3 / 12.0
    D[D_CTT, l] = p[dy.I_MU] * seg
    D[D_HALF, l] = 0.5 * seg
    D[D_MT, l] = mt
    D[D_HRS, l] = 0.5 * p[dy.I_RHO] * p[dy.I_S]
    D[D_SEG3, l] = seg**3
    n_pre, dt_pre, n_win, dt_win = fast.step_plan(genes[1], sv)
    th0, dth0, ddth0 = dy.servo(0.0, p)
    for k in range(N_S):
        S[k, l] = 0.0
    S[S_TH, l] = th0
    S[S_DTH, l] = dth0
    S[S_DDTH, l] = ddth0
    S[S_NPRE, l] = n_pre
    S[S_NTOT, l] = n_pre + n_win
    S[S_NMID, l] = n_pre + n_win // 2
    S[S_DTP, l] = dt_pre
    S[S_DTW, l] = dt_win
    for k in range(Y.shape[0]):
        Y[k, l] = 0.0
    for k in range(RAW.shape[0]):
        RAW[k, l] = 0.0
    for k in range(dy.N_WQ):
        WQ0[k, l] = 0.0


@njit(cache=True, error_model="numpy")
def _finish(l, genes, rv, sv, S, Y, RAW, WQ0, n_seg, out):
    """A design's raw row from lane l, with the final window increment of :func:`fast.integrate_one`."""
    ny = 6 + 2 * n_seg
    raw = np.empty(ev.N_RAW)
    for k in range(ev.N_RAW):
        raw[k] = RAW[k, l]
    y = np.empty(ny)
    for k in range(ny):
        y[k] = Y[k, l]
    status = int(S[S_STATUS, l])
    t = S[S_TEND, l]
    if status == ev.STATUS_OK:
        p = pa.design_params(genes, rv)
        wq0 = np.empty(dy.N_WQ)
        wq1 = np.empty(dy.N_WQ)
        for k in range(dy.N_WQ):
            wq0[k] = WQ0[k, l]
        dt_win = S[S_DTW, l]
        t = sv[st.S_DURATION]
        dy.wake_quantities(t, y, p, n_seg, wq1)
        vx1, vy1 = dy.body_world_velocity(y, n_seg)
        fast._window_increment(raw, dt_win, wq0, wq1, S[S_VX0, l], S[S_VY0, l], vx1, vy1)
        fast._shaft_increment(raw, dt_win, S[S_PS0, l], fast._shaft_sample(raw, y, p, n_seg, dy.servo(t, p)[1]))
    raw[ev.RAW_STATUS] = status
    raw[ev.RAW_T_END] = t
    raw[ev.RAW_X1] = y[0]
    raw[ev.RAW_Y1] = y[1]
    raw[ev.RAW_PSI1] = y[2]
    raw[ev.RAW_QMAX] = S[S_QMAX, l]
    raw[ev.RAW_NSTEPS] = S[S_STEPS, l]
    raw[ev.RAW_JOINT] = S[S_JOINT, l]
    for k in range(ev.N_RAW):
        out[k] = raw[k]


@njit(cache=True, error_model="numpy")
def _step(sv, n_seg, P, D, S, Y, RAW, WQ0, M, Ms, Wm, G, Gs, RHS, K1, K2, YS, ZDS, WQ1, WK):
    """One ROS2 step of every lane (fast.integrate_one's loop body, lane-wise). Lanes that end
    with this step (last step, fold, non-finite) get their status and end time in S."""
    nz = 3 + n_seg
    ny = 6 + 2 * n_seg
    t_win = sv[st.S_DURATION] - sv[st.S_WINDOW]
    fold = sv[st.S_FOLD]
    nf = v.load(S, S_N)
    npre = v.load(S, S_NPRE)
    dtp = v.load(S, S_DTP)
    dtw = v.load(S, S_DTW)
    in_win = nf >= npre
    dt = v.select(in_win, dtw, dtp)
    t = v.select(in_win, (nf - npre) * dtw + t_win, nf * dtp)
    n1 = nf + 1.0
    t_next = v.select(n1 >= npre, (n1 - npre) * dtw + t_win, n1 * dtp)
    y0 = v.load(Y, 0)
    y1 = v.load(Y, 1)
    y2 = v.load(Y, 2)
    at_start = nf == npre
    v.store(RAW, ev.RAW_X0, v.select(at_start, y0, v.load(RAW, ev.RAW_X0)))
    v.store(RAW, ev.RAW_Y0, v.select(at_start, y1, v.load(RAW, ev.RAW_Y0)))
    v.store(RAW, ev.RAW_PSI0, v.select(at_start, y2, v.load(RAW, ev.RAW_PSI0)))
    at_mid = nf == v.load(S, S_NMID)
    v.store(RAW, ev.RAW_XM, v.select(at_mid, y0, v.load(RAW, ev.RAW_XM)))
    v.store(RAW, ev.RAW_YM, v.select(at_mid, y1, v.load(RAW, ev.RAW_YM)))
    v.store(RAW, ev.RAW_TMID, v.select(at_mid, t, v.load(RAW, ev.RAW_TMID)))

    # Stage 1 at (t, y), with the wake quantities for the window's lanes.
    sp, cp = vsincos(y2)
    u = v.load(Y, 3 + n_seg)
    vv = v.load(Y, 4 + n_seg)
    vx1 = u * cp - vv * sp
    vy1 = u * sp + vv * cp
    th0 = v.load(S, S_TH)
    dth0 = v.load(S, S_DTH)
    ddth0 = v.load(S, S_DDTH)
    vassemble(th0, dth0, ddth0, Y, P, D, n_seg, M, G, WQ1, True, WK)
    if v.any_(in_win):
        # dynamics.to_world of the wake vectors, fast._shaft_sample, _window_increment and
        # _shaft_increment, applied to the lanes inside the window only.
        for kx in (dy.WQ_PIX, dy.WQ_FX):
            x = v.load(WQ1, kx)
            yy = v.load(WQ1, kx + 1)
            v.store(WQ1, kx, cp * x - sp * yy)
            v.store(WQ1, kx + 1, sp * x + cp * yy)
        kq = v.load(P, dy.I_KJ)  # joint 1's spring and damper carry the shaft torque
        cq = v.load(P, dy.I_KJ + n_seg)
        tau = -kq * v.load(Y, 3) - cq * v.load(Y, 6 + n_seg)
        atau = v.fabs(tau)
        tpk = v.load(RAW, ev.RAW_TAU_PEAK)
        v.store(RAW, ev.RAW_TAU_PEAK, v.select(in_win & (atau > tpk), atau, tpk))
        adth = v.fabs(dth0)
        opk = v.load(RAW, ev.RAW_OM_PEAK)
        v.store(RAW, ev.RAW_OM_PEAK, v.select(in_win & (adth > opk), adth, opk))
        ps1 = tau * dth0
        inc = nf > npre
        if v.any_(inc):
            vx0 = v.load(S, S_VX0)
            vy0 = v.load(S, S_VY0)
            h = 0.5 * dtw
            dpx = v.load(WQ1, dy.WQ_PIX) - v.load(WQ0, dy.WQ_PIX)
            dpy = v.load(WQ1, dy.WQ_PIY) - v.load(WQ0, dy.WQ_PIY)
            mvx = 0.5 * (vx0 + vx1)
            mvy = 0.5 * (vy0 + vy1)
            fx0 = v.load(WQ0, dy.WQ_FX)
            fx1 = v.load(WQ1, dy.WQ_FX)
            fy0 = v.load(WQ0, dy.WQ_FY)
            fy1 = v.load(WQ1, dy.WQ_FY)
            e = v.load(RAW, ev.RAW_EP)
            v.store(RAW, ev.RAW_EP, v.select(inc, e + (v.load(WQ1, dy.WQ_EA) - v.load(WQ0, dy.WQ_EA)
                                                      + h * (v.load(WQ0, dy.WQ_PV) + v.load(WQ1, dy.WQ_PV))), e))
            e = v.load(RAW, ev.RAW_TXX)
            v.store(RAW, ev.RAW_TXX, v.select(inc, e + (-dpx * mvx + h * (fx0 * vx0 + fx1 * vx1)), e))
            e = v.load(RAW, ev.RAW_TXY)
            v.store(RAW, ev.RAW_TXY, v.select(inc, e + (-dpx * mvy + h * (fx0 * vy0 + fx1 * vy1)), e))
            e = v.load(RAW, ev.RAW_TYX)
            v.store(RAW, ev.RAW_TYX, v.select(inc, e + (-dpy * mvx + h * (fy0 * vx0 + fy1 * vx1)), e))
            e = v.load(RAW, ev.RAW_TYY)
            v.store(RAW, ev.RAW_TYY, v.select(inc, e + (-dpy * mvy + h * (fy0 * vy0 + fy1 * vy1)), e))
            e = v.load(RAW, ev.RAW_FX)
            v.store(RAW, ev.RAW_FX, v.select(inc, e + (-dpx + h * (fx0 + fx1)), e))
            e = v.load(RAW, ev.RAW_FY)
            v.store(RAW, ev.RAW_FY, v.select(inc, e + (-dpy + h * (fy0 + fy1)), e))
            ps0 = v.load(S, S_PS0)
            both = (ps0 >= 0.0) & (ps1 >= 0.0)
            some = ~both & ((ps0 > 0.0) | (ps1 > 0.0))
            trap = 0.5 * dtw * (ps0 + ps1)
            e = v.load(RAW, ev.RAW_SHAFT)
            v.store(RAW, ev.RAW_SHAFT, v.select(inc, e + trap, e))
            hi = v.select(ps1 > ps0, ps1, ps0)  # max(ps0, ps1) as numba computes it
            e = v.load(RAW, ev.RAW_SHAFT_POS)
            pos = v.select(both, e + trap, v.select(some, e + 0.5 * dtw * hi * hi / (v.fabs(ps0) + v.fabs(ps1)), e))
            v.store(RAW, ev.RAW_SHAFT_POS, v.select(inc, pos, e))
        v.store(S, S_PS0, v.select(in_win, ps1, v.load(S, S_PS0)))
        for k in range(dy.N_WQ):
            v.store(WQ0, k, v.select(in_win, v.load(WQ1, k), v.load(WQ0, k)))
        v.store(S, S_VX0, v.select(in_win, vx1, v.load(S, S_VX0)))
        v.store(S, S_VY0, v.select(in_win, vy1, v.load(S, S_VY0)))

    gdt = GAMMA * dt
    for r in range(nz * nz):
        v.store(Wm, r, v.load(M, r))
    for k in range(n_seg):
        # joint k + 1's spring and damper (rows I_KJ.. of P), as fast.integrate_one
        idx = (3 + k) * nz + 3 + k
        diag = gdt * v.load(P, dy.I_KJ + n_seg + k) + gdt * gdt * v.load(P, dy.I_KJ + k)
        v.store(Wm, idx, v.load(Wm, idx) + diag)
    fail = vcholesky(Wm, nz)
    for r in range(nz):
        v.store(RHS, r, v.load(G, r))
    for k in range(n_seg):
        gk = gdt * v.load(P, dy.I_KJ + k)
        v.store(RHS, 3 + k, v.load(RHS, 3 + k) - gk * v.load(Y, 3 + nz + k))
    vsolve_at(Wm, nz, RHS, K1, 3 + n_seg)
    v.store(K1, 0, vx1)
    v.store(K1, 1, vy1)
    v.store(K1, 2, v.load(Y, 5 + n_seg))
    for k in range(n_seg):
        v.store(K1, 3 + k, v.load(Y, 3 + nz + k) + gdt * v.load(K1, 3 + nz + k))
    for i in range(ny):
        v.store(YS, i, v.load(Y, i) + dt * v.load(K1, i))

    # Stage 2 at (t + dt, y + dt k1).
    th0, dth0, ddth0 = vservo(t_next, v.load(P, dy.I_AMP), v.load(P, dy.I_OM))
    v.store(S, S_TH, th0)
    v.store(S, S_DTH, dth0)
    v.store(S, S_DDTH, ddth0)
    vassemble(th0, dth0, ddth0, YS, P, D, n_seg, Ms, Gs, WQ1, False, WK)
    fail = fail | vcholesky(Ms, nz)
    vsolve_at(Ms, nz, Gs, ZDS, 0)
    sp, cp = vsincos(v.load(YS, 2))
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
        acc = v.splat(0.0)
        for c in range(nz):
            acc = acc + v.load(M, r * nz + c) * v.load(ZDS, c)
        v.store(RHS, r, acc)
    for k in range(n_seg):
        gk = gdt * v.load(P, dy.I_KJ + k)
        v.store(RHS, 3 + k, v.load(RHS, 3 + k) - gk * v.load(K2, 3 + k))
    vsolve_at(Wm, nz, RHS, K2, 3 + n_seg)
    for k in range(n_seg):
        v.store(K2, 3 + k, v.load(K2, 3 + k) + gdt * v.load(K2, 3 + nz + k))

    # Commit the lanes whose factorisations succeeded; then the finite and fold checks.
    ok = ~fail
    inf = math.inf
    finite = ok
    for i in range(ny):
        yi = v.load(Y, i)
        yn = yi + dt * (1.5 * v.load(K1, i) + 0.5 * v.load(K2, i))
        finite = finite & (v.fabs(yn) < inf)
        v.store(Y, i, v.select(ok, yn, yi))
    steps = v.load(S, S_STEPS)
    v.store(S, S_STEPS, v.select(ok, steps + 1.0, steps))
    v.store(S, S_TEND, v.select(ok, t_next, t))
    status = v.select(ok & ~finite, float(ev.STATUS_NONFINITE), v.select(fail, float(ev.STATUS_NONFINITE), 0.0))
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
def integrate_chunk(genes, order, rt, ri, sv, out):
    """Raw rows out[order[j]] for designs genes[order[j]] on robots rt[ri[order[j]]], j = 0..,
    W lanes at a time (rt: a table of robot vectors, one row per robot, all of one N)."""
    n = order.shape[0]
    if n == 0:
        return
    n_seg = int(rt[0, pa.R_N])
    nz = 3 + n_seg
    ny = 6 + 2 * n_seg
    P = np.zeros((dy.N_PARAMS + 2 * n_seg, W))  # design_params' layout, one design a column
    D = np.zeros((N_D, W))
    S = np.zeros((N_S, W))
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
        _start(l, genes[j], rt[ri[j]], sv, P, D, S, Y, RAW, WQ0, n_seg)
        if nxt < n:
            design[l] = order[nxt]
            nxt += 1
    busy = min(n, W)
    while busy > 0:
        done = _step(sv, n_seg, P, D, S, Y, RAW, WQ0, M, Ms, Wm, G, Gs, RHS, K1, K2, YS, ZDS, WQ1, WK)
        if v.any_(done):
            for l in range(W):
                if v.lane(v.select(done, 1.0, 0.0), l) == 0.0:
                    continue
                d = design[l]
                if d >= 0:
                    _finish(l, genes[d], rt[ri[d]], sv, S, Y, RAW, WQ0, n_seg, out[d])
                    busy -= 1
                    design[l] = -1
                if nxt < n:
                    j = order[nxt]
                    design[l] = j
                    _start(l, genes[j], rt[ri[j]], sv, P, D, S, Y, RAW, WQ0, n_seg)
                    nxt += 1
                    busy += 1
                else:
                    j = order[n - 1]
                    _start(l, genes[j], rt[ri[j]], sv, P, D, S, Y, RAW, WQ0, n_seg)


def integrate_batch(genes, rv, sv, robot_index=None):
    """Raw rows (n, N_RAW) for genes (n, 6) or graded rows (n, 6 + 2 (N - 1)), each design integrated independently from rest,
    W designs at a time in SIMD lanes, one chunk of the batch per numba thread; bitwise equal
    to :func:`fast.integrate_one` design by design (and independent of the batch and thread count).

    rv : one robot vector (params.robot_vector), or a table of them (n_robots, N_ROBOT), one N;
    robot_index : (n,) the table row of each design (required with a table of more than one
    row). One robot is the table of one row: every design reads the same numbers either way,
    so a design's result does not depend on which robots the other rows of its batch swim on."""
    genes = np.ascontiguousarray(genes, dtype=np.float64)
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
    with threads.launching():  # workqueue: one parallel launch at a time per process
        return integrate_chunks(genes, rt, ri, sv, max(1, min(len(genes), get_num_threads())))


@njit(cache=True, parallel=True, error_model="numpy")
def integrate_chunks(genes, rt, ri, sv, n_chunks):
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
        integrate_chunk(genes, order, rt, ri, sv, out)
    return out
