"""Planforms in the simulator: one height per segment (docs/model.md "Planforms").

Segment i of height d_i has m_i = (pi/4) rho d_i^2 beta, mu_i = rho_fin h d_i, k_r,i = 1/2 rho C_f d_i
and K_i = E_i d_i h^3 / (12 l); where the height steps down at joint i the span it loses sheds its
added momentum as the trailing edge does, (m_i - m_{i+1}) (v_perp v_par n - 1/2 v_perp^2 t); a step
up has no term. Bit-for-bit comparisons have both sides computed here, on this machine.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from fin_designer.robot import RobotProfile
from fin_designer.simulate import SwimSettings, _metrics, fast, lanes, reference, swim_batch
from fin_designer.simulate import dynamics as dy
from fin_designer.simulate import evaluate as ev
from fin_designer.simulate import params as pa
from fin_designer.simulate.result import SCALARS

from energy_checks import check_velocity_form, energy_budget

ROBOT = RobotProfile()
N = ROBOT.n_segments
RV = pa.robot_vector(ROBOT)
SHORT = SwimSettings(duration_s=2.0, window_s=1.0)
SANITY = np.array([0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29])
GRADED = np.array([0.36, 1.68, 0.098, 0.031, 2.5e9, 0.05, 1.5e9, 0.8e9, 0.4e9, 0.2e9, 0.1, 0.2, 0.3, 0.4])
RECTANGLES = np.array([
    SANITY,
    [0.45, 1.0, 0.12, 0.04, 0.15e9, 0.05],      # soft and long
    [0.5, 3.0, 0.03, 0.01, 3.0e9, 0.02],        # shortest-stiffest-fast corner
    [0.5, 1.0, 0.15, 0.05, 0.1e9, 0.02],        # folds within the first beat
])
TAPER = np.linspace(0.045, 0.02, N)  # m, root to tip: every joint a step down
EXPAND = TAPER[::-1].copy()  # every joint a step up
WAISTED = np.array([0.04, 0.02, 0.04, 0.03, 0.035])  # a waist: steps down and up (one span at every station)


def _rectangle(rows):
    return np.repeat(np.asarray(rows)[:, 3:4], N, axis=1)


# ------------------------------------------------------------------ the rectangle is today's fin

def test_rectangle_as_segment_heights_gives_the_same_parameter_vector():
    for row in (*RECTANGLES, GRADED):
        plain = pa.design_params(row, RV)
        given = pa.design_params(row, RV, np.full(N, row[3]))
        assert np.array_equal(plain, given)
    p = pa.design_params(SANITY, RV, TAPER)  # and the heights reach every per-segment entry
    np.testing.assert_allclose(p[dy.I_KJ + dy.J_MV * N:dy.I_KJ + (dy.J_MV + 1) * N],
                               0.25 * math.pi * ROBOT.water_density_kg_m3 * TAPER**2 * ROBOT.virtual_mass_coefficient,
                               rtol=1e-14)
    np.testing.assert_allclose(p[dy.I_KJ:dy.I_KJ + N],
                               SANITY[4] * TAPER * ROBOT.fin_thickness_m**3 / (12 * SANITY[2] / N), rtol=1e-14)


def test_rectangle_as_segment_heights_swims_bitwise_like_the_height_gene():
    rows = np.vstack([RECTANGLES, GRADED[None, :6]])
    a = swim_batch(rows, ROBOT)
    b = swim_batch(rows, ROBOT, heights_m=_rectangle(rows))
    for name in SCALARS:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert np.array_equal(a.failure_code, b.failure_code) and not a.valid[3]  # a folding fin is in it
    g = swim_batch(GRADED[None, :], ROBOT)
    h = swim_batch(GRADED[None, :], ROBOT, heights_m=np.full((1, N), GRADED[3]))
    assert all(np.array_equal(getattr(g, k), getattr(h, k), equal_nan=True) for k in SCALARS)


def test_planform_swims_differently_from_its_rectangle():
    """The heights reach the kernel (not a no-op)."""
    a = swim_batch(SANITY[None, :], ROBOT, SHORT)
    b = swim_batch(SANITY[None, :], ROBOT, SHORT, heights_m=TAPER[None, :])
    assert abs(a.speed_m_s[0] - b.speed_m_s[0]) > 0.05 * a.speed_m_s[0]


def test_lanes_are_bitwise_the_scalar_kernel_on_planforms_mixed_with_rectangles():
    """A lane without a step beside lanes with one keeps its own floats (the step term is a select)."""
    genes = np.vstack([RECTANGLES, RECTANGLES, GRADED[None, :6]])
    heights = np.vstack([_rectangle(RECTANGLES), np.vstack([TAPER, EXPAND, WAISTED, TAPER]),
                         WAISTED[None, :]])
    sv = SHORT.vector()
    batch = lanes.integrate_batch(genes, RV, sv, heights=heights)
    for i in range(len(genes)):
        one = fast.integrate_one(genes[i], RV, sv, np.zeros(6 + 2 * N), np.zeros((0, fast.N_REC_FIXED + N)),
                                 heights[i])
        assert np.array_equal(batch[i], one, equal_nan=True), i
    plain = lanes.integrate_batch(genes[:4], RV, sv)
    assert np.array_equal(batch[:4], plain, equal_nan=True)


# ------------------------------------------------------------------ consistency of the step term

@pytest.mark.parametrize("heights", [TAPER, WAISTED], ids=["taper", "waisted"])
def test_energy_balance_holds_on_a_planform(heights):
    """int tau dtheta0 = int P_abs + int D_hull + int D_damp + Delta E (as tests/test_simulate_servo.py):
    the step force is in the equations of motion (G) and in the fin power (P) alike."""
    shaft, wake, hull, damp, d_e = energy_budget(SANITY, RV, heights)
    assert shaft > 0 and hull > 0 and damp > 0
    assert shaft == pytest.approx(wake + hull + damp + d_e, rel=1e-6)


def test_velocity_form_of_force_and_power_matches_the_acceleration_form_on_a_planform():
    """F_T = -dPi/dt + (tip + step + resistive forces) and P = dE_a/dt + P_v (dynamics.wake_quantities,
    its own loop) against F_T and P from the accelerations (dynamics.equations) along a trajectory,
    and the wake quantities of equations equal the standalone function's."""
    t, Y, p, samples = check_velocity_form(SANITY, RV, WAISTED)
    M, G, AF, F0, aP = dy.outputs_arrays(N)
    for i in samples:
        here = np.zeros(dy.N_WQ)
        dy.wake_quantities(t[i], Y[i], p, N, here)
        wq = np.zeros(dy.N_WQ)
        dy.assemble(t[i], np.ascontiguousarray(Y[i]), p, N, M, G, AF, F0, aP, False, wq, dy.workspace(N))
        np.testing.assert_allclose(wq, here, rtol=1e-12, atol=1e-18)


