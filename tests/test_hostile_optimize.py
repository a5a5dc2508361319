"""Hostile runs of `fin-designer optimize` and `front`: damaged stores, concurrent runs, kills,
evaluators that fail, no terminal. Each gives one line and exit != 0, or a correct result."""

import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))

from fin_designer.errors import StudyError
from fin_designer.optimize.runner import run_study
from fin_designer.optimize.store import StudyLock, StudyStore
from fin_designer.optimize.testproblems import zdt1

ZDT = "fin_designer.optimize.testproblems:zdt1"
SMALL = ["--population", "8", "--generations", "3", "--replicates", "2", "--seed", "3", "--workers", "1",
         "--evaluator", ZDT, "--no-calibration"]


def _one_line(err, pattern):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fin-designer: error: "), err
    assert "Traceback" not in err
    assert re.search(pattern, lines[0]), lines[0]


def _study(root, name="s", generations=3):
    run_study(root / name, population=8, generations=generations, replicates=2, seed=3, workers=1,
              evaluate=zdt1, progress=False)
    return root / name


def test_progress_lines_without_a_terminal_survive_no_feasible_design(in_tmp_root, run_cli, monkeypatch):
    monkeypatch.setenv("FIN_DESIGNER_PROGRESS_S", "0")
    code, out, err = run_cli("optimize", "--out", "s", "--population", "2", "--generations", "3", "--replicates",
                             "1", "--seed", "1", "--workers", "1", "--evaluator", ZDT, "--no-calibration",
                             "--max-power", "1e-9")
    assert code == 0, err
    lines = err.strip().splitlines()
    assert [ln.split(" best")[0] for ln in lines] == [f"optimize: gen {g}/3" for g in (0, 1, 2, 3)], err
    assert all(re.fullmatch(r"optimize: gen \d/3 best speed - cm/s best efficiency - % HV 0 m/s", ln) for ln in lines), err
    assert "best         speed -, efficiency -" in out


def test_progress_lines_report_the_best_designs(in_tmp_root, run_cli, monkeypatch):
    monkeypatch.setenv("FIN_DESIGNER_PROGRESS_S", "0")
    code, out, err = run_cli("optimize", "--out", "s", *SMALL)
    assert code == 0, err
    last = err.strip().splitlines()[-1]
    m = re.fullmatch(r"optimize: gen 3/3 best speed ([\d.]+) cm/s best efficiency ([\d.]+) % HV ([\d.e-]+) m/s", last)
    assert m, err
    store = StudyStore.open(in_tmp_root / "s")
    try:
        g = [r for r in store.generations() if r["generation"] == 3]
    finally:
        store.close()
    assert float(m.group(1)) == pytest.approx(max(r["best_speed_m_s"] for r in g) * 100, rel=1e-3)
    assert float(m.group(2)) == pytest.approx(max(r["best_efficiency"] for r in g) * 100, rel=1e-3)


def test_a_second_run_on_a_held_study_names_the_holder(in_tmp_root, run_cli):
    _study(in_tmp_root)
    with StudyLock(in_tmp_root / "s"):
        code, out, err = run_cli("optimize", "--out", "s", "--resume", "--generations", "4", "--workers", "1")
    assert code != 0
    _one_line(err, rf"s is in use by process {os.getpid()} on .* started .*\); wait for it to finish")
    code, out, err = run_cli("optimize", "--out", "s", "--resume", "--generations", "4", "--workers", "1")
    assert code == 0, err  # the lock went with its holder


def test_the_lock_dies_with_its_process(in_tmp_root):
    _study(in_tmp_root)
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time\n"
                               "from fin_designer.optimize.store import StudyLock\n"
                               f"lock = StudyLock({str(in_tmp_root / 's')!r}).acquire(); print('held', flush=True); "
                               "time.sleep(60)"], stdout=subprocess.PIPE, text=True, env=ENV)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(StudyError, match=rf"in use by process {holder.pid} "):
            StudyLock(in_tmp_root / "s").acquire()
    finally:
        holder.kill()
        holder.wait()
    StudyLock(in_tmp_root / "s").acquire().release()  # a killed holder leaves no stale lock


