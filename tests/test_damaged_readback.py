"""Damaged files read back (docs/robustness.md): `front`, `select` and `report` treat a damaged
`study.sqlite`, `front.csv` or `guidelines.json` as resume does: one line with the cause and the
remedy, no traceback, no output written. A multi-line integrity report is one line; the full
report is behind --debug."""

from __future__ import annotations

import os
import shutil
import sqlite3

import pytest

from fin_designer.optimize.runner import run_study


@pytest.fixture(scope="module")
def clean_study(tmp_path_factory):
    from fin_designer.optimize.front import write_front_outputs

    d = tmp_path_factory.mktemp("damaged") / "S"
    run_study(d, population=8, generations=3, replicates=2, seed=5, workers=1, progress=False)
    write_front_outputs(d)
    return d


def _garbage_page(s):
    db = s / "study.sqlite"
    b = bytearray(db.read_bytes())
    b[4096 * 2:4096 * 3] = os.urandom(4096)
    db.write_bytes(bytes(b))


def _truncated(s):
    db = s / "study.sqlite"
    db.write_bytes(db.read_bytes()[: db.stat().st_size // 2])


def _not_a_database(s):
    (s / "study.sqlite").write_bytes(b"not a database " * 100)


def _flipped_value(s):
    conn = sqlite3.connect(s / "study.sqlite")
    conn.execute("UPDATE individuals SET efficiency = 5.7e182 WHERE id = (SELECT min(id) FROM individuals "
                 "WHERE feasible = 1)")
    conn.commit()
    conn.close()


def _front_csv_flipped(s):
    lines = (s / "front.csv").read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[1].split(",")
    cells[header.index("efficiency")] = "5.7e182"
    lines[1] = ",".join(cells)
    (s / "front.csv").write_text("\n".join(lines) + "\n")


def _guidelines_flipped(s):
    text = (s / "guidelines.json").read_text()
    (s / "guidelines.json").write_text(text.replace('"n_front": ', '"n_front": 1e300, "was": ', 1))


def _guidelines_garbage(s):
    (s / "guidelines.json").write_text('{"n_front": 3, garbage')


STORE_DAMAGE = {"garbage page": _garbage_page, "truncated": _truncated, "not a database": _not_a_database,
                "flipped value": _flipped_value}
FILE_DAMAGE = {"front.csv flipped": _front_csv_flipped, "guidelines.json flipped": _guidelines_flipped,
               "guidelines.json garbage": _guidelines_garbage}
READERS = {"front": ("front", "S"), "select": ("select", "S", "--min-speed", "0"),
           "report": ("report", "S", "--no-calibration")}

CASES = [(reader, damage) for reader in READERS for damage in STORE_DAMAGE] + \
        [("report", damage) for damage in FILE_DAMAGE]


@pytest.mark.parametrize("reader,damage", CASES)
def test_a_damaged_file_read_back_is_one_line_with_the_remedy(in_tmp_root, run_cli, clean_study, reader, damage):
    s = in_tmp_root / "S"
    shutil.copytree(clean_study, s)
    (STORE_DAMAGE | FILE_DAMAGE)[damage](s)
    if damage in FILE_DAMAGE:
        (s / "study.sqlite").unlink()  # the report reads the shipped files alone
    def files():  # SQLite's own -wal/-shm beside a database are not outputs
        return {p.name: p.read_bytes() for p in s.iterdir() if p.is_file() and not p.name.startswith("study.sqlite-")}

    before = files()
    code, out, err = run_cli(*READERS[reader])
    assert code == 1, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fin-designer: error: ") and "Traceback" not in err, err
    line = lines[0]
    if damage in STORE_DAMAGE:
        assert "study.sqlite" in line and ("mv " in line or "move it aside" in line), line
        assert "--resume" not in line  # the remedy is never what just failed
    else:
        assert ("front.csv" if "front" in damage else "guidelines.json") in line
        assert "rewrite it with `fin-designer front STUDY`" in line
    assert files() == before  # nothing written


def test_an_integrity_report_is_one_line_and_in_full_with_debug(in_tmp_root, run_cli, clean_study):
    s = in_tmp_root / "S"
    shutil.copytree(clean_study, s)
    conn = sqlite3.connect(s / "study.sqlite")
    root_page = conn.execute("SELECT rootpage FROM sqlite_master WHERE name = 'individuals_rep_gen'").fetchone()[0]
    page_size = conn.execute("PRAGMA page_size").fetchone()[0]
    conn.close()
    db = s / "study.sqlite"
    b = bytearray(db.read_bytes())
    start = (root_page - 1) * page_size
    b[start + 8:start + page_size] = bytes(page_size - 8)  # the index's cells gone: many integrity problems
    db.write_bytes(bytes(b))
    argv = ("optimize", "--out", "S", "--resume", "--generations", "4", "--workers", "1")
    code, out, err = run_cli(*argv)
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "is damaged (integrity check: " in lines[0] and "--debug shows the full report" in lines[0]
    code, out, err = run_cli(*argv, "--debug")
    assert code == 1 and len(err.strip().splitlines()) > 2  # the full report (and the traceback)


def _settings(s, edit):
    import json

    conn = sqlite3.connect(s / "study.sqlite")
    settings = json.loads(conn.execute("SELECT value FROM meta WHERE key = 'settings'").fetchone()[0])
    edit(settings)
    conn.execute("UPDATE meta SET value = ? WHERE key = 'settings'", (json.dumps(settings),))
    conn.commit()
    conn.close()


SETTINGS_DAMAGE = {  # what is changed -> what the one line must say (the schema layer's wording)
    "misspelt key": (lambda d: d["problem"].update(max_power_w=d["problem"].pop("max_power_W")),
                     "unknown key max_power_w in [problem]; did you mean 'max_power_W'?"),
    "bool for a number": (lambda d: d["problem"].update(max_speed_change=True),
                          "[problem] max_speed_change must be a number or null, got True"),
    "implausible scale": (lambda d: d.update(population=1099511627776), "population must be at most 100000"),
    "text for a core": (lambda d: d["problem"].update(cores=["16"]), "[problem.cores #1]"),
    "missing key": (lambda d: d.pop("seed"), "missing seed"),
    "short core row": (lambda d: d["problem"].update(cores=[[16, 3e8]]), "[problem.cores #1] must be a list of 3 numbers"),
}


@pytest.mark.parametrize("reader", ["front", "select", "resume"])
@pytest.mark.parametrize("damage", SETTINGS_DAMAGE)
def test_damaged_study_settings_are_one_schema_line_with_the_remedy(in_tmp_root, run_cli, clean_study, reader, damage):
    s = in_tmp_root / "S"
    shutil.copytree(clean_study, s)
    edit, said = SETTINGS_DAMAGE[damage]
    _settings(s, edit)
    argv = READERS[reader] if reader != "resume" else ("optimize", "--out", "S", "--resume", "--generations", "4",
                                                         "--workers", "1")
    code, out, err = run_cli(*argv)
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and "Traceback" not in err, err
    assert "study.sqlite: the study settings: " in lines[0] and said in lines[0], lines[0]
    assert "move it aside" in lines[0] and "--resume" not in lines[0]


def _guidelines_edit(s, edit):
    import json

    data = json.loads((s / "guidelines.json").read_text())
    edit(data)
    (s / "guidelines.json").write_text(json.dumps(data))


GUIDELINES_DAMAGE = {  # what is changed -> what the one line must say (the schema layer's wording)
    "misspelt key": (lambda d: d.update(compleat=d.pop("complete")), "unknown key compleat; did you mean 'complete'?"),
    "misspelt section": (lambda d: d.update(speed_cms=d.pop("speed_cm_s")),
                         "unknown section [speed_cms]; did you mean [speed_cm_s]?"),
    "bool for a number": (lambda d: d["length_cm"].update(median=True), "[length_cm] median must be a number, got True"),
    "text for a table": (lambda d: d.update(length_to_height="3"), "length_to_height must be a table or null"),
    "flipped exponent": (lambda d: d["speed_cm_s"].update(max=5.7e182), "[speed_cm_s] max must be at most 1000000000000000.0, got 5.7e+182"),
    "fraction for a count": (lambda d: d.update(n_front=2.5), "n_front must be a whole number"),
}


@pytest.mark.parametrize("damage", GUIDELINES_DAMAGE)
def test_damaged_guidelines_are_one_schema_line_with_the_remedy(in_tmp_root, run_cli, clean_study, damage):
    s = in_tmp_root / "S"
    shutil.copytree(clean_study, s)
    (s / "study.sqlite").unlink()  # the report reads the shipped files alone
    edit, said = GUIDELINES_DAMAGE[damage]
    _guidelines_edit(s, edit)
    before = {p.name: p.read_bytes() for p in s.iterdir() if p.is_file()}
    code, out, err = run_cli("report", "S", "--no-calibration")
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and "Traceback" not in err, err
    assert "guidelines.json: " in lines[0] and said in lines[0], lines[0]
    assert lines[0].endswith("the file is damaged: rewrite it with `fin-designer front STUDY`")
    assert {p.name: p.read_bytes() for p in s.iterdir() if p.is_file()} == before  # nothing written


def test_the_shipped_guidelines_read_through_the_schema():
    from pathlib import Path

    from fin_designer.optimize.study_files import read_study

    g = read_study(Path(__file__).resolve().parents[1] / "studies" / "paper").guidelines
    assert g["n_front"] > 0 and set(g["objectives"]) == {"speed", "efficiency"}
