"""Equations of motion of the fish: pure numba functions on SI float arrays (model.md sections 1-2).

Each piece of physics is written once, on the :mod:`.simd` helpers, and compiled per argument
type: on floats and 1-D arrays for the scalar kernel, on lane vectors and (n, W) arrays for the
lane kernel (the same operations in the same order, so a lane is bitwise the scalar kernel).
Nothing here knows about dataclasses; :mod:`fin_designer.simulate.params` packs a design and a
robot into the flat parameter vector ``p`` these functions read.

State ``y`` (length 6 + 2N): ``X, Y, psi, q_1..q_N, u, v, w, dq_1..dq_N`` (m, rad, m/s, rad/s).
Generalized speeds ``z = y[3+N:]`` (length nz = 3 + N).

The equations come from virtual power (Kane). The world velocity of a fin point on segment i at
arclength sigma from its root is ``v = J(q, sigma) z + dtheta0 Q0`` and its acceleration
``a = J zdot + b``; with ``jn = J_root^T n_i``, ``jt = J_root^T t_i`` and ``s`` the indicator of the
speeds that rotate segment i (w, dq_1..dq_i), ``J^T n = jn + sigma s`` and ``J^T t = jt``. Every
segment integral is then a polynomial in sigma, integrated in closed form (exact), except the
resistive ``|v_perp| v_perp`` term, which is also integrated exactly by splitting the segment where
``v_perp`` changes sign. The result is::

    M(q) zdot = G(t, y)                 M symmetric positive definite
    F_T  = F0 + AF zdot                 fin hydrodynamic force, world frame, N
    P    = P0 + aP . zdot               fin power into the water, W

Accelerations enter the reactive force through M, AF and aP only (never lagged).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fin_designer.simulate import simd as v
from fin_designer.simulate.trig import sincos

# Parameter vector layout (one design on one robot). Built by params.design_params.
I_RHO = 0  # water density, kg/m^3
I_A = 1  # peduncle offset a (C to fin root), m
I_M1 = 2  # m_b + m_x, kg
I_M2 = 3  # m_b + m_y, kg
I_J3 = 4  # J_b + J_a, kg m^2
I_S = 5  # wetted area, m^2
I_CD = 6  # body drag coefficient
I_CL = 7  # body lift coefficient
I_CM = 8  # yaw drag coefficient, kg m^2
I_KR = 9  # segment 1's 1/2 rho C_f d_1, resistive coefficient per unit length, kg/m^2
I_MU = 10  # segment 1's structural mass per length rho_fin h d_1, kg/m
I_MV = 11  # segment 1's virtual mass per length (pi/4) rho d_1^2 beta, kg/m
I_L = 12  # segment length l = L/N, m
I_K = 13  # joint 1's stiffness K_1, N m/rad (= p[I_KJ]; kept for code that reads one joint)
I_C = 14  # joint 1's damping c_1, N m s/rad (= p[I_KJ + N])
I_AMP = 15  # servo amplitude A, rad
I_OM = 16  # servo angular frequency 2 pi F, rad/s
N_PARAMS = 17  # the fixed part; p has N_PARAMS + 5 N entries (params_size)
# Per-segment blocks of N entries from I_KJ, N = n_segments, segment/joint i (1-based) at
# p[I_KJ + J_* N + i - 1]: joint i's stiffness K_i (N m/rad) and damping c_i (N m s/rad), at the
# root of segment i (docs/model.md "Graded fins"), and segment i's structural and virtual mass per
# length mu_i, m_i (kg/m) and resistive coefficient k_r,i (kg/m^2) from its height d_i
# ("Planforms"). For a uniform fin every entry of a block is the same float, p[I_K], p[I_C], ...
I_KJ = N_PARAMS
(J_K, J_C, J_MU, J_MV, J_KR) = range(5)
N_J = 5


# Per-design constants of the equations (the entries of ``d``), computed once per design by
# :func:`constants` so every use is bitwise the same: N_D fixed ones, then per-segment blocks
# E_* of N entries from N_D (segment i's mass matrix constants and mu_i + m_i).
(D_L2, D_L3, D_HALF, D_HRS, D_SEG3) = range(5)
N_D = 5
(E_CGG, E_CSS, E_CTT, E_MT) = range(4)
N_E = 4


@njit(cache=True, error_model="numpy")
def params_size(n_seg):
    """Length of the parameter vector of a robot with ``n_seg`` segments: N_PARAMS + 5 N."""
    return N_PARAMS + N_J * n_seg


@njit(cache=True, error_model="numpy")
def constants_size(n_seg):
    """Length of the constants vector ``d`` of :func:`constants`: N_D + 4 N."""
    return N_D + N_E * n_seg


# Layout of wake_quantities' output.
WQ_EA = 0  # added-mass energy 1/2 int m v_perp^2 ds, J
WQ_PIX = 1  # added-mass momentum int m v_perp n ds, world x, kg m/s
WQ_PIY = 2
WQ_PV = 3  # velocity-only part of the fin power, W
WQ_FX = 4  # tip force + resistive force, world x, N
WQ_FY = 5
N_WQ = 6


@njit(cache=True, error_model="numpy")
def constants(p, d):
    """Fill and return ``d`` (constants_size(N),), the per-design constants of :func:`equations`, from ``p``."""
    n = (p.shape[0] - N_PARAMS) // N_J
    seg = p[I_L]
    d[D_L2] = seg * seg / 2.0
    d[D_L3] = seg**3 / 3.0
    d[D_HALF] = 0.5 * seg
    d[D_HRS] = 0.5 * p[I_RHO] * p[I_S]
    d[D_SEG3] = seg**3
    for i in range(n):
        mu = p[I_KJ + J_MU * n + i]
        mt = mu + p[I_KJ + J_MV * n + i]
        d[N_D + E_CGG * n + i] = mt * seg
        d[N_D + E_CSS * n + i] = mt * seg**3 / 12.0
        d[N_D + E_CTT * n + i] = mu * seg
        d[N_D + E_MT * n + i] = mt
    return d


@njit(cache=True, error_model="numpy")
def servo(t, p):
    """Servo angle theta0 = A sin(Omega t) and its first two derivatives (rad, rad/s, rad/s^2)."""
    amp = v.load(p, I_AMP)
    om = v.load(p, I_OM)
    s, c = sincos(om * t)
    return amp * s, amp * om * c, -amp * om * om * s


@njit(cache=True, error_model="numpy")
def joint_torque(stiffness, damping, q, dq):
    """The joint law: torque of a joint's spring and damper on the segment after it, N m."""
    return -stiffness * q - damping * dq


