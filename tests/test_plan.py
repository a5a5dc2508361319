"""`fin-designer plan`: the planned trials, their expected standard errors against a fit of them, bad requests."""

from __future__ import annotations

import math
from msgspec.structs import replace

import numpy as np
import pytest

from fin_designer.errors import InputError
from fin_designer.robot import load_robot
from fin_designer.optimize.solutions import load_solutions

FIT = "body.drag_coefficient,fin.crossflow_drag_coefficient"
SOLS = "studies/paper/solutions.toml"


def fill_plan(plan, robot, *, seed: int = 11, speed_sd: float = 0.03, power_sd: float = 0.05,
              with_power: bool = True, settings=None) -> str:
    """A :class:`fin_designer.validate.plan.Plan`'s trials file with its measurement columns filled in
    from ``robot`` (the "true" robot) with independent log-normal trial-to-trial factors (relative sd
    ``speed_sd``, ``power_sd``), marked SYNTHETIC: the plan swum in a simulated tank."""
    from fin_designer.design import FinDesign, stack_genes
    from fin_designer.simulate import SwimSettings, swim_batch
    from fin_designer.validate.plan import plan_csv

    genes = stack_genes([FinDesign.from_genes(t.genes) for t in plan.trials])
    batch = swim_batch(genes, robot, settings or SwimSettings())
    rng = np.random.default_rng(seed)
    measured = []
    for i in range(len(plan.trials)):
        v = float(batch.speed_m_s[i]) * float(np.exp(rng.normal(0.0, speed_sd)))
        p = float(batch.power_W[i]) * float(np.exp(rng.normal(0.0, power_sd)))
        measured.append((v, p if with_power else None))
    return plan_csv(plan, measured, comments=(
        f"SYNTHETIC trials: NOT measurements; the plan swum by the model on {robot.name} (seed {seed}, speed sd "
        f"{speed_sd:.0%}, power sd {power_sd:.0%})",))


@pytest.fixture(scope="module")
def plan12():
    from fin_designer.validate.plan import plan_trials

    return plan_trials(fit=FIT, solutions=SOLS, swims=12, gaits="3x3")


def test_filled_plan_fits_with_the_standard_errors_it_predicted(plan12, tmp_path):
    """Fill the plan from a known truth (the profile itself: the plan's linearisation point), fit it, and
    compare the fit's relative standard errors with the plan's: geometric mean of the ratio over seeds
    within 0.5-2 (sampling error of 12 trials' scatter), and every seed within 0.3-3."""
    from fin_designer.validate.fit import fit_profile
    from fin_designer.profile_keys import parse_names
    from fin_designer.validate.trials import read_trials

    base = load_robot()
    sols = load_solutions(SOLS)
    predicted = np.array([c.se_after / c.value for c in plan12.coefficients])
    assert np.all(np.isfinite(predicted)) and np.all(predicted > 0)
    ratios = []
    for seed in range(4):
        path = tmp_path / f"filled{seed}.csv"
        path.write_text(fill_plan(plan12, base, seed=seed))
        trials = read_trials(path, sols)
        assert trials.synthetic
        fit = fit_profile(trials, base, parse_names(base, FIT), leave_one_out=False)
        rel = np.array([c.se / c.value for c in fit.coefficients])
        ratios.append(rel / predicted)
    ratios = np.array(ratios)
    assert np.all((ratios > 0.3) & (ratios < 3.0)), ratios
    gm = np.exp(np.mean(np.log(ratios), axis=0))
    assert np.all((gm > 0.5) & (gm < 2.0)), gm


def test_plan_file_is_read_by_validate_once_filled(plan12, tmp_path, run_cli):

    empty = tmp_path / "plan.csv"
    empty.write_text(plan12.text)
    header = [ln for ln in plan12.text.splitlines() if not ln.startswith("#")][0]
    assert header == "fin,trial,amplitude_rad,frequency_Hz,speed_cm_s,power_W"
    code, _, err = run_cli("validate", empty, "--solutions", SOLS)
    assert code != 0 and "speed" in err  # the measurement columns are empty: refused, one line
    filled = tmp_path / "filled.csv"
    filled.write_text(fill_plan(plan12, load_robot(), seed=3))
    code, out, err = run_cli("validate", filled, "--solutions", SOLS, "--fit", FIT)
    assert code == 0, err
    assert "SYNTHETIC" in out and "fit of 2 coefficient(s)" in out
    # trials at another gait are their own rows of Table II, named by fin and gait
    others = {(t.fin, t.amplitude_rad, t.frequency_Hz) for t in plan12.trials if not t.design_gait}
    assert others and any("@" in line for line in out.splitlines())


