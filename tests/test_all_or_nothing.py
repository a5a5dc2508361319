"""All-or-nothing commands (docs/robustness.md): pipeline, export --all and front --figures.

Each command first runs to completion, then runs again with a late stage failing (and, for the
pipeline, with the paper's own example: another printer, refused by the stored study). The second
run is one line, and every file of the first run is exactly as it was, with no temporary left.
The study store itself is not compared: it is committed generation by generation by design.
"""

from __future__ import annotations

import shutil

import pytest

from fin_designer.errors import GeometryError

PIPELINE = ("pipeline", "--out", "run", "--population", "8", "--generations", "1", "--replicates", "1",
            "--workers", "1", "--no-step", "--count", "2", "--min-speed", "0")
SOLUTIONS = "studies/paper/solutions.toml"


def _fail(*_, **__):
    raise GeometryError("injected failure of a late stage")


def _fail_second(original):
    """``original``, failing on its second call (the second fin of an export)."""
    calls = []

    def second_fails(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            _fail()
        return original(*args, **kwargs)

    return second_fails

# name -> (argv, the directory whose files must survive, how the late stage fails: (module, attribute, replacement))
CASES = {
    "pipeline (report fails)": (PIPELINE, "run", ("fin_designer.report", "build_report", lambda _: _fail)),
    "pipeline (another printer)": (PIPELINE, "run", None),
    "export --all (second fin fails)": (("export", "--all", "--solutions", SOLUTIONS, "--no-step", "--out", "ex"), "ex",
                                        ("fin_designer.export", "_write_all", _fail_second)),
    "front --figures (Fig. 10 fails)": (("front", "S", "--figures", "S/figures"), "S",
                                        ("fin_designer.optimize.figures", "DRAW", lambda draw: {**draw, "fig10": _fail})),
}


def _files(d):
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*"))
            if p.is_file() and not p.name.startswith("study.")}


@pytest.fixture
def study(in_tmp_root):
    from fin_designer.optimize.runner import run_study

    run_study(in_tmp_root / "S", population=8, generations=2, replicates=1, seed=3, workers=1, progress=False)
    return in_tmp_root / "S"


@pytest.mark.parametrize("name", list(CASES))
def test_a_late_failure_leaves_the_earlier_run_as_it_was(in_tmp_root, study, run_cli, monkeypatch, name):
    import importlib

    argv, kept, failure = CASES[name]
    code, out, err = run_cli(*argv)
    assert code == 0, err
    before = _files(in_tmp_root / kept)
    assert before
    if failure is None:
        argv = (*argv, "--printer", "j750")
    else:
        module, attribute, make = failure
        mod = importlib.import_module(module)
        monkeypatch.setattr(mod, attribute, make(getattr(mod, attribute)))
    code, out, err = run_cli(*argv)
    assert code == 1
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("fin-designer: warning:")]
    assert len(lines) == 1 and lines[0].startswith("fin-designer: error: "), err
    assert _files(in_tmp_root / kept) == before
    leftovers = [p for p in in_tmp_root.rglob("*") if ".tmp" in p.name or ".old-" in p.name]
    assert not leftovers


def test_front_figures_onto_a_file_writes_nothing(in_tmp_root, study, run_cli):
    """`front S --figures FILE` used to fail after writing front.csv."""
    (in_tmp_root / "FILE").write_text("mine")
    code, _, err = run_cli("front", "S", "--figures", "FILE")
    assert code == 1 and "FILE is a file, not a directory" in err
    assert not (study / "front.csv").exists() and not (study / "guidelines.json").exists()


