"""Hostile round four, by class (issue 30; docs/robustness.md, "Classes"): each class of hostile
input is made impossible by one mechanism, and tested here over every command or file kind it
applies to. The round's own cases are kept aside: these tests are the classes."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import socket

import pytest

SIX = ("--amplitude", "0.36", "--frequency", "1.68", "--length", "9.8", "--height", "3.1", "--modulus", "0.5",
       "--damping", "0.03")
EXPORT = ("export", "--length", "10", "--height", "3", "--modulus", "0.8", "--no-step", "--out", "ex")
STUDY = ("--population", "8", "--generations", "1", "--replicates", "1", "--workers", "1")


@contextlib.contextmanager
def _deadline(seconds: int):
    """Fail instead of hanging: a read that blocks (a FIFO opened for reading) raises here."""
    def ring(signum, frame):
        raise TimeoutError(f"still running after {seconds} s: the command blocked")

    old = signal.signal(signal.SIGALRM, ring)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _one_line_error(code, err, pattern=None):
    assert code != 0, err
    lines = err.strip().splitlines()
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
    "select --calibration": ("select", "studies/paper", "--calibration", "{X}"),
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
    (in_tmp_root / "data" / "trials.csv").exists() or pytest.skip("no shipped trials")
    target = in_tmp_root / FOUND.get(name, "hostile")
    if target.exists():
        target.unlink()
    keep = _special(kind, target)
    rel = os.path.relpath(target, in_tmp_root)
    if len(rel) + len(str(in_tmp_root)) > 100 and kind == "socket":
        pytest.skip("a socket path is limited to 108 bytes")
    try:
        with _deadline(60):
            code, out, err = run_cli(*[a.replace("{X}", rel) for a in INPUTS[name]])
    finally:
        if keep is not None:
            keep.close()
    what = {"fifo": "named pipe", "directory": "directory", "socket": "socket", "device": "character device"}[kind]
    _one_line_error(code, err, rf"{what}|not a regular file|is a directory|holds no")
