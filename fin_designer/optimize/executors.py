"""Where evaluation batches run: in-process, on a local process pool, or on a Dask cluster.

All three map :func:`fin_designer.evaluation.evaluate_batch` over a list of gene arrays
(with one robot, or a :class:`~fin_designer.robot.RobotRows` cut to each batch's rows) and return
the results in order, so a study's numbers do not depend on what executed it (the
evaluator is deterministic per design and batches are re-assembled in submission order).
``slots()`` is how many batches run at once (the runner splits each generation into 4 per slot).

No worker outlives its study: :meth:`PoolExecutor.abort` terminates the workers at once (the
runner calls it on an error, Ctrl-C or SIGTERM instead of waiting for their batches), and each
worker watches its parent, so a parent killed with SIGKILL takes its workers with it: on Linux
through ``PR_SET_PDEATHSIG`` (immediate), elsewhere a watchdog thread notices within a second.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from fin_designer.errors import StudyError
from fin_designer.evaluation import Evaluation, _limit_threads, batch_robots, evaluate_batch
from fin_designer.robot import RobotProfile, RobotRows


class SerialExecutor:
    """Evaluate every batch in this process (numba keeps its own thread count)."""

    description = "serial"

    def map(self, path: str, robot: RobotProfile | RobotRows, batches: list[np.ndarray]) -> list[Evaluation]:
        return [evaluate_batch(path, r, b) for r, b in zip(batch_robots(robot, batches), batches)]

    def slots(self) -> int:
        return 1

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


def _die_with_parent(parent_pid: int) -> None:
    """Worker initializer: limit threads, then exit as soon as the parent process is gone."""
    _limit_threads()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - the watchdog still works
            pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)

    def watch():
        while True:
            time.sleep(0.5)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="fin-designer-parent-watch", daemon=True).start()


class PoolExecutor:
    """A local pool of ``workers`` processes, started with 'spawn' (no fork of a threaded parent)."""

    def __init__(self, workers: int):
        self.workers = workers
        self.description = f"process pool ({workers} workers)"
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_die_with_parent, initargs=(os.getpid(),))

    def slots(self) -> int:
        return self.workers

    def map(self, path: str, robot: RobotProfile | RobotRows, batches: list[np.ndarray]) -> list[Evaluation]:
        futures = []
        try:
            for r, b in zip(batch_robots(robot, batches), batches):  # submit too raises BrokenProcessPool
                futures.append(self._pool.submit(evaluate_batch, path, r, b, True))  # once a worker has died
            return [f.result() for f in futures]
        except BrokenProcessPool:
            raise StudyError("a worker process died (killed, or out of memory); committed generations are kept: "
                             "continue with --resume, or use --workers 1 (from a Python script, also put the call "
                             "under `if __name__ == '__main__':`, as workers are spawned)") from None
        except BaseException:
            for f in futures:
                f.cancel()
            raise

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def abort(self) -> None:
        """Stop now: terminate every worker (their batches are lost; nothing stored is)."""
        procs = list(getattr(self._pool, "_processes", {}).values())
        for proc in procs:
            with contextlib.suppress(OSError, ValueError, AttributeError):
                proc.terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)
        deadline = time.monotonic() + 3.0
        for proc in procs:
            with contextlib.suppress(OSError, ValueError, AttributeError, AssertionError):
                proc.join(max(0.0, deadline - time.monotonic()))
                if proc.is_alive():
                    proc.kill()


class ClusterLost(StudyError):
    """The Dask scheduler, or every worker, went away during a batch (not the evaluator's fault)."""


#: Seconds without a single worker before the cluster counts as lost (``FIN_DESIGNER_DASK_NO_WORKERS_S``).
NO_WORKERS_S = 60.0
#: The loggers of the Dask stack: their reconnect tracebacks are shown only with --debug.
_DASK_LOGGERS = ("distributed", "tornado", "asyncio")


def _quiet_dask() -> None:
    """Unless fin-designer's own logger is at DEBUG (the CLI's --debug), silence the Dask stack's
    logging: a lost scheduler is reported once, as one line, by :class:`ClusterLost`."""
    import logging

    if logging.getLogger("fin_designer").isEnabledFor(logging.DEBUG):
        return
    import distributed  # noqa: F401  (its import configures its loggers; silence them after it)

    names = [n for n in list(logging.root.manager.loggerDict)
             if any(n == p or n.startswith(p + ".") for p in _DASK_LOGGERS)]
    for name in {*_DASK_LOGGERS, *names}:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


class DaskExecutor:
    """Batches as tasks on a Dask distributed scheduler: its checked address (``tcp://host:port``,
    :func:`check_scheduler_address`; the client is closed with the executor) or a given Client."""

    def __init__(self, scheduler):
        from distributed import Client

        _quiet_dask()
        self._own = isinstance(scheduler, str)
        client = scheduler
        if self._own:
            try:
                client = Client(scheduler, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise StudyError(f"cannot reach the Dask scheduler at {scheduler} ({exc}); start it with "
                                 "`dask scheduler` or check the address") from None
        self.client = client
        self.address = str(client.scheduler.address)
        self.description = f"dask ({self.address})"

    def slots(self) -> int:
        return max(1, sum(self.client.nthreads().values()))

    def map(self, path: str, robot: RobotProfile | RobotRows, batches: list[np.ndarray]) -> list[Evaluation]:
        try:
            futures = [self.client.submit(evaluate_batch, path, r, b, True, pure=False)
                       for r, b in zip(batch_robots(robot, batches), batches)]
        except Exception as exc:
            raise self._lost(exc) from None
        try:
            return self._gather(futures)
        except BaseException:
            with contextlib.suppress(Exception):
                self.client.cancel(futures)
            raise

    def _gather(self, futures):
        """Wait for ``futures``, watching the cluster: a lost scheduler, or no worker for
        :data:`NO_WORKERS_S`, is a :class:`ClusterLost`; an exception of a batch itself (the
        evaluator's) is raised as it is."""
        from distributed import wait

        from fin_designer.paths import env_seconds

        limit = env_seconds("FIN_DESIGNER_DASK_NO_WORKERS_S", NO_WORKERS_S)
        alone_since = None
        while True:
            try:
                wait(futures, timeout=1.0)
                return self.client.gather(futures)
            except Exception as exc:
                if not (isinstance(exc, TimeoutError) or type(exc).__name__ == "TimeoutError"):
                    if self.client.status != "running" or _is_lost(exc):
                        raise self._lost(exc) from None
                    raise
            try:
                n_workers = len(self.client.nthreads())
            except Exception as exc:
                raise self._lost(exc) from None
            if n_workers:
                alone_since = None
                continue
            alone_since = alone_since or time.monotonic()
            if time.monotonic() - alone_since > limit:
                raise self._lost(None, f"no worker has been connected to it for {limit:g} s")

    def _lost(self, exc, why: str | None = None) -> ClusterLost:
        if why is None and "Cancelled" in type(exc).__name__:
            why = "the connection to the scheduler broke and its batches were cancelled"
        first = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else "connection lost"
        why = why or f"{type(exc).__name__}: {first}"
        err = ClusterLost(f"the Dask cluster at {self.address} was lost ({why})")
        err.detail = None if exc is None else repr(exc)
        return err

    def close(self) -> None:
        if self._own:
            with contextlib.suppress(Exception):
                self.client.close(timeout=2)

    def abort(self) -> None:
        self.close()


def _is_lost(exc: BaseException) -> bool:
    """An exception that means the cluster, not the batch, failed."""
    import concurrent.futures

    names = {type(e).__name__ for e in type(exc).__mro__}
    return bool(names & {"CommClosedError", "KilledWorker", "CancelledError", "FutureCancelledError"}) or \
        isinstance(exc, (concurrent.futures.CancelledError, ConnectionError)) or \
        "lost the connection to the scheduler" in str(exc).lower()


#: The schemes ``optimize --scheduler`` can connect to: plain TCP. ``inproc://`` reaches only a
#: scheduler inside the same process (never the case for a command), ``ucx://`` needs ucx-py,
#: ``tls://``/``wss://`` need certificates no flag passes, ``ws://`` a scheduler started for it:
#: refused in one line rather than failing inside distributed with a traceback.
_SCHEMES = ("tcp",)


def check_scheduler_address(address: str) -> str:
    """Refuse a malformed scheduler address in one line, before anything connects or is written:
    ``SCHEME://HOST:PORT`` with a known scheme and a port 1-65535 (``HOST:PORT`` means tcp)."""
    from urllib.parse import urlsplit

    from fin_designer.errors import InputError

    text = address.strip()
    full = text if "://" in text else f"tcp://{text}"
    fix = "give --scheduler as tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)"
    try:
        parts = urlsplit(full)
        port = parts.port
    except ValueError as exc:
        raise InputError(f"--scheduler {address!r} is not an address ({exc}); {fix}") from None
    if parts.scheme not in _SCHEMES:
        known = ("tls", "ucx", "ws", "wss", "inproc")
        what = "a scheme fin-designer cannot connect with" if parts.scheme in known else "unknown scheme"
        raise InputError(f"--scheduler {address!r}: {what} {parts.scheme!r} (supported: {', '.join(_SCHEMES)}); {fix}")
    if not parts.hostname or port is None or not 1 <= port <= 65535:
        raise InputError(f"--scheduler {address!r} needs a host and a port 1-65535; {fix}")
    if parts.path not in ("", "/") or parts.query or parts.fragment:
        raise InputError(f"--scheduler {address!r} has more than SCHEME://HOST:PORT; {fix}")
    return text


def make_executor(workers: int | None = None, scheduler=None):
    """Dask when ``scheduler`` (a checked address or a Client) is given; else a pool of ``workers``
    processes (default: the CPU count); ``workers=1`` evaluates in-process."""
    if scheduler is not None:
        return DaskExecutor(scheduler)
    if workers is None:
        workers = os.cpu_count() or 1
    if workers < 1:
        raise StudyError(f"workers {workers} is fewer than 1; give 1 or more")
    return SerialExecutor() if workers == 1 else PoolExecutor(workers)


def split_batches(genes: np.ndarray, n_batches: int) -> list[np.ndarray]:
    """Split (n, 6) genes into at most ``n_batches`` contiguous, nearly equal batches."""
    n_batches = max(1, min(n_batches, len(genes)))
    return [b for b in np.array_split(genes, n_batches) if len(b)]
