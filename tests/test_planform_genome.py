"""Issue 27, genome: the planform's per-segment heights as one gene family on the genome layout."""

import json
import subprocess
import sys

import numpy as np
import pytest

from fin_designer.design import FinDesign, stack_genes
from fin_designer.errors import InputError
from fin_designer.genome import CORE_FAMILIES, HEIGHT, Layout

BASE = (0.3, 1.5, 0.12, 0.03, 0.5e9, 0.05)
HEIGHTS = (0.03, 0.032, 0.034, 0.036, 0.038)


def _planform(heights=HEIGHTS, **extra):
    return FinDesign(*BASE[:3], heights[0], *BASE[4:], per_segment={"height_m": heights, **extra})


def test_layout_round_trip_genes_design_columns():
    d = _planform()
    assert d.layout == Layout(5, (HEIGHT,)) and d.segment_heights_m == HEIGHTS
    assert d.gene_names[6:] == ("height_2_m", "height_3_m", "height_4_m", "height_5_m")
    assert FinDesign.from_genes(d.to_genes(), d.layout) == d
    assert FinDesign.from_dict(d.as_dict()) == d          # the CSV / store columns name the layout
    assert Layout.of_table(d.as_dict()) == d.layout
    assert Layout.of_row(d.layout.width, 5) == d.layout   # a row's width on a known fin names its layout
    assert list(d.display())[6:] == ["height_2_cm", "height_3_cm", "height_4_cm", "height_5_cm"]
    assert dict(d.per_segment).get("height_m") == HEIGHTS
    graded = _planform(modulus_Pa=(0.5e9,) * 5, damping_ratio=(0.05,) * 5)
    assert graded.layout.families == CORE_FAMILIES + (HEIGHT,)
    assert FinDesign.from_dict(graded.as_dict()) == graded
    with pytest.raises(InputError, match="segment 1"):
        FinDesign(*BASE, per_segment={"height_m": (0.04,) + HEIGHTS[1:]})
    with pytest.raises(InputError, match="cannot vary"):
        FinDesign(*BASE, per_segment={"length_m": (0.1, 0.1)})



def test_a_tables_gene_columns_are_checked_in_one_place():
    """Layout.of_names: which layout a set of column names is (SI or display columns), and one line
    naming what is missing or wrong, ending with the caller's fix."""
    d = _planform()
    assert Layout.of_names(d.as_dict()) == d.layout == Layout.of_names(d.display(), display=True)
    assert Layout.of_names(["label", *FinDesign(*BASE).as_dict()]) == Layout()
    with pytest.raises(InputError, match=r"^missing column\(s\) height_4_m of a fin of 5 segments \(.*\); add it$"):
        Layout.of_names([c for c in d.as_dict() if c != "height_4_m"], "add it")
    with pytest.raises(InputError, match=r"^missing column\(s\) height_4_cm of a fin of 5 segments"):
        Layout.of_names([c for c in d.display() if c != "height_4_cm"], display=True)
    with pytest.raises(InputError, match=r"is 'length_mm' a misspelling of length_m\?"):
        Layout.of_names(["length_mm" if c == "length_m" else c for c in d.as_dict()])
    with pytest.raises(InputError, match=r"column height_51_m names segment 51: segments 2-50"):
        Layout.of_names([*d.as_dict(), "height_51_m"])
    graded = [c for c in Layout(5).names if c != "damping_ratio_5"]
    with pytest.raises(InputError, match=r"did you mean a fin of 4 segments, without modulus_5_Pa\?"):
        Layout.of_names(graded)

