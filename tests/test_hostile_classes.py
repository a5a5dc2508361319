"""Hostile round four, by class (issue 30; docs/robustness.md, "Classes"): each class of hostile
input is made impossible by one mechanism, and tested here over every command or file kind it
applies to. The round's own cases are kept aside: these tests are the classes."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import socket

import pytest

SIX = ("--amplitude", "0.36", "--frequency", "1.68", "--length", "9.8", "--height", "3.1", "--modulus", "0.5",
       "--damping", "0.03")
EXPORT = ("export", "--length", "10", "--height", "3", "--modulus", "0.8", "--no-step", "--out", "ex")
STUDY = ("--population", "8", "--generations", "1", "--replicates", "1", "--workers", "1")


class Blocked(BaseException):
    """A command still running at its deadline. Not an OSError (a TimeoutError is one), so no
    `except OSError` in the code under test can swallow it and pass after the hang."""


@contextlib.contextmanager
def _deadline(seconds: int):
    """Fail instead of hanging: a read that blocks (a FIFO opened for reading) raises here."""
    def ring(signum, frame):
        raise Blocked(f"still running after {seconds} s: the command blocked")

    old = signal.signal(signal.SIGALRM, ring)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _one_line_error(code, err, pattern=None):
    assert code != 0, err
    # a study's own stderr lines (its scale and estimate, progress: `optimize: ...`) are not errors
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("optimize: ")]
    assert len(lines) == 1 and "error:" in lines[0] and "Traceback" not in err, err
    if pattern:
        assert re.search(pattern, lines[0]), lines[0]
    return lines[0]


# ---------------------------------------------------------------------------------------------
# Class 1: every input is opened as a regular file (fileio.read_bytes: O_NONBLOCK + fstat)

#: every input a command reads: name -> argv with {X} where the hostile file goes (from the root)
INPUTS = {
    "simulate --robot": ("simulate", "--robot", "{X}", *SIX),
    "simulate --solutions": ("simulate", "--solution", "Fin1", "--solutions", "{X}"),
    "simulate --designs": ("simulate", "--designs", "{X}"),
    "calibrate CSV": ("calibrate", "{X}", "--out", "c.toml"),
    "calibrate --ringdown": ("calibrate", "data/loadcell.csv", "--ringdown", "{X}", "--out", "c.toml"),
    "calibrate --robot": ("calibrate", "data/loadcell.csv", "--robot", "{X}", "--out", "c.toml"),
    "export --calibration": (*EXPORT, "--calibration", "{X}"),
    "export --robot": (*EXPORT, "--robot", "{X}"),
    "export --mount": (*EXPORT, "--mount", "{X}"),
    "export --printer FILE": (*EXPORT, "--printer", "./{X}"),
    "export --solutions": ("export", "--solution", "Fin1", "--solutions", "{X}", "--no-step", "--out", "ex"),
    "optimize --robot": ("optimize", "--out", "s", "--robot", "{X}", *STUDY),
    "optimize --calibration": ("optimize", "--out", "s", "--calibration", "{X}", *STUDY),
    "pipeline --loadcell": ("pipeline", "--out", "run", "--loadcell", "{X}", *STUDY),
    "pipeline --robot": ("pipeline", "--out", "run", "--robot", "{X}", *STUDY),
    "validate TRIALS": ("validate", "{X}"),
    "validate --solutions": ("validate", "data/trials.csv", "--solutions", "{X}"),
    "validate --robot": ("validate", "data/trials.csv", "--robot", "{X}"),
    "select --calibration": ("select", "mine", "--calibration", "{X}", "--out", "sel.toml"),
    "report --solutions": ("report", "studies/paper", "--solutions", "{X}", "--out", "r.html"),
    "report --calibration": ("report", "studies/paper", "--calibration", "{X}", "--out", "r.html"),
    "report --robot": ("report", "studies/paper", "--robot", "{X}", "--out", "r.html"),
    "report --mount": ("report", "studies/paper", "--mount", "{X}", "--out", "r.html"),
    # files a command finds by name: the material a printer file names, a study's own files
    "material file": (*EXPORT,),
    "study front.csv": ("report", "studies/paper", "--out", "r.html"),
    "study store": ("front", "studies/paper", "--no-figures"),
}
#: inputs found by name: where the hostile file is put
FOUND = {"material file": "materials/VeroWhitePlus.toml", "study front.csv": "studies/paper/front.csv",
         "study store": "studies/paper/study.sqlite"}


def _special(kind: str, where):
    """Make ``where`` a special file of ``kind``; returns what to clean up."""
    if kind == "fifo":
        os.mkfifo(where)
    elif kind == "directory":
        os.mkdir(where)
    elif kind == "socket":
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.bind(str(where))
        return s
    elif kind == "device":
        os.symlink("/dev/zero", where)  # endless bytes: a reader that does not check would never end
    return None


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX special files")
@pytest.mark.parametrize("kind", ["fifo", "directory", "socket", "device"])
@pytest.mark.parametrize("name", list(INPUTS))
def test_every_input_that_is_not_a_regular_file_is_one_line_without_blocking(in_tmp_root, run_cli, name, kind):
    if name == "select --calibration":  # a study of the user's own (the shipped ones are reference data)
        shutil.copytree(in_tmp_root / "studies" / "paper", in_tmp_root / "mine")
        (in_tmp_root / "mine" / ".fin-designer.toml").unlink()
    target = in_tmp_root / FOUND.get(name, "hostile")
    if target.exists():
        target.unlink()
    rel = os.path.relpath(target, in_tmp_root)
    if kind == "socket" and len(os.fsencode(str(target))) > 100:
        pytest.skip("a socket's path is limited to 108 bytes")
    keep = _special(kind, target)
    try:
        with _deadline(60):
            code, out, err = run_cli(*[a.replace("{X}", rel) for a in INPUTS[name]])
    finally:
        if keep is not None:
            keep.close()
    what = {"fifo": "named pipe", "directory": "directory", "socket": "socket", "device": "character device"}[kind]
    _one_line_error(code, err, rf"{what}|not a regular file|is a directory|holds no")


# ---------------------------------------------------------------------------------------------
# Class 2: every URL-like, numeric and path flag parsed into range before use (cli/_common.py)

def _flags():
    """(command, flag, action) for every flag of every command that takes a value."""
    from fin_designer.cli import _subparsers, build_parser

    out = []
    for name, sub in sorted(_subparsers(build_parser()).items()):
        if name != sub.prog.split()[-1]:
            continue  # an alias (optimise)
        for a in sub._actions:
            if a.nargs == 0 or a.dest == "help":
                continue
            out.append((name, (a.option_strings or [a.dest])[0], a))
    return out


#: the positional arguments each command needs to reach its flags' parsing
POSITIONAL = {"calibrate": ["x.csv"], "compare": ["a", "b"], "front": ["s"], "report": ["s"], "select": ["s"],
              "validate": ["t.csv"]}
#: flags that take free text (a name, a list of names), not a number or a path
TEXT = {("simulate", "--solution"), ("export", "--solution"), ("export", "--name"), ("optimize", "--evaluator"),
        ("validate", "--fit"), ("plan", "--fit"), ("plan", "--ship"), ("plan", "--gaits")}


def _is_numeric(action) -> bool:
    return getattr(action.type, "bounds", None) is not None


def test_every_flag_that_takes_a_value_has_a_range_checking_parser():
    """No flag reaches a command unparsed: a number or count has declared bounds, a path is a
    path, a choice is a choice, free text is listed here on purpose."""
    from fin_designer.cli import _common

    loose = [(c, f) for c, f, a in _flags()
             if not (_is_numeric(a) or a.type in (_common.path, _common.scheduler) or a.choices is not None
                     or getattr(a.type, "__name__", "") == "_objectives" or (c, f) in TEXT)]
    assert loose == []


ABSURD = ("1e308", "-1e308", "nan", "inf", "-inf", "1" * 25, "-" + "1" * 25, "0x10", "")
NUMERIC = [(c, f) for c, f, a in _flags() if _is_numeric(a)]


@pytest.mark.parametrize("value", ABSURD)
@pytest.mark.parametrize("command,flag", NUMERIC)
def test_every_numeric_flag_refuses_an_absurd_value_in_one_line(run_cli, command, flag, value):
    argv = [command, *POSITIONAL.get(command, []), f"{flag}={value}"]
    if command == "optimize":
        argv += ["--out", "s"]
    code, out, err = run_cli(*argv)
    assert code == 2
    line = _one_line_error(code, err, rf"argument {re.escape(flag)}")
    assert "Traceback" not in line


@pytest.mark.parametrize("command,flag", NUMERIC)
def test_every_numeric_flag_refuses_minus_one_unless_its_range_allows_it(run_cli, command, flag):
    action = next(a for c, f, a in _flags() if (c, f) == (command, flag))
    low, high = action.type.bounds
    assert high < 1e300 and low > -1e300  # a real range, not just "a number"
    argv = [command, *POSITIONAL.get(command, []), f"{flag}=-1"] + (["--out", "s"] if command == "optimize" else [])
    if low <= -1:
        assert action.type("-1") == -1
    else:
        code, out, err = run_cli(*argv)
        _one_line_error(code, err, rf"argument {re.escape(flag)}: '-1' must be")


def test_flag_bounds_that_mirror_a_library_bound_agree_with_it():
    from fin_designer.simulate.settings import MAX_DURATION_S

    bounds = {(c, f): a.type.bounds for c, f, a in _flags() if _is_numeric(a)}
    assert bounds[("simulate", "--duration")][1] == MAX_DURATION_S


LONG_PATH = "/".join(["d" * 200] * 25)  # 5,024 bytes, each component legal
LONG_NAME = "n" * 300  # one component beyond NAME_MAX
PATHS = [(c, f) for c, f, a in _flags() if getattr(a.type, "__name__", "") == "path"]


@pytest.mark.parametrize("value", [LONG_PATH, LONG_NAME + "/x", ""], ids=["whole path", "component", "empty"])
@pytest.mark.parametrize("command,flag", PATHS)
def test_every_path_flag_refuses_a_path_the_filesystem_cannot_take_in_one_line(run_cli, tmp_path, monkeypatch,
                                                                               command, flag, value):
    monkeypatch.chdir(tmp_path)
    dests = {"calibrate": ["csv"], "compare": ["first", "second"], "front": ["study"], "report": ["study"],
             "select": ["study"], "validate": ["trials"]}.get(command, [])
    positional = [value if d == flag else v for d, v in zip(dests, POSITIONAL.get(command, []))]
    argv = [command, *positional] + ([] if flag in dests else [flag, value])
    if command == "optimize" and flag != "--out":
        argv += ["--out", "s"]
    code, out, err = run_cli(*argv)
    assert code == 2
    _one_line_error(code, err, r"bytes|empty path")
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("address", ["inproc://", "inproc://127.0.0.1/1/x", "ucx://host:8786", "tls://host:8786",
                                     "ws://host:8786", "http://host:8786", "tcp://host:0", "tcp://host:99999",
                                     "tcp://", "tcp://host:8786/path"])
@pytest.mark.parametrize("command", ["optimize", "pipeline"])
def test_every_scheduler_address_fin_designer_cannot_connect_with_is_one_line(run_cli, tmp_path, monkeypatch,
                                                                             command, address):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(command, "--out", "s", "--scheduler", address)
    assert code == 2
    _one_line_error(code, err, r"argument --scheduler: .*tcp://HOST:PORT")
    assert not any(tmp_path.iterdir())


# ---------------------------------------------------------------------------------------------
# Class 3: implausible values refused (schema.quantity: both ends declared, a positive floor)

def _sections():
    """Every schema Section of the package (importing every module that declares one)."""
    import importlib
    import pkgutil

    import fin_designer
    from fin_designer.schema import Section

    for info in pkgutil.walk_packages(fin_designer.__path__, "fin_designer."):
        if ".cli" in info.name or info.name.endswith("__main__"):
            continue
        importlib.import_module(info.name)
    seen, todo = [], list(Section.__subclasses__())
    while todo:
        c = todo.pop()
        seen.append(c)
        todo += c.__subclasses__()
    return seen


def test_every_number_of_every_file_format_has_a_plausible_floor_and_ceiling():
    import typing

    import msgspec

    def metas(tp):
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            base, *extra = typing.get_args(tp)
            if base is float:
                yield from (m for m in extra if isinstance(m, msgspec.Meta))
            else:
                yield from metas(base)
            return
        for arg in typing.get_args(tp):
            yield from metas(arg)

    sections = _sections()
    assert len(sections) > 15
    floats = 0
    for cls in sections:
        for name, tp in typing.get_type_hints(cls, include_extras=True).items():
            for meta in metas(tp):
                floats += 1
                where = f"{cls.__qualname__}.{name}"
                assert meta.le is not None or meta.lt is not None, where
                assert meta.ge is not None and meta.gt is None, where  # a floor, never just "> 0"
    assert floats > 50


def test_a_quantity_cannot_be_declared_without_its_floor():
    from fin_designer.schema import quantity

    for kw in ({"gt": 0.0, "le": 1.0}, {"le": 1.0}, {"ge": 0.0}):
        with pytest.raises(ValueError):
            quantity("m", **kw)


def _sub(root, src, dst, pattern, replacement):
    text = (root / src).read_text()
    new, n = re.subn(pattern, replacement, text, count=1, flags=re.M | re.S)
    assert n == 1, pattern
    (root / dst).write_text(new)
    return dst


IMPLAUSIBLE = {
    "material density 1e-300": (
        lambda r: (_sub(r, "materials/VeroWhitePlus.toml", "materials/VeroWhitePlus.toml", r"^density_kg_m3 = [\d.]+",
                        "density_kg_m3 = 1e-300"), EXPORT)[1], r"density_kg_m3 must be at least 10"),
    "a 5000 % prediction error": (
        lambda r: (*EXPORT, "--calibration", _sub(r, "calibration/calibration.toml", "c.toml",
                                                  r"(modulus_relative_sd = \[\s*)[\d.]+", r"\g<1>50.0")),
        r"modulus_relative_sd #1\] must be at most 1"),
    "an empty allowed_core_layers": (
        lambda r: (*EXPORT, "--calibration", _sub(r, "calibration/calibration.toml", "c.toml",
                                                  r"^allowed_core_layers = \[[^\]]*\]", "allowed_core_layers = []")),
        r"allowed_core_layers must have at least 1 value"),
    "water density outside its own range": (
        lambda r: ("simulate", *SIX, "--robot", _sub(r, "profiles/robot-14cm.toml", "r.toml",
                                                     r"^density_kg_m3 = 1000.0", "density_kg_m3 = 1025.0")),
        r"\[water\] density_kg_m3 1025 is outside the robot's own tolerance range, \[water\] density_min_kg_m3 "
        r"995.65 to \[water\] density_max_kg_m3 1000"),
    "fin density 1e-300": (
        lambda r: ("simulate", *SIX, "--robot", _sub(r, "profiles/robot-14cm.toml", "r.toml",
                                                     r"^density_kg_m3 = 1170.0", "density_kg_m3 = 1e-300")),
        r"\[fin\] density_kg_m3 must be at least 10"),
    "a printer's layer pitch 1e-300": (
        lambda r: (_sub(r, "materials/connex350.toml", "materials/connex350.toml", r"^layer_pitch_m = [\de.-]+",
                        "layer_pitch_m = 1e-300"), EXPORT)[1], r"layer_pitch_m must be at least 1e-06"),
    "--pitch 1e9": (lambda r: ("calibrate", "data/loadcell.csv", "--pitch", "1e9", "--out", "c2.toml"),
                    r"--pitch: '1e9' must be at most 1000 um"),
}


@pytest.mark.parametrize("name", list(IMPLAUSIBLE))
def test_an_implausible_value_in_any_file_is_one_line(in_tmp_root, run_cli, name):
    make, pattern = IMPLAUSIBLE[name]
    argv = make(in_tmp_root)
    code, out, err = run_cli(*argv)
    _one_line_error(code, err, pattern)
    assert not (in_tmp_root / "ex").exists()


# ---------------------------------------------------------------------------------------------
# Class 4: settings the store would not read are refused before a study runs (the settings are its model)

ZDT = ("--evaluator", "fin_designer.optimize.testproblems:zdt1", "--no-calibration")


@pytest.mark.parametrize("argv,pattern", [
    (("--max-power", "1e7"), None),  # the flag's own bound: 1e7 mW = 1e4 W, the store's too: accepted
    (("--max-power", "1e8"), r"argument --max-power: '1e8' must be at most"),
])
def test_max_power_beyond_what_the_store_reads_is_refused_before_any_swim(in_tmp_root, run_cli, argv, pattern):
    code, out, err = run_cli("optimize", "--out", "s", "--population", "8", "--generations", "0", "--replicates",
                             "1", "--workers", "1", "--seed", "1", *ZDT, *argv)
    if pattern is None:
        assert code == 0, err
        code, out, err = run_cli("front", "s", "--no-figures")  # the store reads back
        assert code == 0, err
    else:
        _one_line_error(code, err, pattern)
        assert not (in_tmp_root / "s").exists()


def test_the_library_refuses_settings_the_store_would_not_read_before_creating_anything(in_tmp_root):
    from fin_designer.errors import InputError
    from fin_designer.optimize.runner import run_study

    with pytest.raises(InputError, match=r"^\[problem\] max_power_W must be at most 10000.0, got 1e\+308$"):
        run_study(in_tmp_root / "s", population=8, generations=1, replicates=1, seed=1, workers=1,
                  evaluate="fin_designer.optimize.testproblems:zdt1", max_power_W=1e308,
                  modulus_bounds_Pa=(1e8, 3e9), progress=False)
    assert not (in_tmp_root / "s").exists()


# ---------------------------------------------------------------------------------------------
# Class 5: --resume with nothing to resume refuses and names the command that starts the study

@pytest.mark.parametrize("command", ["optimize", "optimise"])
@pytest.mark.parametrize("scale", [(), ("--population", "8", "--generations", "2", "--replicates", "1")],
                         ids=["paper scale", "given scale"])
@pytest.mark.parametrize("where", ["absent", "empty dir", "dir with a lock only"])
def test_resume_with_nothing_stored_refuses_and_names_the_settings(in_tmp_root, run_cli, command, scale, where):
    out = in_tmp_root / "s"
    if where != "absent":
        out.mkdir()
    if where == "dir with a lock only":  # a study lost before its first generation leaves at most this
        (out / "study.lock").write_text("")
    before = sorted(p.name for p in in_tmp_root.rglob("*"))
    code, o, err = run_cli(command, "--out", "s", "--resume", "--workers", "1", *scale)
    line = _one_line_error(code, err, r"--resume: s holds no study to continue")
    if scale:
        assert "`fin-designer optimize --out s --population 8 --generations 2 --replicates 1`" in line
    else:
        assert re.search(r"--population 200 --generations 500 --replicates 20`.*the paper's scale", line)
    assert sorted(p.name for p in in_tmp_root.rglob("*")) == before


def test_a_cluster_lost_before_the_first_generation_says_run_without_resume():
    from fin_designer.optimize.executors import ClusterLost
    from fin_designer.optimize.runner import _lost_cluster

    class Store:
        path = __import__("pathlib").Path("s/study.sqlite")

    err = _lost_cluster(ClusterLost("the Dask cluster at tcp://h:1 was lost"), Store(), None, -1)
    assert "without --resume" in str(err)


# ---------------------------------------------------------------------------------------------
# Class 10: a full disk says "disk full" with the resume command, never "damaged"

def _small_study(root, run_cli, generations="1"):
    code, out, err = run_cli("optimize", "--out", "s", "--population", "8", "--generations", generations,
                             "--replicates", "1", "--workers", "1", "--seed", "1", *ZDT)
    assert code == 0, err


@pytest.mark.parametrize("failure", ["sqlite full", "sqlite io error on a full disk", "OSError ENOSPC",
                                     "OSError EDQUOT"])
def test_a_full_disk_while_a_study_runs_says_disk_full_with_the_resume_command(in_tmp_root, run_cli, monkeypatch,
                                                                               failure):
    import errno
    import sqlite3

    from fin_designer.optimize import store as store_mod

    _small_study(in_tmp_root, run_cli)
    exc = {"sqlite full": sqlite3.OperationalError("database or disk is full"),
           "sqlite io error on a full disk": sqlite3.OperationalError("disk I/O error"),
           "OSError ENOSPC": OSError(errno.ENOSPC, "No space left on device"),
           "OSError EDQUOT": OSError(errno.EDQUOT, "Disk quota exceeded")}[failure]
    if "full disk" in failure:
        monkeypatch.setattr(store_mod, "_little_space", lambda d, least_bytes=1 << 20: True)
    original = store_mod.StudyStore.commit_generation

    def full(self, generation, records):
        raise exc

    monkeypatch.setattr(store_mod.StudyStore, "commit_generation", store_mod._guarded(full))
    code, out, err = run_cli("optimize", "--out", "s", "--resume", "--generations", "3", "--workers", "1")
    monkeypatch.setattr(store_mod.StudyStore, "commit_generation", original)
    line = _one_line_error(code, err, r"(disk is full|No space left|quota)")
    assert "damaged" not in line and "move it aside" not in line
    assert "--resume" in line
    code, out, err = run_cli("optimize", "--out", "s", "--resume", "--generations", "3", "--workers", "1")
    assert code == 0, err  # the study was not damaged: it continues


def test_a_full_disk_before_the_first_generation_says_run_again_without_resume(in_tmp_root, run_cli, monkeypatch):
    import sqlite3

    from fin_designer.optimize import store as store_mod

    def full(self, generation, records):
        raise sqlite3.OperationalError("database or disk is full")

    monkeypatch.setattr(store_mod.StudyStore, "commit_generation", store_mod._guarded(full))
    code, out, err = run_cli("optimize", "--out", "s", "--population", "8", "--generations", "1", "--replicates",
                             "1", "--workers", "1", "--seed", "1", *ZDT)
    line = _one_line_error(code, err, r"disk under s is full; nothing was stored.*without --resume")
    assert "damaged" not in line
    assert not (in_tmp_root / "s" / "study.sqlite").exists()


# ---------------------------------------------------------------------------------------------
# Class 11: the loser of two studies started on one --out is told who holds it

def test_a_study_being_created_is_in_use_not_foreign(in_tmp_root, run_cli):
    """The window of the race: the winner holds the lock and has created study.sqlite, but its
    schema is not written yet (an empty file, as SQLite leaves it at first)."""
    import fcntl

    out = in_tmp_root / "s"
    out.mkdir()
    with open(out / "study.lock", "a+") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        fh.write("process 4242 on host (fin-designer optimize --out s, started now)\n")
        fh.flush()
        (out / "study.sqlite").write_bytes(b"")
        for argv in (("optimize", "--out", "s", *STUDY, *ZDT), ("optimize", "--out", "s", "--resume", "--workers", "1")):
            code, o, err = run_cli(*argv)
            line = _one_line_error(code, err, r"s is in use by process 4242 on host")
            assert "not a fin-designer study" not in line
    code, o, err = run_cli("optimize", "--out", "s", *STUDY, *ZDT)  # the lock released: now it is foreign
    _one_line_error(code, err, r"is not a fin-designer study")


# ---------------------------------------------------------------------------------------------
# Class 8: a flag is never ignored: simulate --designs --robustness N gives every row its statistics

def test_simulate_designs_with_robustness_gives_every_row_what_one_design_gets(in_tmp_root, run_cli):
    import csv
    import json

    rows = ["0.36,1.68,9.8,3.1,0.5,0.03", "0.30,2.00,12.0,4.0,0.3,0.03"]
    (in_tmp_root / "in.csv").write_text("amplitude_rad,frequency_Hz,length_cm,height_cm,modulus_GPa,damping_ratio\n"
                                        + "\n".join(rows) + "\n")
    code, out, err = run_cli("simulate", "--designs", "in.csv", "--robustness", "4", "--out", "out.csv",
                             "--duration", "3", "--window", "1")
    assert code == 0, err
    with open(in_tmp_root / "out.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    from fin_designer.design_table import ROBUST_COLUMNS

    assert len(table) == 2 and all(c in table[0] for c in ROBUST_COLUMNS)
    for row, genes in zip(table, rows):
        a, f, L, d, E, z = genes.split(",")
        code, out, err = run_cli("simulate", "--amplitude", a, "--frequency", f, "--length", L, "--height", d,
                                 "--modulus", E, "--damping", z, "--robustness", "4", "--json", "--duration", "3",
                                 "--window", "1")
        assert code == 0, err
        one = json.loads(out)["robustness"]
        assert int(row["robust_samples"]) == one["samples"] == 4
        for key in ("invalid_fraction", "speed_m_s_median", "speed_m_s_p10", "efficiency_median"):
            assert float(row[f"robust_{key}"]) == pytest.approx(one[key], rel=1e-9, abs=1e-12), key


# ---------------------------------------------------------------------------------------------
# Class 9: tracebacks: a front of NaN results, a bad record path found only after writing

def _nan_front(root, name="nan"):
    import csv
    import shutil

    shutil.copytree(root / "studies" / "paper", root / name)
    path = root / name / "front.csv"
    lines = path.read_text().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    rows = list(csv.reader(line for line in lines if not line.startswith("#")))
    header = rows[0]
    for r in rows[1:]:
        for col in ("speed_m_s", "efficiency"):
            r[header.index(col)] = "nan"
    path.write_text("\n".join(comments + [",".join(r) for r in rows]) + "\n")
    return name


@pytest.mark.parametrize("argv", [("compare", "studies/paper", "{N}"), ("compare", "{N}", "studies/paper"),
                                  ("report", "studies/paper", "--compare", "{N}", "--out", "r.html")])
def test_a_front_whose_results_are_all_nan_is_one_line_in_every_comparison(in_tmp_root, run_cli, argv):
    name = _nan_front(in_tmp_root)
    code, out, err = run_cli(*[a.replace("{N}", name) for a in argv])
    _one_line_error(code, err, r"no design of its front.csv has a finite speed and efficiency")
    assert not (in_tmp_root / "r.html").exists()


@pytest.mark.parametrize("bad", ["a file as its directory", "a directory", "a fifo", "a name too long"])
@pytest.mark.parametrize("command", ["select", "pipeline"])
def test_a_bad_latest_solutions_record_is_refused_before_anything_is_written(in_tmp_root, run_cli, monkeypatch,
                                                                             bad, command):
    (in_tmp_root / "afile").write_text("x")
    record = {"a file as its directory": in_tmp_root / "afile" / "latest.txt",
              "a directory": in_tmp_root / "adir", "a fifo": in_tmp_root / "afifo",
              "a name too long": in_tmp_root / ("n" * 250)}[bad]
    if bad == "a directory":
        record.mkdir()
    if bad == "a fifo":
        os.mkfifo(record)
    monkeypatch.setenv("FIN_DESIGNER_LATEST_SOLUTIONS", str(record))
    if command == "select":
        _small_study(in_tmp_root, run_cli)
        argv = ("select", "s", "--no-calibration", "--robust-samples", "0", "--min-speed", "0")
    else:
        argv = ("pipeline", "--out", "run", "--population", "8", "--generations", "1", "--replicates", "1",
                "--workers", "1", "--no-step")
    before = sorted(str(p) for p in in_tmp_root.rglob("*"))
    with _deadline(120):
        code, out, err = run_cli(*argv)
    _one_line_error(code, err, r"FIN_DESIGNER_LATEST_SOLUTIONS")
    assert sorted(str(p) for p in in_tmp_root.rglob("*")) == before


# ---------------------------------------------------------------------------------------------
# Classes 6 and 7: a graded store read as graded; stale-source checks cover every gene

CORES = tuple((n, 0.1e9 * (1.2 ** (n - 14)), 0.035 - 0.0002 * n) for n in range(14, 25))
GRADED = dict(population=8, generations=1, replicates=1, seed=5, progress=False, cores=CORES, stiffness="graded",
              workers=1, evaluate="fin_designer.optimize.testproblems:zdt1")


@pytest.fixture
def graded_study(in_tmp_root):
    from fin_designer.optimize.runner import run_study

    run_study(in_tmp_root / "g", **GRADED)
    return in_tmp_root / "g"


def _sql(study, *statements):
    import sqlite3

    conn = sqlite3.connect(study / "study.sqlite")
    with conn:
        for s in statements:
            conn.execute(s)
    conn.close()


@pytest.mark.parametrize("damage", ["settings lost graded_segments", "a core_layers_N column lost"])
@pytest.mark.parametrize("command", ["front", "select", "resume"])
def test_a_graded_store_whose_columns_and_settings_disagree_is_damage(graded_study, run_cli, damage, command):
    import json
    import sqlite3

    conn = sqlite3.connect(graded_study / "study.sqlite")
    with conn:
        if damage.startswith("settings"):
            settings = json.loads(conn.execute("SELECT value FROM meta WHERE key = 'settings'").fetchone()[0])
            del settings["problem"]["graded_segments"]
            conn.execute("UPDATE meta SET value = ? WHERE key = 'settings'", (json.dumps(settings),))
        else:
            conn.execute("ALTER TABLE individuals DROP COLUMN core_layers_5")
    conn.close()
    argv = {"front": ("front", "g", "--no-figures"), "select": ("select", "g", "--robust-samples", "0"),
            "resume": ("optimize", "--out", "g", "--resume", "--generations", "2", "--workers", "1")}[command]
    def files():  # SQLite's -wal/-shm side files come and go with any reader
        return sorted(p.name for p in graded_study.iterdir() if not p.name.endswith(("-wal", "-shm")))

    before = files()
    code, out, err = run_cli(*argv)
    _one_line_error(code, err, r"graded study.*(lack graded_segments|lacks column core_layers_5)")
    assert files() == before


def test_each_segment_of_a_graded_fin_is_range_checked_as_a_uniform_fin(in_tmp_root, run_cli):
    """A graded fin's segment 3 at 29 GPa is refused as a uniform fin at 29 GPa is."""
    text = (in_tmp_root / "studies" / "graded" / "solutions.toml").read_text()
    new, n = re.subn(r"^modulus_3_Pa = .*$", "modulus_3_Pa = 2.9e10", text, count=1, flags=re.M)
    assert n == 1
    (in_tmp_root / "g.toml").write_text(new)
    code, out, err = run_cli("export", "--solution", "Fin1", "--solutions", "g.toml", "--no-step", "--out", "ex")
    lines = [line for line in err.strip().splitlines() if "error:" in line]
    assert code == 1 and len(lines) == 1 and "modulus 29 GPa is outside the calibrated range" in lines[0], err
    assert not (in_tmp_root / "ex").exists()
    code, out, err = run_cli("export", "--length", "10", "--height", "3", "--modulus", "29", "--no-step", "--out", "ex")
    assert code == 1 and "outside the calibrated range" in err