@njit(cache=True, error_model="numpy")
def joint_jacobian(gdt, stiffness, damping):
    """The joint law's share of the stiff step's matrix, M + gamma dt C + (gamma dt)^2 K (fast.py),
    with gdt = gamma dt: -d(torque)/d(dq) gdt - d(torque)/d(q) gdt^2."""
    return gdt * damping + gdt * gdt * stiffness


@njit(cache=True, error_model="numpy")
def shaft_torque(y, p, n_seg):
    """Torque the servo shaft applies to the fin root, N m (model.md section 3, servo power).

    The servo turns a massless horn to theta0(t); joint 1's spring and damper connect the horn to
    segment 1 and apply tau_1 = -K_1 q_1 - c_1 dq_1 to the segment and -tau_1 to the horn, so the
    shaft must supply tau = tau_1. Its shaft power is tau * dtheta0/dt (relative to the hull, on
    which the servo's housing reacts)."""
    return joint_torque(v.load(p, I_KJ), v.load(p, I_KJ + n_seg), v.load(y, 3), v.load(y, 6 + n_seg))


@njit(cache=True, error_model="numpy")
def _one_sign_integrals(g0, g1, lo, hi):
    """Integrals over [lo, hi] of |g| g, sigma |g| g and |g|^3 for the linear g with end values
    g0, g1 and one sign on the interval. Endpoint forms (exact for linear g, no 1/slope):
    int g^2 = d (g0^2 + g0 g1 + g1^2) / 3, int g^3 = d (g0 + g1)(g0^2 + g1^2) / 4,
    int sigma g^2 = lo int g^2 + d^2 (g0^2 + 2 g0 g1 + 3 g1^2) / 12, d = hi - lo."""
    sg = v.select(g0 + g1 >= 0.0, 1.0, -1.0)
    d = hi - lo
    sq = d * (g0 * g0 + g0 * g1 + g1 * g1) / 3.0
    i1 = lo * sq + d * d * (g0 * g0 + 2.0 * g0 * g1 + 3.0 * g1 * g1) / 12.0
    i3 = d * (g0 + g1) * (g0 * g0 + g1 * g1) / 4.0
    return sg * sq, sg * i1, sg * i3


