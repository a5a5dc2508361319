"""Objectives open all the way down: the registered table, cost of transport, a study with
``--objectives speed,cost_of_transport`` through store, front, select, figures and report, and
the one-source links (metric names, units, the paper's scale, the power limit)."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest

from fin_designer.design import DISPLAY_UNITS, FinDesign
from fin_designer.errors import InputError, StudyError
from fin_designer.evaluation import FIELDS, Evaluation, evaluate_batch
from fin_designer.optimize.problem import (DEFAULT_OBJECTIVES, OBJECTIVES, ProblemSpec, hypervolume_unit,
                                           objectives_and_constraints, parse_objectives)
from fin_designer.optimize.select import PREDICTED, front_distance
from fin_designer.robot import load_robot
from fin_designer.simulate.evaluate import METRIC_DISPLAY, METRIC_NAMES, STANDARD_GRAVITY_M_S2

POWER_LAW = "fin_designer.optimize.testproblems:power_law"
COT = ["--objectives", "speed,cost_of_transport"]


# -- the registered objectives and the metric they read ---------------------------------------


def test_every_objective_reads_a_metric_the_store_keeps_and_has_a_display_unit():
    for name, o in OBJECTIVES.items():
        assert o.name == name and o.field in FIELDS and o.field in METRIC_NAMES
        assert o.sense in ("max", "min") and o.sign == (-1.0 if o.sense == "max" else 1.0)
        assert (o.display, o.scale, o.unit) == METRIC_DISPLAY[o.field]
    assert OBJECTIVES["cost_of_transport"].sense == "min" and OBJECTIVES["speed"].sense == "max"
    assert hypervolume_unit(("speed", "efficiency")) == "m/s" == hypervolume_unit(("speed", "cost_of_transport"))
    assert hypervolume_unit(("efficiency", "cost_of_transport")) == "1"


def test_objective_names_are_checked_with_one_clear_message():
    assert parse_objectives(" speed , cost_of_transport ") == ("speed", "cost_of_transport")
    for bad in ("speed", "speed,speed", "speed,cot", ""):
        with pytest.raises(InputError, match="give two or more distinct names of speed, efficiency"):
            parse_objectives(bad)


def test_a_minimised_objective_is_stored_as_is_and_an_invalid_design_gets_its_fallback():
    genes = np.tile([0.3, 1.5, 0.09, 0.02, 1e9, 0.1], (2, 1))
    ev = Evaluation(**{f: np.array([0.5, np.nan]) for f in FIELDS} | {
        "speed_m_s": np.array([0.04, np.nan]), "cost_of_transport": np.array([0.02, np.nan]),
        "violation": np.array([0.0, 2.0])})
    F, _ = objectives_and_constraints(ProblemSpec(objectives=("speed", "cost_of_transport")), genes, ev)
    np.testing.assert_array_equal(F, [[-0.04, 0.02], [-0.0, OBJECTIVES["cost_of_transport"].fallback]])


def test_cost_of_transport_is_power_over_weight_times_speed_and_nan_at_rest():
    from fin_designer.simulate import SwimSettings, swim, swim_batch

    robot, quick = load_robot(), SwimSettings(duration_s=2.0, window_s=1.0)
    r = swim(FinDesign(0.3, 1.5, 0.08, 0.02, 1e9, 0.1), robot, quick)
    assert r.valid and r.speed_m_s > 0
    assert r.cost_of_transport == pytest.approx(r.power_W / (robot.body_mass_kg * 9.80665 * r.speed_m_s), rel=1e-14)
    assert STANDARD_GRAVITY_M_S2 == 9.80665
    rest = swim_batch(np.array([[0.0, 1.5, 0.08, 0.02, 1e9, 0.1]]), robot, quick)
    assert rest.valid[0] and rest.speed_m_s[0] == 0 and np.isnan(rest.cost_of_transport[0])
    assert "cost_of_transport" in r.to_dict(series=False)


def test_an_evaluator_without_cost_of_transport_gets_it_from_power_speed_and_the_robot_mass():
    robot = load_robot()
    genes = np.tile([0.3, 1.5, 0.09, 0.02, 1e9, 0.1], (3, 1))
    genes[:, 0] = [0.1, 0.3, 0.5]
    ev = evaluate_batch(POWER_LAW, robot, genes)
    np.testing.assert_allclose(ev.cost_of_transport,
                               ev.power_W / (robot.body_mass_kg * STANDARD_GRAVITY_M_S2 * ev.speed_m_s), rtol=1e-15)


def test_front_distance_follows_each_objective_direction():
    front = np.array([[0.05, 0.010], [0.03, 0.005]])  # speed (max), cost of transport (min)
    signs = [OBJECTIVES["speed"].sign, OBJECTIVES["cost_of_transport"].sign]
    pts = np.array([[0.05, 0.010], [0.05, 0.011], [0.045, 0.010], [0.06, 0.004]])
    np.testing.assert_allclose(front_distance(pts, front, signs), [0.0, 0.1, 0.1, 0.0])
    # the same points read as two maximised objectives would be judged the other way round
    assert front_distance(pts[1:2], front)[0] == 0.0


# -- a study over speed and cost of transport, end to end -------------------------------------


@pytest.fixture
def cot_study(in_tmp_root, run_cli, monkeypatch):
    monkeypatch.setenv("FIN_DESIGNER_PROGRESS_S", "0")
    code, out, err = run_cli("optimize", "--out", "s", "--population", "24", "--generations", "12", "--replicates",
                             "2", "--seed", "5", "--workers", "1", "--evaluator", POWER_LAW, "--no-calibration", *COT)
    assert code == 0, err
    return in_tmp_root / "s", out, err


def test_a_cost_of_transport_study_stores_its_objectives_and_reports_them_with_units(cot_study):
    study, out, err = cot_study
    assert "objectives   max speed (cm/s), min cost of transport (dimensionless)" in out
    assert re_search(r"best         speed [\d.]+ cm/s, cost of transport [\d.e-]+, hypervolume [\d.e-]+ m/s", out)
    assert re_search(r"optimize: gen 12/12 best speed [\d.]+ cm/s best cost of transport [\d.e-]+ HV [\d.e-]+ m/s",
                     err)
    conn = sqlite3.connect(study / "study.sqlite")
    try:
        cols = [r[1] for r in conn.execute("PRAGMA table_info(individuals)")]
        schema = json.loads(conn.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()[0])
        rows = np.array(conn.execute("SELECT speed_m_s, cost_of_transport, f1, f2 FROM individuals "
                                     "WHERE feasible = 1").fetchall(), dtype=float)
    finally:
        conn.close()
    assert schema == "fin-designer/study@4"
    assert [c for c in cols if c[0] == "f" and c[1:].isdigit()] == ["f1", "f2"]
    np.testing.assert_array_equal(rows[:, 2], -rows[:, 0])   # speed maximised: stored negated
    np.testing.assert_array_equal(rows[:, 3], rows[:, 1])    # cost of transport minimised: stored as is


def test_the_front_is_non_dominated_in_speed_and_cost_of_transport_and_near_the_closed_form(cot_study, run_cli):
    study, _, _ = cot_study
    code, out, err = run_cli("front", study, "--json")
    assert code == 0, err
    g = json.loads(out)["guidelines"]
    assert list(g["objectives"]) == ["speed_m_s", "cost_of_transport"]  # by SI field (issue 21)
    assert g["objectives"]["cost_of_transport"] | {"min": 0, "max": 0} == {"objective": "cost_of_transport",
                                                                         "sense": "min", "min": 0, "max": 0}
    assert json.loads((study / "guidelines.json").read_text())["objectives"]["cost_of_transport"]["label"] == \
        "cost of transport (dimensionless)"
    from fin_designer.optimize.front import combined_front

    front = combined_front(study)
    v, cot = front.columns["speed_m_s"], front.columns["cost_of_transport"]
    assert g["objectives"]["cost_of_transport"]["min"] == cot.min() and g["objectives"]["speed_m_s"]["max"] == v.max()
    assert len(front) >= 5
    assert np.all(np.diff(v) <= 0)                           # sorted by the first objective, best first
    dominated = [(v >= v[i]) & (cot <= cot[i]) & ((v > v[i]) | (cot < cot[i])) for i in range(len(v))]
    assert not np.any(dominated)
    # power_law: P = 2 mW (v / 0.1 m/s)^2 at best (u_F = 0), so COT >= 0.2 W s^2/m^2 * v / (m g)
    m = load_robot().body_mass_kg
    bound = 0.2 * v / (m * STANDARD_GRAVITY_M_S2)
    assert np.all(cot >= bound * (1 - 1e-12))
    assert np.median(cot / bound) < 1.3                      # the search found the cheap edge
    assert g["objectives"]["speed_m_s"]["max"] == pytest.approx(v.max())


def test_figures_label_the_study_objectives_with_their_units(cot_study, monkeypatch):
    from fin_designer.optimize import figures
    from fin_designer.optimize.front import combined_front

    labels = {}

    def record(plt, fig, path):
        labels[path.name] = [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes if ax.get_xlabel()]
        plt.close(fig)
        return path

    monkeypatch.setattr(figures, "_save", record)
    study, _, _ = cot_study
    figures.write_figures(combined_front(study), study / "figures")
    assert labels["fig7_front.png"] == [("speed (cm/s)", "cost of transport (dimensionless)")]
    assert labels["fig8_all_feasible.png"] == [("speed (cm/s)", "cost of transport (dimensionless)")]
    assert [y for _, y in labels["fig9_length.png"]] == ["speed (cm/s)", "cost of transport (dimensionless)"]


def test_select_spreads_over_speed_and_cost_of_transport(cot_study, run_cli):
    study, _, _ = cot_study
    code, out, err = run_cli("select", study, "--min-speed", "0", "--count", "3", "--json")
    assert code == 0, err
    res = json.loads(out)
    assert res["selection"]["objectives"] == ["speed", "cost_of_transport"]
    sols = res["solutions"]
    assert [s["name"] for s in sols][:1] == ["Fin1"] and len(sols) >= 2
    speeds = [s["predicted"]["speed_m_s"] for s in sols]
    assert speeds == sorted(speeds, reverse=True)            # numbered best first in the first objective
    assert all("cost_of_transport" in s["predicted"] for s in sols)
    code, out, err = run_cli("select", study, "--min-speed", "0", "--count", "3")
    assert code == 0, err
    assert "cost of transport" in out.splitlines()[0] and "speed cm/s" in out.splitlines()[0]


def test_the_report_front_chart_has_the_study_objectives_on_its_axes(cot_study, run_cli):
    from fin_designer.optimize import study_files as data
    from fin_designer.report import figures

    study, _, _ = cot_study
    assert run_cli("front", study)[0] == 0
    files = data.read_study(study)
    fig = figures.fig_front(files.front, {}, 2.66e-3, 0.02, files.store_meta["settings"]["problem"]["objectives"])
    assert fig.layout.xaxis.title.text == "speed (cm/s)"
    assert fig.layout.yaxis.title.text == "cost of transport (dimensionless)"
    np.testing.assert_array_equal(fig.data[0].y, files.front["cost_of_transport"])
    # no objectives known (a front.csv without its store): the paper's axes
    fig = figures.fig_front(files.front, {}, None, None)
    assert (fig.layout.xaxis.title.text, fig.layout.yaxis.title.text) == ("speed (cm/s)", "efficiency (%)")


# -- the store: N objective columns, older studies ---------------------------------------------


def test_a_three_objective_study_round_trips_through_the_store(in_tmp_root):
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.store import StudyStore

    objectives = ("speed", "efficiency", "cost_of_transport")
    run_study(in_tmp_root / "s3", population=10, generations=3, replicates=1, seed=2, workers=1,
              evaluate=POWER_LAW, objectives=objectives, progress=False)
    store = StudyStore.open(in_tmp_root / "s3")
    try:
        every = store.individuals()
        pop = store.population(0)
        assert [c for c in store.table_columns() if c[0] == "f" and c[1:].isdigit()] == ["f1", "f2", "f3"]
    finally:
        store.close()
    signs = np.array([OBJECTIVES[o].sign for o in objectives])
    ok = every["feasible"] == 1
    F = np.column_stack([every[f"f{j + 1}"] for j in range(3)])[ok]
    values = np.column_stack([every[OBJECTIVES[o].field] for o in objectives])[ok]
    np.testing.assert_array_equal(F, signs * values)
    assert pop["F"].shape == (10, 3) and np.all(np.isfinite(pop["F"]))
    # resuming with other objectives is refused, naming both
    with pytest.raises(StudyError, match="objectives"):
        run_study(in_tmp_root / "s3", generations=4, resume=True, workers=1, objectives=("speed", "efficiency"),
                  progress=False)


def _make_v2(study) -> None:
    """Turn a @3 study into the layout main's @2 wrote: f1..f3, no cost_of_transport column."""
    conn = sqlite3.connect(study / "study.sqlite")
    with conn:
        conn.execute("ALTER TABLE individuals DROP COLUMN cost_of_transport")
        conn.execute("ALTER TABLE individuals ADD COLUMN f3 REAL")
        conn.execute("UPDATE meta SET value = ? WHERE key = 'schema'", (json.dumps("fin-designer/study@2"),))
    conn.close()