def _advice_is_not_circular(line):
    assert "mv " in line and "study.damaged.sqlite" in line and "fin-designer optimize --out" in line
    assert "--resume" not in line


@pytest.mark.parametrize("page_no", [3, 4])  # an index page; the root page of the designs table
def test_a_garbage_page_is_refused_on_resume_and_by_front(in_tmp_root, run_cli, page_no):
    s = _study(in_tmp_root)
    db = s / "study.sqlite"
    data = bytearray(db.read_bytes())
    page = 4096
    assert len(data) > 4 * page
    data[(page_no - 1) * page:page_no * page] = os.urandom(page)
    db.write_bytes(bytes(data))
    code, out, err = run_cli("optimize", "--out", "s", "--resume", "--generations", "5", "--workers", "1")
    assert code != 0
    _one_line(err, r"study.sqlite (is damaged|is not a readable study database)")
    _advice_is_not_circular(err)
    code, out, err = run_cli("front", "s")
    if page_no == 3 and code == 0:
        return  # front never reads that index: its output is right
    assert code != 0
    _one_line(err, r"study.sqlite")
    _advice_is_not_circular(err)


@pytest.mark.parametrize("column, value", [("efficiency", 5.7e182), ("amplitude_rad", 7.0), ("speed_m_s", float("inf"))])
def test_flipped_values_are_refused_on_resume_and_by_front(in_tmp_root, run_cli, column, value):
    s = _study(in_tmp_root)
    conn = sqlite3.connect(s / "study.sqlite")
    with conn:
        conn.execute(f"UPDATE individuals SET {column} = ? WHERE id = (SELECT individual_id FROM population "
                     "WHERE replicate = 0 AND slot = 0)", (value,))
        conn.execute("UPDATE individuals SET feasible = 1 WHERE id = (SELECT individual_id FROM population "
                     "WHERE replicate = 0 AND slot = 0)")
    conn.close()
    for argv in (["optimize", "--out", "s", "--resume", "--generations", "5", "--workers", "1"], ["front", "s"]):
        code, out, err = run_cli(*argv)
        assert code != 0, argv
        _one_line(err, rf"study.sqlite: a stored {column}")
        _advice_is_not_circular(err)


def test_a_failing_evaluator_is_one_line_and_leaves_no_study(in_tmp_root, run_cli):
    code, out, err = run_cli("optimize", "--out", "s", "--population", "4", "--generations", "1", "--replicates",
                             "1", "--workers", "1", "--evaluator", "builtins:len", "--no-calibration")
    assert code != 0
    _one_line(err, r"the evaluator builtins:len failed \(\w+Error: .*\); .*fix --evaluator")
    assert not (in_tmp_root / "s").exists()


def test_out_is_a_file(in_tmp_root, run_cli):
    (in_tmp_root / "f").write_text("x")
    code, out, err = run_cli("optimize", "--out", "f", *SMALL)
    assert code != 0
    _one_line(err, r"f is a file, not a study directory; choose another --out")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_out_in_a_read_only_directory(in_tmp_root, run_cli):
    ro = in_tmp_root / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    code, out, err = run_cli("optimize", "--out", "ro/s", *SMALL)
    assert code != 0
    _one_line(err, r"ro/s")


def test_disk_full_while_committing_is_one_line(in_tmp_root, run_cli, monkeypatch):
    from fin_designer.optimize import store as store_mod

    def full(self, generation, records):
        raise sqlite3.OperationalError("database or disk is full")

    monkeypatch.setattr(store_mod.StudyStore, "commit_generation", store_mod._guarded(full))
    code, out, err = run_cli("optimize", "--out", "s", *SMALL)
    assert code != 0
    # before the first generation nothing is stored (the empty study is removed): run again, not --resume
    _one_line(err, r"the disk under s is full; nothing was stored .*free space and run the same command again, "
                   r"without --resume")


