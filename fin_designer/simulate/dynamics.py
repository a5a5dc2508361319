"""Equations of motion of the fish: pure numba functions on SI float arrays (model.md sections 1-2).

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
I_KR = 9  # 1/2 rho C_f d, resistive coefficient per unit length, kg/m^2
I_MU = 10  # fin structural mass per length rho_fin h d, kg/m
I_MV = 11  # virtual mass per length (pi/4) rho d^2 beta, kg/m
I_L = 12  # segment length l = L/N, m
I_K = 13  # joint 1's stiffness K_1, N m/rad (= p[I_KJ]; kept for code that reads one joint)
I_C = 14  # joint 1's damping c_1, N m s/rad (= p[I_KJ + N])
I_AMP = 15  # servo amplitude A, rad
I_OM = 16  # servo angular frequency 2 pi F, rad/s
N_PARAMS = 17  # the fixed part; p has N_PARAMS + 2 N entries (params_size)
# Per-joint springs and dampers (docs/model.md "Graded fins"): joint i (1-based, at the root of
# segment i) has stiffness p[I_KJ + i - 1] and damping p[I_KJ + N + i - 1], N = n_segments. For a
# uniform fin every K_i is the same float (and every c_i), equal to p[I_K] (p[I_C]).
I_KJ = N_PARAMS  # K_1..K_N, N m/rad, then c_1..c_N, N m s/rad


@njit(cache=True, error_model="numpy")
def params_size(n_seg):
    """Length of the parameter vector of a robot with ``n_seg`` segments: N_PARAMS + 2 N."""
    return N_PARAMS + 2 * n_seg

# Layout of wake_quantities' output.
WQ_EA = 0  # added-mass energy 1/2 int m v_perp^2 ds, J
WQ_PIX = 1  # added-mass momentum int m v_perp n ds, world x, kg m/s
WQ_PIY = 2
WQ_PV = 3  # velocity-only part of the fin power, W
WQ_FX = 4  # tip force + resistive force, world x, N
WQ_FY = 5
N_WQ = 6


@njit(cache=True, error_model="numpy")
def servo(t, p):
    """Servo angle theta0 = A sin(Omega t) and its first two derivatives (rad, rad/s, rad/s^2)."""
    amp = p[I_AMP]
    om = p[I_OM]
    s, c = sincos(om * t)
    return amp * s, amp * om * c, -amp * om * om * s


@njit(cache=True, error_model="numpy")
def _one_sign_integrals(g0, g1, lo, hi):
    """Integrals over [lo, hi] of |g| g, sigma |g| g and |g|^3 for the linear g with end values
    g0, g1 and one sign on the interval. Endpoint forms (exact for linear g, no 1/slope):
    int g^2 = d (g0^2 + g0 g1 + g1^2) / 3, int g^3 = d (g0 + g1)(g0^2 + g1^2) / 4,
    int sigma g^2 = lo int g^2 + d^2 (g0^2 + 2 g0 g1 + 3 g1^2) / 12, d = hi - lo."""
    sg = 1.0 if g0 + g1 >= 0.0 else -1.0
    d = hi - lo
    sq = d * (g0 * g0 + g0 * g1 + g1 * g1) / 3.0
    i1 = lo * sq + d * d * (g0 * g0 + 2.0 * g0 * g1 + 3.0 * g1 * g1) / 12.0
    i3 = d * (g0 + g1) * (g0 * g0 + g1 * g1) / 4.0
    return sg * sq, sg * i1, sg * i3


@njit(cache=True, error_model="numpy")
def resistive_integrals(alpha, beta, length):
    """Exact integrals over [0, length] of |g| g, sigma |g| g and |g|^3, g = alpha + beta sigma.

    Used for the cross-flow drag -1/2 rho C_f d |v_perp| v_perp (model.md section 2), whose
    integrand is not a polynomial: the segment is split where v_perp changes sign.
    """
    g_end = alpha + beta * length
    if (alpha > 0.0 and g_end < 0.0) or (alpha < 0.0 and g_end > 0.0):
        root = -alpha / beta
        a0, a1, a3 = _one_sign_integrals(alpha, 0.0, 0.0, root)
        b0, b1, b3 = _one_sign_integrals(0.0, g_end, root, length)
        return a0 + b0, a1 + b1, a3 + b3
    return _one_sign_integrals(alpha, g_end, 0.0, length)


@njit(cache=True, error_model="numpy")
def workspace(n_seg):
    """Scratch array for :func:`assemble`."""
    return np.zeros((5, 3 + n_seg))


@njit(cache=True, error_model="numpy")
def assemble(t, y, p, n_seg, M, G, AF, F0, aP, outputs, wq, wk):
    """Fill the mass matrix and generalized forces at time ``t`` (s) and state ``y``.

    M : (nz, nz) out, kg / kg m / kg m^2 blocks, symmetric positive definite.
    G : (nz,) out, generalized forces (body-frame N, N m; joint N m), incl. springs and dampers.
    AF : (2, nz) out and F0 : (2,) out, fin hydrodynamic force F_T = F0 + AF zdot (world, N).
    aP : (nz,) out; returns P0 with fin power P = P0 + aP . zdot (W, into the water).
    outputs : when False, AF, F0, aP are left untouched and 0 is returned (the time stepper needs
        only M and G).
    wq : (N_WQ,) out, or shape (0,) to skip: the velocity-only quantities of
        :func:`wake_quantities`, computed here from the same trigonometry when asked.
    wk : (5, nz) scratch from :func:`workspace` (passed in so the hot loop allocates nothing).
    Equations: model.md section 2 (paper Eqs. 1, 2, 6; Wang-Tan body; resistive [choice]).
    This is :func:`assemble_body` at the servo state of ``t``, its vectors turned to the world.
    """
    th, dth, ddth = servo(t, p)
    p0 = assemble_body(th, dth, ddth, y, p, n_seg, M, G, AF, F0, aP, outputs, wq, wk)
    if outputs or wq.shape[0] > 0:
        s, c = sincos(y[2])
        to_world(c, s, AF, F0, wq, outputs)
    return p0


@njit(cache=True, error_model="numpy")
def to_world(c, s, AF, F0, wq, outputs):
    """Rotate assemble_body's body-frame fin vectors (F0, AF rows, wake Pi and F) by the heading
    psi (c = cos psi, s = sin psi) into the world frame, in place."""
    if outputs:
        x, yy = F0[0], F0[1]
        F0[0] = c * x - s * yy
        F0[1] = s * x + c * yy
        for r in range(AF.shape[1]):
            x, yy = AF[0, r], AF[1, r]
            AF[0, r] = c * x - s * yy
            AF[1, r] = s * x + c * yy
    if wq.shape[0] > 0:
        x, yy = wq[WQ_PIX], wq[WQ_PIY]
        wq[WQ_PIX] = c * x - s * yy
        wq[WQ_PIY] = s * x + c * yy
        x, yy = wq[WQ_FX], wq[WQ_FY]
        wq[WQ_FX] = c * x - s * yy
        wq[WQ_FY] = s * x + c * yy


@njit(cache=True, error_model="numpy")
def assemble_body(th, dth, ddth, y, p, n_seg, M, G, AF, F0, aP, outputs, wq, wk):
    """:func:`assemble` at servo angle th, rate dth, acceleration ddth (rad, rad/s, rad/s^2),
    with F0, AF and the wake vectors left in the BODY frame (turn them with :func:`to_world`).

    M, G and the powers are scalars of the generalized speeds, which are body-frame, so they do
    not depend on the heading: computing in the body frame (e1 = (1, 0), e2 = (0, 1)) needs no
    trigonometry of psi, and segment i's angle to the body axis is th + q_1 + ... + q_i.
    Per segment, M gains (m + mu) l g g^T + (m + mu) l^3/12 s s^T + mu l jt jt^T with
    g = jn + (l/2) s, the closed form of int (m J^T n n^T J + mu J^T J) dsigma.
    """
    nz = 3 + n_seg
    u = y[3 + n_seg]
    v = y[4 + n_seg]
    w = y[5 + n_seg]
    rho = p[I_RHO]
    a = p[I_A]
    m1 = p[I_M1]
    m2 = p[I_M2]
    mu = p[I_MU]
    mv = p[I_MV]
    kr = p[I_KR]
    seg = p[I_L]
    mt = mu + mv
    l1 = seg
    l2 = seg * seg / 2.0
    l3 = seg**3 / 3.0
    c_gg = mt * l1
    c_ss = mt * seg**3 / 12.0
    c_tt = mu * l1
    half_seg = 0.5 * seg

    # Explicit loops, no slices: a slice is a view whose reference counting costs more than
    # these few stores (measured ~10 % of this function).
    for r in range(nz):
        G[r] = 0.0
        for q in range(nz):
            M[r, q] = 0.0
    if outputs:
        for r in range(nz):
            AF[0, r] = 0.0
            AF[1, r] = 0.0
            aP[r] = 0.0
        F0[0] = 0.0
        F0[1] = 0.0

    # Rigid body in its own frame (Wang-Tan): Kirchhoff terms, drag, lift, yaw drag.
    M[0, 0] = m1
    M[1, 1] = m2
    M[2, 2] = p[I_J3]
    speed = math.sqrt(u * u + v * v)
    alpha = math.atan2(v, u) if speed > 0.0 else 0.0
    half_rho_s = 0.5 * rho * p[I_S]
    G[0] = m2 * v * w - half_rho_s * p[I_CD] * speed * u + half_rho_s * p[I_CL] * speed * alpha * v
    G[1] = -m1 * u * w - half_rho_s * p[I_CD] * speed * v - half_rho_s * p[I_CL] * speed * alpha * u
    G[2] = (m1 - m2) * u * v - p[I_CM] * w * abs(w)

    # Root of segment 1 (the peduncle, at -a e1): partial velocities jx/jy = wk[0], wk[1] (body
    # x/y rows), velocity vr, velocity-only acceleration br, carried from root to root; per
    # segment jn = wk[2], jt = wk[3], g = wk[4] (model.md section 1).
    for k in range(nz):
        wk[0, k] = 0.0
        wk[1, k] = 0.0
    wk[0, 0] = 1.0
    wk[1, 1] = 1.0
    wk[1, 2] = -a
    vrx = u
    vry = v - a * w
    brx = -v * w + a * w * w
    bry = u * w

    phi = th
    om = w + dth
    p0 = 0.0
    vtip = 0.0
    fl_t = 0.0
    fl_n = 0.0
    wake = wq.shape[0] > 0
    for k in range(wq.shape[0]):
        wq[k] = 0.0
    for i in range(n_seg):
        phi += y[3 + i]
        om += y[6 + n_seg + i]
        # Tangent root -> tip points backwards (the fin trails the body); n = k x t.
        sphi, cphi = sincos(phi)
        tx = -cphi
        ty = -sphi
        nx = sphi
        ny = -cphi
        na = 4 + i  # speeds u, v, w, dq_1..dq_{i+1} move this segment
        for k in range(na):
            wk[2, k] = wk[0, k] * nx + wk[1, k] * ny
            wk[3, k] = wk[0, k] * tx + wk[1, k] * ty
            wk[4, k] = wk[2, k] + (half_seg if k >= 2 else 0.0)
        vn = vrx * nx + vry * ny  # v_perp at the root; v_perp(sigma) = vn + om sigma
        vt = vrx * tx + vry * ty  # v_par, constant along a rigid segment
        nb = brx * nx + bry * ny  # (b.n)(sigma) = nb + ddth sigma
        tb = brx * tx + bry * ty  # (b.t)(sigma) = tb - om^2 sigma

        # Mass matrix (upper triangle; mirrored below).
        for r in range(na):
            gr = c_gg * wk[4, r]
            tr = c_tt * wk[3, r]
            extra = c_ss if r >= 2 else 0.0
            for q in range(r, na):
                M[r, q] += gr * wk[4, q] + tr * wk[3, q] + extra

        i_nb = nb * l1 + ddth * l2
        i_snb = nb * l2 + ddth * l3
        i_tb = tb * l1 - om * om * l2
        i_vn = vn * l1 + om * l2
        r0, r1, r3 = resistive_integrals(vn, om, seg)

        # Generalized forces: -mu J^T b (structure) + reactive velocity terms + resistive drag.
        cn = -mt * i_nb + mv * om * vt * l1 - kr * r0
        cs = -mt * i_snb + mv * om * vt * l2 - kr * r1
        ct = -mu * i_tb + mv * om * i_vn
        if i == n_seg - 1:
            # Tip force at the trailing edge (paper Eq. 2), in the same pass.
            vtip = vn + om * seg
            fl_t = -0.5 * mv * vtip * vtip
            fl_n = mv * vtip * vt
            cn += fl_n
            ct += fl_t
            cs += seg * fl_n
        for r in range(2):
            G[r] += cn * wk[2, r] + ct * wk[3, r]
        for r in range(2, na):
            G[r] += cn * wk[2, r] + ct * wk[3, r] + cs

        if outputs:
            # Fin force on the water side: f = -m (a.n) n + m om v_par n + m v_perp om t + f_res.
            i_svn = vn * l2 + om * l3
            fn = -mv * i_nb + mv * om * vt * l1 - kr * r0
            ft = mv * om * i_vn
            F0[0] += fn * nx + ft * tx
            F0[1] += fn * ny + ft * ty
            for r in range(na):
                sr = 1.0 if r >= 2 else 0.0
                g = l1 * wk[2, r] + l2 * sr
                AF[0, r] -= mv * nx * g
                AF[1, r] -= mv * ny * g
                aP[r] += mv * (wk[2, r] * i_vn + sr * i_svn)
            # P = -int f.v = int m (a.n) v_perp - 2 m om v_par v_perp + k_r |v_perp|^3.
            p0 += mv * (nb * vn * l1 + (nb * om + ddth * vn) * l2 + ddth * om * l3)
            p0 += -2.0 * mv * om * vt * i_vn + kr * r3
            if i == n_seg - 1:
                F0[0] += fl_n * nx + fl_t * tx
                F0[1] += fl_n * ny + fl_t * ty
                p0 += -0.5 * mv * vtip * vtip * vt

        if wake:
            _wake_segment(wq, mv, kr, seg, vn, vt, om, nx, ny, r0, r3)
            if i == n_seg - 1:
                _wake_tip(wq, mv, vtip, vt, nx, ny, tx, ty)

        # Carry the root quantities to the next joint.
        for k in range(2, na):
            wk[0, k] += seg * nx
            wk[1, k] += seg * ny
        vrx += seg * om * nx
        vry += seg * om * ny
        brx += seg * (ddth * nx - om * om * tx)
        bry += seg * (ddth * ny - om * om * ty)

    for r in range(nz):
        for q in range(r + 1, nz):
            M[q, r] = M[r, q]
    for k in range(n_seg):
        G[3 + k] += -p[I_KJ + k] * y[3 + k] - p[I_KJ + n_seg + k] * y[6 + n_seg + k]
    return p0


@njit(cache=True, error_model="numpy")
def cholesky(A, n):
    """In-place LDL^T factorisation of the leading n x n block of an SPD matrix (lower triangle).

    L (unit diagonal) is stored below the diagonal and 1/D on it, so the solve multiplies
    instead of dividing and no square root is taken; the upper triangle is overwritten with
    L D (row j of L times D, kept so each inner product costs one multiplication, not two).
    Returns False if A is not positive definite (a pivot <= 0 or NaN).
    """
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[k, j]
        if not d > 0.0:
            return False
        inv = 1.0 / d
        for i in range(j + 1, n):
            x = A[i, j]
            for k in range(j):
                x -= A[i, k] * A[k, j]
            A[j, i] = x  # (L D)[i, j], read by later columns
            A[i, j] = x * inv
        A[j, j] = d
    for j in range(n):
        A[j, j] = 1.0 / A[j, j]
    return True


@njit(cache=True, error_model="numpy")
def cholesky_solve(L, n, b, x):
    """Solve A x = b with the factor from :func:`cholesky` (x may alias b)."""
    cholesky_solve_at(L, n, b, x, 0)


@njit(cache=True, error_model="numpy")
def cholesky_solve_at(L, n, b, x, off):
    """:func:`cholesky_solve` into x[off:off + n] (an offset instead of a view: a view's
    reference counting costs more than an 8 x 8 solve's bookkeeping in the hot loop)."""
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[off + k]
        x[off + i] = s
    for i in range(n):
        x[off + i] *= L[i, i]
    for i in range(n - 1, -1, -1):
        s = x[off + i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[off + k]
        x[off + i] = s


@njit(cache=True, error_model="numpy")
def shaft_torque(y, p, n_seg):
    """Torque the servo shaft applies to the fin root, N m (model.md section 3, servo power).

    The servo turns a massless horn to theta0(t); joint 1's spring and damper connect the horn to
    segment 1 and apply tau_1 = -K_1 q_1 - c_1 dq_1 to the segment and -tau_1 to the horn, so the
    shaft must supply tau = tau_1. Its shaft power is tau * dtheta0/dt (relative to the hull, on
    which the servo's housing reacts)."""
    return -p[I_KJ] * y[3] - p[I_KJ + n_seg] * y[6 + n_seg]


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
    v = y[4 + n_seg]
    w = y[5 + n_seg]
    th, dth, ddth = servo(t, p)
    e = 0.5 * (p[I_M1] * u * u + p[I_M2] * v * v + p[I_J3] * w * w)
    seg = p[I_L]
    mu = p[I_MU]
    vrx = u
    vry = v - p[I_A] * w
    phi = th
    om = w + dth
    for i in range(n_seg):
        phi += y[3 + i]
        om += y[6 + n_seg + i]
        nx = math.sin(phi)
        ny = -math.cos(phi)
        vn = vrx * nx + vry * ny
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
    v = y[4 + n_seg]
    w = y[5 + n_seg]
    speed = math.sqrt(u * u + v * v)
    d_hull = 0.5 * p[I_RHO] * p[I_S] * p[I_CD] * speed**3 + p[I_CM] * abs(w) ** 3
    d_damp = 0.0
    for k in range(n_seg):
        d_damp += p[I_KJ + n_seg + k] * y[6 + n_seg + k] ** 2
    return d_hull, d_damp


@njit(cache=True, error_model="numpy")
def body_world_velocity(y, n_seg):
    """World velocity (m/s) of the centre of mass C from the body-frame speeds u, v."""
    s, c = sincos(y[2])
    u = y[3 + n_seg]
    v = y[4 + n_seg]
    return u * c - v * s, u * s + v * c


@njit(cache=True, error_model="numpy")
def kinetic_energy(t, y, p, n_seg):
    """1/2 z^T M z + 1/2 sum K_i q_i^2 (J): conserved when rho = 0, c = 0, C_M = 0 and A = 0."""
    nz = 3 + n_seg
    M = np.zeros((nz, nz))
    G = np.zeros(nz)
    AF = np.zeros((2, nz))
    F0 = np.zeros(2)
    aP = np.zeros(nz)
    assemble(t, y, p, n_seg, M, G, AF, F0, aP, False, np.zeros(0), workspace(n_seg))
    z = y[3 + n_seg:]
    e = 0.0
    for i in range(nz):
        for j in range(nz):
            e += 0.5 * z[i] * M[i, j] * z[j]
    for k in range(n_seg):
        e += 0.5 * p[I_KJ + k] * y[3 + k] ** 2
    return e



@njit(cache=True, error_model="numpy")
def _wake_segment(out, mv, kr, seg, vn, vt, om, nx, ny, r0, r3):
    i_vn = vn * seg + om * seg * seg / 2.0
    out[WQ_EA] += 0.5 * mv * (vn * vn * seg + vn * om * seg * seg + om * om * seg**3 / 3.0)
    out[WQ_PIX] += mv * i_vn * nx
    out[WQ_PIY] += mv * i_vn * ny
    out[WQ_PV] += -mv * om * vt * i_vn + kr * r3
    out[WQ_FX] += -kr * r0 * nx
    out[WQ_FY] += -kr * r0 * ny


@njit(cache=True, error_model="numpy")
def _wake_tip(out, mv, vtip, vt, nx, ny, tx, ty):
    fl_t = -0.5 * mv * vtip * vtip
    fl_n = mv * vtip * vt
    out[WQ_FX] += fl_n * nx + fl_t * tx
    out[WQ_FY] += fl_n * ny + fl_t * ty
    out[WQ_PV] += -0.5 * mv * vtip * vtip * vt


@njit(cache=True, error_model="numpy")
def wake_quantities(t, y, p, n_seg, out):
    """Velocity-only form of the fin power and force (used by the fast path's window integrals).

    Since f = -m d/dt(v_perp n) and m (a.n) v_perp = d/dt(1/2 m v_perp^2) + m om v_par v_perp,

        P   = dE_a/dt - int m om v_par v_perp ds + k_r int |v_perp|^3 ds - 1/2 m v_tip^2 v_par
        F_T = -dPi/dt + f_L + int f_res ds

    with E_a = 1/2 int m v_perp^2 ds and Pi = int m v_perp n ds, written into ``out`` (layout
    WQ_*). Their window integrals need no accelerations, whose stiff part a step much longer than
    the fin's natural period cannot resolve pointwise (it would amplify position errors by
    omega^2). :func:`assemble` computes the same quantities on request; this standalone version
    is the readable one and is tested against it.
    """
    psi = y[2]
    u = y[3 + n_seg]
    v = y[4 + n_seg]
    w = y[5 + n_seg]
    a = p[I_A]
    mv = p[I_MV]
    kr = p[I_KR]
    seg = p[I_L]
    th, dth, ddth = servo(t, p)
    c = math.cos(psi)
    s = math.sin(psi)
    vrx = u * c - v * s + a * w * s
    vry = u * s + v * c - a * w * c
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
        r0, r1, r3 = resistive_integrals(vn, om, seg)
        _wake_segment(out, mv, kr, seg, vn, vt, om, nx, ny, r0, r3)
        if i == n_seg - 1:
            _wake_tip(out, mv, vn + om * seg, vt, nx, ny, tx, ty)
        vrx += seg * om * nx
        vry += seg * om * ny
