"""Graded studies (optimize --stiffness graded): root and tip cores, every segment on the straight
line between them, stored per segment, resumed exactly, run alike on every executor, read back by
front and select."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from fin_designer.design import FinDesign
from fin_designer.genome import DAMPING, MODULUS, Layout


def segment_values(genes, n):
    layout = Layout(n)
    return layout.segment_values(genes, MODULUS), layout.segment_values(genes, DAMPING)
from fin_designer.errors import InputError, StudyError
from fin_designer.optimize.problem import CoreRounding, FinProblem, ProblemSpec
from fin_designer.optimize.runner import run_study
from fin_designer.optimize.store import GRADED_SCHEMA, StudyStore
from fin_designer.optimize.testproblems import zdt1

CORES = tuple((n, 0.1e9 * (1.2 ** (n - 14)), 0.035 - 0.0002 * n) for n in range(14, 25))  # 11 cores
N = 5
SMALL = dict(population=16, generations=6, replicates=2, seed=5, progress=False, cores=CORES, stiffness="graded")


def spec(**kw):
    return ProblemSpec.with_modulus_bounds(cores=CORES, graded_segments=N, **kw)


def stored(study_dir):
    store = StudyStore.open(study_dir)
    try:
        pops = [store.population(r) for r in range(2)]
        return store.individuals(), store.meta(), pops
    finally:
        store.close()


def test_each_segment_takes_the_core_on_the_line_from_root_to_tip():
    s = spec()
    assert s.stiffness.n_var == 7 and s.stiffness.layout.width == Layout(N).width == 14
    xl, xu = s.stiffness.variable_bounds(s.lower, s.upper)
    assert (xl[6], xu[6]) == (-(len(CORES) - 1) - 0.5, len(CORES) - 1 + 0.5)  # the root-to-tip step
    X = np.tile([0.2, 1.0, 0.1, 0.03, 0.0, 0.03, 0.0], (3, 1))
    X[:, 4], X[:, 6] = [0, 10, 3], [10, -10, 0]  # soft root to stiff tip, the reverse, uniform
    genes = s.stiffness.to_genes(X)
    E, Z = segment_values(genes, N)
    layers = s.stiffness.layers(genes)
    # index k_i = round(k_root + (k_tip - k_root) (i - 1) / (N - 1)), half up: 0, 2.5 -> 3, 5, 7.5 -> 8, 10
    np.testing.assert_array_equal(layers[0], [14, 17, 19, 22, 24])
    np.testing.assert_array_equal(layers[1], [24, 22, 19, 17, 14])  # 7.5 -> 8, 2.5 -> 3 (half up)
    np.testing.assert_array_equal(layers[2], [17] * N)
    by_layers = {n: (e, z) for n, e, z in CORES}
    for row_layers, row_E, row_Z in zip(layers, E, Z):
        for n, e, z in zip(row_layers, row_E, row_Z):
            assert (e, z) == by_layers[n]  # exactly the core's calibrated E and zeta
    # root = tip is the uniform fin: every segment equal, segment 1 in the classic columns
    uniform = FinDesign.from_genes(genes[2], Layout(N))
    assert uniform.segment_moduli_Pa == (uniform.modulus_Pa,) * N
    np.testing.assert_array_equal(s.stiffness.to_variables(genes), CoreRounding()._do(FinProblem(s, None), X))  # exact inverse


def test_rounding_makes_both_core_variables_whole_and_the_inverse_exact():
    s = spec()
    xl, xu = s.stiffness.variable_bounds(s.lower, s.upper)
    x = np.random.default_rng(0).uniform(xl, xu, size=(5000, 7))
    r = CoreRounding()._do(FinProblem(s, None), x)
    n = len(CORES)
    assert set(r[:, 4]) == set(range(n))
    assert np.all(r[:, 6] == np.round(r[:, 6])) and set(r[:, 6]) == set(range(-(n - 1), n))
    tip = r[:, 4] + r[:, 6]
    assert set(tip) == set(range(n))  # the step is clipped to a tip core that exists
    np.testing.assert_array_equal(s.stiffness.to_variables(s.stiffness.to_genes(r)), r)


def test_a_mutation_of_the_root_alone_keeps_a_fin_uniform():
    """The search coordinates are root and step: a uniform fin (step 0) whose root alone changes is
    still uniform, so the uniform fins stay within the operators' reach."""
    s = spec()
    X = np.array([[0.2, 1.0, 0.1, 0.03, 3.0, 0.03, 0.0]])
    for root in (0.0, 4.2, 9.7):
        X[0, 4] = root
        layers = s.stiffness.layers(s.stiffness.to_genes(CoreRounding()._do(FinProblem(s, None), X)))[0]
        assert len(set(layers)) == 1


def test_graded_needs_printable_cores_and_a_segment_count():
    with pytest.raises(InputError, match="needs a calibration"):
        ProblemSpec(graded_segments=N)
    with pytest.raises(InputError, match="graded_segments"):
        ProblemSpec.with_modulus_bounds(cores=CORES, graded_segments=1)


