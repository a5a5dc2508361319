"""`--fit`: recovery of a known synthetic truth, refusals, and the fitted profile file."""

from __future__ import annotations

import dataclasses

import hashlib
import json
import sqlite3
import tomllib
from dataclasses import replace

import msgspec
import numpy as np
import pytest

from fin_designer.robot import load_robot
from fin_designer.optimize.solutions import load_solutions
from fin_designer.validate import FitError, fit_profile, parse_names, read_trials
from fin_designer.validate.synthetic import TRUTH, SyntheticSpec, generate

BOTH = "body.drag_coefficient,fin.crossflow_drag_coefficient"


def _synthetic(tmp_path, **spec):
    p = tmp_path / "syn.csv"
    p.write_text(generate(load_solutions(), load_robot(), replace(SyntheticSpec(), **spec)))
    return read_trials(p)


@pytest.mark.parametrize("seed", [1, 2])
def test_fit_recovers_the_synthetic_truth_within_its_standard_errors(seed, in_tmp_root):
    robot = load_robot()
    fit = fit_profile(_synthetic(in_tmp_root, seed=seed), robot, parse_names(robot, BOTH))
    for c in fit.coefficients:
        assert abs(c.value - TRUTH[c.name]) <= 3 * c.se, (c, TRUTH[c.name])
        assert 0 < c.se and not c.at_bound
    assert fit.used_power and fit.dof == 2 * len(load_solutions().solutions) - 2
    assert np.allclose(np.diag(fit.correlation), 1) and np.all(np.abs(fit.correlation) <= 1 + 1e-12)
    assert fit.robot.drag_coefficient == fit.coefficients[0].value
    assert all(x.problem is None for x in fit.lofo) and np.isfinite(fit.lofo_rms_m_s)


def test_nearly_noise_free_trials_pin_the_truth_tightly(in_tmp_root):
    robot = load_robot()
    fit = fit_profile(_synthetic(in_tmp_root, speed_sd=2e-4, power_sd=2e-4), robot, parse_names(robot, BOTH))
    for c in fit.coefficients:
        assert c.value == pytest.approx(TRUTH[c.name], rel=5e-3)
        assert abs(c.value - TRUTH[c.name]) <= 4 * c.se


def test_the_shipped_example_recovers_the_truth_it_states(in_tmp_root):
    path = in_tmp_root / "data" / "trials.csv"
    stated = {}
    for line in path.read_text().splitlines():
        if line.startswith("# true "):
            key, value = line[len("# true "):].split(" = ")
            stated[key] = float(value)
    assert set(stated) == {"body.drag_coefficient", "fin.crossflow_drag_coefficient"}
    robot = load_robot()
    fit = fit_profile(read_trials(path), robot, parse_names(robot, ",".join(stated)), leave_one_out=False)
    for c in fit.coefficients:
        assert abs(c.value - stated[c.name]) <= 3 * c.se, c


def test_more_coefficients_than_fins_is_refused(in_tmp_root):
    robot = load_robot()
    trials = _synthetic(in_tmp_root)
    names = "body.drag_coefficient,fin.crossflow_drag_coefficient,body.lift_coefficient,body.yaw_drag_coefficient_kg_m2,body.mass_kg"
    with pytest.raises(FitError, match="underdetermined"):
        fit_profile(trials, robot, parse_names(robot, names))


def test_a_coefficient_that_changes_nothing_is_refused(in_tmp_root):
    robot = load_robot()
    with pytest.raises(FitError, match="limits.max_power_W is not identifiable from these trials .*: it does not change"):
        fit_profile(_synthetic(in_tmp_root), robot, parse_names(robot, "body.drag_coefficient,limits.max_power_W"))


def test_two_coefficients_acting_alike_are_refused_as_near_singular(in_tmp_root):
    # Hull drag and lift are 1/2 rho S C_D u^2 and 1/2 rho S C_L u^2 alpha: S enters only through S C_D
    # and S C_L, so scaling S up and both coefficients down changes nothing any trial can see.
    robot = load_robot()
    names = "body.wetted_area_m2,body.drag_coefficient,body.lift_coefficient"
    with pytest.raises(FitError, match="near-singular at the (starting profile|fitted values): body.wetted_area_m2.* and "
                                       "body.drag_coefficient change .* almost alike"):
        fit_profile(_synthetic(in_tmp_root), robot, parse_names(robot, names))


def test_unknown_and_duplicate_names_are_refused():
    robot = load_robot()
    with pytest.raises(ValueError, match="not a coefficient of the robot profile"):
        parse_names(robot, "body.drag")
    with pytest.raises(ValueError, match="more than once"):
        parse_names(robot, "body.drag_coefficient,body.drag_coefficient")
    with pytest.raises(ValueError, match="not a coefficient"):
        parse_names(robot, "fin.segments")  # a count, not a continuous coefficient


