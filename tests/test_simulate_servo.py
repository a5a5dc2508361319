"""Servo shaft power: the energy balance it must satisfy, and the profile's accounting switch."""

from __future__ import annotations

import numpy as np
import pytest

from fin_designer.design import FinDesign
from fin_designer.robot import RobotProfile
from fin_designer.simulate import dynamics as dy
from fin_designer.simulate import params as pa
from fin_designer.simulate import swim, swim_batch

from energy_checks import energy_budget

SANITY = [0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29]
SOFT = [0.45, 1.0, 0.12, 0.04, 0.15e9, 0.05]
# a graded fin (docs/model.md "Graded fins"): stiff, lightly damped root, soft, well-damped tip;
# genes are the six, then E_2..E_5 (Pa), then zeta_2..zeta_5
GRADED = [0.36, 1.68, 0.098, 0.031, 2.5e9, 0.05, 1.5e9, 0.8e9, 0.4e9, 0.2e9, 0.1, 0.2, 0.3, 0.4]


@pytest.mark.parametrize("genes", [SANITY, SOFT, GRADED], ids=["sanity-1", "soft-long", "graded"])
def test_mean_shaft_power_is_wake_plus_dissipation_plus_stored_energy_change(genes):
    """int tau dtheta0 = int P_abs + int D_hull + int D_damp + Delta E over any interval (with each
    joint's own K_i in E and c_i in D_damp for the graded fin)."""
    shaft, wake, hull, damp, d_e = energy_budget(genes, pa.robot_vector(RobotProfile()))
    assert shaft > 0 and hull > 0 and damp > 0
    assert shaft == pytest.approx(wake + hull + damp + d_e, rel=1e-6)


def test_shaft_power_drives_the_fin_forward_of_a_lagging_fin():
    # tau = -K_1 q_1 - c_1 dq_1: a fin lagging the servo (q_1 < 0) is pushed forward (tau > 0);
    # only joint 1's spring and damper reach the shaft (the other joints' values are decoys)
    p = np.full(dy.params_size(5), 99.0)
    p[dy.I_KJ], p[dy.I_KJ + 5] = 2.0, 0.5
    y = np.zeros(6 + 2 * 5)
    y[3] = -0.1
    assert dy.shaft_torque(y, p, 5) == pytest.approx(0.2)
    y[6 + 5] = 0.4
    assert dy.shaft_torque(y, p, 5) == pytest.approx(0.2 - 0.2)


def test_regenerative_servo_pays_the_signed_mean_and_a_hobby_servo_the_positive_part():
    genes = np.array([SANITY, SOFT])
    plain = swim_batch(genes, RobotProfile())
    regen = swim_batch(genes, RobotProfile(servo_regenerative=True))
    np.testing.assert_array_equal(plain.power_W, plain.shaft_power_positive_W)
    np.testing.assert_array_equal(regen.power_W, regen.shaft_power_signed_W)
    np.testing.assert_array_equal(plain.shaft_power_signed_W, regen.shaft_power_signed_W)
    assert np.all(plain.power_W > regen.power_W)  # the water hands power back in every beat
    np.testing.assert_allclose(plain.efficiency, plain.effective_power_W / plain.power_W)
    np.testing.assert_allclose(regen.efficiency, regen.effective_power_W / regen.power_W)
    np.testing.assert_allclose(plain.froude_efficiency, plain.effective_power_W / plain.fin_power_W)


def test_servo_reports_its_peaks_and_envelope_use():
    d = FinDesign.from_genes(SANITY)
    r = swim(d)
    assert r.peak_shaft_speed_rad_s == pytest.approx(d.amplitude_rad * 2 * np.pi * d.frequency_Hz, rel=1e-3)
    assert r.peak_torque_N_m > 0
    robot = RobotProfile()
    assert r.servo_envelope_use == pytest.approx(r.peak_torque_N_m / robot.servo_stall_torque_N_m
                                                 + r.peak_shaft_speed_rad_s / robot.servo_no_load_speed_rad_s)


def test_series_shaft_power_averages_to_the_window_figure():
    r = swim(FinDesign.from_genes(SANITY), series=True)
    s = r.series
    win = s.t_s >= r.settings.duration_s - r.settings.window_s
    mean_pos = np.trapezoid(np.maximum(s.shaft_power_W[win], 0), s.t_s[win]) / r.settings.window_s
    assert mean_pos == pytest.approx(r.shaft_power_positive_W, rel=1e-2)


def test_a_settled_swim_reports_a_small_window_speed_change_and_a_slow_start_a_positive_one():
    settled = swim(FinDesign.from_genes(SANITY))
    assert abs(settled.window_speed_change) < 0.01
    from fin_designer.simulate import SwimSettings

    early = swim(FinDesign.from_genes(SANITY), settings=SwimSettings(duration_s=2.0, window_s=1.5))
    assert early.window_speed_change > 0.05  # still accelerating from rest