def test_a_study_at_schema_2_is_read_and_continued_with_cost_of_transport_derived(in_tmp_root, run_cli):
    from fin_designer.optimize.front import combined_front
    from fin_designer.optimize.runner import run_study

    kw = dict(population=8, replicates=1, seed=4, workers=1, evaluate=POWER_LAW, progress=False)
    run_study(in_tmp_root / "a", generations=2, **kw)
    run_study(in_tmp_root / "b", generations=2, **kw)
    before = combined_front(in_tmp_root / "a").columns
    _make_v2(in_tmp_root / "a")
    old = combined_front(in_tmp_root / "a").columns
    np.testing.assert_array_equal(old["id"], before["id"])
    np.testing.assert_allclose(old["cost_of_transport"], before["cost_of_transport"], rtol=1e-15)
    # continuing the old study gives what the new one gives (cost of transport is not stored in @2)
    run_study(in_tmp_root / "a", generations=4, resume=True, workers=1, progress=False)
    run_study(in_tmp_root / "b", generations=4, resume=True, workers=1, progress=False)
    a, b = combined_front(in_tmp_root / "a").columns, combined_front(in_tmp_root / "b").columns
    for k in ("speed_m_s", "efficiency", "power_W", "f1", "f2", "cost_of_transport"):
        np.testing.assert_array_equal(a[k], b[k])
    assert run_cli("select", in_tmp_root / "a", "--min-speed", "0", "--count", "2")[0] == 0


