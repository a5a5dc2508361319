"""Hostile inputs to `fin-designer simulate`: each gives one line and exit != 0, or a correct
result with a loud warning; none a traceback or a silent wrong result."""

import csv
import re

import pytest

from fin_designer.fileio import write_toml
from fin_designer.robot import RobotProfile, robot_to_toml_dict

QUICK = ["--duration", "2", "--window", "1"]
GENES = ["--amplitude", "0.36", "--frequency", "1.68", "--length", "9.8", "--height", "3.1",
         "--modulus", "1.94", "--damping", "0.29"]
HEADER = "amplitude_rad,frequency_Hz,length_cm,height_cm,modulus_GPa,damping_ratio"
ROW = "0.36,1.68,9.8,3.1,1.94,0.29"


def _robot(root, edits=None):
    d = robot_to_toml_dict(RobotProfile())
    for (table, key), value in (edits or {}).items():
        d[table][key] = value
    return write_toml(root / "robot.toml", d)


def _one_line(err, pattern):
    lines = err.strip().splitlines()
    # "fin-designer: error:" from the command, "fin-designer simulate: error: argument --X:" from a flag's parser
    assert len(lines) == 1 and re.match(r"fin-designer( simulate)?: error: ", lines[0]), err
    assert "Traceback" not in err
    assert re.search(pattern, lines[0]), lines[0]


TABLES = {
    "duplicated column": (f"{HEADER},length_cm\n{ROW},50\n", r"row 1, column 'length_cm': column 'length_cm' appears "
                          r"twice \(columns 3 and 7\); keep one of them"),
    "unnamed column": (f"{HEADER},\n{ROW},x\n", r"row 1: column 7 has no name"),
    "extra cells": (f"{HEADER},label\n{ROW},a,b,c\n", r"row 2: 9 fields but the header has 7; give every row one cell"),
    "extra cells after a blank line": (f"{HEADER}\n\n{ROW},9\n", r"row 3: 7 fields but the header has 6"),
    "missing cells": (f"{HEADER},label\n{ROW}\n", r"row 2: 6 fields but the header has 7"),
    "not UTF-8": ((HEADER + ",note\n" + ROW + ",caf\xe9\n").encode("latin-1"), r"not UTF-8 .*save it as UTF-8 CSV"),
    "missing gene column": ("amplitude_rad,frequency_Hz\n0.3,1\n", r"missing column\(s\) length_cm"),
    "no designs": (HEADER + "\n", r"no designs in the table"),
}


@pytest.mark.parametrize("case", sorted(TABLES))
def test_bad_design_tables_are_refused(in_tmp_root, run_cli, case):
    text, pattern = TABLES[case]
    p = in_tmp_root / "in.csv"
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    code, out, err = run_cli("simulate", "--designs", "in.csv", "--out", "out.csv", *QUICK)
    assert code != 0
    _one_line(err, pattern)
    assert not (in_tmp_root / "out.csv").exists()


SETTINGS = {
    "window of one step": (["--duration", "1e-9", "--window", "1e-9"], r"window_s 1e-09 s is shorter than 0.2 s"),
    # the flag's parser holds the library's bound (simulate.settings.MAX_DURATION_S)
    "unbounded duration": (["--duration", "1e7"], r"argument --duration: '1e7' must be at most 600 s"),
    "window beyond duration": (["--duration", "2", "--window", "3"], r"must not exceed duration_s"),
}


@pytest.mark.parametrize("case", sorted(SETTINGS))
def test_bad_swim_settings_are_refused(in_tmp_root, run_cli, case):
    flags, pattern = SETTINGS[case]
    code, out, err = run_cli("simulate", *GENES, *flags)
    assert code != 0
    _one_line(err, pattern)


ROBOTS = {
    "boolean mass": ({("body", "mass_kg"): True}, r"\[body\] mass_kg must be a number, got True"),
    "text segments": ({("fin", "segments"): "abc"}, r"\[fin\] segments must be a whole number >= 1 \(e.g. 5\), got 'abc'"),
    "list segments": ({("fin", "segments"): [5]}, r"\[fin\] segments must be a whole number >= 1 \(e.g. 5\), got \[5\]"),
    "fractional segments": ({("fin", "segments"): 4.5}, r"\[fin\] segments must be a whole number"),
    "boolean segments": ({("fin", "segments"): True}, r"\[fin\] segments must be a whole number"),
    "text number": ({("body", "drag_coefficient"): "0.3"}, r"\[body\] drag_coefficient must be a number, got '0.3'"),
}


