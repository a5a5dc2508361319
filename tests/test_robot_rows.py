"""Robots per row (issue 29): every tolerance sample of every fin in one batch, bitwise what one
``swim_batch`` call per sample gives (same machine, same process: bit identity is the right test).

The reference functions below are the per-sample loops the package ran before the batch."""

from __future__ import annotations

import json
import math
from msgspec.structs import replace

import numpy as np
import pytest

from fin_designer import paths
from fin_designer.calibration import load_calibration
from fin_designer.evaluation import Evaluation, evaluate_with
from fin_designer.optimize.executors import SerialExecutor
from fin_designer.robot import RobotProfile, RobotRows, load_robot
from fin_designer.optimize.damping import default_or_given_calibration
from fin_designer.optimize.robust_select import RobustCheck
from fin_designer.robustness import (DEFAULT_SEED, Robustness, RobustRule, SampleResults, draw, perturbed,
                                     robustness_batch, sample_batch, tolerances_for)
from fin_designer.simulate import SwimSettings, swim_batch
from fin_designer.optimize.solutions import load_solutions

KEYS = ("speed_m_s", "efficiency", "power_W", "valid", "max_joint_angle_rad")
FIELDS = ("speed_m_s", "efficiency", "power_W", "violation", "cost_of_transport", "servo_envelope_use",
          "valid", "failure_code", "t_end_s", "max_joint_angle_rad", "peak_torque_N_m")
SHORT = SwimSettings(duration_s=3.0, window_s=1.0)


def per_sample(genes, robot, tol, draws, settings=None) -> SampleResults:
    """The old sample_batch: one swim_batch call per sample."""
    rows = {k: [] for k in KEYS}
    for g, r in perturbed(genes, robot, tol, draws):
        b = swim_batch(g, r, settings)
        for k in KEYS:
            rows[k].append(np.asarray(getattr(b, k)))
    return SampleResults(**{k: np.array(v) for k, v in rows.items()})


def _assert_same_batch(a, b):
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


def _shipped_fins():
    """(name, genes, robot) of the shipped studies' named fins, uniform and graded."""
    robot = load_robot()
    out = []
    for study in ("paper", "graded"):
        sols = load_solutions(paths.project_root() / "studies" / study / "solutions.toml")
        out += [(f"{study}/{s.name}", s.design.to_genes(), robot) for s in sols.solutions]
    return out


def test_one_robot_as_a_table_of_one_row_is_bitwise_the_single_robot():
    rng = np.random.default_rng(3)
    genes = np.column_stack([rng.uniform(0.1, 0.6, 11), rng.uniform(0.8, 3.0, 11), rng.uniform(0.06, 0.15, 11),
                             rng.uniform(0.02, 0.05, 11), rng.uniform(1e8, 2e9, 11), rng.uniform(0.02, 0.3, 11)])
    robot = load_robot()
    _assert_same_batch(swim_batch(genes, robot, SHORT), swim_batch(genes, RobotRows((robot,), np.zeros(11)), SHORT))


def test_each_row_on_its_own_robot_is_bitwise_its_own_call():
    base = load_robot()
    robots = (base, replace(base, water_density_kg_m3=996.0, fin_thickness_m=1.25e-3),
              replace(base, body_mass_kg=0.25, servo_regenerative=True, servo_stall_torque_N_m=0.3))
    genes = np.array([[0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29], [0.2, 2.5, 0.15, 0.05, 1.3e8, 0.03],
                      [0.5, 1.2, 0.12, 0.04, 6e8, 0.1]] * 3)
    index = np.array([0, 1, 2, 2, 0, 1, 1, 2, 0])
    rows = RobotRows(robots, index)
    together = swim_batch(genes, rows, SHORT)
    for k, robot in enumerate(robots):
        alone = swim_batch(genes[index == k], robot, SHORT)
        for f in FIELDS:
            np.testing.assert_array_equal(np.asarray(getattr(together, f))[index == k], getattr(alone, f),
                                          err_msg=f"robot {k} {f}")
    # an evaluator that takes one robot is called once per robot of the table, with the same result
    def one_robot_only(g, r):
        assert isinstance(r, RobotProfile)
        return swim_batch(g, r, SHORT)

    def rows_ok(g, r):
        return swim_batch(g, r, SHORT)

    rows_ok.robot_rows = True
    a, b = evaluate_with(one_robot_only, rows, genes), evaluate_with(rows_ok, rows, genes)
    for f in Evaluation.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


