"""Issue 27, part 5: `validate` and `--fit` take planform fins named in a solutions file.

Each planform fin swims at its own per-segment heights (the simulator's ``heights_m``), the fit
swims them so, and bad input about them is one line. The rectangles' results stay bitwise as
before: tests/test_validate_*.py, unchanged, pin them.
"""

from __future__ import annotations

import dataclasses
import json

import msgspec
import numpy as np
import pytest

from fin_designer.design import FinDesign
from fin_designer.optimize.solutions import SolutionSet, load_solutions, save_solutions
from fin_designer.robot import load_robot
from fin_designer.simulate import swim, swim_batch
from fin_designer.validate import fit_profile, parse_names, read_trials
from fin_designer.validate.synthetic import TRUTH, SyntheticSpec, generate

BOTH = "body.drag_coefficient,fin.crossflow_drag_coefficient"
TAPER = (1.0, 0.925, 0.85, 0.775, 0.7)     # tip 0.7 x the root's height
EXPAND = TAPER[::-1]                        # the root 0.7 x the tip's


def _planform(design: FinDesign, shape) -> FinDesign:
    """``design``'s drive, length and core on a planform whose heights are ``shape`` x its height."""
    heights = tuple(design.height_m * s for s in shape)
    return FinDesign(design.amplitude_rad, design.frequency_Hz, design.length_m, heights[0], design.modulus_Pa,
                     design.damping_ratio, per_segment={"height_m": heights})


def _planform_fins(root, with_shipped: bool):
    """A solutions file of the shipped named fins' printed parts as planforms: P1 and P3 tapering,
    P2 and P4 expanding, each with its source fin's core (its part names it: the printed part);
    the shipped rectangles too when ``with_shipped``."""
    shipped = load_solutions()
    planforms = tuple(dataclasses.replace(s, name=f"P{k}", design=_planform(s.design, TAPER if k % 2 else EXPAND))
                      for k, s in enumerate(shipped.solutions, 1))
    path = save_solutions(root / "planforms.toml", SolutionSet((*shipped.solutions, *planforms) if with_shipped
                                                               else planforms))
    return load_solutions(path), path


def test_a_planform_fin_is_predicted_at_its_own_heights(run_cli, in_tmp_root):
    sols, path = _planform_fins(in_tmp_root, with_shipped=True)
    robot = load_robot()
    trials = in_tmp_root / "trials.csv"
    trials.write_text(generate(sols, robot, SyntheticSpec(trials=2)))
    code, out, err = run_cli("validate", trials, "--solutions", path, "--json")
    assert code == 0, err
    rows = {f["name"]: f for f in json.loads(out)["trials"]["fins"]}
    for sol in sols.solutions:
        d = sol.design
        alone = swim(d, robot)
        assert rows[sol.name]["simulated_m_s"] == alone.speed_m_s   # beside the others as alone
        assert rows[sol.name]["simulated_power_W"] == alone.power_W
        if not sol.name.startswith("P"):
            assert d.segment_heights_m is None
            continue
        six = FinDesign(*d.to_genes()[:6]).to_genes()[None, :]         # the rectangle at its root height
        at_heights = swim_batch(six, robot, heights_m=np.array([d.segment_heights_m]))
        assert rows[sol.name]["simulated_m_s"] == at_heights.speed_m_s[0]
        assert rows[sol.name]["simulated_m_s"] != swim_batch(six, robot).speed_m_s[0]


def test_a_planform_fin_at_another_gait_keeps_its_heights(run_cli, in_tmp_root):
    sols, path = _planform_fins(in_tmp_root, with_shipped=False)
    p1 = sols.get("P1").design
    own = f"{p1.amplitude_rad!r},{p1.frequency_Hz!r}"
    (in_tmp_root / "gait.csv").write_text("fin,trial,amplitude_rad,frequency_Hz,speed_cm_s\n"
                                          f"P1,1,{own},5.0\nP1,2,{own},5.2\nP1,1,0.3,1.5,5.0\nP1,2,0.3,1.5,5.2\n")
    code, out, err = run_cli("validate", "gait.csv", "--solutions", path, "--json")
    assert code == 0, err
    rows = {f["name"]: f for f in json.loads(out)["trials"]["fins"]}
    assert list(rows) == ["P1", "P1@0.3rad/1.5Hz"]
    at_gait = dataclasses.replace(p1, amplitude_rad=0.3, frequency_Hz=1.5)
    assert at_gait.segment_heights_m == p1.segment_heights_m
    robot = load_robot()
    assert rows["P1"]["simulated_m_s"] == swim(p1, robot).speed_m_s
    assert rows["P1@0.3rad/1.5Hz"]["simulated_m_s"] == swim(at_gait, robot).speed_m_s


def test_fit_recovers_the_truth_from_trials_of_planform_fins_alone(in_tmp_root):
    sols, _ = _planform_fins(in_tmp_root, with_shipped=False)
    robot = load_robot()
    path = in_tmp_root / "planform_trials.csv"
    path.write_text(generate(sols, robot, SyntheticSpec(speed_sd=2e-4, power_sd=2e-4)))
    trials = read_trials(path, solutions=sols)
    assert [f.design.segment_heights_m is not None for f in trials.fins] == [True] * 4
    fit = fit_profile(trials, robot, parse_names(robot, BOTH))
    for c in fit.coefficients:   # the planforms' own heights swum: the truth, to the trials' scatter
        assert c.value == pytest.approx(TRUTH[c.name], rel=5e-3)
        assert abs(c.value - TRUTH[c.name]) <= 4 * c.se and not c.at_bound
    assert fit.fins == ("P1", "P2", "P3", "P4")
    assert np.all(np.abs(fit.speed_residuals_m_s) < 5e-4)
    assert all(x.problem is None for x in fit.lofo) and fit.lofo_rms_m_s < 5e-4