@njit(cache=True, error_model="numpy")
def resistive_integrals(alpha, beta, length):
    """Exact integrals over [0, length] of |g| g, sigma |g| g and |g|^3, g = alpha + beta sigma.

    Used for the cross-flow drag -1/2 rho C_f d |v_perp| v_perp (model.md section 2), whose
    integrand is not a polynomial: the segment is split where v_perp changes sign (both cases
    are computed and each lane keeps its own).
    """
    zero = v.fill(alpha, 0.0)
    g_end = alpha + beta * length
    split = ((alpha > 0.0) & (g_end < 0.0)) | ((alpha < 0.0) & (g_end > 0.0))
    root = -alpha / beta
    a0, a1, a3 = _one_sign_integrals(alpha, zero, zero, root)
    b0, b1, b3 = _one_sign_integrals(zero, g_end, root, length)
    c0, c1, c3 = _one_sign_integrals(alpha, g_end, zero, length)
    return v.select(split, a0 + b0, c0), v.select(split, a1 + b1, c1), v.select(split, a3 + b3, c3)


@njit(cache=True, error_model="numpy")
def wake_segment(wq, mv, kr, seg, seg3, vn, vt, om, nx, ny, r0, r3):
    """Add segment i's share of the wake quantities (layout WQ_*, :func:`wake_quantities`):
    v_perp = vn + om sigma, v_par = vt, normal (nx, ny), resistive integrals r0, r3, seg3 = l^3."""
    i_vn = vn * seg + om * seg * seg / 2.0
    v.store(wq, WQ_EA, v.load(wq, WQ_EA) + 0.5 * mv * (vn * vn * seg + vn * om * seg * seg + om * om * seg3 / 3.0))
    v.store(wq, WQ_PIX, v.load(wq, WQ_PIX) + mv * i_vn * nx)
    v.store(wq, WQ_PIY, v.load(wq, WQ_PIY) + mv * i_vn * ny)
    v.store(wq, WQ_PV, v.load(wq, WQ_PV) + (-mv * om * vt * i_vn + kr * r3))
    v.store(wq, WQ_FX, v.load(wq, WQ_FX) + -kr * r0 * nx)
    v.store(wq, WQ_FY, v.load(wq, WQ_FY) + -kr * r0 * ny)


@njit(cache=True, error_model="numpy")
def wake_tip(wq, mv, vtip, vt, nx, ny, tx, ty):
    """Add the trailing edge's share (paper Eq. 2) to the wake quantities, or a step down's with
    ``mv`` = m_i - m_{i+1} (model.md "Planforms")."""
    fl_t = -0.5 * mv * vtip * vtip
    fl_n = mv * vtip * vt
    v.store(wq, WQ_FX, v.load(wq, WQ_FX) + (fl_n * nx + fl_t * tx))
    v.store(wq, WQ_FY, v.load(wq, WQ_FY) + (fl_n * ny + fl_t * ty))
    v.store(wq, WQ_PV, v.load(wq, WQ_PV) + -0.5 * mv * vtip * vtip * vt)


@njit(cache=True, error_model="numpy")
def rotate(c, s, a, kx, ky):
    """Turn the vector (a[kx], a[ky]) by the heading psi (c = cos psi, s = sin psi), in place."""
    x = v.load(a, kx)
    y = v.load(a, ky)
    v.store(a, kx, c * x - s * y)
    v.store(a, ky, s * x + c * y)