def test_a_table_refuses_robots_of_different_segments_and_a_wrong_length():
    from fin_designer.errors import InputError

    base = load_robot()
    with pytest.raises(InputError, match="same number of fin segments"):
        RobotRows((base, replace(base, n_segments=4)), [0, 1])
    with pytest.raises(InputError, match="one robot per design"):
        swim_batch(np.array([[0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29]] * 2), RobotRows((base,), [0, 0, 0]))


@pytest.mark.parametrize("name,genes,robot", _shipped_fins(), ids=lambda v: v if isinstance(v, str) else "")
def test_robustness_of_the_shipped_fins_is_bitwise_the_per_sample_loop(name, genes, robot):
    cal = load_calibration()
    tol = tolerances_for(robot, None, cal)
    draws = draw(24, DEFAULT_SEED, len(tol.fit_fields))
    old = per_sample(genes[None, :], robot, tol, draws)
    new = sample_batch(genes[None, :], robot, tolerances=tol, draws=draws)
    for k in KEYS:
        np.testing.assert_array_equal(getattr(new, k), getattr(old, k), err_msg=k)
    assert new.statistics(robot.max_power_W, DEFAULT_SEED) == old.statistics(robot.max_power_W, DEFAULT_SEED)


def test_several_fins_at_once_are_bitwise_each_fin_alone():
    fins = [g for _, g, _ in _shipped_fins() if g.size == 6]
    robot, cal = load_robot(), load_calibration()
    together = robustness_batch(np.array(fins), robot, samples=16, calibration=cal)
    tol = tolerances_for(robot, None, cal)
    for g, rob in zip(fins, together):
        old = per_sample(g[None, :], robot, tol, draw(16, DEFAULT_SEED, len(tol.fit_fields)))
        assert rob == old.statistics(robot.max_power_W, DEFAULT_SEED)[0]


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


@pytest.mark.parametrize("fin", ["Fin1", "Fin3"])
def test_simulate_robustness_is_the_per_sample_loop_on_a_shipped_fin(run_cli, fin):
    code, out, err = run_cli("simulate", "--solution", fin, "--robustness", "20", "--json")
    assert code == 0, err
    got = json.loads(out)
    from fin_designer.design import FinDesign

    genes = FinDesign.from_dict(got["design"]).to_genes()
    robot = RobotProfile(**{k: (tuple(map(tuple, v)) if k == "fit_covariance" else tuple(v) if isinstance(v, list)
                                else v) for k, v in got["robot"].items()})
    cal = default_or_given_calibration()
    tol = tolerances_for(robot, None, cal)
    old = per_sample(genes[None, :], robot, tol, draw(20, DEFAULT_SEED, len(tol.fit_fields)))
    want = old.statistics(robot.max_power_W, DEFAULT_SEED)[0].as_dict()
    assert all(_same(got["robustness"][k], v) for k, v in want.items()), (got["robustness"], want)


class _Sequential(RobustCheck):
    """Today's check: one candidate at a time, each sample its own swim_batch call."""

    def first(self, candidates):
        return next((i for i in candidates if self.accept(i)), None)

    def _evaluate(self, indices):
        tol = tolerances_for(self.robot, None, self.calibration)
        for i in indices:
            res = per_sample(self.genes[[i]], self.robot, tol, draw(self.samples, self.seed, len(tol.fit_fields)))
            self.results[i] = res.statistics(self.robot.max_power_W, self.seed)[0]


@pytest.fixture(scope="module")
def swum_study(tmp_path_factory):
    from fin_designer.optimize.runner import run_study

    out = tmp_path_factory.mktemp("rows") / "study"
    run_study(out, population=16, generations=3, replicates=1, seed=5, workers=1, progress=False)
    return out