# ------------------------------------------------------------------ the step term's known answer

def _shed_force(heights, length, n_seg, state):
    """World-frame velocity-only force of wake_quantities without resistive drag (C_f = 0): the
    trailing edge's and the steps' terms, on a straight fin (q = 0) at t = 0 and psi = 0."""
    rv = RV.copy()
    rv[pa.R_N] = n_seg
    rv[pa.R_CF] = 0.0
    u, v, w = state
    y = np.zeros(6 + 2 * n_seg)
    y[3 + n_seg:6 + n_seg] = u, v, w
    p = pa.design_params(np.array([0.3, 1.5, length, 0.03, 1e9, 0.1]), rv, np.asarray(heights, float))
    out = np.zeros(dy.N_WQ)
    dy.wake_quantities(0.0, y, p, n_seg, out)
    return out[[dy.WQ_FX, dy.WQ_FY]], p


def _smooth_answer(d_of_s, length, p, state):
    """The smooth-height limit (docs/model.md "Planforms"): m(L) X(L) + int max(-m'(s), 0) X(s) ds,
    X = v_perp v_par n - 1/2 v_perp^2 t, on the straight fin pointing along -x (n = (0, -1))."""
    u, v, w = state
    k = 0.25 * math.pi * ROBOT.water_density_kg_m3 * ROBOT.virtual_mass_coefficient
    om = w + p[dy.I_AMP] * p[dy.I_OM]  # servo rate at t = 0
    vr = np.array([u, v - ROBOT.peduncle_offset_m * w])
    n_vec, t_vec = np.array([0.0, -1.0]), np.array([-1.0, 0.0])

    def x_of(s):
        vp = vr @ n_vec + om * s
        return vp * (vr @ t_vec) * n_vec - 0.5 * vp * vp * t_vec

    def minus_dm(s, eps=1e-7):
        return -k * (d_of_s(s + eps) ** 2 - d_of_s(s - eps) ** 2) / (2 * eps)

    shed = [quad(lambda s, c=c: max(minus_dm(s), 0.0) * x_of(s)[c], 0.0, length, points=[length / 4],
                 epsabs=0, epsrel=1e-11)[0] for c in (0, 1)]
    return k * d_of_s(length) ** 2 * x_of(length) + np.array(shed)