def test_a_study_at_schema_1_is_refused_in_one_line(in_tmp_root, run_cli):
    from fin_designer.optimize.runner import run_study

    run_study(in_tmp_root / "s", population=4, generations=1, replicates=1, seed=1, workers=1, evaluate=POWER_LAW,
              progress=False)
    conn = sqlite3.connect(in_tmp_root / "s" / "study.sqlite")
    with conn:
        conn.execute("UPDATE meta SET value = ? WHERE key = 'schema'", (json.dumps("fin-designer/study@1"),))
    conn.close()
    code, out, err = run_cli("front", "s")
    assert code == 1 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    from fin_designer.optimize.store import READABLE_SCHEMAS

    # the message names the file's schema and every schema this version reads (@2 and newer)
    assert "'fin-designer/study@1'" in err and f"reads {', '.join(READABLE_SCHEMAS)}" in err
    assert "fin-designer/study@1" not in READABLE_SCHEMAS and "fin-designer/study@2" in READABLE_SCHEMAS


# -- one source for each fact -------------------------------------------------------------------


def test_metric_names_reach_every_table_that_lists_metrics():
    from dataclasses import fields

    from fin_designer.optimize.store import individual_columns
    from fin_designer.simulate.result import SCALARS, BatchResult, SwimResult
    from fin_designer.design_table import RESULT_COLUMNS

    from fin_designer.simulate.evaluate import PATH_NAMES

    assert set(METRIC_DISPLAY) == {*METRIC_NAMES, "servo_envelope_use", *PATH_NAMES}
    assert not set(PATH_NAMES) & set(FIELDS)  # reported, not stored (the store's schema is unchanged)
    assert set(METRIC_NAMES) <= set(FIELDS) and set(FIELDS) <= {*SCALARS}
    assert [f.name for f in fields(Evaluation)] == list(FIELDS)
    for cls in (SwimResult, BatchResult):
        assert set(SCALARS) <= {f.name for f in fields(cls)}
    assert set(SCALARS) <= set(RESULT_COLUMNS)
    assert set(FIELDS) <= set(individual_columns(2))
    assert set(PREDICTED) <= set(METRIC_NAMES)