@njit(cache=True, error_model="numpy")
def equations(th, dth, ddth, y, p, d, n_seg, M, G, wk, wq, wake, AF, F0, aP, outputs):
    """The mass matrix and generalized forces at servo angle th, rate dth, acceleration ddth
    (rad, rad/s, rad/s^2) and state ``y``; parameters ``p``, constants ``d`` (:func:`constants`).

    M : (nz * nz,) out, row-major, kg / kg m / kg m^2 blocks, symmetric positive definite.
    G : (nz,) out, generalized forces (body-frame N, N m; joint N m), incl. springs and dampers.
    wk : (5 nz,) scratch (passed in so the hot loop allocates nothing).
    wq : (N_WQ,) out when ``wake``: the velocity-only quantities of :func:`wake_quantities`, from
        the same trigonometry, with Pi and F in the BODY frame (turn them with :func:`rotate`).
    AF : (2 nz,) out, rows x then y, and F0 : (2,) out when ``outputs``: the fin hydrodynamic
        force F_T = F0 + AF zdot, BODY frame, N; aP : (nz,) out; returns P0 with the fin power
        P = P0 + aP . zdot (W, into the water; 0 unless ``outputs``).
    Every argument is a float / 1-D array (one design) or a lane vector / (n, W) array (:mod:`.simd`).

    M, G and the powers are scalars of the generalized speeds, which are body-frame, so they do
    not depend on the heading: computing in the body frame (e1 = (1, 0), e2 = (0, 1)) needs no
    trigonometry of psi, and segment i's angle to the body axis is th + q_1 + ... + q_i.
    Per segment, M gains (m_i + mu_i) l g g^T + (m_i + mu_i) l^3/12 s s^T + mu_i l jt jt^T with
    g = jn + (l/2) s, the closed form of int (m J^T n n^T J + mu J^T J) dsigma, with segment i's
    own masses; where the height steps down at a segment's end, the tip force of m_i - m_{i+1}.
    Equations: model.md sections 2, 2b (paper Eqs. 1, 2, 6; Wang-Tan body; resistive [choice]).
    """
    nz = 3 + n_seg
    u = v.load(y, 3 + n_seg)
    vv = v.load(y, 4 + n_seg)
    w = v.load(y, 5 + n_seg)
    zero = v.fill(u, 0.0)

    # Rigid body in its own frame (Wang-Tan): Kirchhoff terms, drag, lift, yaw drag.
    m1 = v.load(p, I_M1)
    m2 = v.load(p, I_M2)
    for r in range(nz * nz):
        v.store(M, r, zero)
    v.store(M, 0, m1)
    v.store(M, nz + 1, m2)
    v.store(M, 2 * nz + 2, v.load(p, I_J3))
    speed = v.sqrt(u * u + vv * vv)
    alpha = zero
    for l in range(v.width(speed)):  # libm's atan2, lane by lane
        if v.lane(speed, l) > 0.0:
            alpha = v.put(alpha, l, math.atan2(v.lane(vv, l), v.lane(u, l)))
    half_rho_s = v.load(d, D_HRS)
    cd = v.load(p, I_CD)
    cl = v.load(p, I_CL)
    v.store(G, 0, m2 * vv * w - half_rho_s * cd * speed * u + half_rho_s * cl * speed * alpha * vv)
    v.store(G, 1, -m1 * u * w - half_rho_s * cd * speed * vv - half_rho_s * cl * speed * alpha * u)
    v.store(G, 2, (m1 - m2) * u * vv - v.load(p, I_CM) * w * v.fabs(w))
    for r in range(3, nz):
        v.store(G, r, zero)
    if outputs:
        for r in range(2 * nz):
            v.store(AF, r, zero)
        for r in range(nz):
            v.store(aP, r, zero)
        v.store(F0, 0, zero)
        v.store(F0, 1, zero)
    if wake:
        for k in range(N_WQ):
            v.store(wq, k, zero)

    # The fin: segment length and the constants of its integrals (per-length masses and drag per segment).
    seg = v.load(p, I_L)
    l1 = seg
    l2 = v.load(d, D_L2)
    l3 = v.load(d, D_L3)
    half_seg = v.load(d, D_HALF)
    seg3 = v.load(d, D_SEG3)

    # Root of segment 1 (the peduncle, at -a e1): partial velocities jx, jy (wk rows k, nz + k:
    # body x/y), velocity vr, velocity-only acceleration br, carried from root to root; per
    # segment jn, jt, g (wk rows 2 nz + k, 3 nz + k, 4 nz + k; model.md section 1).
    for k in range(nz):
        v.store(wk, k, zero)
        v.store(wk, nz + k, zero)
    v.store(wk, 0, v.fill(u, 1.0))
    v.store(wk, nz + 1, v.fill(u, 1.0))
    a = v.load(p, I_A)
    v.store(wk, nz + 2, -a)
    vrx = u
    vry = vv - a * w
    brx = -vv * w + a * w * w
    bry = u * w

    phi = th
    om = w + dth
    p0 = zero
    vtip = zero
    fl_t = zero
    fl_n = zero
    shed = zero
    steps = zero > zero
    for i in range(n_seg):
        mu = v.load(p, I_KJ + J_MU * n_seg + i)
        mv = v.load(p, I_KJ + J_MV * n_seg + i)
        kr = v.load(p, I_KJ + J_KR * n_seg + i)
        mt = v.load(d, N_D + E_MT * n_seg + i)
        c_gg = v.load(d, N_D + E_CGG * n_seg + i)  # the mass matrix's constants of this segment
        c_ss = v.load(d, N_D + E_CSS * n_seg + i)
        c_tt = v.load(d, N_D + E_CTT * n_seg + i)
        phi = phi + v.load(y, 3 + i)
        om = om + v.load(y, 6 + n_seg + i)
        # Tangent root -> tip points backwards (the fin trails the body); n = k x t.
        sphi, cphi = sincos(phi)
        tx = -cphi
        ty = -sphi
        nx = sphi
        ny = -cphi
        na = 4 + i  # speeds u, v, w, dq_1..dq_{i+1} move this segment
        for k in range(na):
            jx = v.load(wk, k)
            jy = v.load(wk, nz + k)
            jn = jx * nx + jy * ny
            v.store(wk, 2 * nz + k, jn)
            v.store(wk, 3 * nz + k, jx * tx + jy * ty)
            v.store(wk, 4 * nz + k, jn + (half_seg if k >= 2 else zero))
        vn = vrx * nx + vry * ny  # v_perp at the root; v_perp(sigma) = vn + om sigma
        vt = vrx * tx + vry * ty  # v_par, constant along a rigid segment
        nb = brx * nx + bry * ny  # (b.n)(sigma) = nb + ddth sigma
        tb = brx * tx + bry * ty  # (b.t)(sigma) = tb - om^2 sigma

        # Mass matrix (upper triangle; mirrored below).
        for r in range(na):
            gr = c_gg * v.load(wk, 4 * nz + r)
            tr = c_tt * v.load(wk, 3 * nz + r)
            extra = c_ss if r >= 2 else zero
            for q in range(r, na):
                idx = r * nz + q
                v.store(M, idx, v.load(M, idx) + (gr * v.load(wk, 4 * nz + q) + tr * v.load(wk, 3 * nz + q) + extra))

        i_nb = nb * l1 + ddth * l2
        i_snb = nb * l2 + ddth * l3
        i_tb = tb * l1 - om * om * l2
        i_vn = vn * l1 + om * l2
        r0, r1, r3 = resistive_integrals(vn, om, seg)

        # Generalized forces: -mu J^T b (structure) + reactive velocity terms + resistive drag.
        cn = -mt * i_nb + mv * om * vt * l1 - kr * r0
        cs = -mt * i_snb + mv * om * vt * l2 - kr * r1
        ct = -mu * i_tb + mv * om * i_vn
        edge = i == n_seg - 1
        if edge:
            # Tip force at the trailing edge (paper Eq. 2), in the same pass.
            vtip = vn + om * seg
            fl_t = -0.5 * mv * vtip * vtip
            fl_n = mv * vtip * vt
            cn = cn + fl_n
            ct = ct + fl_t
            cs = cs + seg * fl_n
        else:
            # Where the height steps down at this segment's end, the span it loses sheds its added
            # momentum as a trailing edge does: the tip force of m_i - m_{i+1} (model.md
            # "Planforms"); a step up has no term. Lanes without a step keep their floats.
            shed = mv - v.load(p, I_KJ + J_MV * n_seg + i + 1)
            steps = shed > 0.0
            edge = v.any_(steps)
            if edge:
                shed = v.select(steps, shed, zero)
                vtip = vn + om * seg
                fl_t = -0.5 * shed * vtip * vtip
                fl_n = shed * vtip * vt
                cn = v.select(steps, cn + fl_n, cn)
                ct = v.select(steps, ct + fl_t, ct)
                cs = v.select(steps, cs + seg * fl_n, cs)
        for r in range(2):
            v.store(G, r, v.load(G, r) + (cn * v.load(wk, 2 * nz + r) + ct * v.load(wk, 3 * nz + r)))
        for r in range(2, na):
            v.store(G, r, v.load(G, r) + (cn * v.load(wk, 2 * nz + r) + ct * v.load(wk, 3 * nz + r) + cs))

        if outputs:
            # Fin force on the water side: f = -m (a.n) n + m om v_par n + m v_perp om t + f_res.
            i_svn = vn * l2 + om * l3
            fn = -mv * i_nb + mv * om * vt * l1 - kr * r0
            ft = mv * om * i_vn
            v.store(F0, 0, v.load(F0, 0) + (fn * nx + ft * tx))
            v.store(F0, 1, v.load(F0, 1) + (fn * ny + ft * ty))
            for r in range(na):
                sr = 1.0 if r >= 2 else 0.0
                g = l1 * v.load(wk, 2 * nz + r) + l2 * sr
                v.store(AF, r, v.load(AF, r) - mv * nx * g)
                v.store(AF, nz + r, v.load(AF, nz + r) - mv * ny * g)
                v.store(aP, r, v.load(aP, r) + mv * (v.load(wk, 2 * nz + r) * i_vn + sr * i_svn))
            # P = -int f.v = int m (a.n) v_perp - 2 m om v_par v_perp + k_r |v_perp|^3.
            p0 = p0 + mv * (nb * vn * l1 + (nb * om + ddth * vn) * l2 + ddth * om * l3)
            p0 = p0 + (-2.0 * mv * om * vt * i_vn + kr * r3)
            if i == n_seg - 1:
                v.store(F0, 0, v.load(F0, 0) + (fl_n * nx + fl_t * tx))
                v.store(F0, 1, v.load(F0, 1) + (fl_n * ny + fl_t * ty))
                p0 = p0 + -0.5 * mv * vtip * vtip * vt
            elif edge:
                v.store(F0, 0, v.select(steps, v.load(F0, 0) + (fl_n * nx + fl_t * tx), v.load(F0, 0)))
                v.store(F0, 1, v.select(steps, v.load(F0, 1) + (fl_n * ny + fl_t * ty), v.load(F0, 1)))
                p0 = v.select(steps, p0 + -0.5 * shed * vtip * vtip * vt, p0)

        if wake:
            wake_segment(wq, mv, kr, seg, seg3, vn, vt, om, nx, ny, r0, r3)
            if i == n_seg - 1:
                wake_tip(wq, mv, vtip, vt, nx, ny, tx, ty)
            elif edge:  # shed = 0 adds exact zeros in lanes without a step (wq is never -0.0)
                wake_tip(wq, shed, vtip, vt, nx, ny, tx, ty)

        # Carry the root quantities to the next joint.
        snx = seg * nx
        sny = seg * ny
        for k in range(2, na):
            v.store(wk, k, v.load(wk, k) + snx)
            v.store(wk, nz + k, v.load(wk, nz + k) + sny)
        vrx = vrx + seg * om * nx
        vry = vry + seg * om * ny
        brx = brx + seg * (ddth * nx - om * om * tx)
        bry = bry + seg * (ddth * ny - om * om * ty)

    for r in range(nz):
        for q in range(r + 1, nz):
            v.store(M, q * nz + r, v.load(M, r * nz + q))
    for k in range(n_seg):
        tau = joint_torque(v.load(p, I_KJ + k), v.load(p, I_KJ + n_seg + k), v.load(y, 3 + k), v.load(y, 6 + n_seg + k))
        v.store(G, 3 + k, v.load(G, 3 + k) + tau)
    return p0