def test_stale_source_checks_cover_graded_genes(graded_study, run_cli):
    import warnings

    from fin_designer.errors import StaleSourceWarning
    from fin_designer.optimize.select import select_solutions
    from fin_designer.optimize.solutions import check_against_study, load_solutions, study_genes

    sols, path, _ = select_solutions(graded_study, count=1, min_speed_m_s=None, robust=False, record_as=None,
                                     calibration=None)
    assert len(study_genes(sols.solutions[0])) == 6 + 2 * 4
    with warnings.catch_warnings():
        warnings.simplefilter("error", StaleSourceWarning)
        assert check_against_study(load_solutions(path)) == []
    text = path.read_text()
    new, n = re.subn(r"^(modulus_4_Pa = )([\d.e+]+)$", lambda m: m.group(1) + repr(float(m.group(2)) * 1.01), text,
                     count=1, flags=re.M)
    assert n == 1
    path.write_text(new)
    with pytest.warns(StaleSourceWarning, match=r"Fin1 is not a design of its study"):
        assert check_against_study(load_solutions(path)) == ["Fin1"]


def test_a_solutions_file_of_another_study_is_not_shown_as_this_studys_fins(in_tmp_root, run_cli):
    import shutil

    from fin_designer.errors import StaleSourceWarning
    from fin_designer.optimize.solutions import solutions_of_study

    shutil.copy(in_tmp_root / "studies" / "graded" / "solutions.toml", in_tmp_root / "studies" / "paper" / "solutions.toml")
    with pytest.warns(StaleSourceWarning, match=r"names fins of the study studies/graded, not of"):
        assert solutions_of_study(in_tmp_root / "studies" / "paper") is None
    assert solutions_of_study(in_tmp_root / "studies" / "graded") is not None