def test_gene_units_convert_with_one_correctly_rounded_operation():
    for gene, u in DISPLAY_UNITS.items():
        for shown in (0.1, 1.94, 3.0, 9.8, 13.0):
            assert u.show(u.si(shown)) == pytest.approx(shown, rel=1e-15)
    assert DISPLAY_UNITS["length_m"].si(9.8) == 0.098 and DISPLAY_UNITS["modulus_Pa"].si(1.94) == 1.94e9
    d = FinDesign.from_display(amplitude_rad=0.36, frequency_Hz=1.68, length_cm=9.8, height_cm=3.1,
                               modulus_GPa=1.94, damping_ratio=0.29)
    assert (d.length_m, d.height_m, d.modulus_Pa) == (0.098, 0.031, 1.94e9)


def test_simulate_help_shows_the_genome_bounds_of_design_py(monkeypatch):
    import fin_designer.design as design

    text = _help("simulate")
    for flag, expected in (("--amplitude", "0.08-0.5"), ("--length", "3-15"), ("--modulus", "0.1-3"),
                           ("--damping", "0.02-0.5")):
        assert expected in text.split(flag, 2)[2].split("--")[0], flag
    upper = design.GENE_UPPER.copy()
    upper[design.gene_index("length_m")] = 0.25
    monkeypatch.setattr(design, "GENE_UPPER", upper)  # a wider genome shows in the help at once
    assert "--length CM fin length L, cm (genome 3-25)" in _help("simulate")