def test_graded_study_stores_every_segment_and_resumes_exactly(in_tmp_root):
    run_study(in_tmp_root / "long", workers=1, evaluate=zdt1, **SMALL)
    run_study(in_tmp_root / "ext", workers=1, evaluate=zdt1, **dict(SMALL, generations=3))
    run_study(in_tmp_root / "ext", resume=True, generations=6, workers=1, evaluate=zdt1, progress=False)
    a, meta, pops_a = stored(in_tmp_root / "long")
    b, _, pops_b = stored(in_tmp_root / "ext")
    assert meta["schema"] == GRADED_SCHEMA and meta["settings"]["problem"]["graded_segments"] == N
    names = Layout(N).extra_names
    for key in ("generation", "modulus_Pa", *names, "core_layers", *(f"core_layers_{i}" for i in range(2, N + 1)),
                "f1", "f2", "cv"):
        np.testing.assert_array_equal(a[key], b[key])
    for pa, pb in zip(pops_a, pops_b):
        assert pa["X"].shape[1] == Layout(N).width
        np.testing.assert_array_equal(pa["X"], pb["X"])
    layers = np.column_stack([a["core_layers"]] + [a[f"core_layers_{i}"] for i in range(2, N + 1)])
    line = layers[:, 0:1] + (layers[:, -1:] - layers[:, 0:1]) * np.arange(N) / (N - 1)
    assert np.all(np.abs(layers - line) <= 0.5 + 1e-9)  # every segment on the root-tip line (cores 1 layer apart)
    assert np.mean(layers[:, 0] != layers[:, -1]) > 0.5  # the search does grade
    with pytest.raises(StudyError, match="stiffness = graded"):
        run_study(in_tmp_root / "ext", resume=True, workers=1, evaluate=zdt1, progress=False, stiffness="uniform")


# Bit for bit: both sides computed in this test, on this machine (legitimate; never against another machine's numbers)
def test_graded_study_is_identical_in_process_in_a_pool_and_on_dask(in_tmp_root, dask_client):
    run_study(in_tmp_root / "serial", workers=1, evaluate=zdt1, **SMALL)
    run_study(in_tmp_root / "pool", workers=2, evaluate=zdt1, **SMALL)
    run_study(in_tmp_root / "dask", scheduler=dask_client, evaluate=zdt1, **SMALL)
    ref, _, _ = stored(in_tmp_root / "serial")
    for other in ("pool", "dask"):
        got, _, _ = stored(in_tmp_root / other)
        for key in ("modulus_Pa", "modulus_5_Pa", "core_layers_5", "f1", "f2"):
            np.testing.assert_array_equal(ref[key], got[key])


def test_front_and_select_carry_the_segments(in_tmp_root):
    from fin_designer.optimize.front import write_front_outputs
    from fin_designer.optimize.select import select_solutions
    from fin_designer.optimize.solutions import load_solutions

    run_study(in_tmp_root / "s", workers=1, evaluate=zdt1, **SMALL)
    front, stats, written = write_front_outputs(in_tmp_root / "s", in_tmp_root / "figs")
    assert "gradient" in written and written["gradient"].stat().st_size > 0
    with open(written["front_csv"], newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and all(f"core_layers_{N}" in r and "modulus_5_Pa" in r for r in rows)
    g = stats["stiffness"]["gradient"]
    assert g["segments"] == N
    assert g["share_stiffer_root"] + g["share_uniform"] + g["share_stiffer_tip"] == pytest.approx(1.0)
    root = np.array([int(r["core_layers"]) for r in rows])
    tip = np.array([int(r[f"core_layers_{N}"]) for r in rows])
    assert g["share_stiffer_root"] == pytest.approx(np.mean(root > tip))
    sols, path, _ = select_solutions(in_tmp_root / "s", count=2, min_speed_m_s=None, robust=False, record_as=None)
    assert sols.solutions
    back = load_solutions(path)
    for s, r in zip(sols.solutions, back.solutions):
        assert r.design.graded and r.design == s.design
        layers = s.part.segment_core_layers
        assert len(layers) == N and layers[0] == s.part.core_layers
        E, _ = segment_values(s.design.to_genes(), N)
        by_layers = {n: e for n, e, _ in CORES}
        assert list(E[0]) == [by_layers[n] for n in layers]


def test_graded_polish_swims_every_root_tip_pair_of_each_design():
    """scripts/graded_polish.py builds, for each design, every (root, tip) core pair, each segment
    on the line between them (a wrong coordinate for pymoo's seventh variable would not)."""
    from tests.conftest import load_script

    mod = load_script("scripts/graded_polish.py")
    s = spec()
    genes6 = np.array([[0.2, 1.0, 0.1, 0.03, CORES[3][1], CORES[3][2]], [0.3, 2.0, 0.12, 0.04, CORES[0][1], CORES[0][2]]])
    genes, pairs = mod.graded_variants(genes6, s)
    n = len(CORES)
    assert genes.shape == (2 * n * n, Layout(N).width)
    layers = s.stiffness.layers(genes)
    lay = np.array([c[0] for c in CORES])
    np.testing.assert_array_equal(layers[:, 0], lay[pairs[:, 0]])
    np.testing.assert_array_equal(layers[:, -1], lay[pairs[:, 1]])
    assert {tuple(p) for p in pairs[:n * n]} == {(a, b) for a in range(n) for b in range(n)}
    np.testing.assert_array_equal(genes[:n * n, :4], np.repeat(genes6[:1, :4], n * n, axis=0))
