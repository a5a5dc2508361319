"""A lost cluster is one line (docs/robustness.md): a real Dask scheduler and worker (separate
processes) run a study; the scheduler, or every worker, is killed mid-study. `optimize` says so in
one line (which generation is stored, how to resume), shows none of distributed's reconnect
tracebacks, and the study then resumes on this machine to exactly the uninterrupted result.

Robust under load: the study's evaluator is a paced ZDT1 (tests/paced_evaluator.py: nothing to
compile in the worker, at least 50 ms a generation, so the kill always lands mid-study), every wait
is on a condition (the worker connected, 3 generations stored, optimize exited) with a generous
bound, and a bound that runs out fails with what was being waited for."""

from __future__ import annotations

import os
import re
import signal
import socket
import sqlite3
import subprocess
import sys
import time

import pytest

from test_optimize_runner import assert_same_study

GENERATIONS = 80
STUDY = ("--population", "8", "--replicates", "1", "--seed", "7", "--generations", str(GENERATIONS),
         "--evaluator", "paced_evaluator:paced_zdt1")
TESTS = os.path.dirname(os.path.abspath(__file__))
#: Bounds of the waits (s): far above what an idle machine needs (about 5, 1 and 5 s), so only a
#: hung step fails, and with a message naming it.
START_S, GOING_S, LOST_S = 300.0, 600.0, 300.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _generations(db) -> int:
    try:
        conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1)
        try:
            return conn.execute("SELECT count(*) FROM generations").fetchone()[0]
        finally:
            conn.close()
    except sqlite3.Error:
        return 0


def _wait_for_worker(address: str, timeout_s: float = START_S) -> None:
    from distributed import Client

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with Client(address, timeout=5) as c:
                if c.nthreads():
                    return
        except OSError:
            pass
        time.sleep(0.5)
    pytest.fail(f"the Dask worker did not connect to {address} within {timeout_s:g} s")


def _start(args, env):
    return subprocess.Popen([sys.executable, "-m", *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=env, start_new_session=True)


@pytest.mark.slow
@pytest.mark.parametrize("lose", ["scheduler", "every worker"])
def test_a_lost_cluster_is_one_line_and_the_study_resumes_exactly(in_tmp_root, run_cli, lose):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "FIN_DESIGNER_DASK_NO_WORKERS_S": "3", "FIN_DESIGNER_PROGRESS_S": "3600",
           "PYTHONPATH": os.pathsep.join(p for p in (TESTS, os.environ.get("PYTHONPATH")) if p)}
    scheduler = _start(["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
                        "--no-dashboard"], env)
    worker = _start(["distributed.cli.dask_worker", address, "--nworkers", "1", "--nthreads", "1",
                     "--no-dashboard"], env)
    opt = None
    try:
        _wait_for_worker(address)
        opt = subprocess.Popen([sys.executable, "-m", "fin_designer", "optimize", "--out", "s", *STUDY,
                                "--scheduler", address], cwd=in_tmp_root, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + GOING_S
        while (stored := _generations(in_tmp_root / "s" / "study.sqlite")) < 3:
            assert opt.poll() is None, opt.communicate()
            if time.monotonic() > deadline:
                pytest.fail(f"the study stored {stored} of 3 generations within {GOING_S:g} s on the cluster")
            time.sleep(0.2)
        os.killpg((scheduler if lose == "scheduler" else worker).pid, signal.SIGKILL)
        try:
            _, err = opt.communicate(timeout=LOST_S)
        except subprocess.TimeoutExpired:
            pytest.fail(f"optimize did not stop within {LOST_S:g} s of losing the {lose}")
    finally:
        for p in (scheduler, worker):  # each in its own session: the group takes a nanny's children too
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        if opt is not None and opt.poll() is None:
            opt.kill()
            opt.wait()
    assert opt.returncode == 1, err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("optimize: ")]  # scale, estimate, progress
    assert len(lines) == 1, err
    line = lines[0]
    assert line.startswith(f"fin-designer: error: the Dask cluster at {address} was lost"), line
    assert re.search(rf"the study is safe: generation \d+ of {GENERATIONS} is stored in s/study.sqlite", line), line
    assert "--resume" in line and "fix --evaluator" not in line and "Traceback" not in err
    # resumed on this machine, it is exactly the study an uninterrupted run gives
    code, _, err = run_cli("optimize", "--out", "s", "--resume", "--workers", "1")
    assert code == 0, err
    code, _, err = run_cli("optimize", "--out", "whole", *STUDY, "--workers", "1")
    assert code == 0, err
    assert_same_study(in_tmp_root / "whole", in_tmp_root / "s")