def _help(command: str) -> str:
    from fin_designer.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return " ".join(sub.choices[command].format_help().split())


def test_the_paper_scale_is_written_once():
    from fin_designer.optimize.runner import DEFAULTS
    from fin_designer.optimize.scale import PAPER_SCALE
    from fin_designer.pipeline import QUICK

    assert DEFAULTS is PAPER_SCALE
    text = _help("pipeline")
    assert "population {population}, {generations} generations, {replicates} replicates".format(**PAPER_SCALE) in text
    assert "the paper's {population} x {generations} x {replicates}".format(**PAPER_SCALE) in text
    assert "population {population} x {generations} generations x {replicates} replicates".format(**QUICK) in text
    assert f"(default {PAPER_SCALE['generations']})" in _help("optimize")


def test_the_power_limit_comes_from_the_robot_not_from_a_default():
    robot = load_robot()
    assert ProblemSpec().max_power_W is None and "power" not in ProblemSpec().constraint_names
    assert ProblemSpec.for_robot(robot).max_power_W == robot.max_power_W
    assert ProblemSpec.for_robot(robot, max_power_W=1e-3).max_power_W == 1e-3
    assert ProblemSpec.for_robot(robot, max_power_W=None).max_power_W is None
    assert ProblemSpec().objectives == DEFAULT_OBJECTIVES


def re_search(pattern: str, text: str):
    import re

    return re.search(pattern, text)


def test_a_huge_cost_of_transport_is_a_slow_fin_not_damage(in_tmp_root):
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.store import StudyStore

    run_study(in_tmp_root / "s", population=4, generations=1, replicates=1, seed=1, workers=1, evaluate=POWER_LAW,
              objectives=("speed", "cost_of_transport"), progress=False)
    conn = sqlite3.connect(in_tmp_root / "s" / "study.sqlite")
    with conn:  # 2 mW at 1 um/s: a cost of transport of about 1e3
        conn.execute("UPDATE individuals SET cost_of_transport = 1e6, f2 = 1e6 WHERE id = 1")
    store = StudyStore.open(in_tmp_root / "s")
    try:
        assert store.individuals()["f2"][0] == 1e6
        with conn:
            conn.execute("UPDATE individuals SET f1 = -1e6 WHERE id = 1")  # a speed of 1000 km/s is damage
        with pytest.raises(StudyError, match="a stored objective f1"):
            store.individuals()
    finally:
        store.close()
        conn.close()
