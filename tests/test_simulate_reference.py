"""The fast path against the scipy Radau reference on the corners of the genome box (model.md 6).

The reference runs at rtol 1e-6 here to keep the suite fast; measured: its speeds and
efficiencies agree with rtol 1e-8 runs to better than 1e-8 relative on these designs, so it is
still an oracle three orders of magnitude tighter than the 0.5 % tested.
"""

from __future__ import annotations

import numpy as np
import pytest

from fin_designer.design import FinDesign
from fin_designer.robot import RobotProfile
from fin_designer.simulate import SwimSettings, swim, swim_batch

ROBOT = RobotProfile()
REF = SwimSettings(reference_rtol=1e-6, reference_atol=1e-9)
CORNERS = {
    # name: A rad, F Hz, L m, d m, E Pa, zeta
    "shortest-stiffest-fast": [0.5, 3.0, 0.03, 0.01, 3.0e9, 0.02],
    "shortest-stiffest-slow": [0.08, 0.5, 0.03, 0.01, 3.0e9, 0.5],
    "longest-softest-slow": [0.5, 0.5, 0.15, 0.05, 0.1e9, 0.5],
    "longest-softest-fast": [0.15, 3.0, 0.15, 0.05, 0.1e9, 0.5],  # A = 0.2 folds (both paths)
    "sanity-1": [0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29],
    "sanity-2": [0.37, 1.28, 0.130, 0.042, 1.22e9, 0.16],
    "sanity-3": [0.39, 2.92, 0.069, 0.022, 1.46e9, 0.11],
}


def assert_fast_matches_reference(design, robot=None):
    """The fast path against the Radau reference on one design, to the tolerances of the corners."""
    robot = ROBOT if robot is None else robot
    fast = swim(design, robot)
    ref = swim(design, robot, REF, method="reference")
    assert fast.valid and ref.valid, (fast.failure, ref.failure)
    assert fast.speed_m_s == pytest.approx(ref.speed_m_s, rel=5e-3)
    assert fast.efficiency == pytest.approx(ref.efficiency, abs=5e-3)
    # shaft power: 2 % or 10 nW (the shortest, stiffest, slowest fin draws 27 nW, its positive
    # part 4 % below the reference at 60 steps per beat; MAX_POWER is of the order of mW)
    assert fast.power_W == pytest.approx(ref.power_W, rel=2e-2, abs=1e-8)
    assert fast.froude_efficiency == pytest.approx(ref.froude_efficiency, abs=5e-3)
    assert fast.fin_power_W == pytest.approx(ref.fin_power_W, rel=2e-2)
    assert fast.peak_torque_N_m == pytest.approx(ref.peak_torque_N_m, rel=2e-2)
    assert fast.window_speed_change == pytest.approx(ref.window_speed_change, abs=5e-3)
    assert fast.heading_drift_rad == pytest.approx(ref.heading_drift_rad, abs=5e-3)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CORNERS))
def test_fast_path_matches_reference(name):
    assert_fast_matches_reference(FinDesign.from_genes(CORNERS[name]))


def test_halving_the_step_changes_speed_by_less_than_half_a_percent():
    genes = np.array(list(CORNERS.values()))
    base = swim_batch(genes, ROBOT)
    half = swim_batch(genes, ROBOT, SwimSettings(steps_per_period=2 * SwimSettings().steps_per_period))
    assert base.valid.all() and half.valid.all()
    np.testing.assert_allclose(base.speed_m_s, half.speed_m_s, rtol=5e-3)
    np.testing.assert_allclose(base.efficiency, half.efficiency, atol=5e-3)


def test_stiff_corner_is_stable_at_beat_tied_steps():
    # K_s ~ 3.6 N m, J_seg ~ 1.4e-7 kg m^2: omega ~ 5,000 rad/s against dt ~ 1/180 s.
    g = [0.3, 1.0, 0.03, 0.05, 3.0e9, 0.02]
    r = swim(FinDesign.from_genes(g), ROBOT)
    assert r.valid and r.n_steps <= 10 * 1.0 * SwimSettings().steps_per_period + 2
    assert r.max_joint_angle_rad < 1e-2


@pytest.mark.slow
def test_folding_is_seen_by_both_paths():
    design = FinDesign.from_genes([0.5, 1.0, 0.15, 0.05, 0.1e9, 0.02])
    fast = swim(design, ROBOT)
    ref = swim(design, ROBOT, REF, method="reference")
    assert not fast.valid and not ref.valid
    assert "folded" in fast.failure and "folded" in ref.failure
    assert fast.violation > 0 and ref.violation > 0


@pytest.mark.slow
def test_small_slow_beat_has_a_froude_efficiency_below_one_on_both_paths():
    # A small, stiff, slow beat whose absolute-velocity fin power (the wake power) is smaller
    # than the useful power: dividing by it gives 1.35, outside any efficiency. The rate of
    # working (wake + useful) keeps the Froude efficiency inside (0, 1), and the reference agrees.
    design = FinDesign.from_genes([0.1185, 1.025, 0.149, 0.0391, 2.617e9, 0.0438])
    fast = swim(design, ROBOT)
    ref = swim(design, ROBOT, REF, method="reference")
    assert fast.valid and ref.valid
    assert fast.effective_power_W / fast.wake_power_W > 1.2
    assert 0 < fast.efficiency < 1 and 0 < ref.efficiency < 1
    # 9 uW of power: the default step's absolute error (~0.1 uW) is a few % here, and it
    # vanishes with the step (240 steps per beat: 0.0004 in efficiency).
    assert fast.efficiency == pytest.approx(ref.efficiency, abs=0.01)
    assert fast.power_W == pytest.approx(ref.power_W, rel=0.03)
