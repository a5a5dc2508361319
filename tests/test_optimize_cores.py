"""Printable-cores studies: every evaluated design is at one allowed core's E and damping, the core
index is a whole number after every operator, the store keeps the layer count, and a resume is exact."""

from __future__ import annotations

import numpy as np
import pytest

from fin_designer.design import gene_index
from fin_designer.errors import StudyError
from fin_designer.optimize.problem import CoreRounding, FinProblem, ProblemSpec
from fin_designer.optimize.runner import run_study
from fin_designer.optimize.store import SCHEMA, StudyStore
from fin_designer.optimize.testproblems import zdt1

CORES = ((14, 0.102e9, 0.0324), (16, 0.152e9, 0.0316), (18, 0.216e9, 0.0311), (20, 0.295e9, 0.0307))
SMALL = dict(population=16, generations=6, replicates=2, seed=11, progress=False)
_E, _Z = gene_index("modulus_Pa"), gene_index("damping_ratio")


def stored(study_dir):
    store = StudyStore.open(study_dir)
    try:
        return store.individuals(), store.meta()
    finally:
        store.close()


def test_every_evaluated_design_is_an_allowed_core_with_its_damping_and_layers(in_tmp_root):
    run_study(in_tmp_root / "c", workers=1, evaluate=zdt1, cores=CORES, **SMALL)
    every, meta = stored(in_tmp_root / "c")
    by_E = {e: (n, z) for n, e, z in CORES}
    assert meta["schema"] == SCHEMA and meta["settings"]["problem"]["cores"] == [
        {"layers": n, "modulus_Pa": e, "damping_ratio": z} for n, e, z in CORES]
    for E, zeta, layers in zip(every["modulus_Pa"], every["damping_ratio"], every["core_layers"]):
        assert E in by_E, E  # exactly a core's calibrated modulus, not near it
        assert (layers, zeta) == by_E[E]
    # the search reaches more than one core, and the end cores as often as SBX/PM take it there
    assert len(set(every["core_layers"])) >= 3


def test_core_index_is_rounded_and_uniform_over_the_cores_at_sampling():
    spec = ProblemSpec.with_modulus_bounds(cores=CORES)
    xl, xu = spec.stiffness.variable_bounds(spec.lower, spec.upper)
    assert (xl[_E], xu[_E]) == (-0.5, len(CORES) - 0.5)
    x = np.random.default_rng(0).uniform(xl, xu, size=(40000, 6))
    rounded = CoreRounding()._do(FinProblem(spec, None), x)
    k = rounded[:, _E]
    assert np.all(k == np.round(k)) and set(k) == set(range(len(CORES)))
    share = np.bincount(k.astype(int)) / len(k)
    np.testing.assert_allclose(share, 1 / len(CORES), atol=0.01)  # each core an equal share
    genes = spec.stiffness.to_genes(rounded)
    np.testing.assert_array_equal(spec.stiffness.to_variables(genes)[:, _E], k)  # exact inverse
    np.testing.assert_array_equal(spec.stiffness.layers(genes)[:, 0], np.array([c[0] for c in CORES])[k.astype(int)])


def test_rounding_is_a_no_op_without_cores():
    spec = ProblemSpec()
    x = np.random.default_rng(1).uniform(spec.lower, spec.upper, size=(50, 6))
    np.testing.assert_array_equal(CoreRounding()._do(FinProblem(spec, None), x), x)
    np.testing.assert_array_equal(spec.stiffness.to_genes(x), x)


# Bit for bit: both sides computed in this test, on this machine (legitimate; never against another machine's numbers)
def test_cores_study_resumes_exactly_and_refuses_other_cores(in_tmp_root):
    run_study(in_tmp_root / "long", workers=1, evaluate=zdt1, cores=CORES, **SMALL)
    run_study(in_tmp_root / "ext", workers=1, evaluate=zdt1, cores=CORES, **dict(SMALL, generations=3))
    run_study(in_tmp_root / "ext", resume=True, generations=6, workers=1, evaluate=zdt1, progress=False)
    a, _ = stored(in_tmp_root / "long")
    b, _ = stored(in_tmp_root / "ext")
    for key in ("generation", "modulus_Pa", "damping_ratio", "core_layers", "amplitude_rad", "f1", "f2", "cv"):
        np.testing.assert_array_equal(a[key], b[key])
    with pytest.raises(StudyError, match="printable cores"):
        run_study(in_tmp_root / "ext", resume=True, workers=1, evaluate=zdt1, progress=False, cores=CORES[:3])