def test_cli_writes_the_plan_through_ownership(in_tmp_root, run_cli):
    code, out, err = run_cli("plan", "--fit", FIT, "--solutions", SOLS, "--swims", "4", "--gaits", "2x2",
                             "--out", "next.csv")
    assert code == 0, err
    assert "expected standard errors" in out and "se_after" in out and "wrote" in out
    text = (in_tmp_root / "next.csv").read_text()
    assert text.startswith("# fin-designer plan:")
    rows = [ln for ln in text.splitlines() if not ln.startswith("#")][1:]
    assert len(rows) == 4 and all(r.endswith(",,") for r in rows)
    (in_tmp_root / "mine.csv").write_text("not a plan\n")
    code, _, err = run_cli("plan", "--fit", FIT, "--solutions", SOLS, "--swims", "2", "--gaits", "1x1",
                           "--out", "mine.csv")
    assert code != 0 and "--force" in err and len(err.strip().splitlines()) == 1


def test_trials_carried_and_new_prints_from_a_front(in_tmp_root):
    """--trials: today's trials are information in hand and start the plan's file; --prints 1 from a front.csv
    uses at most one new print, given by its six genes, with its export command."""
    from fin_designer.validate.plan import plan_trials

    p = plan_trials(fit=FIT, solutions=SOLS, trials="data/trials.csv", candidates="studies/paper/front.csv",
                    prints=1, swims=8, gaits="2x2", max_candidates=4)
    assert p.columns == "genes" and len(p.carried) == 20
    assert all(c.today == "trials" for c in p.coefficients)
    assert all(c.se_after <= c.se_today for c in p.coefficients)
    assert len(p.prints) <= 1 and len(p.export_commands) == len(p.prints)
    assert all(cmd.startswith("fin-designer export --name ") for cmd in p.export_commands)
    assert sum(1 for t in p.trials) == 8
    assert "SYNTHETIC" in p.text.splitlines()[0]


def test_prior_from_fit_covariance_and_speed_variance(in_tmp_root):
    from fin_designer.validate.plan import plan_trials

    base = load_robot()
    cov = [[0.02 ** 2, 0.0], [0.0, 0.1 ** 2]]
    robot = replace(base, fit_coefficients=("body.drag_coefficient", "fin.crossflow_drag_coefficient"),
                    fit_covariance=tuple(map(tuple, cov)))
    p = plan_trials(fit=FIT, robot=robot, solutions=SOLS, swims=6, gaits="2x2", criterion="speed-variance",
                    ship="Fin1,Fin2")
    assert [c.today for c in p.coefficients] == ["fit", "fit"]
    assert [round(c.se_today, 6) for c in p.coefficients] == [0.02, 0.1]
    for v0, v1, e0, e1 in p.ship_rel_sd.values():
        assert v1 < v0 and e1 <= e0
    assert p.criterion_after > p.criterion_today


def test_a_coefficient_no_trial_moves_is_called_not_pinned():
    from fin_designer.validate.plan import plan_trials

    p = plan_trials(fit="body.drag_coefficient,limits.max_power_W", solutions=SOLS, swims=4, gaits="1x1")
    by = {c.name: c for c in p.coefficients}
    assert by["body.drag_coefficient"].pinned
    assert not by["limits.max_power_W"].pinned and "does not change" in by["limits.max_power_W"].reason


