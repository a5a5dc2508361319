"""Say so on stderr when numba compiles the simulator, instead of a silent pause.

The simulator has two compiled kernels, and a command compiles only the one it reaches: the
batch kernel (``swim_batch``, and ``swim`` without a time series) and the scalar kernel
(``swim(..., series=True)``: ``simulate --plot`` and the synthetic-trial scripts). A fresh
install (or an edit of the kernels) compiles a kernel once, in about the CPU seconds of
:data:`ESTIMATE_S` (README "Compile time" has the measurements); numba's cache
(``fin_designer/simulate/__pycache__/*.nb*``) then loads it in about a second. Inside
:func:`announced`, if numba compiles anything (a cache miss, seen through its ``numba:compile``
event), one line names the kernel and the expected time, once per kernel and process, and a
second says how long it took; on an interactive stderr (a terminal) only, so a log, a pipe or a
test's captured output gets no extra lines. A command that reaches both kernels compiles them
together first (:func:`fin_designer.simulate.warm`), under one announcement.
"""

from __future__ import annotations

import contextlib
import sys
import time

from numba.core import event

# CPU seconds of import + compile with an empty cache on the 2-core development machine
# (compilation is single-threaded, so on an idle machine this is the wall time).
ESTIMATE_S = {"batch": 25, "scalar": 25}
_LABEL = {"batch": "the simulator", "scalar": "the simulator's time-series kernel"}
_said: set[str] = set()


def message(*kernels: str) -> str:
    """The line printed when ``kernels`` ("batch", "scalar" or both, compiled together) start compiling."""
    what = " and ".join(_LABEL[k] for k in kernels)
    return f"compiling {what} (once, ~{sum(ESTIMATE_S[k] for k in kernels)} s; cached afterwards)..."


class _Announcer(event.Listener):
    """Says :func:`message` at the first compilation it hears of, and notes when that was."""

    def __init__(self, kernels: tuple[str, ...]):
        self.kernels = kernels
        self.started = None

    def on_start(self, ev):
        if self.started is None:
            _said.update(self.kernels)
            self.started = time.perf_counter()
            print(message(*self.kernels), file=sys.stderr, flush=True)

    def on_end(self, ev):
        pass


def _interactive() -> bool:
    try:
        return bool(sys.stderr.isatty())
    except (AttributeError, ValueError):  # no stderr, or a closed one
        return False


@contextlib.contextmanager
def announced(*kernels: str):
    """Print :func:`message` on stderr if numba compiles within the block (once per kernel and
    process); a block that compiles several kernels together (:func:`fin_designer.simulate.warm`)
    names them all in one line."""
    kernels = tuple(k for k in (kernels or ("batch",)) if k not in _said)
    if not kernels or not _interactive():
        yield
        return
    listener = _Announcer(kernels)
    with event.install_listener("numba:compile", listener):
        yield
    if listener.started is not None:
        print(f"compiled in {time.perf_counter() - listener.started:.0f} s", file=sys.stderr, flush=True)