@pytest.mark.parametrize("case", sorted(ROBOTS))
def test_bad_robot_profiles_are_refused(in_tmp_root, run_cli, case):
    edits, pattern = ROBOTS[case]
    _robot(in_tmp_root, edits)
    code, out, err = run_cli("simulate", *GENES, *QUICK, "--robot", "robot.toml")
    assert code != 0
    _one_line(err, r"robot\.toml: " + pattern)


def test_robot_profile_not_utf8_is_one_line(in_tmp_root, run_cli):
    p = _robot(in_tmp_root)
    p.write_bytes(p.read_bytes().replace(b'name = "robot-14cm"', 'name = "caf\xe9"'.encode("latin-1")))
    code, out, err = run_cli("simulate", *GENES, *QUICK, "--robot", "robot.toml")
    assert code != 0
    _one_line(err, r"robot\.toml: the robot profile is not UTF-8")


def test_out_of_range_genes_warn_and_still_simulate(in_tmp_root, run_cli):
    flags = list(GENES)
    flags[flags.index("--amplitude") + 1] = "3"
    flags[flags.index("--modulus") + 1] = "2.9"
    flags[flags.index("--length") + 1] = "5"
    code, out, err = run_cli("simulate", *flags, *QUICK)
    assert code == 0, err
    assert "Traceback" not in err
    assert re.search(r"warning: amplitude_rad = 3 rad lies outside the genome 0.08 rad to 0.5 rad", err), err
    assert re.search(r"warning: L = 5 cm is below 3 d = 9.3 cm", err), err
    assert re.search(r"warning: E = 2.9 GPa is outside the printable .* GPa of .*calibration.toml", err), err


def test_in_range_design_gets_no_warning_and_a_feasibility(in_tmp_root, run_cli):
    import json

    flags = list(GENES)
    flags[flags.index("--modulus") + 1] = "0.15"
    code, out, err = run_cli("simulate", *flags, *QUICK, "--json")
    assert code == 0 and err == "", err
    d = json.loads(out)
    assert d["power_fraction_of_limit"] == pytest.approx(d["power_W"] / d["robot"]["max_power_W"], rel=1e-12)
    assert d["feasible"] == (d["valid"] and d["power_W"] <= d["robot"]["max_power_W"])


def test_table_marks_power_hungry_designs_infeasible(in_tmp_root, run_cli):
    """A valid design drawing many times the power limit is `valid` but not `feasible`."""
    rows = [ROW, "0.5,3,15,5,1.5,0.5", "0.36,1.68,5,3.1,1.94,0.29"]
    (in_tmp_root / "in.csv").write_text(HEADER + "\n" + "\n".join(rows) + "\n")
    code, out, err = run_cli("simulate", "--designs", "in.csv", "--out", "out.csv", *QUICK)
    assert code == 0, err
    assert "1 design(s) with L < 3 d" in err and "design(s) 3" in err
    with open(in_tmp_root / "out.csv", newline="") as fh:
        got = list(csv.DictReader(fh))
    robot = RobotProfile()
    for r in got:
        frac = float(r["power_fraction_of_limit"])
        power = float(r["power_W"])
        assert frac == pytest.approx(power / robot.max_power_W, rel=1e-12) or (power != power)
        slender = float(r["length_cm"]) >= 3 * float(r["height_cm"]) * (1 - 1e-12)
        want = r["valid"] == "true" and slender and power <= robot.max_power_W
        assert r["feasible"] == str(want).lower()
    hungry = got[1]
    assert hungry["valid"] == "true" and float(hungry["power_fraction_of_limit"]) > 1
    assert hungry["feasible"] == "false"
    assert got[2]["feasible"] == "false"  # L = 5 cm < 3 d = 9.3 cm
    assert f"3 designs ({sum(r['valid'] == 'true' for r in got)} valid, " \
           f"{sum(r['feasible'] == 'true' for r in got)} feasible)" in out


def test_out_onto_a_directory_is_one_line(in_tmp_root, run_cli):
    (in_tmp_root / "in.csv").write_text(HEADER + "\n0.36,1.68,9.8,3.1,0.8,0.29\n")  # a design with no warning
    (in_tmp_root / "outdir").mkdir()
    code, out, err = run_cli("simulate", "--designs", "in.csv", "--out", "outdir", *QUICK)
    assert code != 0
    _one_line(err, r"cannot write outdir: it is a directory; give a file name")