def test_a_study_stored_with_the_old_water_range_resumes_with_the_profile(in_tmp_root):
    """The nominal-water check is the profile file's: a study that stored a robot from before it
    (995.65-999.70 kg/m^3 around 1000.0) resumes, also with the profile given again (tolerance
    fields never enter a nominal study's results)."""
    from msgspec.structs import replace

    from fin_designer.optimize.runner import run_study
    from fin_designer.robot import load_robot

    old = replace(load_robot(), water_density_max_kg_m3=999.70)
    kw = dict(population=8, replicates=1, seed=1, workers=1, progress=False,
              evaluate="fin_designer.optimize.testproblems:zdt1", modulus_bounds_Pa=(1e8, 3e9))
    run_study(in_tmp_root / "s", generations=1, robot=old, **kw)
    info = run_study(in_tmp_root / "s", generations=2, robot=load_robot(), resume=True, **kw)
    assert info.generations_done == 2


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX special files")
@pytest.mark.parametrize("where", ["an export's marker", "an export's build sheet", "an output of select",
                                   "an output of calibrate", "the latest-solutions record"])
def test_a_fifo_where_a_command_looks_at_its_own_files_never_blocks(in_tmp_root, run_cli, monkeypatch, where):
    """Files a command reads to recognise its own outputs (ownership) or its bookkeeping: a FIFO
    there is skipped or refused in one line, never opened for a blocking read."""
    (in_tmp_root / "ex" / "Custom").mkdir(parents=True)
    argv = {"an export's marker": (*EXPORT,), "an export's build sheet": (*EXPORT,),
            "an output of select": ("select", "studies/paper", "--out", "fifo.toml"),
            "an output of calibrate": ("calibrate", "data/loadcell.csv", "--out", "fifo.toml"),
            "the latest-solutions record": ("simulate", "--solution", "Fin1", "--duration", "2", "--window", "1")}[where]
    fifo = {"an export's marker": in_tmp_root / "ex" / "Custom" / ".fin-designer.toml",
            "an export's build sheet": in_tmp_root / "ex" / "Custom" / "Custom-build.json",
            "the latest-solutions record": in_tmp_root / "record.txt"}.get(where, in_tmp_root / "fifo.toml")
    os.mkfifo(fifo)
    if where == "the latest-solutions record":
        monkeypatch.setenv("FIN_DESIGNER_LATEST_SOLUTIONS", str(fifo))
    with _deadline(90):
        code, out, err = run_cli(*argv)
    assert "Traceback" not in err
    if code != 0:
        _one_line_error(code, err)


