"""Shared invariant checks of the swimming equations, used by the uniform, graded and planform tests
(tests/test_simulate_servo.py, test_simulate_dynamics.py, test_planform_physics.py)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fin_designer.simulate import dynamics as dy
from fin_designer.simulate import params as pa
from fin_designer.simulate import reference


def energy_budget(genes, rv, heights=None, t0: float = 2.0, t1: float = 3.5):
    """(shaft work, wake work, hull and joint dissipation, stored-energy change) over [t0, t1],
    integrated with the reference equations from rest to an arbitrary state mid-swim (t0) and on
    over 1.5 beats and more: int tau dtheta0 = int P_abs + int D_hull + int D_damp + Delta E."""
    sysm = reference._System(np.asarray(genes, float), rv, heights)
    n, ny, p = sysm.n_seg, sysm.ny, sysm.p

    def rhs(t, s):
        y = np.ascontiguousarray(s[:ny])
        zd, p_abs, _, vel = sysm.outputs(t, y)
        d_hull, d_damp = dy.dissipation(y, p, n)
        out = np.empty(ny + 4)
        out[0:2] = vel
        out[2] = y[5 + n]
        out[3:3 + n] = y[6 + n:ny]
        out[3 + n:ny] = zd
        out[ny:] = sysm.shaft_power(t, y), p_abs, d_hull, d_damp
        return out

    s0 = solve_ivp(rhs, (0.0, t0), np.zeros(ny + 4), method="Radau", rtol=1e-10, atol=1e-12).y[:, -1]
    s0[ny:] = 0.0
    s1 = solve_ivp(rhs, (t0, t1), s0, method="Radau", rtol=1e-10, atol=1e-12).y[:, -1]
    shaft, wake, hull, damp = s1[ny:]
    d_e = dy.stored_energy(t1, np.ascontiguousarray(s1[:ny]), p, n) - dy.stored_energy(
        t0, np.ascontiguousarray(s0[:ny]), p, n)
    return shaft, wake, hull, damp, d_e


def check_velocity_form(genes, rv, heights=None):
    """P = dE_a/dt + P_v and F_T = -dPi/dt + F_rest (dynamics.wake_quantities), by a central
    difference of E_a and Pi along the exact trajectory, against P and F_T from the accelerations;
    returns the trajectory, its parameters and the sample indices for further checks."""
    genes = np.asarray(genes, float)
    n = int(rv[pa.R_N])
    p = pa.design_params(genes, rv, heights)
    t, Y = reference.trajectory(genes, rv, np.zeros(6 + 2 * n), 1.0, n_out=1001, heights_m=heights)
    sysm = reference._System(genes, rv, heights)
    samples = (300, 600, 900)
    for i in samples:
        h = t[1] - t[0]
        before, after, here = np.zeros(dy.N_WQ), np.zeros(dy.N_WQ), np.zeros(dy.N_WQ)
        dy.wake_quantities(t[i - 1], Y[i - 1], p, n, before)
        dy.wake_quantities(t[i + 1], Y[i + 1], p, n, after)
        dy.wake_quantities(t[i], Y[i], p, n, here)
        _, power, force, _ = sysm.outputs(t[i], Y[i])
        d = (after - before) / (2 * h)
        assert d[dy.WQ_EA] + here[dy.WQ_PV] == pytest.approx(power, rel=2e-3, abs=1e-7)
        np.testing.assert_allclose(-d[[dy.WQ_PIX, dy.WQ_PIY]] + here[[dy.WQ_FX, dy.WQ_FY]], force,
                                   rtol=2e-3, atol=2e-6)
    return t, Y, p, samples
