"""Pack a robot profile and fin genes into the flat SI vectors the numba kernels read.

``robot_vector(robot)`` -> (N_ROBOT,) floats; ``design_params(genes, rv)`` -> (N_PARAMS + 2 N,)
floats laid out as in :mod:`fin_designer.simulate.dynamics` (the fixed part, then the per-segment
blocks K_i, c_i, mu_i, m_i, k_r,i from ``dynamics.I_KJ``). Derived constants (docs/model.md
sections 2, 7, "Graded fins", "Planforms"), d_i segment i's height (the height gene d for every
segment, or ``heights[i]``):

    l = L / N                          segment length, m
    K_i = E_i d_i h^3 / (12 l)         stiffness of joint i, N m/rad (paper Eq. 6, EI/l per segment)
    m_i = (pi/4) rho d_i^2 beta        virtual mass per length, kg/m (paper Eq. 1)
    mu_i = rho_fin h d_i               structural mass per length, kg/m [choice]
    k_r,i = 1/2 rho C_f d_i            resistive coefficient per length, kg/m^2
    J_i = (m_i + mu_i) l^3 / 3         segment inertia about its joint, kg m^2
    c_i = zeta_i 2 sqrt(K_i J_i)       damping of joint i, N m s/rad [choice]

Joint i sits at the root (proximal end) of segment i, joint 1 at the peduncle, and carries segment
i's laminate: its spring is segment i's bending compliance l / (E_i I) lumped at the segment's
root, so a stepped core's steps fall exactly where segments meet. E_i, zeta_i are the row's
modulus and damping ratio for a uniform row (width 6), and the per-segment genes of a row of the
graded :class:`fin_designer.genome.Layout` (segment 1's in the classic columns). J_i depends on the
height alone (the structural mass does not depend on the core's modulus): one value on a rectangle.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fin_designer.robot import KERNEL_FIELDS, RobotProfile
from fin_designer.simulate import dynamics as dy

#: The robot profile fields the kernels read, in vector order (declared with each field's ``kernel=``).
ROBOT_FIELDS: tuple[str, ...] = KERNEL_FIELDS
(R_RHO, R_A, R_MB, R_MX, R_MY, R_JB, R_JA, R_S, R_CD, R_CL, R_CM, R_CF, R_N, R_H, R_RHOF,
 R_BETA) = range(len(ROBOT_FIELDS))
N_ROBOT = len(ROBOT_FIELDS)


def robot_vector(robot: RobotProfile) -> np.ndarray:
    """The robot profile as a float vector in :data:`ROBOT_FIELDS` order (SI)."""
    return np.array([float(getattr(robot, f)) for f in ROBOT_FIELDS], dtype=np.float64)


@njit(cache=True, error_model="numpy")
def design_params(genes, rv, heights=None):
    """Parameter vector of one design on robot vector ``rv``: genes (6,) in GENE_NAMES order or a
    graded row (6 + 2 (N - 1),) (:class:`fin_designer.genome.Layout`), SI; ``heights`` (N,) the
    segments' heights d_i (m) of a planform, in place of the height gene, or None / shape (0,): a rectangle."""
    if heights is None:
        return _design_params(genes, rv, np.empty(0))
    return _design_params(genes, rv, heights)


@njit(cache=True, error_model="numpy")
def _design_params(genes, rv, heights):
    amp, freq, length = genes[0], genes[1], genes[2]
    n_seg = rv[R_N]
    n = int(n_seg)
    # the genome layout (fin_designer.genome): the six genes, then each core family's segments 2..m+1;
    # m = N - 1 for a graded row, 0 for six genes (every segment then reads the base genes)
    m = (genes.shape[0] - 6) // 2
    if genes.shape[0] != 6 + 2 * m or (m != 0 and m != n - 1):
        raise ValueError("genes must have 6 or 6 + 2 (N - 1) entries")
    if heights.shape[0] != 0 and heights.shape[0] != n:
        raise ValueError("heights must have N entries (or none)")
    rho = rv[R_RHO]
    h = rv[R_H]
    seg = length / n_seg
    p = np.empty(dy.params_size(n))
    p[dy.I_RHO] = rho
    p[dy.I_A] = rv[R_A]
    p[dy.I_M1] = rv[R_MB] + rv[R_MX]
    p[dy.I_M2] = rv[R_MB] + rv[R_MY]
    p[dy.I_J3] = rv[R_JB] + rv[R_JA]
    p[dy.I_S] = rv[R_S]
    p[dy.I_CD] = rv[R_CD]
    p[dy.I_CL] = rv[R_CL]
    p[dy.I_CM] = rv[R_CM]
    p[dy.I_L] = seg
    p[dy.I_AMP] = amp
    p[dy.I_OM] = 2.0 * math.pi * freq
    for i in range(n):
        # segment i + 1's modulus and damping ratio: column k of each family (k = 0: the base gene)
        k = min(i, m)
        modulus = genes[4] if k == 0 else genes[5 + k]
        zeta = genes[5] if k == 0 else genes[5 + m + k]
        height = genes[3] if heights.shape[0] == 0 else heights[i]
        mv = 0.25 * math.pi * rho * height * height * rv[R_BETA]
        mu = rv[R_RHOF] * h * height
        j_seg = (mv + mu) * seg**3 / 3.0
        k_s = modulus * height * h**3 / (12.0 * seg)
        p[dy.I_KJ + dy.J_K * n + i] = k_s
        p[dy.I_KJ + dy.J_C * n + i] = zeta * 2.0 * math.sqrt(k_s * j_seg)
        p[dy.I_KJ + dy.J_MU * n + i] = mu
        p[dy.I_KJ + dy.J_MV * n + i] = mv
        p[dy.I_KJ + dy.J_KR * n + i] = 0.5 * rho * rv[R_CF] * height
    p[dy.I_K] = p[dy.I_KJ]
    p[dy.I_C] = p[dy.I_KJ + n]
    p[dy.I_MU] = p[dy.I_KJ + dy.J_MU * n]
    p[dy.I_MV] = p[dy.I_KJ + dy.J_MV * n]
    p[dy.I_KR] = p[dy.I_KJ + dy.J_KR * n]
    return p