@njit(cache=True, error_model="numpy")
def workspace(n_seg):
    """Scratch array for :func:`assemble` and :func:`equations`."""
    return np.zeros(5 * (3 + n_seg))


@njit(cache=True, error_model="numpy")
def outputs_arrays(n_seg):
    """(M, G, AF, F0, aP) for :func:`assemble` (uninitialised: it fills them)."""
    nz = 3 + n_seg
    return np.empty((nz, nz)), np.empty(nz), np.empty((2, nz)), np.empty(2), np.empty(nz)


@njit(cache=True, error_model="numpy")
def assemble(t, y, p, n_seg, M, G, AF, F0, aP, outputs, wq, wk):
    """:func:`equations` of one design at time ``t`` (s), its fin and wake vectors turned to the
    world frame: M (nz, nz), AF (2, nz), wq (N_WQ,) or shape (0,) to skip; returns P0."""
    nz = 3 + n_seg
    th, dth, ddth = servo(t, p)
    d = constants(p, np.empty(constants_size(n_seg)))
    af = AF.reshape(2 * nz)
    wake = wq.shape[0] > 0
    p0 = equations(th, dth, ddth, y, p, d, n_seg, M.reshape(nz * nz), G, wk, wq, wake, af, F0, aP, outputs)
    s, c = sincos(y[2])
    if outputs:
        rotate(c, s, F0, 0, 1)
        for r in range(nz):
            rotate(c, s, af, r, nz + r)
    if wake:
        rotate(c, s, wq, WQ_PIX, WQ_PIY)
        rotate(c, s, wq, WQ_FX, WQ_FY)
    return p0