def test_many_small_steps_converge_to_the_smooth_height_formula():
    """A fin flat over its first quarter, then tapering linearly to 40 % of its root height, in N
    segments of its midpoint heights: the steps' shed forces sum to the smooth-height integral,
    second order in l (midpoint heights); without the step term the force misses by far more."""
    length, d0, d1 = 0.1, 0.05, 0.02
    state = (0.05, 0.02, 0.3)  # u, v (m/s), w (rad/s): swimming forward, the fin trailing along -x

    def d_of_s(s):
        return d0 if s <= length / 4 else d0 + (d1 - d0) * (s - length / 4) / (0.75 * length)

    errors = []
    for n_seg in (8, 16, 32, 64):
        mid = (np.arange(n_seg) + 0.5) * length / n_seg
        force, p = _shed_force([d_of_s(s) for s in mid], length, n_seg, state)
        want = _smooth_answer(d_of_s, length, p, state)
        errors.append(np.linalg.norm(force - want) / np.linalg.norm(want))
        tip_only, _ = _shed_force(np.full(n_seg, d_of_s(mid[-1])), length, n_seg, state)
        assert np.linalg.norm(tip_only - want) > 0.2 * np.linalg.norm(want)  # the steps carry a large share
    assert errors[-1] < 1e-4  # measured 2.7e-3, 6.8e-4, 1.7e-4, 4.3e-5 (tip only: 59-67 % off)
    assert all(e1 / e2 > 3.5 for e1, e2 in zip(errors, errors[1:]))  # second order: 4x per halving


def test_a_step_up_has_no_term_and_a_step_down_the_tip_term_of_the_lost_span():
    """Two segments of heights (d_a, d_b): the velocity-only force is m_b X(L) plus, only when
    d_a > d_b, (m_a - m_b) X(l) at the joint (straight fin, no drag)."""
    length, state = 0.1, (0.05, 0.02, 0.3)
    for d_a, d_b in ((0.02, 0.05), (0.05, 0.02)):
        force, p = _shed_force([d_a, d_b], length, 2, state)
        x_joint = _smooth_answer(lambda s: 1.0, length / 2, p, state)  # m X at s = l for d = 1 m
        x_tip = _smooth_answer(lambda s: 1.0, length, p, state)
        want = d_b**2 * x_tip + max(d_a**2 - d_b**2, 0.0) * x_joint
        np.testing.assert_allclose(force, want, rtol=1e-12)


# ------------------------------------------------------------------ the reference path

@pytest.mark.slow
@pytest.mark.parametrize("heights", [TAPER, WAISTED], ids=["taper", "waisted"])
def test_planform_fast_path_matches_reference(heights):
    """Tolerances of tests/test_simulate_reference.py::assert_fast_matches_reference (the graded fins')."""
    ref_settings = SwimSettings(reference_rtol=1e-6, reference_atol=1e-9)
    fast_r = swim_batch(SANITY[None, :], ROBOT, heights_m=heights[None, :])
    raw, _ = reference.integrate_reference(SANITY, RV, ref_settings, heights_m=heights)
    ref = _metrics(raw[None, :], ROBOT, ref_settings)
    assert fast_r.valid[0] and ref["valid"][0] and raw[ev.RAW_STATUS] == ev.STATUS_OK
    assert fast_r.speed_m_s[0] == pytest.approx(ref["speed_m_s"][0], rel=5e-3)
    assert fast_r.efficiency[0] == pytest.approx(ref["efficiency"][0], abs=5e-3)
    assert fast_r.power_W[0] == pytest.approx(ref["power_W"][0], rel=2e-2, abs=1e-8)
    assert fast_r.froude_efficiency[0] == pytest.approx(ref["froude_efficiency"][0], abs=5e-3)
    assert fast_r.fin_power_W[0] == pytest.approx(ref["fin_power_W"][0], rel=2e-2)
    assert fast_r.peak_torque_N_m[0] == pytest.approx(ref["peak_torque_N_m"][0], rel=2e-2)
    assert fast_r.window_speed_change[0] == pytest.approx(ref["window_speed_change"][0], abs=5e-3)
    assert fast_r.heading_drift_rad[0] == pytest.approx(ref["heading_drift_rad"][0], abs=5e-3)
