"""Robustness (issue 18): tolerances as data, samples, select's robust rule, the fold-cliff margin, --robust."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from fin_designer import paths
from fin_designer.calibration import load_calibration
from fin_designer.evaluation import to_evaluation
from fin_designer.optimize.margin import DEFAULT_JOINT_MARGIN_RAD
from fin_designer.optimize.problem import ProblemSpec, objectives_and_constraints
from fin_designer.optimize.select import choose_distinct
from fin_designer.robot import load_robot
from fin_designer.optimize.robust_select import RobustCheck
from fin_designer.robustness import (FALLBACK_RELATIVE_SD, draw, perturbed, robustness_batch, tolerances_for)
from fin_designer.simulate import swim_batch
from fin_designer.optimize.solutions import load_solutions

# The first paper-scale study's Fin1 sits on the fold cliff: 44 % of its 0.1 % neighbours fold (issue 18);
# its Fin2 does not. Kept here as numbers, so the test does not depend on which fins a later study names.
CLIFF = np.array([0.21529565276830886, 2.7446764763678324, 0.14999999953981266, 0.0499999997024548,
                  132136331.9690661, 0.03153230755086677])
SAFE = np.array([0.09733159883014036, 1.233608066334546, 0.14999993339702233, 0.049999931511047216,
                 183895484.63904616, 0.03099643090703268])


def _root_toml(*parts):
    return tomllib.loads(paths.project_root().joinpath(*parts).read_text())


def test_tolerances_come_from_the_files_that_own_them():
    robot, cal = load_robot(), load_calibration()
    tol = tolerances_for(robot, None, cal)
    prof = _root_toml("profiles", "robot-14cm.toml")  # independent reader
    printer = _root_toml("materials", "connex350.toml")
    assert tol.amplitude_resolution_rad == prof["servo"]["amplitude_resolution_rad"]
    assert tol.frequency_resolution_Hz == prof["servo"]["frequency_resolution_Hz"]
    assert tol.water_density_range_kg_m3 == (prof["water"]["density_min_kg_m3"], prof["water"]["density_max_kg_m3"])
    assert tol.plane_accuracy_m == printer["plane_accuracy_m"]
    assert tol.thickness_sd_m == pytest.approx(printer["layer_accuracy_m"] * math.sqrt(40))
    for key in ("plane_accuracy_m", "layer_accuracy_m"):
        assert printer["sources"][key].strip()
    # the calibration's prediction error: held-out error and each specimen's scatter, root sum of squares
    raw = _root_toml("calibration", "calibration.toml")
    loo = raw["fit"]["loo_relative_rmse"]
    want = [math.hypot(loo, s["E_std_Pa"] / s["E_Pa"]) for s in raw["specimens"]]
    np.testing.assert_allclose(raw["prediction_error"]["modulus_relative_sd"], want, rtol=1e-12)
    zloo = raw["damping"]["fit"]["loo_rmse"]
    np.testing.assert_allclose(raw["prediction_error"]["damping_sd"],
                               [math.hypot(zloo, s["zeta_std"]) for s in raw["damping"]["specimens"]], rtol=1e-12)
    s3 = raw["specimens"][2]  # at a specimen's core the sampled sd is that specimen's
    E3 = cal.modulus_at(s3["t_inner_m"])
    assert tol.modulus_relative_sd(np.array([E3]))[0] == pytest.approx(want[2], rel=1e-9)
    assert tolerances_for(robot).modulus_relative_sd(np.array([E3]))[0] == FALLBACK_RELATIVE_SD


# Bit for bit: both sides computed in this test, on this machine (legitimate; never against another machine's numbers)
def test_samples_are_deterministic_and_independent_of_the_other_designs():
    robot = load_robot()
    a = robustness_batch(SAFE[None, :], robot, samples=6)
    b = robustness_batch(np.array([CLIFF, SAFE]), robot, samples=6)
    assert a[0] == b[1]
    assert robustness_batch(SAFE[None, :], robot, samples=6, seed=5)[0] != a[0]
    d1, d2 = draw(6, 3), draw(6, 3)
    np.testing.assert_array_equal(d1.uniform, d2.uniform)
    # every sample stays within its tolerance: servo resolution, printer accuracy
    tol = tolerances_for(robot, None, load_calibration())
    for g, r in perturbed(SAFE[None, :], robot, tol, draw(20, 1)):
        assert abs(g[0, 0] - SAFE[0]) <= tol.amplitude_resolution_rad / 2
        assert abs(g[0, 2] - SAFE[2]) <= tol.plane_accuracy_m
        assert tol.water_density_range_kg_m3[0] <= r.water_density_kg_m3 <= tol.water_density_range_kg_m3[1]


def test_select_skips_a_design_on_the_fold_cliff_and_takes_the_next():
    robot = load_robot()
    nominal = swim_batch(np.array([CLIFF, SAFE]), robot)
    assert nominal.valid.all()  # the cliff design itself swims: only its neighbours fold
    check = RobustCheck(samples=20, calibration=load_calibration(), robot=robot, genes=np.array([CLIFF, SAFE]),
                        nominal_speed_m_s=np.asarray(nominal.speed_m_s))
    parts = np.array([CLIFF[2:5], SAFE[2:5]])
    objectives = np.column_stack([nominal.speed_m_s, nominal.efficiency])
    picked = choose_distinct(parts, objectives, np.zeros(2), 2, 0.10, first_accepted=check.first)
    assert picked == [1]
    (skipped,) = check.skipped
    assert "tolerance samples invalid" in skipped["reason"] and skipped["robustness"]["invalid_fraction"] > 0
    assert check.robustness_of(1)["invalid_fraction"] == 0


def test_the_margin_keeps_a_cliff_design_off_the_front():
    robot = load_robot()
    genes = np.array([CLIFF, SAFE])
    ev = to_evaluation(swim_batch(genes, robot), 2)
    with_margin = ProblemSpec.for_robot(robot, max_joint_angle_rad=DEFAULT_JOINT_MARGIN_RAD)
    without = ProblemSpec.for_robot(robot)
    assert with_margin.constraint_names[-1] == "margin"
    _, G = objectives_and_constraints(with_margin, genes, ev)
    _, G0 = objectives_and_constraints(without, genes, ev)
    assert np.all(G0 <= 0, axis=1).tolist() == [True, True]  # both feasible by validity alone
    assert np.all(G <= 0, axis=1).tolist() == [False, True]  # the margin makes the cliff design infeasible
    assert G[0, -1] == pytest.approx(ev.max_joint_angle_rad[0] / DEFAULT_JOINT_MARGIN_RAD - 1)
    # pymoo's constrained domination ranks a feasible design above any infeasible one: never on the front


def test_a_robust_study_resumes_exactly(in_tmp_root):
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.store import StudyStore

    tol = tolerances_for(load_robot(), None, load_calibration())
    kw = dict(population=6, replicates=1, seed=4, workers=1, progress=False, robust_samples=2, robust_tolerances=tol)
    run_study(in_tmp_root / "a", generations=2, **kw)
    run_study(in_tmp_root / "b", generations=1, **kw)
    run_study(in_tmp_root / "b", generations=2, resume=True, **{k: v for k, v in kw.items()
                                                                 if k not in ("robust_samples", "robust_tolerances")})
    rows = []
    for name in ("a", "b"):
        store = StudyStore.open(in_tmp_root / name)
        try:
            rows.append(store.individuals())
            assert store.meta()["settings"]["problem"]["robust_samples"] == 2
        finally:
            store.close()
    for key in ("amplitude_rad", "f1", "f2", "g_robust", "cv"):
        np.testing.assert_array_equal(rows[0][key], rows[1][key])
    assert np.all(np.isfinite(rows[0]["g_robust"]))
    from fin_designer.errors import StudyError

    with pytest.raises(StudyError, match="robust samples = 2, not 3"):
        run_study(in_tmp_root / "a", generations=3, resume=True, **{**kw, "robust_samples": 3})


def test_simulate_robustness_flag(run_cli):
    code, out, err = run_cli("simulate", "--solution", "Fin2", "--robustness", "4", "--json")
    assert code == 0, err
    import json

    rob = json.loads(out)["robustness"]
    assert rob["samples"] == 4 and 0 <= rob["invalid_fraction"] <= 1
    code, out, err = run_cli("simulate", "--solution", "Fin2", "--robustness", "4")
    assert code == 0 and "10th percentile" in out and "tolerances" in out


def test_the_solutions_file_carries_each_fins_robustness_and_the_report_card_shows_it(tmp_path):
    from fin_designer.design import FinDesign
    from fin_designer.report import _robustness_text
    from fin_designer.optimize.solutions import NamedSolution, save_solutions

    rob = robustness_batch(SAFE[None, :], load_robot(), samples=3)[0]
    path = save_solutions(tmp_path / "s.toml", [NamedSolution("Fin1", FinDesign.from_genes(SAFE), {"speed_m_s": 0.05},
                                                              rob.as_toml_dict())])
    raw = tomllib.loads(path.read_text())["solutions"][0]["robustness"]  # independent reader
    assert raw["samples"] == 3 and raw["speed_m_s_p10"] == rob.speed_m_s_p10
    back = load_solutions(path)
    assert back.get("Fin1").robustness == rob.as_toml_dict()
    assert f"{rob.speed_m_s_p10 * 100:.3f} cm/s" in _robustness_text(back, "Fin1")


def test_a_planforms_samples_move_every_segment_height_by_the_outlines_one_draw():
    """A taper's tolerance samples shift all its segment heights by one plane-accuracy draw (one
    printed outline), and its other genes as a rectangle's with the same draws."""
    from fin_designer.genome import HEIGHT, Layout

    robot = load_robot()
    layout = Layout(robot.n_segments, (HEIGHT,))
    heights = np.array([0.03, 0.035, 0.04, 0.045, 0.05])
    taper = np.concatenate([SAFE[:3], heights[:1], SAFE[4:], heights[1:]])[None, :]
    assert taper.shape[1] == layout.width
    tol = tolerances_for(robot, None, load_calibration())
    rect = np.concatenate([SAFE[:3], heights[:1], SAFE[4:]])[None, :]
    cols = layout.family_columns(HEIGHT)
    moved = 0
    for (g, _), (r, _) in zip(perturbed(taper, robot, tol, draw(20, 1)), perturbed(rect, robot, tol, draw(20, 1))):
        shift = g[0, cols] - heights
        assert np.allclose(shift, shift[0], rtol=0, atol=1e-15) and abs(shift[0]) <= tol.plane_accuracy_m
        assert np.array_equal(g[0, :6], r[0, :6])  # the root and the other genes: the rectangle's draw
        moved += abs(shift[0]) > 0
    assert moved >= 18