@njit(cache=True, error_model="numpy")
def cholesky(A, n):
    """In-place LDL^T factorisation of the n x n SPD matrix A stored row-major (A[i n + j]).

    L (unit diagonal) is stored below the diagonal and 1/D on it, so the solve multiplies
    instead of dividing and no square root is taken; the upper triangle is overwritten with
    L D (row j of L times D, kept so each inner product costs one multiplication, not two).
    Returns whether it failed (a pivot <= 0 or NaN; per lane on vectors): the factor is then garbage.
    """
    zero = v.fill(v.load(A, 0), 0.0)
    fail = zero != zero
    for j in range(n):
        d = v.load(A, j * n + j)
        for k in range(j):
            d = d - v.load(A, j * n + k) * v.load(A, k * n + j)
        fail = fail | v.not_(d > 0.0)
        inv = 1.0 / d
        for i in range(j + 1, n):
            x = v.load(A, i * n + j)
            for k in range(j):
                x = x - v.load(A, i * n + k) * v.load(A, k * n + j)
            v.store(A, j * n + i, x)  # (L D)[i, j], read by later columns
            v.store(A, i * n + j, x * inv)
        v.store(A, j * n + j, d)
    for j in range(n):
        v.store(A, j * n + j, 1.0 / v.load(A, j * n + j))
    return fail


