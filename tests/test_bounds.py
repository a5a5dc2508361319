"""Bounded work (docs/robustness.md, "Bounded work"): every value that sets the cost of a run has
a stated upper bound, a name's length is counted in bytes, a URL-like flag is parsed first, and an
integer too large for any quantity is refused in every TOML file, each in one line, before anything
is written or allocated."""

from __future__ import annotations

import re

import pytest

SIX = ("--amplitude", "0.36", "--frequency", "1.68", "--length", "9.8", "--height", "3.1", "--modulus", "0.5",
       "--damping", "0.03")
STUDY = ("--population", "8", "--generations", "1", "--replicates", "1", "--workers", "1")
EXPORT = ("export", "--length", "10", "--height", "3", "--modulus", "0.8", "--no-step", "--out", "ex")
LONG = "x" * 240


def _edit(root, src, dst, pattern, replacement):
    text = (root / src).read_text()
    new, n = re.subn(pattern, replacement, text, count=1, flags=re.M)
    assert n == 1, pattern
    (root / dst).write_text(new)
    return dst


# name -> (argv from the root, the message)
CASES = {
    "fin segments": (lambda r: ("simulate", "--robot", _edit(r, "profiles/robot-14cm.toml", "r.toml", r"^segments = .*",
                                                             "segments = 1000"), *SIX),
                     r"\[fin\] segments must be at most 50"),
    "mount hole sides": (lambda r: (*EXPORT, "--mount", _edit(r, "profiles/mount-servo-horn.toml", "m.toml",
                                                               r"^sides = \d+", "sides = 2000000")),
                         r"\[holes\] sides must be at most 1024"),
    "mount hole count": (lambda r: (*EXPORT, "--mount", _edit(r, "profiles/mount-servo-horn.toml", "m.toml",
                                                               r"^count = \d+", "count = 100000")),
                         r"\[holes\] count must be at most 64"),
    "optimize --population": (lambda r: ("optimize", "--out", "s", "--population", "1099511627776"),
                              r"population 1099511627776 is more than the 100,000"),
    "optimize --generations": (lambda r: ("optimize", "--out", "s", "--generations", "10000000"),
                               r"generations 10000000 is more than the 1,000,000"),
    "optimize --replicates": (lambda r: ("optimize", "--out", "s", "--replicates", "100000"),
                              r"replicates 100000 is more than the 1,000"),
    "optimize population x replicates": (lambda r: ("optimize", "--out", "s", "--population", "100000",
                                                    "--replicates", "100"), r"designs per generation is more than"),
    "pipeline --population": (lambda r: ("pipeline", "--out", "run", "--population", "1099511627776"),
                              r"population 1099511627776 is more than"),
    "optimize --scheduler": (lambda r: ("optimize", "--out", "s", *STUDY[:-2], "--scheduler", "tcp://127.0.0.1:notaport"),
                             r"--scheduler: 'tcp://127.0.0.1:notaport' is not an address"),
    "optimize --scheduler scheme": (lambda r: ("optimize", "--out", "s", "--scheduler", "http://host:8786"),
                                    r"unknown scheme 'http' \(supported: tcp\)"),
    "pipeline --scheduler": (lambda r: ("pipeline", "--out", "run", "--scheduler", "tcp://:8786"),
                             r"needs a host and a port"),
    "optimize --out name bytes": (lambda r: ("optimize", "--out", LONG, *STUDY), r"is 240 bytes; file names may"),
    "pipeline --out name bytes": (lambda r: ("pipeline", "--out", "é" * 120, *STUDY), r"is 240 bytes"),
    "calibrate --out name bytes": (lambda r: ("calibrate", "data/loadcell.csv", "--out", LONG + ".toml"), r"bytes"),
    "select --out name bytes": (lambda r: ("select", "studies/paper", "--out", LONG + ".toml"), r"bytes"),
    "simulate --plot name bytes": (lambda r: ("simulate", *SIX, "--plot", LONG + ".png"), r"is 244 bytes"),
    "report --out name bytes": (lambda r: ("report", "studies/paper", "--out", LONG + ".html"), r"is 245 bytes"),
    "export --name bytes": (lambda r: (*EXPORT, "--name", "鱼" * 34), r"\(102 bytes in UTF-8\); use at most 100"),
    # beyond the filesystem's 255 bytes (a stat of the name itself fails): still counted first
    "simulate --designs --out over 255 bytes": (lambda r: ("simulate", "--designs", _designs(r), "--out", "x" * 300 + ".csv"),
                                                r"is 304 bytes; file names may"),
    # beyond PATH_MAX as a whole, every component legal: counted by the flag's parser
    "optimize --out over 4,095 bytes": (lambda r: ("optimize", "--out", "/".join(["d" * 200] * 25), *STUDY),
                                        r"is [\d,]+ bytes as an absolute path; paths may have at most 4,095"),
}


def _designs(root) -> str:
    (root / "in.csv").write_text("amplitude_rad,frequency_Hz,length_cm,height_cm,modulus_GPa,damping_ratio\n"
                                 "0.36,1.68,9.8,3.1,0.5,0.03\n")
    return "in.csv"


@pytest.mark.parametrize("name", list(CASES))
def test_a_cost_beyond_its_bound_is_one_line_before_anything_is_written(in_tmp_root, run_cli, name):
    make, message = CASES[name]
    argv = make(in_tmp_root)
    before = {p for p in in_tmp_root.rglob("*")}
    code, out, err = run_cli(*argv)
    assert code != 0
    lines = err.strip().splitlines()
    # "fin-designer: error:" from a command, "fin-designer CMD: error: argument --X:" from a flag's parser
    assert len(lines) == 1 and re.match(r"fin-designer( \w+)?: error: ", lines[0]) and re.search(message, lines[0]), err
    assert {p for p in in_tmp_root.rglob("*")} == before  # nothing written


# every TOML file the tool reads: (the file, how a command reads it)
TOML_FILES = {
    "robot profile": ("profiles/robot-14cm.toml", ("simulate", "--robot", "{F}", *SIX)),
    "mount profile": ("profiles/mount-servo-horn.toml", (*EXPORT, "--mount", "{F}")),
    "printer": ("materials/connex350.toml", ("export", "--length", "10", "--height", "3", "--modulus", "0.8",
                                             "--no-step", "--printer", "{P}", "--out", "ex")),
    "material": ("materials/VeroWhitePlus.toml", ("export", "--length", "10", "--height", "3", "--modulus", "0.8",
                                                  "--no-step", "--out", "ex")),
    "solutions": ("studies/paper/solutions.toml", ("simulate", "--solution", "Fin1", "--solutions", "{F}")),
    "calibration": ("calibration/calibration.toml", (*EXPORT, "--calibration", "{F}")),
}


@pytest.mark.parametrize("kind", list(TOML_FILES))
def test_a_400_digit_integer_in_any_toml_file_is_one_line(in_tmp_root, run_cli, kind):
    src, argv = TOML_FILES[kind]
    path = in_tmp_root / src
    text = path.read_text()
    huge = "1" + "0" * 399
    new, n = re.subn(r"^(\w+) = (\d+\.?\d*(e-?\d+)?)\b", rf"\1 = {huge}", text, count=1, flags=re.M)
    assert n == 1
    if kind in ("printer", "material"):  # files found by name in materials/: edit in place
        path.write_text(new)
        f = src
    else:
        f = "edited.toml"
        (in_tmp_root / f).write_text(new)
    code, out, err = run_cli(*[a.replace("{F}", f).replace("{P}", "connex350") for a in argv])
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "is a 400-digit integer, too large" in lines[0], err