def test_a_study_resumes_with_the_same_calibration_computed_on_another_machine(in_tmp_root):
    """The same calibration file on another machine gives the cores' E and zeta an ulp or so apart
    (its libm): the study resumes, with its stored cores, exactly; a core 1e-6 off is another
    calibration and is refused."""
    ulps = tuple((n, e * (1 + 1e-15), z * (1 - 2e-16)) for n, e, z in CORES)
    assert ulps != CORES
    run_study(in_tmp_root / "long", workers=1, evaluate=zdt1, cores=CORES, **SMALL)
    run_study(in_tmp_root / "ext", workers=1, evaluate=zdt1, cores=CORES, **dict(SMALL, generations=3))
    run_study(in_tmp_root / "ext", resume=True, generations=6, workers=1, evaluate=zdt1, progress=False, cores=ulps)
    a, _ = stored(in_tmp_root / "long")
    b, meta = stored(in_tmp_root / "ext")
    for key in ("generation", "modulus_Pa", "damping_ratio", "f1", "f2"):  # same machine: bit for bit
        np.testing.assert_array_equal(a[key], b[key])
    assert meta["settings"]["problem"]["cores"][0]["modulus_Pa"] == CORES[0][1]  # the stored cores kept
    off = tuple((n, e * (1 + 1e-6), z) for n, e, z in CORES)
    with pytest.raises(StudyError, match="printable cores"):
        run_study(in_tmp_root / "ext", resume=True, generations=7, workers=1, evaluate=zdt1, progress=False, cores=off)


def test_without_calibration_damping_the_cores_keep_the_damping_gene(in_tmp_root):
    bare = tuple((n, e, None) for n, e, _ in CORES)
    run_study(in_tmp_root / "b", workers=1, evaluate=zdt1, cores=bare, damping_bounds=(0.015, 0.06), **SMALL)
    every, _ = stored(in_tmp_root / "b")
    assert set(every["modulus_Pa"]) <= {e for _, e, _ in CORES}
    assert len(set(every["damping_ratio"])) > 10  # searched, not derived
    assert np.all((every["damping_ratio"] >= 0.015) & (every["damping_ratio"] <= 0.06))


def test_a_continuous_study_has_no_core_layers(in_tmp_root):
    run_study(in_tmp_root / "e", workers=1, evaluate=zdt1, **SMALL)
    every, meta = stored(in_tmp_root / "e")
    assert np.all(np.isnan(every["core_layers"])) and "cores" not in meta["settings"]["problem"]
    assert len(set(every["modulus_Pa"])) > 50


def test_a_study_at_schema_3_reads_and_resumes_as_the_continuous_study_it_was(in_tmp_root):
    import json
    import sqlite3

    table = ((0.2e9, 0.12), (0.8e9, 0.08), (1.4e9, 0.05))  # the damping table of the studies before cores
    kw = dict(population=12, replicates=1, seed=5, workers=1, evaluate=zdt1, damping_table=table, progress=False)
    run_study(in_tmp_root / "old", generations=2, **kw)
    run_study(in_tmp_root / "new", generations=2, **kw)
    conn = sqlite3.connect(in_tmp_root / "old" / "study.sqlite")
    with conn:  # the layout @3 wrote: no core_layers column
        conn.execute("ALTER TABLE individuals DROP COLUMN core_layers")
        conn.execute("UPDATE meta SET value = ? WHERE key = 'schema'", (json.dumps("fin-designer/study@3"),))
    conn.close()
    for d in ("old", "new"):
        run_study(in_tmp_root / d, generations=4, resume=True, workers=1, evaluate=zdt1, progress=False)
    a, meta = stored(in_tmp_root / "old")
    b, _ = stored(in_tmp_root / "new")
    assert meta["schema"] == "fin-designer/study@3" and np.all(np.isnan(a["core_layers"]))
    for key in ("modulus_Pa", "damping_ratio", "f1", "f2", "cv"):
        np.testing.assert_array_equal(a[key], b[key])
