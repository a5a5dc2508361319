"""select: designs evenly spread in arc length along the normalised front, named Fin1 (fastest) .. FinN."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from fin_designer.errors import InputError, StudyError
from fin_designer.optimize.front import combined_front
from fin_designer.optimize.runner import run_study
from fin_designer.design import GENE_NAMES
from fin_designer.optimize.select import PREDICTED, choose_distinct, front_distance, part_distance, select_solutions
from fin_designer.optimize.testproblems import zdt1
from fin_designer.optimize.solutions import load_solutions


def test_front_distance_is_zero_on_the_front_and_the_relative_shortfall_off_it():
    front = np.array([[0.05, 0.20], [0.04, 0.25]])
    pts = np.array([[0.05, 0.20], [0.045, 0.20], [0.04, 0.2375], [0.06, 0.30]])
    np.testing.assert_allclose(front_distance(pts, front), [0.0, 0.1, 0.05, 0.0])  # beating it: 0 too
    assert front_distance(np.array([[0.0475, 0.19]]), front)[0] == pytest.approx(0.05)


def test_part_distance_is_the_largest_relative_difference():
    a = np.array([0.10, 0.03, 1.0e9])
    assert part_distance(a, a) == 0
    assert part_distance(a, np.array([0.10, 0.03, 1.2e9])) == pytest.approx(0.2 / 1.1)
    assert part_distance(a, np.array([0.12, 0.03, 1.0e9])) == pytest.approx(0.02 / 0.11)


def test_one_morphology_front_takes_distinct_parts_from_near_it():
    # rows 0-3: the front, one part at four amplitudes; rows 4-6: near-front designs
    parts = np.array([[0.15, 0.05, 1.5e9]] * 4 + [[0.12, 0.04, 1.5e9], [0.15, 0.05, 0.8e9], [0.149, 0.05, 1.5e9]])
    obj = np.array([[0.058, 0.22], [0.056, 0.23], [0.054, 0.24], [0.052, 0.25],
                    [0.055, 0.235], [0.053, 0.245], [0.057, 0.225]])
    dist = np.array([0, 0, 0, 0, 0.02, 0.03, 0.01])
    picked = choose_distinct(parts, obj, dist, 4, 0.10)
    assert picked[0] == 0 and sorted(picked) == [0, 4, 5]  # row 6 is the same part as row 0
    for i in picked:
        for j in picked:
            assert i == j or part_distance(parts[i], parts[j]) >= 0.10


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("sel") / "study"
    run_study(out, population=20, generations=8, replicates=1, seed=2, workers=1, evaluate=zdt1, progress=False)
    return out


def test_select_writes_named_designs_of_or_near_the_front(study):
    front = combined_front(study)
    sols, path, report = select_solutions(study, count=4, calibration=False)
    assert path == study / "solutions.toml" and path.is_file()
    back = load_solutions(path)
    assert back.names() == ["Fin1", "Fin2", "Fin3", "Fin4"] and report["named"] == 4
    c, every = front.columns, front.feasible_all
    all_genes = np.column_stack([every[g] for g in GENE_NAMES])
    for s in back.solutions:
        on_front = np.flatnonzero(np.all(front.genes == s.design.to_genes(), axis=1))
        assert (len(on_front) > 0) == (s.predicted["front_distance"] == 0)
        src, i = (c, int(on_front[0])) if len(on_front) else (
            every, int(np.flatnonzero(np.all(all_genes == s.design.to_genes(), axis=1))[0]))
        for name in PREDICTED:
            if np.isfinite(src[name][i]):
                assert s.predicted[name] == src[name][i]
        assert s.predicted["front_distance"] <= report["tolerance"]
    speeds = [s.predicted["speed_m_s"] for s in back.solutions]
    assert speeds[0] == c["speed_m_s"].max() and speeds == sorted(speeds, reverse=True)
    # the study, relative to the solutions file (here its own folder): no local absolute path (issue 21)
    assert tomllib.loads(path.read_text())["source"] == "."


def test_min_speed_and_out(study, tmp_path):
    front = combined_front(study)
    floor = float(np.median(front.columns["speed_m_s"]))
    sols, path, _ = select_solutions(study, count=2, min_speed_m_s=floor, out=tmp_path / "fast.toml", calibration=False)
    assert path == tmp_path / "fast.toml"
    assert all(s.predicted["speed_m_s"] >= floor for s in load_solutions(path).solutions)
    assert "at speeds >= " in path.read_text()


def test_bad_counts_are_clear_errors_and_write_nothing(study, tmp_path):
    with pytest.raises(InputError, match="count must be >= 1"):
        select_solutions(study, count=0, out=tmp_path / "a.toml")
    top = float(combined_front(study).columns["speed_m_s"].max())
    with pytest.raises(StudyError, match="has no design at >= "):
        select_solutions(study, count=2, min_speed_m_s=top * 1.01, out=tmp_path / "b.toml")
    assert not list(tmp_path.iterdir())


def test_designs_on_one_printable_core_are_one_part():
    from fin_designer.optimize.problem import ProblemSpec
    from fin_designer.optimize.select import printed_modulus

    spec = ProblemSpec(damping_table=((0.1022e9, 0.032), (0.1519e9, 0.0315), (0.2157e9, 0.031)))
    E = np.array([0.132e9, 0.150e9, 0.184e9, 0.11e9])
    np.testing.assert_array_equal(printed_modulus(E, spec), [0.1519e9, 0.1519e9, 0.2157e9, 0.1022e9])
    # 0.132 and 0.150 GPa differ by 13 % as genes, but print on the same 16-layer core
    a, b = np.array([0.15, 0.05, 0.132e9]), np.array([0.15, 0.05, 0.150e9])
    assert part_distance(a, b) > 0.10
    pa, pb = (np.array([0.15, 0.05, printed_modulus(np.array([x[2]]), spec)[0]]) for x in (a, b))
    assert part_distance(pa, pb) == 0
    np.testing.assert_array_equal(printed_modulus(E, ProblemSpec()), E)  # no cores known: the gene


def test_a_continuous_study_names_printed_parts_with_their_own_prediction(study, tmp_path):
    """With a calibration, each named fin of a continuous-E study is its printed part: an allowed
    core's E and damping, predicted by simulating that part (here zdt1, a function of the genes)."""
    from fin_designer.calibration import load_calibration
    from fin_designer.optimize.testproblems import zdt1 as evaluate

    cal = load_calibration()
    cores = {c.modulus_achieved_Pa: c for c in cal.allowed_cores()}
    sols, path, report = select_solutions(study, count=4, out=tmp_path / "p.toml", calibration=cal)
    assert "printed parts" in report["prediction"]
    for s in load_solutions(path).solutions:
        core = cores[s.design.modulus_Pa]  # exactly an allowed core's modulus
        assert s.part.core_layers == core.layers
        assert s.design.damping_ratio == pytest.approx(float(cal.damping_ratio_at(core.t_inner_m)), rel=1e-15)
        again = evaluate(s.design.to_genes()[None, :])
        assert s.predicted["speed_m_s"] == again["speed_m_s"][0]  # the prediction is the printed part's
        assert s.part.designed_modulus_Pa is not None


