"""numba's threading layer, chosen on purpose: ``workqueue``, numba's own, on every machine.

Left to its default, numba takes the first layer that loads (TBB, OpenMP, workqueue), and with
the system TBB that ``prusa-slicer`` pulls in, numba's exit hook can spin for minutes after the
work is done (numba issues 5983 and 10556); docs/model.md section 4 gives the whole story and
the measured cost of each layer (``python benchmarks/bench_threading.py``). ``workqueue`` is
compiled into numba and has no exit hook; its one limit, that two threads of a process may not
launch parallel kernels at once (numba aborts the process), is met by :func:`launching`.

The choice is numba's ``config.THREADING_LAYER``, set at import of this module (imported by
every module with a parallel kernel); it cannot change once a parallel kernel has run.
"""

from __future__ import annotations

import contextlib
import threading

import numba

numba.config.THREADING_LAYER = "workqueue"
_launch = threading.Lock()


@contextlib.contextmanager
def launching():
    """Hold the process-wide lock around one parallel kernel launch (workqueue is not thread-safe)."""
    with _launch:
        yield
