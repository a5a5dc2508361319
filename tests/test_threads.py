"""numba's threading layer is fixed (workqueue) so no command hangs at exit, whatever the machine has.

Each check runs in a fresh interpreter, because the layer is chosen once per process, at the first
parallel launch, and the exit is what is being tested.
"""

from __future__ import annotations

import ctypes.util
import subprocess
import sys
import textwrap

import pytest

from tests.conftest import ROOT

# Generous bounds: a loaded 2-core CI machine may need minutes for a first compile.
_BOUND_S = 900


def _python(code: str, *, timeout: float = _BOUND_S, cwd=None) -> subprocess.CompletedProcess:
    try:
        return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                              text=True, timeout=timeout, cwd=cwd)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"the process did not end within {timeout} s (hang at exit?): {exc.stderr!r:.500}")


def test_the_simulator_runs_on_workqueue_whatever_the_machine_has():
    proc = _python("""
        import numba
        from fin_designer.simulate import swim_batch
        swim_batch([[0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29]])
        print(numba.threading_layer())
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split()[-1] == "workqueue"


def test_two_threads_launching_the_batch_kernel_at_once_do_not_abort_the_process():
    """workqueue aborts a process whose threads launch parallel kernels concurrently; the launch
    lock (simulate.threads.launching) serialises them (Dask's thread workers do exactly this)."""
    proc = _python("""
        import threading
        import numpy as np
        from fin_designer.simulate import swim_batch
        genes = np.tile([0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29], (16, 1))
        ref = swim_batch(genes).speed_m_s
        out = {}
        def run(k):
            out[k] = [swim_batch(genes).speed_m_s for _ in range(3)]
        ts = [threading.Thread(target=run, args=(k,)) for k in range(3)]
        [t.start() for t in ts]
        [t.join() for t in ts]
        assert all(np.array_equal(s, ref) for v in out.values() for s in v)
        print("ok")
    """)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split()[-1] == "ok"


@pytest.mark.slow
@pytest.mark.skipif(ctypes.util.find_library("tbb") is None,
                    reason="no system TBB (libtbb12) here: the exit hang it causes cannot be reproduced; "
                           "CI installs it with prusa-slicer")
def test_the_pipeline_ends_on_a_machine_with_tbb(tmp_path):
    """Issue 30: with TBB installed numba's default picks it, and the pipeline hung at interpreter
    exit in tbb::finalize. The pipeline's CLI, in its own process with a local pool, must end."""
    default = _python("""
        import numba, numpy as np
        @numba.njit(parallel=True)
        def f(a):
            s = 0.0
            for i in numba.prange(a.size):
                s += a[i]
            return s
        f(np.ones(8))
        print(numba.threading_layer())
    """, timeout=300)
    assert default.stdout.split()[-1:] == ["tbb"], "TBB is installed but numba's default did not pick it"
    proc = _python(f"""
        import sys, numba
        from fin_designer.cli import main
        rc = main(["pipeline", "--out", {str(tmp_path / "run")!r}, "--population", "8",
                   "--generations", "2", "--replicates", "1", "--count", "1", "--workers", "2",
                   "--min-speed", "0", "--no-step"])
        print("layer", numba.threading_layer())
        sys.exit(rc)
    """, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split()[-2:] == ["layer", "workqueue"]
