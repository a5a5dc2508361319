"""Public API of fin_designer.simulate: shapes, validity, invariants that need no oracle."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fin_designer.design import GENE_LOWER, GENE_UPPER, FinDesign
from fin_designer.errors import InputError
from fin_designer.robot import RobotProfile
from fin_designer.simulate import BatchResult, SwimResult, SwimSettings, swim, swim_batch

SANITY = np.array([
    [0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29],
    [0.37, 1.28, 0.130, 0.042, 1.22e9, 0.16],
    [0.39, 2.92, 0.069, 0.022, 1.46e9, 0.11],
])
#: Folds within the first beat even with C_f = 0.3 (docs/model.md section 3, validity).
FOLDING = np.array([0.5, 1.0, 0.15, 0.05, 0.1e9, 0.02])
ROBOT = RobotProfile()
SHORT = SwimSettings(duration_s=2.0, window_s=1.0)


def test_batch_fields_have_shape_n_and_objectives_are_finite_where_valid():
    b = swim_batch(np.vstack([SANITY, FOLDING]), ROBOT)
    assert isinstance(b, BatchResult) and len(b) == 4
    for name in ("speed_m_s", "efficiency", "power_W", "effective_power_W", "thrust_N",
                 "heading_drift_rad", "max_joint_angle_rad", "valid", "violation"):
        assert getattr(b, name).shape == (4,)
    assert b.valid.tolist() == [True, True, True, False]
    assert np.all(np.isfinite(b.speed_m_s[:3])) and np.all(b.violation[:3] == 0)
    assert np.isnan(b.speed_m_s[3]) and np.isnan(b.efficiency[3]) and np.isnan(b.power_W[3])
    assert b.violation[3] > 0 and b.t_end_s[3] < 2.0  # stopped early, in the first two beats


def test_sanity_designs_land_near_the_independent_implementation():
    # Sanity marks of model.md section 3 (not an oracle): speeds within 5 %, and within 20 % the
    # original specification's power and "efficiency", which use the absolute-velocity fin power
    # (-sum f . v = the wake power here; docs/model.md section 3 says why power_W differs).
    b = swim_batch(SANITY, ROBOT)
    np.testing.assert_allclose(b.speed_m_s, [0.0505, 0.0482, 0.0670], rtol=0.05)
    np.testing.assert_allclose(b.effective_power_W / b.wake_power_W, [0.38, 0.52, 0.29], rtol=0.2)
    np.testing.assert_allclose(b.wake_power_W, [1.0e-3, 0.72e-3, 3.5e-3], rtol=0.2)
    # rate of working = wake + what the fin gives the body: more than either, so the Froude
    # efficiency sits below the absolute-velocity ratio, an eta / (1 - eta)-like figure
    assert np.all(b.power_W > b.wake_power_W) and np.all(b.power_W > b.effective_power_W)
    assert np.all(b.efficiency < b.effective_power_W / b.wake_power_W)


# Bit for bit: both sides computed in this test, on this machine (legitimate; never against another machine's numbers)
def test_batch_equals_single_design_runs_bitwise_whatever_the_batch():
    rng = np.random.default_rng(7)
    genes = GENE_LOWER + rng.random((9, 6)) * (GENE_UPPER - GENE_LOWER)
    whole = swim_batch(genes, ROBOT, SHORT)
    parts = [swim_batch(genes[i:i + k], ROBOT, SHORT) for i, k in ((0, 1), (1, 3), (4, 5))]
    for name in ("speed_m_s", "efficiency", "power_W", "violation"):
        joined = np.concatenate([getattr(p, name) for p in parts])
        np.testing.assert_array_equal(joined, getattr(whole, name))
    for i in (0, 5):
        one = swim(FinDesign.from_genes(genes[i]), ROBOT, SHORT)
        assert one.speed_m_s == whole.speed_m_s[i] or (math.isnan(one.speed_m_s) and not whole.valid[i])
        assert one.violation == whole.violation[i]


def test_folding_design_is_invalid_quickly_with_a_reason_not_an_exception():
    r = swim(FinDesign.from_genes(FOLDING), ROBOT)
    assert not r.valid and r.violation > 0 and math.isnan(r.speed_m_s)
    assert "folded past 90 deg" in r.failure and r.n_steps < 100


def test_violation_is_graded_earlier_and_further_folds_weigh_more():
    early = FOLDING.copy()
    early[1] = 2.0  # faster beat: folds in the first beat, earlier
    late = FOLDING.copy()
    b = swim_batch(np.vstack([early, late]), ROBOT)
    assert not b.valid.any()
    assert b.t_end_s[0] < b.t_end_s[1] and b.violation[0] > b.violation[1]


def test_zero_amplitude_stays_at_rest():
    d = FinDesign(0.0, 1.0, 0.08, 0.03, 1e9, 0.2)
    r = swim(d, ROBOT, SHORT)
    assert r.valid and r.speed_m_s == 0.0 and r.power_W == 0.0 and r.max_joint_angle_rad == 0.0


def test_mirror_symmetry_of_amplitude_sign():
    g = SANITY[0].copy()
    a = swim(FinDesign.from_genes(g), ROBOT, SHORT, series=True)
    g[0] = -g[0]
    b = swim(FinDesign.from_genes(g), ROBOT, SHORT, series=True)
    assert b.speed_m_s == pytest.approx(a.speed_m_s, rel=1e-9)
    assert b.efficiency == pytest.approx(a.efficiency, rel=1e-9)
    np.testing.assert_allclose(b.series.y_m, -a.series.y_m, atol=1e-12)
    np.testing.assert_allclose(b.series.x_m, a.series.x_m, atol=1e-12)
    np.testing.assert_allclose(b.series.q_rad, -a.series.q_rad, atol=1e-12)


def test_efficiency_between_zero_and_one_over_random_feasible_designs():
    # With the rate of working in the denominator (docs/model.md section 3) the Froude
    # efficiency stays inside (0, 1) on its own: no design of the sample needs the power-balance
    # safety flag (failure code 3); the only invalid ones are folds.
    rng = np.random.default_rng(2014)
    genes = GENE_LOWER + rng.random((200, 6)) * (GENE_UPPER - GENE_LOWER)
    genes = genes[3 * genes[:, 3] <= genes[:, 2]]  # paper Eq. 3
    b = swim_batch(genes, ROBOT)
    ok = b.valid
    assert ok.sum() >= 0.97 * len(genes)
    assert np.all((b.efficiency[ok] > 0) & (b.efficiency[ok] < 1))
    assert np.all(b.speed_m_s[ok] > 0) and np.all(b.power_W[ok] > 0)
    assert np.all(b.failure_code[~ok] == 1)


def test_series_and_to_dict_are_complete_and_json_able():
    r = swim(FinDesign.from_genes(SANITY[1]), ROBOT, SHORT, series=True)
    assert isinstance(r, SwimResult)
    s = r.series
    n = s.t_s.size
    assert s.t_s[0] == 0 and s.t_s[-1] == pytest.approx(SHORT.duration_s)
    assert s.q_rad.shape == (n, ROBOT.n_segments) and s.power_W.shape == (n,)
    d = json.loads(json.dumps(r.to_dict()))
    assert d["design"]["length_m"] == pytest.approx(0.13) and d["robot"]["n_segments"] == 5
    assert d["settings"]["duration_s"] == 2.0 and len(d["series"]["t_s"]) == n


def test_bad_inputs_raise_one_line_errors():
    with pytest.raises(InputError, match="shape"):
        swim_batch(np.zeros((2, 5)))
    with pytest.raises(InputError, match="length_m"):
        swim_batch([[0.3, 1.0, -0.1, 0.03, 1e9, 0.1]])
    with pytest.raises(InputError, match="method"):
        swim(FinDesign.from_genes(SANITY[0]), method="euler")
    with pytest.raises(InputError, match="window_s"):
        SwimSettings(duration_s=2.0, window_s=5.0)
    with pytest.raises(InputError, match="initial_state"):
        swim(FinDesign.from_genes(SANITY[0]), ROBOT, SHORT, initial_state=[0.0] * 3)


def test_empty_batch():
    b = swim_batch(np.zeros((0, 6)), ROBOT)
    assert len(b) == 0


# --- issue 21 item 5: the window's path direction (the paper's d_5to10s) and its turn ---

def _raw_path(points, t_mid: float, duration: float = 10.0):
    """A raw row of a valid swim whose centre of mass is at ``points`` (start, middle, end)."""
    from fin_designer.simulate import evaluate as ev

    raw = np.zeros(25)
    raw[ev.RAW_STATUS], raw[ev.RAW_T_END], raw[ev.RAW_TMID] = ev.STATUS_OK, duration, t_mid
    (raw[ev.RAW_X0], raw[ev.RAW_Y0]), (raw[ev.RAW_XM], raw[ev.RAW_YM]), (raw[ev.RAW_X1], raw[ev.RAW_Y1]) = points
    raw[ev.RAW_SHAFT_POS] = raw[ev.RAW_SHAFT] = 1e-2  # some power, no useful power: valid, efficiency 0
    return raw


def test_path_direction_and_turn_on_a_line_and_on_a_circle():
    from fin_designer.simulate import evaluate as ev

    # a straight path at 30 deg: direction 30 deg, no turn, whatever the yaw does
    d = np.radians(30)
    line = [(0.1 + s * np.cos(d), 0.2 + s * np.sin(d)) for s in (0.0, 0.1, 0.2)]
    m = ev.metrics(_raw_path(line, 7.5)[None, :], 5.0, 10.0, 1.5)
    assert m["path_direction_rad"][0] == pytest.approx(d) and m["path_turn_rad"][0] == pytest.approx(0, abs=1e-12)
    # a circle of radius R swum at rate w from angle 0: the chord directions differ by w T / 2
    R, w, T = 0.3, 0.2, 5.0
    circle = [(R * np.sin(w * t), R * (1 - np.cos(w * t))) for t in (0.0, T / 2, T)]
    m = ev.metrics(_raw_path(circle, 7.5)[None, :], T, 10.0, 1.5)
    assert m["path_turn_rad"][0] == pytest.approx(w * T / 2)
    assert m["path_direction_rad"][0] == pytest.approx(w * T / 2)  # the chord of an arc from 0 to w T
    # a turn across +-180 deg is wrapped, not 2 pi off
    back = [(0.0, 0.0), (-1.0, 0.01), (-2.0, 0.0)]
    m = ev.metrics(_raw_path(back, 7.5)[None, :], 5.0, 10.0, 1.5)
    assert abs(m["path_turn_rad"][0]) < 0.03


def test_path_direction_is_the_series_net_displacement_from_the_start_heading():
    r = swim(FinDesign(0.0973, 1.23, 0.15, 0.05, 0.184e9, 0.031), series=True)
    s = r.series
    assert s.psi_rad[0] == 0.0 and s.t_s[0] == 0.0  # a swim from rest starts heading along +X
    i0 = np.argmin(np.abs(s.t_s - (r.settings.duration_s - r.settings.window_s)))
    assert s.t_s[i0] == pytest.approx(r.settings.duration_s - r.settings.window_s, abs=1e-9)
    direction = np.arctan2(s.y_m[-1] - s.y_m[i0], s.x_m[-1] - s.x_m[i0])
    assert r.path_direction_rad == pytest.approx(direction, abs=1e-9)
    # this fin turns during start-up (about 35 deg) and then swims straight: the yaw's phase
    # change over the window says nothing of it, the path direction does
    assert math.degrees(r.path_direction_rad) == pytest.approx(35, abs=3)
    assert abs(r.path_turn_rad) < math.radians(1)
    b = swim_batch([r.design.to_genes()])
    assert b.path_direction_rad[0] == r.path_direction_rad and b.path_turn_rad[0] == r.path_turn_rad