def test_single_trials_without_scatter_cannot_give_an_uncertainty(in_tmp_root):
    robot = load_robot()
    with pytest.raises(FitError, match="no fin has two different speed trials.*swim each fin at least twice"):
        fit_profile(_synthetic(in_tmp_root, trials=1), robot, parse_names(robot, "body.drag_coefficient"))


def test_fit_cli_writes_a_profile_that_round_trips_and_optimize_accepts(run_cli, in_tmp_root):
    code, out, err = run_cli("validate", "data/trials.csv", "--fit", BOTH, "--out", "fitted.toml")
    assert code == 0, err
    assert "SYNTHETIC" in out and "leave-one-fin-out" in out and "wrote fitted.toml" in out
    raw = tomllib.loads((in_tmp_root / "fitted.toml").read_text())  # independent reader
    prov = raw["provenance"]
    assert prov["trials_sha256"] == hashlib.sha256((in_tmp_root / "data" / "trials.csv").read_bytes()).hexdigest()
    assert prov["trials_synthetic"] is True and prov["date_utc"].endswith("+00:00")
    assert set(prov["residuals"]) == set(load_solutions().names())
    coef = prov["coefficients"]["body.drag_coefficient"]
    assert raw["body"]["drag_coefficient"] == coef["value"] and coef["se"] > 0
    base = tomllib.loads((in_tmp_root / "profiles" / "robot-14cm.toml").read_text())
    for table, section in base.items():  # same schema: every table and key of the shipped profile
        if isinstance(section, dict):
            assert set(section) <= set(raw[table]), table
    fitted = load_robot(in_tmp_root / "fitted.toml")
    assert fitted.drag_coefficient == coef["value"]
    assert fitted == msgspec.structs.replace(load_robot(), drag_coefficient=coef["value"], name=fitted.name,
                                         crossflow_drag_coefficient=raw["fin"]["crossflow_drag_coefficient"],
                                         fit_coefficients=tuple(raw["fit"]["coefficients"]),
                                         fit_covariance=tuple(map(tuple, raw["fit"]["covariance"])))
    # [fit] holds the coefficients' covariance: its diagonal is the square of each reported se
    assert raw["fit"]["coefficients"] == BOTH.split(",")
    assert raw["fit"]["covariance"][0][0] == pytest.approx(coef["se"] ** 2, rel=1e-9)

    code, out, err = run_cli("simulate", "--solution", "Fin1", "--robot", "fitted.toml", "--json")
    assert code == 0, err
    assert json.loads(out)["robot"]["drag_coefficient"] == coef["value"]
    code, out, err = run_cli("optimize", "--out", "studies/fitted", "--robot", "fitted.toml", "--population", "8",
                             "--generations", "1", "--replicates", "1", "--seed", "1", "--workers", "1")
    assert code == 0, err
    conn = sqlite3.connect(in_tmp_root / "studies" / "fitted" / "study.sqlite")
    stored = json.loads(conn.execute("SELECT value FROM meta WHERE key = 'robot'").fetchone()[0])
    assert stored["drag_coefficient"] == coef["value"] and stored["name"] == fitted.name


def test_out_without_fit_and_a_bad_fit_name_are_one_line_errors(run_cli, in_tmp_root):
    code, _, err = run_cli("validate", "data/trials.csv", "--out", "f.toml")
    assert code != 0 and "--fit" in err and err.count("\n") == 1
    code, _, err = run_cli("validate", "data/trials.csv", "--fit", "body.nope", "--out", "f.toml")
    assert code != 0 and "body.drag_coefficient" in err and err.count("\n") == 1
    assert not (in_tmp_root / "f.toml").exists()


def test_validate_on_the_fitted_profile_closes_the_gap(run_cli, in_tmp_root):
    code, _, err = run_cli("validate", "data/trials.csv", "--fit", BOTH, "--out", "fitted.toml")
    assert code == 0, err
    maes = []
    for extra in ([], ["--robot", "fitted.toml"]):
        code, out, err = run_cli("validate", "data/trials.csv", "--json", *extra)
        assert code == 0, err
        maes.append(json.loads(out)["trials"]["summary"]["mae_m_s"])
    assert maes[1] < 0.5 * maes[0]


def test_fins_are_looked_up_in_the_solutions_file_given(run_cli, in_tmp_root):
    text = (in_tmp_root / "studies" / "paper" / "solutions.toml").read_text().replace('name = "Fin1"', 'name = "Blue"')
    (in_tmp_root / "mine.toml").write_text(text)
    (in_tmp_root / "t.csv").write_text("fin,trial,speed_cm_s\nBlue,1,5.0\nBlue,2,5.1\n")
    code, out, err = run_cli("validate", "t.csv", "--solutions", "mine.toml")
    assert code == 0, err
    assert "Blue" in out
    code, _, err = run_cli("validate", "t.csv")
    assert code != 0 and "unknown fin 'Blue'" in err


