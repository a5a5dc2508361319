import pytest

from fin_designer.design import FinDesign
from fin_designer.errors import DataFileError, NotFoundError
from fin_designer.optimize.solutions import NamedSolution, load_solutions, save_solutions


def test_shipped_solutions_load():
    s = load_solutions()
    assert {"Fin1", "Fin2", "Fin3", "Fin4"} <= set(s.names())
    assert s.get("fin3").name == "Fin3"


def test_round_trip_and_unknown_name(tmp_path):
    sol = NamedSolution("Fin9", FinDesign(0.3, 1.0, 0.1, 0.03, 1e9, 0.1), {"speed_m_s": 0.05})
    p = save_solutions(tmp_path / "s.toml", [sol], source="test")
    back = load_solutions(p)
    assert back.solutions == (sol,) and back.source == "test"
    with pytest.raises(NotFoundError, match="known: Fin9"):
        back.get("Fin1")


def test_duplicate_names_rejected(tmp_path):
    sol = NamedSolution("A", FinDesign(0.3, 1.0, 0.1, 0.03, 1e9, 0.1))
    p = save_solutions(tmp_path / "s.toml", [sol, sol])
    with pytest.raises(DataFileError, match="twice"):
        load_solutions(p)


# --- issue 21 item 1: which solutions file a bare `--solution NAME` reads, said in the first line ---

@pytest.fixture(scope="module")
def mine(tmp_path_factory):
    """A small study of another problem (zdt1): its Fin1 is no fin of the paper's."""
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.testproblems import zdt1

    out = tmp_path_factory.mktemp("mine") / "mine"
    run_study(out, population=20, generations=6, replicates=1, seed=4, workers=1, evaluate=zdt1, progress=False,
              modulus_bounds_Pa=(0.2e9, 1.4e9))  # printable with the shipped calibration
    return out


def test_default_rule_explicit_then_latest_written_then_shipped(mine, tmp_path, _own_latest_solutions_record):
    from fin_designer import paths
    from fin_designer.optimize.select import select_solutions
    from fin_designer.optimize.solutions import resolve_solutions

    path, why = resolve_solutions()
    assert path == paths.default_solutions_path() and "shipped" in why and "no select or pipeline" in why
    sols, written, _ = select_solutions(mine, count=2, min_speed_m_s=None, separation=0)
    assert resolve_solutions() == (written, "the latest written by `fin-designer select`; --solutions FILE for another")
    other = save_solutions(tmp_path / "other.toml", [NamedSolution("X", FinDesign(0.3, 1.0, 0.1, 0.03, 1e9, 0.1))])
    assert resolve_solutions(other) == (other, "given by --solutions")  # explicit always wins
    assert load_solutions().path == written and load_solutions().get("Fin1") == sols.get("Fin1")
    # the record names the file relative to itself, not by an absolute path
    assert str(mine) not in _own_latest_solutions_record.read_text()
    written.rename(written.with_suffix(".old"))
    path, why = resolve_solutions()
    assert path == paths.default_solutions_path() and "is gone" in why


def test_simulate_and_export_after_select_read_that_study_and_say_so(mine, run_cli, tmp_path):
    import json

    code, out, err = run_cli("select", mine, "--count", "2", "--min-speed", "0", "--separation", "0")
    assert code == 0, err
    written = mine / "solutions.toml"
    mine_fin1 = load_solutions(written).get("Fin1")
    hint = [line.strip() for line in out.splitlines() if line.strip().startswith("fin-designer simulate")]
    assert hint == [f"fin-designer simulate --solution Fin1 --solutions {written}"]  # reproduces *its* fin
    code, out, err = run_cli("simulate", "--solution", "Fin1")
    assert code == 0, err
    assert out.splitlines()[0] == (f"solutions: {written} (the latest written by `fin-designer select`; "
                                   "--solutions FILE for another)")
    code, out, err = run_cli("simulate", "--solution", "Fin1", "--json")
    d = json.loads(out)
    assert d["solutions"] == str(written) and d["design"]["length_m"] == mine_fin1.design.length_m
    code, out, err = run_cli("export", "--solution", "Fin1", "--no-step", "--out", tmp_path / "ex")
    assert code == 0, err
    assert out.splitlines()[0].startswith(f"solutions: {written} (the latest written")
    sheet = json.loads((tmp_path / "ex" / "Fin1" / "Fin1-build.json").read_text())
    assert sheet["genes"]["si"]["length_m"] == mine_fin1.design.length_m
    # an explicit file is read and named as such
    from fin_designer import paths

    code, out, err = run_cli("simulate", "--solution", "Fin1", "--solutions", paths.default_solutions_path())
    assert out.splitlines()[0] == f"solutions: {paths.shown(paths.default_solutions_path())} (given by --solutions)"
