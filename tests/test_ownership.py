"""Ownership of outputs, over every writing command (docs/robustness.md, "Ownership of outputs").

One table names every command that writes and where it writes; the tests run each of them
against (1) a file or directory of the user's at that place, (2) one of the command's own inputs
given as the output, (3) a rerun onto its own earlier output, and (4) ``--force``. A refusal is one
line naming the path and the way out, and changes no byte of the user's files.
"""

from __future__ import annotations

import os
import re
import shutil
import sqlite3
from pathlib import Path

import pytest

from fin_designer.optimize.runner import run_study

SIX = ("--amplitude", "0.36", "--frequency", "1.68", "--length", "9.8", "--height", "3.1", "--modulus", "0.5",
       "--damping", "0.03")
EXPORT = ("export", "--length", "10", "--height", "3", "--modulus", "0.8", "--no-step")
MINE = b"the user's own file: not to be touched\n"


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    """A 2 x 8 x 3 study and its front.csv and guidelines.json, built once and copied per test."""
    from fin_designer.optimize.front import write_front_outputs

    d = tmp_path_factory.mktemp("study") / "S"
    run_study(d, population=8, generations=3, replicates=2, seed=3, workers=1, progress=False)
    write_front_outputs(d)
    return d


@pytest.fixture
def root(in_tmp_root, small_study):
    shutil.copytree(small_study, in_tmp_root / "S")
    (in_tmp_root / "in.csv").write_text("amplitude_rad,frequency_Hz,length_cm,height_cm,modulus_GPa,damping_ratio\n"
                                        "0.36,1.68,9.8,3.1,0.5,0.03\n")
    return in_tmp_root


# name -> (argv with {T} for the output and {R} for the root, the output's name, file or directory)
WRITERS = {
    "calibrate --out": (("calibrate", "data/loadcell.csv", "--out", "{T}"), "mine.toml", "file"),
    "calibrate --plot": (("calibrate", "data/loadcell.csv", "--out", "cal.toml", "--plot", "{T}"), "mine.png", "file"),
    "export": ((*EXPORT, "--out", "out", "--name", "{T}"), "out/mine", "dir"),
    "export --all": (("export", "--all", "--solutions", "studies/paper/solutions.toml", "--no-step", "--out", "out"),
                     "out/Fin2", "dir"),
    "select": (("select", "S", "--count", "2", "--min-speed", "0", "--out", "{T}"), "mine.toml", "file"),
    "select (default out)": (("select", "S", "--count", "2", "--min-speed", "0"), "S/solutions.toml", "file"),
    "front": (("front", "S"), "S/front.csv", "file"),
    "front --figures": (("front", "S", "--figures", "figs"), "figs/fig9_length.png", "file"),
    "simulate --out": (("simulate", "--designs", "in.csv", "--out", "{T}"), "mine.csv", "file"),
    "simulate --plot": (("simulate", *SIX, "--plot", "{T}"), "mine.png", "file"),
    "optimize": (("optimize", "--out", "{T}", "--population", "8", "--generations", "1", "--replicates", "1",
                  "--workers", "1", "--seed", "1"), "opt/study.sqlite", "file"),
    "pipeline": (("pipeline", "--out", "run", "--population", "8", "--generations", "1", "--replicates", "1",
                  "--workers", "1", "--no-step", "--count", "2", "--min-speed", "0"), "run/calibration.toml", "file"),
    "pipeline (report)": (("pipeline", "--out", "run", "--population", "8", "--generations", "1", "--replicates", "1",
                           "--workers", "1", "--no-step", "--count", "2"), "run/report.html", "file"),
    "validate --fit --out": (("validate", "data/trials.csv", "--fit", "body.drag_coefficient", "--out", "{T}"),
                             "mine.toml", "file"),
    "plan --out": (("plan", "--fit", "body.drag_coefficient", "--trials", "data/trials.csv", "--solutions",
                    "studies/paper/solutions.toml", "--swims", "8", "--out", "{T}"), "mine.csv", "file"),
    "validate --plot": (("validate", "data/trials.csv", "--plot", "{T}"), "mine.png", "file"),
    "report": (("report", "S", "--no-calibration", "--out", "{T}"), "mine.html", "file"),
    "report --screenshot": (("report", "S", "--no-calibration", "--out", "r.html", "--screenshot", "{T}"), "mine.png",
                            "file"),
}


def _argv(spec, root: Path, target: str) -> list[str]:
    argv, name, _ = spec
    t = name if target is None else target
    if argv[0] == "optimize":
        t = str(Path(t).parent)
    elif argv[:1] == ("export",) and "--name" in argv:
        t = Path(t).name
    return [a.replace("{T}", t) for a in argv]


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    errors = [ln for ln in lines if not ln.startswith("fin-designer: warning:")]
    assert len(errors) == 1 and errors[0].startswith("fin-designer: error: "), err
    assert "Traceback" not in err
    return errors[0]