@njit(cache=True, error_model="numpy")
def cholesky_solve_at(L, n, b, x, off):
    """Solve A x = b with the factor from :func:`cholesky` into x[off:off + n] (an offset instead
    of a view: a view's reference counting costs more than an 8 x 8 solve's bookkeeping)."""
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
def stored_energy(t, y, p, n_seg):
    """Mechanical energy of body and fin without the fin's added-mass energy (J): the hull's
    kinetic energy with its added masses, 1/2 (m1 u^2 + m2 v^2 + J3 w^2), the fin's structural
    kinetic energy 1/2 int mu |v|^2 ds with absolute velocities (servo motion included), and the
    springs' 1/2 sum K_i q_i^2. With P_abs the fin's power into the water (which contains the rate
    of change of the added-mass energy), the energy balance of the equations of motion is

        dE/dt = tau dtheta0/dt - P_abs - D_hull - sum c_i dq_i^2,
        D_hull = 1/2 rho S C_D V^3 + C_M |w|^3   (lift is normal to the velocity: no work).
    """
    u = y[3 + n_seg]
    vv = y[4 + n_seg]
    w = y[5 + n_seg]
    th, dth, ddth = servo(t, p)
    e = 0.5 * (p[I_M1] * u * u + p[I_M2] * vv * vv + p[I_J3] * w * w)
    seg = p[I_L]
    vrx = u
    vry = vv - p[I_A] * w
    phi = th
    om = w + dth
    for i in range(n_seg):
        phi += y[3 + i]
        om += y[6 + n_seg + i]
        nx = math.sin(phi)
        ny = -math.cos(phi)
        vn = vrx * nx + vry * ny
        mu = p[I_KJ + J_MU * n_seg + i]
        e += 0.5 * mu * (seg * (vrx * vrx + vry * vry) + seg * seg * om * vn + seg**3 * om * om / 3.0)
        vrx += seg * om * nx
        vry += seg * om * ny
    for k in range(n_seg):
        e += 0.5 * p[I_KJ + k] * y[3 + k] ** 2
    return e