def test_select_names_the_same_fins_with_the_same_numbers_and_skips_the_same(swum_study, tmp_path):
    from fin_designer.optimize.select import select_solutions

    rule = RobustRule(max_invalid_fraction=0.0, max_speed_drop=0.006)  # strict: many candidates skipped
    cal = load_calibration()
    runs = []
    for cls in (_Sequential, RobustCheck):
        check = cls(rule=rule, samples=12, calibration=cal)
        sols, _, report = select_solutions(swum_study, count=3, out=tmp_path / f"{cls.__name__}.toml",
                                           calibration=False, robust=check, record_as=None, min_speed_m_s=None,
                                           tolerance=0.3)
        runs.append((sols, report, check))
    (s0, r0, c0), (s1, r1, c1) = runs
    assert r0["skipped"], "the rule must skip some candidates for the comparison to mean something"
    assert [s.name for s in s0.solutions] == [s.name for s in s1.solutions]
    for a, b in zip(s0.solutions, s1.solutions):
        np.testing.assert_array_equal(a.design.to_genes(), b.design.to_genes())
        assert a.robustness == b.robustness and a.predicted == b.predicted
    assert r0["skipped"] == r1["skipped"]
    # it checks the candidates of each pick in order and stops at the one it names: whatever
    # it swam ahead is at most the rest of the last batches, never the whole candidate list
    named_or_skipped = len(r1["skipped"]) + len(s1.solutions)
    assert len(c0.results) == named_or_skipped
    assert named_or_skipped <= len(c1.results) < named_or_skipped + 3 * 8


def test_select_stops_at_the_named_fins_when_each_first_candidate_passes(swum_study, tmp_path):
    from fin_designer.optimize.select import select_solutions

    check = RobustCheck(rule=RobustRule(0.99, 0.99), samples=4, calibration=load_calibration())
    sols, _, report = select_solutions(swum_study, count=2, out=tmp_path / "s.toml", calibration=False,
                                       robust=check, record_as=None, min_speed_m_s=None)
    assert not report["skipped"] and len(sols.solutions) >= 1
    assert len(check.results) == len(sols.solutions)  # no candidate it does not name was swum


def _reference_robust_columns(settings, robot, genes_by_replicate, generation):
    """The old robust_columns: one evaluator call per replicate and sample."""
    from fin_designer.optimize.robust import ROBUST_STREAM
    from fin_designer.robustness import Tolerances

    spec = settings.problem
    tol = Tolerances.from_dict(spec.robust_tolerances)
    out = []
    for r, genes in enumerate(genes_by_replicate):
        draws = draw(spec.robust_samples, (settings.seed, r, generation, ROBUST_STREAM), len(tol.fit_fields))
        speed, eff, valid = [], [], []
        for g, rob in perturbed(genes, robot, tol, draws):
            ev = Evaluation.concat(SerialExecutor().map(settings.evaluator, rob, [g[:3], g[3:]]))
            speed.append(np.where(ev.valid, ev.speed_m_s, 0.0))
            eff.append(np.where(ev.valid, ev.efficiency, 0.0))
            valid.append(ev.valid)
        speed, eff, valid = np.array(speed), np.array(eff), np.array(valid)
        out.append((np.percentile(speed, 10, axis=0), eff.mean(axis=0), 1.0 - valid.mean(axis=0)))
    return tuple(np.concatenate([o[j] for o in out]) for j in range(3))