def test_a_step_across_the_fold_cliff_is_not_identifiable_and_gets_no_standard_error(tmp_path):
    # The first paper-scale study's Fin1 (continuous E, no fold margin) sits on the fold cliff: it
    # folds when the water is 1e-4 denser (issue 18), so a forward difference would read the
    # invalid-fin penalty as a slope of ~1e7 standard errors per unit theta. Trials of it (genes
    # given in the file, as a lab that printed it would write them) beside a fin far from the cliff.
    cliff = "0.21529565276830886,2.7446764763678324,14.999999953981266,4.99999997024548,0.1321363319690661,0.03153230755086677"
    safe = "0.112,1.134,15.0,5.0,0.1519,0.0316"
    rows = [f"{fin},{k},{v},{genes}" for fin, v, genes in (("Fin1", 4.9, cliff), ("Fin2", 4.4, safe))
            for k, v in enumerate((v, v * 1.02, v * 0.98), 1)]
    path = tmp_path / "cliff.csv"
    path.write_text("fin,trial,speed_cm_s,amplitude_rad,frequency_Hz,length_cm,height_cm,modulus_GPa,damping_ratio\n"
                    + "\n".join(rows) + "\n")
    robot = load_robot()
    trials = read_trials(path)
    with pytest.raises(FitError, match="water.density_kg_m3 is not identifiable from these trials.*Fin1 valid"):
        fit_profile(trials, robot, parse_names(robot, "water.density_kg_m3"), leave_one_out=False)


def test_the_fitted_profile_carries_the_coefficients_covariance(in_tmp_root):
    from fin_designer.robot import load_robot as reload, robot_to_toml_dict
    from fin_designer.fileio import write_toml

    robot = load_robot()
    fit = fit_profile(_synthetic(in_tmp_root), robot, parse_names(robot, "body.drag_coefficient"), leave_one_out=False)
    c = fit.coefficients[0]
    assert fit.robot.fit_coefficients == ("body.drag_coefficient",)
    assert fit.robot.fit_covariance[0][0] == pytest.approx(c.se ** 2, rel=1e-9)
    path = write_toml(in_tmp_root / "fitted.toml", robot_to_toml_dict(fit.robot))
    back = reload(path)
    assert back.fit_coefficients == fit.robot.fit_coefficients and back.fit_covariance == fit.robot.fit_covariance


def _with_graded_fin(in_tmp_root):
    """The shipped named fins plus G1: Fin2's planform and drive on a stepped core, 20 layers at the
    root to 14 at the tip, each step the calibration's core (the part a lab would print)."""
    from fin_designer.calibration import load_calibration
    from fin_designer.design import FinDesign
    from fin_designer.optimize.solutions import NamedSolution, Part, SolutionSet, save_solutions

    sols = load_solutions()
    cal = load_calibration()
    by_layers = {c.layers: c for c in cal.allowed_cores()}
    layers = [20, 18, 17, 15, 14]
    E = tuple(by_layers[n].modulus_achieved_Pa for n in layers)
    Z = tuple(float(cal.damping_ratio_at(by_layers[n].t_inner_m)) for n in layers)
    base = sols.get("Fin2").design
    g1 = FinDesign(base.amplitude_rad, base.frequency_Hz, base.length_m, base.height_m, E[0], Z[0],
                   per_segment={"modulus_Pa": E, "damping_ratio": Z})
    graded = NamedSolution("G1", g1, {}, part=Part(core_layers=20, segment_core_layers=layers))
    path = save_solutions(in_tmp_root / "with_graded.toml", SolutionSet((*sols.solutions, graded)))
    return load_solutions(path), path, g1


def test_validate_and_fit_take_a_graded_fin_named_in_a_solutions_file(run_cli, in_tmp_root):
    from fin_designer.simulate import swim

    sols, path, g1 = _with_graded_fin(in_tmp_root)
    assert sols.get("G1").design == g1 and g1.graded
    trials = in_tmp_root / "graded_trials.csv"
    trials.write_text(generate(sols, load_robot(), replace(SyntheticSpec(), speed_sd=2e-4, power_sd=2e-4)))
    code, out, err = run_cli("validate", trials, "--solutions", path, "--json")
    assert code == 0, err
    rows = {f["name"]: f for f in json.loads(out)["trials"]["fins"]}
    assert rows["G1"]["simulated_m_s"] == swim(g1, load_robot()).speed_m_s  # the stepped part, not segment 1's
    uniform = dataclasses.replace(g1, per_segment=())
    assert rows["G1"]["simulated_m_s"] != swim(uniform, load_robot()).speed_m_s
    robot = load_robot()
    fit = fit_profile(read_trials(trials, solutions=sols), robot, parse_names(robot, BOTH))
    for c in fit.coefficients:  # the graded fin's trials pin the truth as a uniform fin's do
        assert c.value == pytest.approx(TRUTH[c.name], rel=5e-3)