def test_fins_whose_printed_parts_swim_alike_count_as_one():
    parts = np.array([[0.15, 0.05, 1.5e9], [0.12, 0.04, 1.0e9], [0.10, 0.03, 0.5e9]])
    obj = np.array([[0.058, 0.22], [0.0575, 0.221], [0.05, 0.25]])  # row 1 within 2 % of row 0
    assert choose_distinct(parts, obj, np.zeros(3), 3, 0.10) == [0, 2, 1]
    assert sorted(choose_distinct(parts, obj, np.zeros(3), 3, 0.10, perf_separation=0.02)) == [0, 2]
    # an unusable first row (its printed part is infeasible) is never named
    assert 0 not in choose_distinct(parts, obj, np.zeros(3), 3, 0.10, 0.02, usable=[False, True, True])


def test_cli_percent_flags_are_checked_in_percent_and_min_speed_0_gets_no_lower_it(study, run_cli, tmp_path):
    """Issue 21 item 10: `--separation 1000` is refused in the flag's unit (percent), and a study
    with nothing feasible is not told to lower a --min-speed that is already 0."""
    code, _, err = run_cli("select", study, "--separation", "1000", "--out", tmp_path / "x.toml")
    assert code != 0 and "--separation 1000 is a percentage and must be below 200" in err and "10.0" not in err
    code, _, err = run_cli("select", study, "--tolerance", "150", "--out", tmp_path / "x.toml")
    assert code != 0 and "--tolerance 150 is a percentage and must be below 100" in err
    assert not (tmp_path / "x.toml").exists()
    # within the flag's range (at most 10,000 cm/s, the store's plausible speed) but above every design
    code, _, err = run_cli("select", study, "--min-speed", "5000", "--out", tmp_path / "x.toml")
    assert code != 0 and "lower --min-speed" in err
    with pytest.raises(StudyError) as info:
        from unittest import mock

        empty = {k: v[:0] for k, v in combined_front(study).columns.items()}
        with mock.patch("fin_designer.optimize.select.combined_front") as cf:
            cf.return_value = mock.Mock(columns=empty, feasible_all=empty, __len__=lambda self: 0)
            select_solutions(study, count=2, min_speed_m_s=None, out=tmp_path / "x.toml")
    assert "lower --min-speed" not in str(info.value) and "nothing in the study is feasible" in str(info.value)


def test_a_select_that_names_no_fin_is_one_line_and_writes_nothing(run_cli, tmp_path):
    """When every candidate fails the robustness rule, select says so and how to get fins, exits
    non-zero and writes no (empty) solutions file; it used to write one and then crash."""
    out = tmp_path / "swim"
    run_study(out, population=8, generations=2, replicates=1, seed=3, workers=1, progress=False)
    # a 0 % allowed drop: a 10th percentile at or above the prediction itself, which tolerance
    # samples of a printed part never reach
    code, stdout, err = run_cli("select", out, "--robust-speed-drop", "0", "--robust-samples", "20",
                                "--no-calibration")
    assert code == 1 and "Traceback" not in err
    assert "select named no fin" in err and "failed the robustness rule" in err and "--robust-speed-drop" in err
    assert not (out / "solutions.toml").exists()