@pytest.mark.parametrize("name", ["FIN_DESIGNER_PROGRESS_S", "FIN_DESIGNER_DASK_NO_WORKERS_S"])
@pytest.mark.parametrize("value", ["abc", "nan", "inf", "-1", "1e308", "1" * 25])
def test_every_numeric_environment_variable_is_parsed_into_range_before_a_study(in_tmp_root, run_cli, monkeypatch,
                                                                              name, value):
    monkeypatch.setenv(name, value)
    code, out, err = run_cli("optimize", "--out", "s", *STUDY, *ZDT)
    _one_line_error(code, err, rf"{name}=.* is not a number of seconds in 0-86400; fix it or unset it")
    assert not (in_tmp_root / "s").exists()


def test_segment_core_layers_that_contradict_the_moduli_are_named(in_tmp_root, run_cli):
    text = (in_tmp_root / "studies" / "graded" / "solutions.toml").read_text()
    new, n = re.subn(r"(segment_core_layers = \[\s*\d+,\s*\d+,\s*)\d+", r"\g<1>20", text, count=1)
    assert n == 1
    (in_tmp_root / "g.toml").write_text(new)
    code, out, err = run_cli("export", "--solution", "Fin1", "--solutions", "g.toml", "--no-step", "--out", "ex")
    assert re.search(r"segment_core_layers\[3\] = 20 layers \(E [\d.]+ GPa\) is not the core of segment 3's "
                     r"modulus_3_Pa", err + out), err + out