def test_equal_heights_swim_bitwise_like_the_rectangle():
    from fin_designer.simulate import swim, swim_batch

    rect = FinDesign(*BASE)
    flat = _planform(heights=(BASE[3],) * 5)
    rows = stack_genes([rect, flat, _planform()])
    assert rows.shape == (3, 10)
    b = swim_batch(rows)
    one = swim_batch(np.array([BASE]))
    for k in ("speed_m_s", "power_W", "efficiency"):
        assert getattr(b, k)[0] == getattr(b, k)[1] == getattr(one, k)[0]
    assert swim(flat).speed_m_s == swim(rect).speed_m_s
    explicit = swim_batch(np.array([BASE]), heights_m=np.array([HEIGHTS]))
    assert b.speed_m_s[2] == explicit.speed_m_s[0] != b.speed_m_s[0]
    assert swim(_planform()).speed_m_s == explicit.speed_m_s[0]
    assert swim(_planform(), series=True).speed_m_s == pytest.approx(explicit.speed_m_s[0], rel=1e-12)  # scalar kernel


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "fin_designer", *args], capture_output=True, text=True)


def test_simulate_segment_height_equals_swim_batch_heights():
    from fin_designer.simulate import swim_batch

    out = _cli("simulate", "--amplitude", "0.3", "--frequency", "1.5", "--length", "12", "--modulus", "0.5",
               "--damping", "0.05", "--segment-height", ",".join(f"{h * 100:g}" for h in HEIGHTS), "--json")
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    cm = np.array([[float(f"{h * 100:g}") / 100 for h in HEIGHTS]])
    want = swim_batch(np.array([BASE]), heights_m=cm)
    assert got["speed_m_s"] == pytest.approx(float(want.speed_m_s[0]), rel=1e-14)
    assert got["power_W"] == pytest.approx(float(want.power_W[0]), rel=1e-14)
    bad = _cli("simulate", "--amplitude", "0.3", "--frequency", "1.5", "--length", "12", "--modulus", "0.5",
               "--damping", "0.05", "--segment-height", "3,3")
    assert bad.returncode != 0 and "--segment-height has 2 values" in bad.stderr and "Traceback" not in bad.stderr


def test_reference_path_takes_the_heights():
    from fin_designer.simulate import SwimSettings, swim

    s = SwimSettings(duration_s=1.0, window_s=0.5)
    fast, ref = (swim(_planform(), settings=s, method=m) for m in ("fast", "reference"))
    rect = swim(FinDesign(*BASE), settings=s, method="reference")
    assert ref.speed_m_s == pytest.approx(fast.speed_m_s, rel=2e-2)
    assert ref.speed_m_s != rect.speed_m_s


def test_slender_rule_uses_the_largest_height():
    from fin_designer.checks import slender_problem

    d = _planform(heights=(0.03, 0.03, 0.03, 0.03, 0.045))
    assert "13.5 cm" in slender_problem(d.to_genes(), d.layout)
    assert slender_problem(FinDesign(*BASE).to_genes()) is None


CORES = tuple((n, 0.1e9 * (1.2 ** (n - 14)), 0.035 - 0.0002 * n) for n in range(14, 25))
TINY = dict(population=8, replicates=1, seed=7, progress=False, workers=1, planform="taper")


def _stored(study_dir):
    from fin_designer.optimize.store import StudyStore

    store = StudyStore.open(study_dir)
    try:
        return store.individuals(), store.meta(), store.population(0)
    finally:
        store.close()


def test_taper_strategy_maps_variables_and_genes_both_ways_exactly():
    from fin_designer.optimize.problem import ProblemSpec

    for kw in ({}, {"cores": CORES}, {"cores": CORES, "graded_segments": 5}):
        s = ProblemSpec.with_modulus_bounds(planform_segments=5, **kw).stiffness
        assert s.layout.varies(HEIGHT) and s.n_var == s.inner.n_var + 1
        spec = ProblemSpec.with_modulus_bounds(**kw)
        xl, xu = s.variable_bounds(spec.lower, spec.upper)
        rng = np.random.default_rng(1)
        X = s.repair(xl + (xu - xl) * rng.random((6, len(xl))))
        genes = s.to_genes(X)
        d = s.layout.segment_values(genes, HEIGHT)
        assert np.array_equal(d[:, 0], genes[:, 3]) and np.array_equal(d[:, -1], X[:, -1])
        assert np.all(np.diff(np.sign(np.diff(d, axis=1)), axis=1) == 0)  # a straight span: monotone
        np.testing.assert_array_equal(s.to_genes(s.to_variables(genes)), genes)
        X[:, -1] = X[:, 3]  # tip = root: the rectangle, bitwise
        assert np.all(s.layout.segment_values(s.to_genes(X), HEIGHT) == s.to_genes(X)[:, 3:4])