def test_export_all_with_a_name_too_long_in_bytes_writes_nothing(in_tmp_root, run_cli):
    """A 100-character CJK name is 300 bytes: refused before Fin1 is written."""
    text = (in_tmp_root / SOLUTIONS).read_text()
    (in_tmp_root / "sol.toml").write_text(text.replace('name = "Fin4"', 'name = "' + "鱼" * 100 + '"'))
    code, _, err = run_cli("export", "--all", "--solutions", "sol.toml", "--no-step", "--out", "ex")
    assert code == 1 and "(300 bytes in UTF-8); use at most 100 bytes" in err
    assert not (in_tmp_root / "ex").exists() or not list((in_tmp_root / "ex").iterdir())
    shutil.rmtree(in_tmp_root / "ex", ignore_errors=True)


# -- kill -9 mid-transaction: the next writing command finishes the swap ---------------------------
def _dead_pid() -> int:
    """The pid of a real process that has exited (free: no process has it)."""
    import subprocess
    import sys

    return int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                              text=True, check=True).stdout)


EXPORT = ("export", "--length", "10", "--height", "3", "--modulus", "0.8", "--no-step", "--name", "Mine",
          "--out", "ex")


def test_a_killed_swap_is_finished_by_the_next_run_without_losing_data(in_tmp_root, run_cli):
    """A run killed with SIGKILL leaves ``.NAME.old-PID`` (the replaced output, set aside). The next
    run of a writing command puts it back when the new output never landed, and otherwise removes
    it after moving the user's files of an old directory into the new one; a live process's is kept."""
    import os

    from fin_designer.fileio import atomic_write_text, remove_stale_temporaries
    from fin_designer.optimize.front import FRONT_KIND
    from fin_designer.ownership import Outputs

    assert run_cli(*EXPORT)[0] == 0
    ex, dead = in_tmp_root / "ex", _dead_pid()
    built = sorted(p.name for p in (ex / "Mine").iterdir())
    (ex / "Mine" / "notes.txt").write_text("my notes")

    # killed after the old export was moved aside, before the new one landed: only the backup holds
    # the user's notes; the next export puts it back, then rebuilds it keeping the notes
    os.replace(ex / "Mine", ex / f".Mine.old-{dead}")
    assert run_cli(*EXPORT)[0] == 0
    assert sorted(os.listdir(ex)) == ["Mine"]
    assert (ex / "Mine" / "notes.txt").read_text() == "my notes"
    assert sorted(p.name for p in (ex / "Mine").iterdir()) == sorted([*built, "notes.txt"])

    # killed after the new export landed, before the commit moved the user's files over: they are
    # moved into the new one, and the superseded backup goes
    old = ex / f".Mine.old-{dead}"
    shutil.copytree(ex / "Mine", old)
    (ex / "Mine" / "notes.txt").unlink()
    (old / "photo.jpg").write_text("a photo")
    assert run_cli(*EXPORT)[0] == 0
    assert sorted(os.listdir(ex)) == ["Mine"]
    assert (ex / "Mine" / "notes.txt").read_text() == "my notes" and (ex / "Mine" / "photo.jpg").exists()

    # a file: set aside as a second link, then replaced; killed with the new file in place, the
    # backup is superseded and removed by the next write of that file
    f = in_tmp_root / "front.csv"
    f.write_text("new,content\n")
    (in_tmp_root / f".front.csv.old-{dead}").write_text("old,content\n")
    atomic_write_text(f, "newer,content\n")
    assert sorted(p.name for p in in_tmp_root.glob("*front.csv*")) == ["front.csv"]

    # a rollback cut short (the new file removed, the old not yet back): the check of the next run
    # sees the user's file put back, and refuses to replace it
    f.unlink()
    (in_tmp_root / f".front.csv.old-{dead}").write_text("the user's table\n")
    with pytest.raises(Exception, match="exists and is not a front.csv written by fin-designer"):
        Outputs().file(f, FRONT_KIND)
    assert f.read_text() == "the user's table\n" and not (in_tmp_root / f".front.csv.old-{dead}").exists()

    # a running process's backup is its own, mid-swap: kept
    live = in_tmp_root / f".front.csv.old-{os.getppid()}"
    live.write_text("in use")
    assert remove_stale_temporaries(f) == [] and live.read_text() == "in use"