@pytest.mark.parametrize("argv, words", [
    (["--solutions", SOLS, "--swims", "0"], "budget of 0"),
    (["--swims", "4"], "no fins to plan with"),
    (["--solutions", SOLS, "--prints", "2", "--swims", "4"], "no candidates"),
    (["--candidates", "studies/paper/front.csv", "--prints", "0", "--swims", "4"], "--prints 0"),
    (["--solutions", SOLS, "--swims", "4", "--criterion", "speed-variance"], "--ship"),
])
def test_bad_requests_are_one_line(in_tmp_root, run_cli, argv, words):
    code, out, err = run_cli("plan", "--fit", FIT, *argv)
    assert code != 0 and words in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("kw, words", [
    ({"criterion": "a-optimal"}, "--criterion must be d-optimal or speed-variance"),
    ({"prints": -1}, "--prints must be"),
    ({"power_sd": 0.0}, "relative standard deviations > 0"),
])
def test_bad_arguments_from_python_are_one_line(kw, words):
    """The checks the CLI's parser makes, made again for a call from Python (scripts/plan_lab.py), before any swim."""
    from fin_designer.validate.plan import PlanError, plan_trials

    with pytest.raises(PlanError, match=words) as exc:
        plan_trials(fit=FIT, solutions=SOLS, **kw)
    assert "\n" not in str(exc.value)


def test_a_planform_or_graded_front_is_refused_as_candidates(tmp_path):
    """A front fin is given by its six genes; a tapered or graded one would lose its shape, so it is refused."""
    import csv

    from fin_designer.validate.plan import PlanError, plan_trials

    rows = list(csv.reader(open("studies/paper/front.csv")))
    j, h = rows[0].index("damping_ratio") + 1, rows[0].index("height_m")
    taper = [rows[0][:j] + [f"height_{i}_m" for i in range(2, 6)] + rows[0][j:]]
    taper += [r[:j] + [repr(float(r[h]) * (1 - 0.1 * (i - 1))) for i in range(2, 6)] + r[j:] for r in rows[1:]]
    path = tmp_path / "front.csv"
    with open(path, "w", newline="") as f:
        csv.writer(f).writerows(taper)
    for front, kind in ((path, "a planform front"), ("studies/graded/front.csv", "a graded front")):
        with pytest.raises(PlanError, match=kind):
            plan_trials(fit=FIT, candidates=front, prints=1, swims=4, gaits="1x1")


def test_unknown_coefficient_is_one_line(in_tmp_root, run_cli):
    code, _, err = run_cli("plan", "--fit", "body.drag_coeff", "--solutions", SOLS, "--swims", "4")
    assert code != 0 and "is not a coefficient of the robot profile" in err and len(err.strip().splitlines()) == 1


def test_covariance_not_positive_definite_is_refused(in_tmp_root):
    from fin_designer.validate.plan import PlanError, plan_trials

    base = load_robot()
    c = [[1e-4, 1e-4 * 0.3 / 0.3], [1e-4, 1e-4]]  # singular: two coefficients known only as a combination
    robot = replace(base, fit_coefficients=("body.drag_coefficient", "fin.crossflow_drag_coefficient"),
                    fit_covariance=tuple(map(tuple, c)))
    with pytest.raises(PlanError, match="not positive definite"):
        plan_trials(fit=FIT, robot=robot, solutions=SOLS, swims=4, gaits="1x1")
    assert issubclass(PlanError, InputError)


def test_gait_grid_stays_inside_the_servo_range():
    from fin_designer.validate.plan import gait_grid

    robot = load_robot()
    grid = gait_grid(robot, "5x5")
    assert grid and all(0.08 <= a <= 0.5 and 0.5 <= f <= 3.0 for a, f in grid)
    assert all(2 * math.pi * a * f <= robot.servo_no_load_speed_rad_s for a, f in grid)
    assert len(grid) < 25  # the fast, wide corner is beyond the servo's no-load speed
    slow = replace(robot, servo_no_load_speed_rad_s=1.0)
    assert len(gait_grid(slow, "5x5")) < len(grid)