def _place_users(root: Path, name: str, shape: str) -> Path:
    p = root / name
    p.parent.mkdir(parents=True, exist_ok=True)
    if shape == "dir":
        p.mkdir()
        (p / "notes.txt").write_bytes(MINE)
    else:
        p.write_bytes(MINE)
    return p


@pytest.mark.parametrize("name", list(WRITERS))
def test_a_users_file_in_the_way_is_refused_and_kept(root, run_cli, name):
    spec = WRITERS[name]
    target = _place_users(root, spec[1], spec[2])
    before = _snapshot(root)
    code, out, err = run_cli(*_argv(spec, root, spec[1]))
    assert code == 1, (out, err)
    line = _one_line(err)
    assert str(target.relative_to(root)) in line or str(target) in line, line
    assert re.search(r"choose another (--out|--plot|--figures|--screenshot|STUDY)", line), line
    assert _snapshot(root) == before  # nothing written, nothing removed, the user's file intact


# name -> (argv, the input given as the output)
INPUTS = {
    "calibrate --out": (("calibrate", "data/loadcell.csv", "--out", "data/loadcell.csv"), "data/loadcell.csv"),
    "calibrate --plot": (("calibrate", "lc.svg", "--out", "c.toml", "--plot", "lc.svg"), "lc.svg"),
    "select": (("select", "S", "--out", "S/study.sqlite"), "S/study.sqlite"),
    "simulate --out": (("simulate", "--designs", "in.csv", "--out", "in.csv"), "in.csv"),
    "simulate --out (a study)": (("simulate", "--designs", "in.csv", "--out", "S/study.sqlite"), "S/study.sqlite"),
    "simulate --plot": (("simulate", "--solution", "Fin1", "--solutions", "sol.png", "--plot", "sol.png"), "sol.png"),
    "validate --out": (("validate", "data/trials.csv", "--solutions", "studies/paper/solutions.toml",
                        "--fit", "body.drag_coefficient", "--out", "studies/paper/solutions.toml"),
                       "studies/paper/solutions.toml"),
    "report": (("report", "S", "--no-calibration", "--solutions", "sol.html", "--out", "sol.html"), "sol.html"),
}


@pytest.mark.parametrize("force", [False, True], ids=["plain", "--force"])
@pytest.mark.parametrize("name", list(INPUTS))
def test_an_input_given_as_the_output_is_refused_even_with_force(root, run_cli, name, force):
    argv, given = INPUTS[name]
    if given.startswith("sol."):  # a solutions file under another suffix: still an input
        shutil.copy(root / "studies/paper/solutions.toml", root / given)
    if given == "lc.svg":  # a load-cell table under a figure's suffix
        shutil.copy(root / "data/loadcell.csv", root / given)
    before = _snapshot(root)
    code, out, err = run_cli(*argv, *(["--force"] if force else []))
    assert code != 0, (out, err)
    line = _one_line(err)
    assert given in line and "choose another" in line, line
    assert "is an input of this command" in line or "is a fin-designer study; no output is ever written" in line
    assert _snapshot(root) == before


REPLACEABLE = ("calibrate --out", "calibrate --plot", "select", "simulate --out", "simulate --plot", "report",
               "front --figures")


@pytest.mark.parametrize("name", REPLACEABLE)
def test_its_own_output_is_replaced_and_force_replaces_a_users_file(root, run_cli, name):
    spec = WRITERS[name]
    argv = _argv(spec, root, spec[1])
    code, out, err = run_cli(*argv)
    assert code == 0, err
    first = (root / spec[1]).read_bytes()
    code, out, err = run_cli(*argv)  # a rerun replaces what it wrote itself
    assert code == 0, err
    (root / spec[1]).write_bytes(MINE)
    code, out, err = run_cli(*argv)
    assert code == 1 and "--force" in _one_line(err)
    code, out, err = run_cli(*argv, "--force")
    assert code == 0, err
    assert (root / spec[1]).read_bytes()[:8] == first[:8]


def test_reexport_keeps_the_files_a_user_added(root, run_cli):
    code, _, err = run_cli(*EXPORT, "--out", "out", "--name", "Fin2")
    assert code == 0, err
    d = root / "out" / "Fin2"
    (d / "notes.txt").write_bytes(MINE)
    (d / "photos").mkdir()
    (d / "photos" / "print.jpg").write_bytes(MINE)
    code, _, err = run_cli(*EXPORT[:-1], "--out", "out", "--name", "Fin2")  # now with STEP: more files
    assert code == 0, err
    assert (d / "notes.txt").read_bytes() == MINE and (d / "photos" / "print.jpg").read_bytes() == MINE
    assert (d / "Fin2.step").is_file()
    assert not [p for p in (root / "out").iterdir() if p.name.startswith(".")]  # no old copy left aside


