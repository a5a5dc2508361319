"""`fin-designer optimize / front / select` on a tiny study with the analytic evaluator."""

from __future__ import annotations

import csv
import json
import sqlite3
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fin_designer.optimize.solutions import load_solutions

EVAL = "fin_designer.optimize.testproblems:zdt1"
TINY = ["--population", "24", "--generations", "12", "--replicates", "2", "--seed", "4", "--workers", "1",
        "--evaluator", EVAL, "--no-calibration"]


@pytest.fixture
def study(in_tmp_root, run_cli):
    code, out, err = run_cli("optimize", "--out", "studies/t", *TINY)
    assert code == 0, err
    assert "generation 12/12" in out
    return in_tmp_root / "studies" / "t"


def test_front_writes_csv_guidelines_and_figures(study, run_cli):
    code, out, err = run_cli("front", study, "--figures", study / "figs", "--json")
    assert code == 0, err
    stats = json.loads(out)["guidelines"]
    with open(study / "front.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == stats["n_front"] > 3
    speed = np.array([float(r["speed_m_s"]) for r in rows])
    eff = np.array([float(r["efficiency"]) for r in rows])
    # Sorted fastest first, and a real front: efficiency rises as speed falls, nothing dominated.
    assert np.all(np.diff(speed) <= 0) and np.all(np.diff(eff) >= 0)
    # Front designs are feasible final-population members in the store.
    conn = sqlite3.connect(study / "study.sqlite")
    ids = [int(r["id"]) for r in rows]
    feasible = conn.execute(f"SELECT COUNT(*) FROM individuals i JOIN population p ON p.individual_id = i.id "
                            f"WHERE i.feasible = 1 AND i.id IN ({','.join(map(str, ids))})").fetchone()[0]
    assert feasible == len(set(ids))
    ratio = np.array([float(r["length_m"]) / float(r["height_m"]) for r in rows])
    assert stats["length_to_height"]["median"] == pytest.approx(np.median(ratio))
    assert json.loads((study / "guidelines.json").read_text())["n_front"] == len(rows)
    for name in ("fig7_front", "fig8_all_feasible", "fig9_length", "fig10_parallel"):
        assert (study / "figs" / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_select_names_fins_along_the_front(study, run_cli):
    # the analytic study's designs, as evaluated (a study's printed parts are tested in test_select.py)
    code, out, err = run_cli("select", study, "--count", "4", "--no-calibration")
    assert code == 0, err
    sols = load_solutions(study / "solutions.toml")
    assert sols.names() == ["Fin1", "Fin2", "Fin3", "Fin4"]
    speeds = [s.predicted["speed_m_s"] for s in sols.solutions]
    assert speeds == sorted(speeds, reverse=True)
    raw = tomllib.loads((study / "solutions.toml").read_text())
    assert set(raw["solutions"][0]["predicted"]) >= {"speed_m_s", "efficiency", "power_W"}
    # Fin1 is the fastest and Fin4 the most efficient design of the front.
    code, out, _ = run_cli("front", study, "--json")
    g = json.loads(out)["guidelines"]
    assert speeds[0] == pytest.approx(g["speed_m_s"]["max"])  # --json is SI (issue 21)
    assert sols.solutions[-1].predicted["efficiency"] == pytest.approx(g["efficiency"]["max"])


def test_select_min_speed_keeps_to_the_fast_part_of_the_front(study, run_cli):
    code, out, _ = run_cli("front", study, "--json")
    g = json.loads(out)["guidelines"]["speed_m_s"]
    floor = 100 * (g["min"] + 0.6 * (g["max"] - g["min"]))  # cm/s, the flag's unit: cuts the slow part away
    code, out, err = run_cli("select", study, "--count", "2", "--min-speed", f"{floor:.6f}", "--out", study / "fast.toml")
    assert code == 0, err
    sols = load_solutions(study / "fast.toml")
    assert all(s.predicted["speed_m_s"] * 100 >= floor - 1e-9 for s in sols.solutions)
    assert sols.solutions[0].predicted["speed_m_s"] == pytest.approx(g["max"])
    code, _, err = run_cli("select", study, "--count", "2", "--min-speed", f"{g['max'] * 100 + 1:.6f}",
                           "--out", study / "none.toml")
    assert code != 0 and "--min-speed" in err and not (study / "none.toml").exists()


def test_existing_study_without_resume_is_refused(study, run_cli):
    code, out, err = run_cli("optimize", "--out", study, *TINY)
    assert code != 0 and "--resume" in err and "Traceback" not in err


def test_resume_with_different_settings_is_refused(study, run_cli):
    code, _, err = run_cli("optimize", "--out", study, "--resume", "--population", "30")
    assert code != 0 and "was created with population = 24" in err


def _study_rows(study) -> dict:
    """Every row of every table of the study, in a fixed order."""
    conn = sqlite3.connect(study / "study.sqlite")
    try:
        tables = [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")]
        return {t: sorted(conn.execute(f"SELECT * FROM {t}").fetchall(), key=repr) for t in tables}
    finally:
        conn.close()


def test_resume_of_a_complete_study_changes_nothing(study, run_cli):
    before = _study_rows(study)
    assert len(before["individuals"]) > 24 and before["population"]  # a real study to compare
    code, out, err = run_cli("optimize", "--out", study, "--resume")
    assert code == 0, err
    assert "generation 12/12" in out
    assert _study_rows(study) == before


@pytest.mark.parametrize("command", ["front", "select"])
def test_missing_study_is_one_clear_line(in_tmp_root, run_cli, command):
    code, out, err = run_cli(command, "studies/nope")
    assert code != 0
    assert err.strip().count("\n") == 0 and "no study directory" in err and "fin-designer optimize" in err


def test_bad_evaluator_is_one_clear_line(in_tmp_root, run_cli):
    code, _, err = run_cli("optimize", "--out", "studies/x", *TINY[:-3], "--evaluator", "nowhere_xyz:f",
                           "--no-calibration")
    assert code != 0 and "cannot import evaluator module" in err
    assert not (in_tmp_root / "studies" / "x").exists()  # nothing half-made to trip over on the retry


def test_select_never_names_two_fins_closer_than_its_separation(study, run_cli):
    from fin_designer.optimize.select import part_distance

    code, out, err = run_cli("select", study, "--count", "4", "--separation", "25", "--json")
    assert code == 0, err
    sel = json.loads(out)
    parts = np.array([[s["length_m"], s["height_m"], s["modulus_Pa"]] for s in sel["solutions"]])
    assert len(parts) == sel["selection"]["named"] >= 2
    for i in range(len(parts)):
        for j in range(i + 1, len(parts)):
            assert part_distance(parts[i], parts[j]) >= 0.25
    assert all(s["predicted"]["front_distance"] <= 0.05 for s in sel["solutions"])


def test_select_says_so_when_fewer_distinct_parts_exist(study, run_cli):
    # 190 % apart in length, height or modulus: hardly two such parts exist near the front
    code, out, err = run_cli("select", study, "--count", "4", "--separation", "190", "--tolerance", "0")
    assert code == 0, err
    assert "note: only" in out and "fewer than the 4 asked for" in out
    assert len(load_solutions(study / "solutions.toml").solutions) < 4


def test_front_writes_the_figures_by_default_and_none_with_no_figures(study, run_cli):
    """Issue 21 item 9: the README's `front STUDY` writes Figs. 7-10 (into STUDY/figures)."""
    import shutil

    shutil.rmtree(study / "figures", ignore_errors=True)
    code, out, err = run_cli("front", study, "--no-figures")
    assert code == 0, err
    assert not (study / "figures").exists() and (study / "front.csv").is_file()
    code, out, err = run_cli("front", study)
    assert code == 0, err
    names = {"fig7_front.png", "fig8_all_feasible.png", "fig9_length.png", "fig10_parallel.png"}
    assert names <= {p.name for p in (study / "figures").iterdir()}
    for n in names:
        assert (study / "figures" / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"wrote        {study / 'figures' / n}" in out
    code, _, err = run_cli("front", study, "--figures", study / "f2", "--no-figures")
    assert code != 0 and "not allowed with" in err


def test_every_png_figure_has_a_title(study, tmp_path, monkeypatch):
    """Issue 21 item 10: Fig. 9 had no title."""
    from fin_designer.optimize import figures
    from fin_designer.optimize.front import combined_front

    titles = {}
    real = figures._save

    def capture(plt, fig, path):
        titles[Path(path).stem] = (fig._suptitle.get_text() if fig._suptitle else "") + " ".join(
            ax.get_title() for ax in fig.axes)
        return real(plt, fig, path)

    monkeypatch.setattr(figures, "_save", capture)
    front = combined_front(study)
    figures.fig9_length(front, tmp_path / "fig9_length.png")
    assert "Fin length against speed and efficiency" in titles["fig9_length"]