def test_taper_study_resumes_exactly_and_front_and_select_read_it(in_tmp_root):
    from fin_designer.optimize.front import write_front_outputs
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.select import select_solutions
    from fin_designer.optimize.solutions import load_solutions
    from fin_designer.stiffness import PLANFORM_STUDY_SCHEMA

    kw = dict(TINY, cores=CORES, stiffness="graded")
    run_study(in_tmp_root / "straight", generations=2, **kw)
    run_study(in_tmp_root / "resumed", generations=1, **kw)
    run_study(in_tmp_root / "resumed", resume=True, generations=2, workers=1, progress=False)
    a, meta, pop_a = _stored(in_tmp_root / "straight")
    b, _, pop_b = _stored(in_tmp_root / "resumed")
    assert meta["schema"] == PLANFORM_STUDY_SCHEMA and meta["settings"]["problem"]["planform_segments"] == 5
    for key in ("generation", "height_m", "height_5_m", "modulus_5_Pa", "core_layers_5", "f1", "f2", "cv"):
        np.testing.assert_array_equal(a[key], b[key])
    np.testing.assert_array_equal(pop_a["X"], pop_b["X"])
    assert np.any(a["height_5_m"] != a["height_m"])  # the search does taper
    with pytest.raises(Exception, match="planform = taper"):
        run_study(in_tmp_root / "resumed", resume=True, workers=1, progress=False, planform="rectangle")
    front, stats, written = write_front_outputs(in_tmp_root / "straight", in_tmp_root / "figs")
    assert written["fig10"].stat().st_size > 0 and written["gradient"].stat().st_size > 0
    assert "height_5_m" in written["front_csv"].read_text().splitlines()[0].split(",")
    assert stats["stiffness"]["planform"]["segments"] == 5
    from fin_designer.optimize.compare import compare_and_draw
    from fin_designer.optimize.study_files import read_front_csv

    columns, _ = read_front_csv(written["front_csv"])
    np.testing.assert_array_equal(columns["height_5_m"], front.columns["height_5_m"])
    summary = compare_and_draw(in_tmp_root / "straight", in_tmp_root / "straight")
    first = summary["studies"][0]
    assert first["stiffness"] == "graded" and first["planform_kind"] == "taper" and first["planform"]["segments"] == 5
    assert first["gradient"] is not None  # a graded taper compares its gradient too
    sols, path, _ = select_solutions(in_tmp_root / "straight", count=2, min_speed_m_s=None, robust=False,
                                     record_as=None)
    back = load_solutions(path)
    assert sols.solutions and [s.design for s in back.solutions] == [s.design for s in sols.solutions]
    assert all(s.design.segment_heights_m is not None for s in back.solutions)


def test_a_rectangle_study_keeps_its_settings_and_schema():
    from fin_designer.optimize.problem import ProblemSpec
    from fin_designer.stiffness import STUDY_SCHEMA, stored_layout, strategy_class

    d = ProblemSpec.with_modulus_bounds(cores=CORES).as_dict()
    assert "planform" not in d and "planform_segments" not in d
    assert stored_layout(d) == Layout() and strategy_class(Layout()).schema == STUDY_SCHEMA
    assert ProblemSpec.from_dict(d) == ProblemSpec.with_modulus_bounds(cores=CORES)


# Bit for bit: both sides computed in this test, on this machine
def test_taper_study_is_identical_in_process_and_on_dask(in_tmp_root, dask_client):
    from fin_designer.optimize.runner import run_study

    run_study(in_tmp_root / "serial", generations=2, **TINY)
    run_study(in_tmp_root / "dask", generations=2, **dict(TINY, workers=None), scheduler=dask_client)
    a, _, _ = _stored(in_tmp_root / "serial")
    b, _, _ = _stored(in_tmp_root / "dask")
    for key in ("height_m", "height_5_m", "modulus_Pa", "f1", "f2"):
        np.testing.assert_array_equal(a[key], b[key])
