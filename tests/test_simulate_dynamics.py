"""The equations themselves (fin_designer.simulate.dynamics): closed forms and invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from fin_designer.design import FinDesign
from fin_designer.robot import RobotProfile
from fin_designer.simulate import SwimSettings, swim, swim_batch
from fin_designer.simulate import dynamics as dy
from fin_designer.simulate import params as pa
from fin_designer.simulate import reference

from energy_checks import check_velocity_form

N = 5
NZ = 3 + N


def _assemble(t, y, p, n_seg=N, wake=False):
    nz = 3 + n_seg
    M, G, AF, F0, aP = np.zeros((nz, nz)), np.zeros(nz), np.zeros((2, nz)), np.zeros(2), np.zeros(nz)
    wq = np.zeros(dy.N_WQ if wake else 0)
    p0 = dy.assemble(t, np.asarray(y, float), p, n_seg, M, G, AF, F0, aP, True, wq, dy.workspace(n_seg))
    return M, G, AF, F0, aP, p0, wq


def _kinetic_energy(t, y, p, n_seg=N):
    """1/2 z^T M z + 1/2 sum K_i q_i^2 (J): conserved when rho = 0, c = 0, C_M = 0 and A = 0."""
    y = np.asarray(y, float)
    M, z, q = _assemble(t, y, p, n_seg)[0], y[3 + n_seg:], y[3:3 + n_seg]
    return 0.5 * z @ M @ z + 0.5 * float(np.sum(p[dy.I_KJ:dy.I_KJ + n_seg] * q**2))


angles = st.floats(-1.5, 1.5)
speeds = st.floats(-0.5, 0.5)


@settings(max_examples=60, deadline=None)
@given(genes=st.tuples(st.floats(0.08, 0.5), st.floats(0.5, 3.0), st.floats(0.03, 0.15), st.floats(0.01, 0.05),
                       st.floats(0.1e9, 3e9), st.floats(0.02, 0.5)),
       q=st.lists(angles, min_size=N, max_size=N), z=st.lists(speeds, min_size=NZ, max_size=NZ),
       psi=st.floats(-3.2, 3.2), t=st.floats(0.0, 10.0))
def test_mass_matrix_is_symmetric_positive_definite(genes, q, z, psi, t):
    p = pa.design_params(np.array(genes), pa.robot_vector(RobotProfile()))
    y = np.array([0.1, -0.2, psi, *q, *z])
    M = _assemble(t, y, p)[0]
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0


@settings(max_examples=200, deadline=None)
@given(alpha=st.floats(-1.0, 1.0), beta=st.floats(-50.0, 50.0), length=st.floats(1e-3, 0.05))
def test_resistive_integrals_match_numerical_quadrature(alpha, beta, length):
    got = dy.resistive_integrals(alpha, beta, length)
    g = lambda s: alpha + beta * s  # noqa: E731
    root = [-alpha / beta] if beta and 0 < -alpha / beta < length else None
    want = [quad(f, 0, length, points=root, epsabs=1e-14)[0] for f in
            (lambda s: abs(g(s)) * g(s), lambda s: s * abs(g(s)) * g(s), lambda s: abs(g(s)) ** 3)]
    scale = (abs(alpha) + abs(beta) * length) ** 2 * length
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * scale * max(1.0, length * abs(beta)))


def test_single_rigid_segment_pitching_about_a_still_body_closed_forms():
    # Body still, q = 0, servo at theta0 = 0 with rate A*Omega: v_perp = A Omega sigma, v_par = 0,
    # n = (0, -1), t = (-1, 0). Then (model.md section 2, by hand): F0_x = +1/2 m w^2 L^2 (tip) -
    # 1/2 m w^2 L^2 (the m v_perp om t term) = 0; F0_y = k_r w^2 L^3 / 3 (resistive, along -n);
    # P0 = k_r w^3 L^4 / 4; aP = m w (0, -L^2/2, a L^2/2 + L^3/3, L^3/3).
    robot = RobotProfile(n_segments=1)
    genes = np.array([0.3, 1.5, 0.08, 0.03, 1e9, 0.1])
    p = pa.design_params(genes, pa.robot_vector(robot))
    w, L, m, kr, a = 0.3 * 2 * math.pi * 1.5, 0.08, p[dy.I_MV], p[dy.I_KR], robot.peduncle_offset_m
    M, G, AF, F0, aP, p0, _ = _assemble(0.0, np.zeros(8), p, n_seg=1)
    np.testing.assert_allclose(F0, [0.0, kr * w**2 * L**3 / 3], atol=1e-15)
    assert p0 == pytest.approx(kr * w**3 * L**4 / 4, rel=1e-12)
    np.testing.assert_allclose(aP, m * w * np.array([0, -L**2 / 2, a * L**2 / 2 + L**3 / 3, L**3 / 3]), rtol=1e-12,
                               atol=1e-15)
    # Rigid-plate inertia about the joint: (m + mu) L^3 / 3.
    assert M[3, 3] == pytest.approx((p[dy.I_MV] + p[dy.I_MU]) * L**3 / 3, rel=1e-12)


def test_wake_quantities_inside_assemble_equal_the_standalone_function():
    p = pa.design_params(np.array([0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29]), pa.robot_vector(RobotProfile()))
    rng = np.random.default_rng(0)
    for _ in range(5):
        y = rng.normal(scale=0.3, size=6 + 2 * N)
        wq = _assemble(0.37, y, p, wake=True)[6]
        out = np.zeros(dy.N_WQ)
        dy.wake_quantities(0.37, y, p, N, out)
        np.testing.assert_allclose(wq, out, rtol=1e-12, atol=1e-18)


def test_velocity_form_of_power_and_force_matches_the_acceleration_form():
    # P = dE_a/dt + P_v and F_T = -dPi/dt + F_rest (wake_quantities), checked by a central
    # difference of E_a and Pi along the exact trajectory against P and F_T from accelerations.
    check_velocity_form([0.36, 1.68, 0.098, 0.031, 0.2e9, 0.29], pa.robot_vector(RobotProfile()))


def test_energy_is_conserved_without_water_damping_or_servo():
    # rho = 0 (no fluid forces), c = 0 (zeta = 0), C_M = 0, servo still (A = 0); start with the
    # joints deflected: kinetic + spring energy must stay constant while the chain and body move.
    robot = RobotProfile(water_density_kg_m3=0.0, yaw_drag_coefficient_kg_m2=0.0)
    genes = np.array([0.0, 1.0, 0.15, 0.05, 0.1e9, 0.0])
    rv = pa.robot_vector(robot)
    p = pa.design_params(genes, rv)
    y0 = np.zeros(6 + 2 * N)
    y0[3:3 + N] = [0.3, -0.2, 0.1, 0.2, -0.1]
    y0[3 + N:6 + N] = [0.01, 0.0, 0.05]
    t, Y = reference.trajectory(genes, rv, y0, 0.1, rtol=1e-9, atol=1e-12, n_out=30)
    energy = np.array([_kinetic_energy(ti, yi, p) for ti, yi in zip(t, Y)])
    kinetic = energy - 0.5 * p[dy.I_K] * (Y[:, 3:3 + N] ** 2).sum(axis=1)
    assert kinetic.max() > 0.3 * energy[0]  # energy really moves between spring and motion
    np.testing.assert_allclose(energy, energy[0], rtol=1e-6)
    # ... and the same system with a damped joint loses energy (the test can tell).
    damped = pa.design_params(genes + [0, 0, 0, 0, 0, 0.05], rv)
    t, Y = reference.trajectory(genes + [0, 0, 0, 0, 0, 0.05], rv, y0, 0.1, rtol=1e-9, atol=1e-12, n_out=5)
    assert _kinetic_energy(t[-1], Y[-1], damped) < 0.99 * energy[0]


def test_rigid_fin_converges_to_a_single_rigid_plate():
    # E -> infinity: the 5-joint chain stops bending and swims like one rigid plate of length L
    # (the same robot with n_segments = 1, also rigid).
    genes = np.array([[0.3, 1.5, 0.08, 0.025, 1e13, 0.3]])
    chain = swim_batch(genes, RobotProfile())
    plate = swim_batch(genes, RobotProfile(n_segments=1))
    assert chain.max_joint_angle_rad[0] < 1e-5
    assert chain.speed_m_s[0] == pytest.approx(plate.speed_m_s[0], rel=2e-3)
    assert chain.efficiency[0] == pytest.approx(plate.efficiency[0], abs=2e-3)
    softer = swim_batch(genes * [[1, 1, 1, 1, 1e-4, 1], [1, 1, 1, 1, 1e-3, 1]], RobotProfile())
    gaps = np.abs(np.append(softer.speed_m_s, chain.speed_m_s) - plate.speed_m_s[0])
    assert gaps[0] > gaps[1] > gaps[2]  # 1 GPa, 10 GPa, 10,000 GPa approach the plate


def test_pure_functions_run_with_the_jit_disabled():
    # poliastro style: the kernels are plain Python on floats; a short batch swim in a fresh
    # interpreter with NUMBA_DISABLE_JIT=1 must give what the compiled kernels give.
    import json
    import os
    import subprocess
    import sys

    code = (
        "import json, numpy as np\n"
        "from fin_designer.robot import RobotProfile\n"
        "from fin_designer.simulate import SwimSettings, swim_batch\n"
        "b = swim_batch([[0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29]], RobotProfile(),\n"
        "               SwimSettings(duration_s=1.5, window_s=0.6, steps_per_period=12))\n"
        "print(json.dumps([b.speed_m_s[0], b.efficiency[0], b.power_W[0], bool(b.valid[0])]))\n"
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    *pure, pure_valid = json.loads(out.stdout)
    b = swim_batch([[0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29]], RobotProfile(),
                   SwimSettings(duration_s=1.5, window_s=0.6, steps_per_period=12))
    assert pure_valid and b.valid[0]
    np.testing.assert_allclose(pure, [b.speed_m_s[0], b.efficiency[0], b.power_W[0]], rtol=1e-9)


def test_swim_with_initial_state_uses_it():
    d = FinDesign(0.0, 1.0, 0.1, 0.03, 0.5e9, 0.1)
    y0 = np.zeros(16)
    y0[3] = 0.2
    r = swim(d, RobotProfile(), SwimSettings(duration_s=0.5, window_s=0.25), initial_state=y0, series=True)
    assert r.series.q_rad[0, 0] == pytest.approx(0.2)
    assert abs(r.series.q_rad[-1, 0]) < 0.2  # the damped joint relaxes