@njit(cache=True, error_model="numpy")
def dissipation(y, p, n_seg):
    """(D_hull, D_damp), W: power the hull's drag and yaw drag and the joint dampers dissipate."""
    u = y[3 + n_seg]
    vv = y[4 + n_seg]
    w = y[5 + n_seg]
    speed = math.sqrt(u * u + vv * vv)
    d_hull = 0.5 * p[I_RHO] * p[I_S] * p[I_CD] * speed**3 + p[I_CM] * abs(w) ** 3
    d_damp = 0.0
    for k in range(n_seg):
        d_damp += p[I_KJ + n_seg + k] * y[6 + n_seg + k] ** 2
    return d_hull, d_damp


@njit(cache=True, error_model="numpy")
def wake_quantities(t, y, p, n_seg, out):
    """Velocity-only form of the fin power and force (used by the fast path's window integrals).

    Since f = -m d/dt(v_perp n) and m (a.n) v_perp = d/dt(1/2 m v_perp^2) + m om v_par v_perp,

        P   = dE_a/dt - int m om v_par v_perp ds + k_r int |v_perp|^3 ds - 1/2 m v_tip^2 v_par
        F_T = -dPi/dt + f_L + int f_res ds

    with E_a = 1/2 int m v_perp^2 ds and Pi = int m v_perp n ds, written into ``out`` (layout
    WQ_*). Their window integrals need no accelerations, whose stiff part a step much longer than
    the fin's natural period cannot resolve pointwise (it would amplify position errors by
    omega^2). :func:`equations` computes the same quantities on request in the body frame, with
    the same per-segment terms (:func:`wake_segment`, :func:`wake_tip`); this world-frame version
    gives the window's last sample (fast.finish) and is tested against it.
    """
    psi = y[2]
    u = y[3 + n_seg]
    vv = y[4 + n_seg]
    w = y[5 + n_seg]
    a = p[I_A]
    seg = p[I_L]
    th, dth, ddth = servo(t, p)
    c = math.cos(psi)
    s = math.sin(psi)
    vrx = u * c - vv * s + a * w * s
    vry = u * s + vv * c - a * w * c
    phi = psi + th
    om = w + dth
    out[:] = 0.0
    for i in range(n_seg):
        phi += y[3 + i]
        om += y[6 + n_seg + i]
        tx = -math.cos(phi)
        ty = -math.sin(phi)
        nx = -ty
        ny = tx
        vn = vrx * nx + vry * ny
        vt = vrx * tx + vry * ty
        mv = p[I_KJ + J_MV * n_seg + i]
        r0, r1, r3 = resistive_integrals(vn, om, seg)
        wake_segment(out, mv, p[I_KJ + J_KR * n_seg + i], seg, seg**3, vn, vt, om, nx, ny, r0, r3)
        if i == n_seg - 1:
            wake_tip(out, mv, vn + om * seg, vt, nx, ny, tx, ty)
        elif mv > p[I_KJ + J_MV * n_seg + i + 1]:  # a step down sheds (as in equations)
            wake_tip(out, mv - p[I_KJ + J_MV * n_seg + i + 1], vn + om * seg, vt, nx, ny, tx, ty)
        vrx += seg * om * nx
        vry += seg * om * ny