def _children(pid):
    """Pids of every process whose parent is ``pid`` (Linux /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc to find the workers")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_no_worker_outlives_a_killed_optimize_by_5_s(in_tmp_root, sig):
    env = dict(ENV, FIN_DESIGNER_ROOT=str(in_tmp_root))
    proc = subprocess.Popen([sys.executable, "-m", "fin_designer", "optimize", "--out", "s", "--population", "200",
                             "--generations", "100000", "--replicates", "4", "--seed", "1", "--workers", "2",
                             "--evaluator", ZDT, "--no-calibration"], env=env, cwd=in_tmp_root,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    kids = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            kids = _children(proc.pid)
            done = (in_tmp_root / "s" / "study.sqlite").exists() and len(kids) >= 2
            if done:
                conn = sqlite3.connect(in_tmp_root / "s" / "study.sqlite", timeout=5)
                try:
                    n = conn.execute("SELECT COUNT(*) FROM generations").fetchone()[0]
                except sqlite3.Error:
                    n = 0
                conn.close()
                if n > 0:
                    break
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.2)
        else:
            pytest.fail("the study never got going")
        kids = _children(proc.pid)
        assert len(kids) >= 2
        proc.send_signal(sig)
        proc.wait(timeout=30)
        t_dead = time.monotonic()
        while any(_alive(k) for k in kids) and time.monotonic() - t_dead < 5:
            time.sleep(0.1)
        survivors = [k for k in kids if _alive(k)]
        assert not survivors, f"{len(survivors)} processes outlived the parent by 5 s"
        if sig == signal.SIGTERM:
            err = proc.stderr.read()
            assert proc.returncode == 143
            assert err.strip().splitlines()[-1] == ("fin-designer: error: stopped by SIGTERM; finished work is kept "
                                                    "(studies continue with --resume)"), err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for k in set(kids) | set(_children(proc.pid)):  # never leave a stray process behind
            try:
                os.kill(k, signal.SIGKILL)
            except ProcessLookupError:
                pass


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc to find the workers")
def test_a_killed_worker_is_one_line_that_says_resume(in_tmp_root):
    env = dict(ENV, FIN_DESIGNER_ROOT=str(in_tmp_root))
    proc = subprocess.Popen([sys.executable, "-m", "fin_designer", "optimize", "--out", "s", "--population", "200",
                             "--generations", "100000", "--replicates", "4", "--seed", "1", "--workers", "2",
                             "--evaluator", ZDT, "--no-calibration"], env=env, cwd=in_tmp_root,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    kids = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            kids = _children(proc.pid)
            workers = [k for k in kids if "resource_tracker" not in Path(f"/proc/{k}/cmdline").read_bytes().decode(
                errors="replace")] if kids else []
            if len(workers) >= 2 and (in_tmp_root / "s" / "study.sqlite").exists():
                time.sleep(1.0)
                break
            time.sleep(0.2)
        else:
            pytest.fail("the study never got going")
        os.kill(workers[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 1
        lines = [ln for ln in err.strip().splitlines() if not ln.startswith("optimize: gen ")]  # progress
        assert len(lines) == 1 and "Traceback" not in err, err
        assert lines[0].startswith("fin-designer: error: a worker process died (killed, or out of memory); "
                                   "committed generations are kept: continue with --resume"), lines[0]
        survivors = [k for k in kids if _alive(k)]
        t0 = time.monotonic()
        while survivors and time.monotonic() - t0 < 5:
            time.sleep(0.1)
            survivors = [k for k in kids if _alive(k)]
        assert not survivors
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for k in kids:
            try:
                os.kill(k, signal.SIGKILL)
            except ProcessLookupError:
                pass
