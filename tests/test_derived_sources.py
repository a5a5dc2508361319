"""Issue 20 item 2: derived files are checked against their sources, and say so in one line.

A calibration against the load-cell CSV it records (sha256), a solutions file against the study it
names (each fin's genes a row of the study's individuals table). Both warn, never refuse: the
derived file is self-contained; the user must know that the two no longer agree."""

from __future__ import annotations

import warnings

import pytest

from fin_designer.calibration import load_calibration
from fin_designer.errors import StaleSourceWarning
from fin_designer.optimize.solutions import NamedSolution, load_solutions, save_solutions


def _stale(fn, *args):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = fn(*args)
    return result, [str(w.message) for w in caught if issubclass(w.category, StaleSourceWarning)]


def test_calibration_warns_once_when_its_load_cell_csv_changed(in_tmp_root, run_cli):
    csv = in_tmp_root / "data" / "loadcell.csv"
    assert _stale(load_calibration)[1] == []  # the shipped pair agrees
    csv.write_text(csv.read_text().replace("\n", "\n# an added note\n", 1))
    cal, found = _stale(load_calibration)
    assert cal.source_path == "data/loadcell.csv" and len(found) == 1
    assert "calibration/calibration.toml" in found[0] and "data/loadcell.csv" in found[0]
    assert found[0].endswith("re-run `fin-designer calibrate data/loadcell.csv`")
    other = in_tmp_root / "elsewhere.toml"
    other.write_bytes((in_tmp_root / "calibration" / "calibration.toml").read_bytes())
    assert _stale(load_calibration, other)[1][0].endswith("calibrate data/loadcell.csv --out elsewhere.toml`")
    # every command reading it says so once, in one line, and still runs
    code, out, err = run_cli("simulate", "--solution", "Fin1", "--json")
    assert code == 0, err
    lines = [line for line in err.splitlines() if "fitted from" in line]
    assert lines == [f"fin-designer: warning: {found[0]}"]
    csv.unlink()  # moved away: nothing to compare with, no warning
    assert _stale(load_calibration)[1] == []


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.testproblems import zdt1

    out = tmp_path_factory.mktemp("derived") / "study"
    run_study(out, population=12, generations=3, replicates=1, seed=7, workers=1, evaluate=zdt1, progress=False,
              modulus_bounds_Pa=(0.2e9, 1.4e9))
    return out


def test_solutions_file_warns_when_a_fin_is_not_a_design_of_its_study(study, tmp_path):
    from fin_designer.optimize.select import select_solutions

    sols, written, _ = select_solutions(study, count=2, min_speed_m_s=None, separation=0)
    assert written.parent == study and _stale(load_solutions, written)[1] == []  # printed parts: designed_* genes
    fin = sols.solutions[0]
    edited = NamedSolution(fin.name, fin.design.__class__(**{**fin.design.as_dict(),
                                                             "length_m": fin.design.length_m * 1.01}),
                           dict(fin.predicted), part=fin.part)
    save_solutions(written, [edited, *sols.solutions[1:]], source=sols.source)
    back, found = _stale(load_solutions, written)
    assert back.names() == sols.names() and len(found) == 1
    assert f"{fin.name} is not a design of its study" in found[0] and "study.sqlite" in found[0]
    assert found[0].endswith(f"re-run `fin-designer select {study}` to name fins of this study")
    # no store at the named study (the shipped one, or moved): not checked
    moved = save_solutions(tmp_path / "s.toml", [edited], source="no/such/study")
    assert _stale(load_solutions, moved)[1] == []