def test_two_studies_started_on_one_out_at_once_the_loser_is_told_it_is_in_use(in_tmp_root):
    """Two real processes race for one --out, three times: each run either makes the study or is
    refused as in use (never as "not a fin-designer study"); exactly one study is made."""
    import subprocess
    import sys
    from pathlib import Path

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent), "FIN_DESIGNER_ROOT": str(in_tmp_root)}
    for round_ in range(3):
        out = f"race{round_}"
        argv = [sys.executable, "-m", "fin_designer", "optimize", "--out", out, "--population", "8", "--generations",
                "1", "--replicates", "1", "--workers", "1", "--seed", "1", *ZDT]
        procs = [subprocess.Popen(argv, cwd=in_tmp_root, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True) for _ in range(2)]
        results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
        for p in procs:
            p.stdout.close()
            p.stderr.close()
        errors = [err for code, err in results if code != 0]
        assert all("not a fin-designer study" not in e for e in errors), errors
        assert all(re.search(r"is in use by process \d+|already holds a study", e) for e in errors), errors
        assert (in_tmp_root / out / "study.sqlite").is_file()


@pytest.mark.parametrize("exc,pattern", [
    (OSError(36, "File name too long", "x" * 300), r"cannot use x+.*name is too long"),
    (OSError(28, "No space left on device", "f.csv"), r"disk is full.*studies continue with --resume"),
    (__import__("sqlite3").OperationalError("database or disk is full"), r"the disk is full .*free space, then continue"),
    (__import__("sqlite3").DatabaseError("file is not a database"), r"a study database cannot be read .*damaged"),
])
def test_an_unguarded_os_or_database_error_is_still_one_line(run_cli, monkeypatch, exc, pattern):
    """The CLI's backstop (cli.main): an error no layer words itself is one line, a full disk
    never called damage."""
    from fin_designer.cli import simulate

    def boom(args):
        raise exc

    monkeypatch.setattr(simulate, "run", boom)
    code, out, err = run_cli("simulate", *SIX)
    line = _one_line_error(code, err, pattern)
    if "full" in str(exc) or "No space" in str(exc):
        assert "damaged" not in line