def test_fit_of_noisy_planform_trials_brackets_the_truth(in_tmp_root):
    sols, _ = _planform_fins(in_tmp_root, with_shipped=False)
    robot = load_robot()
    path = in_tmp_root / "noisy.csv"
    path.write_text(generate(sols, robot, SyntheticSpec(seed=5)))
    fit = fit_profile(read_trials(path, solutions=sols), robot, parse_names(robot, BOTH), leave_one_out=False)
    for c in fit.coefficients:
        assert abs(c.value - TRUTH[c.name]) <= 3 * c.se and 0 < c.se, c


def test_a_planform_fin_on_a_robot_of_other_segments_is_one_line(run_cli, in_tmp_root):
    sols, path = _planform_fins(in_tmp_root, with_shipped=False)
    (in_tmp_root / "t.csv").write_text("fin,trial,speed_cm_s\nP1,1,5.0\nP1,2,5.1\nP2,1,4.0\nP2,2,4.2\n")
    four = in_tmp_root / "profiles" / "robot-14cm.toml"
    text = four.read_text()
    assert "\nsegments = 5 " in text
    (in_tmp_root / "four.toml").write_text(text.replace("\nsegments = 5 ", "\nsegments = 4 "))
    for extra in ([], ["--fit", "body.drag_coefficient"]):
        code, out, err = run_cli("validate", "t.csv", "--solutions", path, "--robot", "four.toml", *extra)
        assert code != 0 and len(err.strip().splitlines()) == 1, err
        assert "fin 'P1' has per-segment height_m for 5 segments; the robot has 4" in err
        assert "[fin] segments = 5" in err and "Traceback" not in err


@pytest.mark.parametrize("header", [
    "fin,trial,speed_cm_s,height_2_cm",
    "fin,trial,speed_cm_s,amplitude_rad,frequency_Hz,length_cm,height_cm,modulus_GPa,damping_ratio,height_2_mm",
    "fin,trial,speed_cm_s,modulus_3_GPa",
])
def test_per_segment_columns_in_a_trials_file_are_one_line(run_cli, in_tmp_root, header):
    _, path = _planform_fins(in_tmp_root, with_shipped=False)
    cells = len(header.split(",")) - 3
    (in_tmp_root / "bad.csv").write_text(f"{header}\n" + "".join(f"P1,{k},5.0{',1' * cells}\n" for k in (1, 2)))
    code, _, err = run_cli("validate", "bad.csv", "--solutions", path)
    column = header.rsplit(",", 1)[1]
    assert code != 0 and len(err.strip().splitlines()) == 1, err
    assert f"column '{column}': a per-segment gene" in err and "name that fin in a solutions file" in err


def test_a_rectangle_beside_planforms_swims_bitwise_as_alone(in_tmp_root):
    sols, _ = _planform_fins(in_tmp_root, with_shipped=True)
    robot = msgspec.structs.replace(load_robot(), drag_coefficient=0.4)
    path = in_tmp_root / "mixed.csv"
    path.write_text(generate(sols, robot, SyntheticSpec(trials=2)))
    mixed = read_trials(path, solutions=sols)
    genes = mixed.genes(robot.n_segments)
    assert genes.shape[1] == 10      # six genes and heights 2..5: the rectangles' heights repeated
    rect = [i for i, f in enumerate(mixed.fins) if f.design.segment_heights_m is None]
    alone = swim_batch(np.array([mixed.fins[i].design.to_genes() for i in rect]), robot)
    beside = swim_batch(genes, robot)
    assert np.array_equal(beside.speed_m_s[rect], alone.speed_m_s)
    assert np.array_equal(beside.power_W[rect], alone.power_W)


def test_a_taper_studys_named_fins_validate_and_fit_end_to_end(run_cli, in_tmp_root):
    """A tiny `optimize --planform taper` study, `select`, synthetic trials of its fins, `validate --fit`."""
    study = in_tmp_root / "studies" / "mytaper"
    for argv in (["optimize", "--out", study, "--planform", "taper", "--population", "8", "--generations", "2",
                  "--replicates", "2", "--seed", "3", "--workers", "1"], ["front", study], ["select", study]):
        code, out, err = run_cli(*argv)
        assert code == 0, err
    path = study / "solutions.toml"
    sols = load_solutions(path)
    assert all(s.design.segment_heights_m is not None for s in sols.solutions)
    robot = load_robot()
    trials = in_tmp_root / "taper_trials.csv"
    truth = {"body.drag_coefficient": TRUTH["body.drag_coefficient"]}   # the one coefficient fitted
    trials.write_text(generate(sols, robot, SyntheticSpec(truth=truth, speed_sd=2e-4, power_sd=2e-4)))
    code, out, err = run_cli("validate", trials, "--solutions", path, "--fit", "body.drag_coefficient",
                             "--out", "fitted.toml", "--json")
    assert code == 0, err
    res = json.loads(out)
    for row in res["trials"]["fins"]:
        assert row["simulated_m_s"] == swim(sols.get(row["name"]).design, robot).speed_m_s
    (c,) = res["fit"]["coefficients"]
    assert c["value"] == pytest.approx(truth["body.drag_coefficient"], rel=5e-3) and not c["at_bound"]
    assert load_robot(in_tmp_root / "fitted.toml").drag_coefficient == c["value"]
