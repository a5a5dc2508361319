import pytest

from fin_designer.design import FinDesign
from fin_designer.errors import DataFileError, NotFoundError
from fin_designer.solutions import NamedSolution, load_solutions, save_solutions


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
