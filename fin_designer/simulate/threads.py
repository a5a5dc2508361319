"""numba's threading layer, chosen on purpose: ``workqueue``, numba's own, on every machine.

numba runs ``parallel=True`` kernels (the batch kernel's ``prange`` over chunks) on one of three
threading layers and, left to its default, takes the first that loads: TBB, then OpenMP, then
its built-in ``workqueue``. Which one a user gets therefore depends on what else the machine has
installed. Debian's ``prusa-slicer`` package pulls in the system TBB (``libtbb12``), and with TBB
loaded numba's interpreter-exit hook (``tbb::finalize``) can spin in ``sched_yield`` for many
minutes on a loaded machine after the work is done (numba issues 5983 and 10556): the pipeline
printed its summary and never exited. OpenMP (``libgomp``) is not on every machine either.

So the layer is fixed here, before any parallel kernel runs: ``workqueue`` is compiled into
numba itself, present everywhere, and has no exit hook. Its one limit is that two threads of a
process may not launch parallel kernels at the same time (numba aborts the process), so every
launch goes through :func:`launching`, which serialises them with a process-wide lock; separate
processes (the local pool, Dask's worker processes) are unaffected. The batch kernel's work is a
few coarse chunks per launch, so the layer's scheduling cost does not show:
``python benchmarks/bench_threading.py`` times the kernel on each layer the machine has, in the
same run, and docs/model.md section 8 quotes the ratios.

The choice is numba's ``config.THREADING_LAYER``; it is set at import of this module (imported
by every module with a parallel kernel) and cannot be changed once a parallel kernel has run.
"""

from __future__ import annotations

import contextlib
import threading

import numba

LAYER = "workqueue"

numba.config.THREADING_LAYER = LAYER
_launch = threading.Lock()


@contextlib.contextmanager
def launching():
    """Hold the process-wide lock around one parallel kernel launch (workqueue is not thread-safe)."""
    with _launch:
        yield