def test_trials_at_other_gaits_are_conditions_of_the_printed_part(tmp_path):
    """amplitude_rad, frequency_Hz beside fin: the named fin's printed part at that gait; its design gait keeps
    the fin's name, another gait is a row of its own; trial numbers count per fin and gait."""
    from fin_designer.optimize.printed import printed_design
    from fin_designer.validate.compare import compare
    from fin_designer.validate.trials import read_trials

    sols = load_solutions(SOLS)
    fin1 = printed_design(sols.get("Fin1"))
    path = tmp_path / "gaits.csv"
    path.write_text("fin,trial,amplitude_rad,frequency_Hz,speed_cm_s\n"
                    f"Fin1,1,{fin1.amplitude_rad!r},{fin1.frequency_Hz!r},4.8\n"
                    f"Fin1,2,{fin1.amplitude_rad!r},{fin1.frequency_Hz!r},4.9\n"
                    "Fin1,1,0.3,1.5,6.1\nFin1,2,0.3,1.5,6.3\n")
    tr = read_trials(path, sols)
    assert tr.names() == ["Fin1", "Fin1@0.3rad/1.5Hz"]
    other = tr.fins[1]
    assert other.fin == "Fin1" and other.n == 2
    assert (other.design.amplitude_rad, other.design.frequency_Hz) == (0.3, 1.5)
    assert np.allclose(other.design.to_genes()[2:], fin1.to_genes()[2:], rtol=0, atol=0)
    comp = compare(tr, load_robot())
    assert comp.rows[0].simulated_m_s != comp.rows[1].simulated_m_s
    # a trial number repeated at one gait is refused; the same number at two gaits is two trials
    bad = tmp_path / "dup.csv"
    bad.write_text("fin,trial,amplitude_rad,frequency_Hz,speed_cm_s\nFin1,1,0.3,1.5,6.1\nFin1,1,0.3,1.5,6.2\n")
    with pytest.raises(InputError, match="already given"):
        read_trials(bad, sols)


def test_six_gene_trials_may_change_the_gait_not_the_part(tmp_path):
    from fin_designer.validate.trials import read_trials

    head = "fin,trial,amplitude_rad,frequency_Hz,length_cm,height_cm,modulus_GPa,damping_ratio,speed_cm_s\n"
    ok = tmp_path / "ok.csv"
    ok.write_text(head + "A,1,0.2,1.0,10,4,0.5,0.1,3.0\nA,1,0.3,1.5,10,4,0.5,0.1,4.0\n")
    tr = read_trials(ok)
    assert tr.names() == ["A@0.2rad/1Hz", "A@0.3rad/1.5Hz"] and [f.fin for f in tr.fins] == ["A", "A"]
    bad = tmp_path / "bad.csv"
    bad.write_text(head + "A,1,0.2,1.0,10,4,0.5,0.1,3.0\nA,2,0.2,1.0,11,4,0.5,0.1,4.0\n")
    with pytest.raises(InputError, match="another part"):
        read_trials(bad)
    half = tmp_path / "half.csv"
    half.write_text("fin,trial,amplitude_rad,speed_cm_s\nFin1,1,0.3,4.0\n")
    with pytest.raises(InputError, match="only the gait"):
        read_trials(half, load_solutions(SOLS))


def test_plan_json_is_si(run_cli, in_tmp_root):
    import json

    from tests.test_json_si import problems

    code, out, err = run_cli("plan", "--fit", FIT, "--solutions", SOLS, "--swims", "4", "--gaits", "2x2", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert problems(d) == []
    assert len(d["trials"]) == 4 and set(d["coefficients"]) == set(FIT.split(","))


def test_gait_columns_carry_todays_trials_into_one_file(in_tmp_root):
    """--trials of named fins and no new prints: the plan's file (fin, trial, gait columns) starts with today's
    trials at their design gaits, so validate reads Fin1..Fin4 by name and the new conditions beside them."""
    from fin_designer.validate.plan import plan_trials
    from fin_designer.validate.trials import read_trials

    p = plan_trials(fit=FIT, solutions=SOLS, trials="data/trials.csv", swims=6, gaits="2x2")
    assert p.columns == "gait" and len(p.carried) == 20
    path = in_tmp_root / "round2.csv"
    path.write_text(fill_plan(p, load_robot(), seed=1))
    tr = read_trials(path, load_solutions(SOLS))
    assert tr.names()[:4] == ["Fin1", "Fin2", "Fin3", "Fin4"] and [f.n for f in tr.fins[:4]] == [5, 5, 5, 5]
    assert sum(f.n for f in tr.fins) == 26