@pytest.mark.parametrize("workers", [1, 2])
def test_the_robust_studys_samples_in_one_batch_are_bitwise_one_call_per_sample(workers):
    from types import SimpleNamespace

    from fin_designer.optimize.executors import PoolExecutor, split_batches
    from fin_designer.optimize.robust import robust_columns

    robot = load_robot()
    tol = tolerances_for(robot, None, load_calibration())
    settings = SimpleNamespace(seed=7, evaluator="fin_designer.simulate:swim_batch",
                               problem=SimpleNamespace(robust_samples=3, robust_tolerances=tol.as_dict()))
    fins = np.array([g for _, g, _ in _shipped_fins() if g.size == 6])
    parts = [fins[:3], fins[1:4]]

    executor = SerialExecutor() if workers == 1 else PoolExecutor(workers)  # a pool: the rows' robots travel

    def run_batches(g, rob):  # as the runner: split over the executor's batches
        assert isinstance(rob, RobotRows) and len(rob) == len(g)
        return Evaluation.concat(executor.map(settings.evaluator, rob, split_batches(g, 3)))

    try:
        new = robust_columns(settings, robot, parts, 2, run_batches)
    finally:
        executor.close()
    old = _reference_robust_columns(settings, robot, parts, 2)
    for a, b in zip(new, old):
        np.testing.assert_array_equal(a, b)


def test_the_fits_jacobian_in_one_batch_is_bitwise_one_swim_per_point(tmp_path):
    from fin_designer.validate import fit as fit_mod
    from fin_designer.validate import parse_names, read_trials
    from fin_designer.validate.synthetic import SyntheticSpec, generate

    p = tmp_path / "syn.csv"
    robot = load_robot()
    p.write_text(generate(load_solutions(), robot, SyntheticSpec()))
    trials = read_trials(p)
    fields = [f for _, f in parse_names(robot, "body.drag_coefficient,fin.crossflow_drag_coefficient")]
    theta = np.array([0.05, -0.1])
    batched = fit_mod._Problem(trials, robot, fields, list(range(len(trials.fins))))
    single = fit_mod._Problem(trials, robot, fields, list(range(len(trials.fins))))
    single.prefetch = lambda thetas: None  # the old path: one swim_batch per point
    for central in (False, True):
        np.testing.assert_array_equal(batched.jacobian(theta, central), single.jacobian(theta, central))
        assert batched.unidentifiable(theta, central) == single.unidentifiable(theta, central)
    assert batched.n_swims == single.n_swims


def test_a_varied_robot_is_the_replaced_one_and_is_checked():
    from fin_designer.errors import InputError

    base = load_robot()
    changes = {"water_density_kg_m3": np.float64(997.25), "fin_thickness_m": 1.21e-3, "drag_coefficient": 0.31}
    assert base.varied(**changes) == replace(base, **changes)
    with pytest.raises(InputError, match="fin_thickness_m must be at least 1e-05 \\(m\\), got -1.0"):
        base.varied(fin_thickness_m=-1.0)
    with pytest.raises(InputError, match="numbers only"):
        base.varied(n_segments=4)


@pytest.mark.parametrize("central", [True, False])
def test_the_planners_sensitivities_are_one_batch_bitwise_the_per_step_loop(central):
    """plan's (and --fit's) slopes: the point and every step's robot as row blocks of one swim_batch
    call give bitwise what one call per step gave (same machine, same run: bit identity is right)."""
    from fin_designer.validate.fit import STEP, robot_at, sensitivities

    robot = load_robot()
    genes = np.array([sol.design.to_genes() for sol in load_solutions(paths.default_solutions_path()).solutions][:3])
    fields = ["drag_coefficient", "crossflow_drag_coefficient"]
    start = np.array([getattr(robot, f) for f in fields])
    got = sensitivities(genes, robot, fields, central=central)
    b0 = swim_batch(genes, robot)
    assert np.array_equal(got.speed_m_s, b0.speed_m_s) and np.array_equal(got.power_W, b0.power_W)
    for j in range(len(fields)):
        e = np.zeros(len(fields))
        e[j] = STEP
        hi = swim_batch(genes, robot_at(robot, fields, start, e))
        lo = swim_batch(genes, robot_at(robot, fields, start, -e)) if central else b0
        h = (2 if central else 1) * STEP
        assert np.array_equal(got.d_speed[:, j], (hi.speed_m_s - lo.speed_m_s) / h)
        assert np.array_equal(got.d_power[:, j], (hi.power_W - lo.power_W) / h)
        assert np.array_equal(got.d_efficiency[:, j], (hi.efficiency - lo.efficiency) / h)