def test_export_name_onto_a_users_directory_is_refused(root, run_cli):
    """`export --name data --out .` used to replace the user's data/ directory."""
    before = _snapshot(root)
    code, _, err = run_cli(*EXPORT, "--name", "data", "--out", ".")
    assert code == 1
    assert "data exists and is a directory fin-designer did not make" in _one_line(err)
    assert _snapshot(root) == before
    code, _, err = run_cli(*EXPORT, "--name", "data", "--out", ".", "--force")
    assert code == 0, err  # --force builds the export there and still keeps every file of the user's
    assert {k: v for k, v in _snapshot(root).items() if k in before} == before


def test_fresh_removes_only_a_study_it_recognises(root, run_cli):
    run = root / "thesis"
    (run / "study").mkdir(parents=True)
    (run / "study" / "chapter1.tex").write_bytes(MINE)
    before = _snapshot(root)
    code, _, err = run_cli("pipeline", "--out", "thesis", "--fresh", "--population", "8", "--generations", "1",
                           "--replicates", "1", "--workers", "1", "--no-step")
    assert code == 1
    assert "holds no fin-designer study; --fresh removes only a study" in _one_line(err)
    assert _snapshot(root) == before


def test_optimize_never_takes_over_another_programs_sqlite(root, run_cli):
    (root / "opt").mkdir()
    conn = sqlite3.connect(root / "opt" / "study.sqlite")
    conn.execute("CREATE TABLE mine (x)")
    conn.commit()
    conn.close()
    before = _snapshot(root)
    for extra in ((), ("--resume",)):
        code, _, err = run_cli("optimize", "--out", "opt", "--population", "8", "--generations", "1",
                               "--replicates", "1", "--workers", "1", *extra)
        assert code == 1
        assert "study.sqlite" in _one_line(err)
    assert _snapshot(root) == before


def test_every_writing_command_is_in_the_table_and_has_force():
    """A command with an output flag is in WRITERS, and offers --force (the table must grow with it)."""
    from fin_designer.cli import _options, _subparsers, build_parser

    for command, sub in _subparsers(build_parser()).items():
        flags = set(_options(sub))
        outputs = flags & {"--out", "--plot", "--figures"}
        if not outputs:
            continue
        # optimize replaces nothing, ever (an existing study is resumed or refused): its --force only
        # lets it write into a shipped reference study (test_reference_studies.py)
        assert "--force" in flags, command
        for flag in outputs:
            assert any(spec[0][0] == command.replace("optimise", "optimize") and (flag in spec[0] or flag == "--out")
                       for spec in WRITERS.values()), f"{command} {flag} is not in WRITERS"


def test_an_input_under_another_name_is_refused(tmp_path):
    """The same file by inode (a hard link) or through a symlink is the input, under any name."""
    from fin_designer.errors import ExportError
    from fin_designer.optimize.solutions import SOLUTIONS
    from fin_designer.ownership import Outputs

    src = tmp_path / "solutions.toml"
    src.write_bytes(b'schema = "fin-designer/solutions@1"\n')
    (tmp_path / "hard.toml").hardlink_to(src)
    (tmp_path / "soft.toml").symlink_to(src)
    for alias in ("hard.toml", "soft.toml"):
        with pytest.raises(ExportError, match=rf"{alias} is an input of this command \(as .*solutions\.toml\)"):
            Outputs([src]).file(tmp_path / alias, SOLUTIONS)
    assert Outputs([src]).file(tmp_path / "other.toml", SOLUTIONS) == tmp_path / "other.toml"


def test_every_kind_has_a_name_of_its_own():
    """Each kind is declared beside its writer, so no list holds them all: a marker or figure tag
    names its kind, and two kinds of one name would each take the other's files for their own."""
    import importlib
    import pkgutil

    import fin_designer
    from fin_designer.ownership import Kind

    kinds = {}
    for mod in pkgutil.walk_packages(fin_designer.__path__, "fin_designer."):
        if mod.name != "fin_designer.__main__":
            for attr, value in vars(importlib.import_module(mod.name)).items():
                if isinstance(value, Kind):
                    kinds.setdefault(value.name, set()).add(id(value))
    assert {"solutions", "front-csv", "study", "export", "report", "study-figure", "calibration"} <= kinds.keys()
    assert [name for name, ids in kinds.items() if len(ids) > 1] == []
