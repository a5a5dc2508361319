"""Hostile inputs to `fin-designer export`: one line and nothing written, or the files and a warning."""

import os
import re
import subprocess
import sys

import pytest

from fin_designer.calibration import save_calibration
from test_export import CAL, fin
from fin_designer.optimize.solutions import save_solutions


@pytest.fixture
def root(in_tmp_root):
    save_calibration(in_tmp_root / "calibration" / "calibration.toml", CAL)
    save_solutions(in_tmp_root / "studies" / "paper" / "solutions.toml", [fin("Fin1", E=0.5e9), fin("Fin3")])
    return in_tmp_root


def _refused(root, err, pattern):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fin-designer: error: "), err
    assert "Traceback" not in err
    assert re.search(pattern, lines[0]), lines[0]
    assert not (root / "exports").exists() or os.listdir(root / "exports") == []


def test_a_fin_shorter_than_three_heights_is_refused(root, run_cli):
    code, out, err = run_cli("export", "--length", "3", "--height", "5", "--modulus", "0.8", "--no-step")
    assert code != 0
    _refused(root, err, r"Custom: L = 3 cm is below 3 d = 15 cm: .*; make the length at least 3 x the height")


def test_a_name_too_long_for_a_file_is_refused(root, run_cli):
    code, out, err = run_cli("export", "--length", "10", "--height", "3", "--modulus", "0.8", "--no-step",
                             "--name", "N" * 251)
    assert code != 0
    _refused(root, err, r"is 251 characters; use at most 100")


@pytest.mark.parametrize("which", ["calibration", "solutions", "mount"])
def test_toml_inputs_that_are_not_utf8_are_one_line(root, run_cli, which):
    p = root / f"bad-{which}.toml"
    p.write_bytes('# caf\xe9\nname = "x"\n'.encode("latin-1"))
    flag = {"calibration": "--calibration", "solutions": "--solutions", "mount": "--mount"}[which]
    code, out, err = run_cli("export", "--solution", "Fin3", "--no-step", flag, str(p))
    assert code != 0
    _refused(root, err, rf"bad-{which}.toml: .*not UTF-8 \(at byte offset 5\); save it as UTF-8")


def test_out_onto_a_file_is_one_line(root, run_cli):
    (root / "exports").mkdir()
    (root / "exports" / "Fin3").write_text("a file where the directory goes")
    code, out, err = run_cli("export", "--solution", "Fin3", "--no-step")
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "a file of that name exists; remove it or choose another name" in lines[0], err
    assert (root / "exports" / "Fin3").read_text() == "a file where the directory goes"


def test_genes_outside_the_genome_warn(root, run_cli):
    code, out, err = run_cli("export", "--length", "20", "--height", "3", "--modulus", "0.8", "--no-step",
                             "--no-mount")
    assert code == 0, err
    assert re.search(r"warning: Custom: length_cm = 20 cm lies outside the genome 3 cm to 15 cm", err), err
    assert (root / "exports" / "Custom" / "Custom.3mf").is_file()


def test_temporaries_of_a_killed_export_are_removed_by_the_next(root, run_cli):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    (root / "exports").mkdir()
    left = root / "exports" / f".Fin3.{dead}.k9x2.tmp"  # what kill -9 during an export leaves
    left.mkdir()
    (left / "Fin3.3mf").write_bytes(b"half")
    code, out, err = run_cli("export", "--solution", "Fin3", "--no-step")
    assert code == 0, err
    assert sorted(os.listdir(root / "exports")) == ["Fin3"]
