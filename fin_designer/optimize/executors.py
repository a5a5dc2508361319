"""Where evaluation batches run: in-process, on a local process pool, or on a Dask cluster.

All three map :func:`fin_designer.optimize.evaluation.evaluate_batch` over a list of gene arrays
and return the results in order, so a study's numbers do not depend on what executed it (the
evaluator is deterministic per design and batches are re-assembled in submission order).
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from fin_designer.errors import StudyError
from fin_designer.optimize.evaluation import Evaluation, _limit_threads, evaluate_batch
from fin_designer.robot import RobotProfile


class SerialExecutor:
    """Evaluate every batch in this process (numba keeps its own thread count)."""

    description = "serial"

    def map(self, path: str, robot: RobotProfile, batches: list[np.ndarray]) -> list[Evaluation]:
        return [evaluate_batch(path, robot, b) for b in batches]

    def close(self) -> None:
        pass


class PoolExecutor:
    """A local pool of ``workers`` processes, started with 'spawn' (no fork of a threaded parent)."""

    def __init__(self, workers: int):
        self.workers = workers
        self.description = f"process pool ({workers} workers)"
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_limit_threads)

    def map(self, path: str, robot: RobotProfile, batches: list[np.ndarray]) -> list[Evaluation]:
        futures = [self._pool.submit(evaluate_batch, path, robot, b, True) for b in batches]
        try:
            return [f.result() for f in futures]
        except BrokenProcessPool:
            raise StudyError("a worker process died; when calling run_study from a script, put the call under "
                             "`if __name__ == '__main__':` (workers are spawned), or use --workers 1") from None
        except BaseException:
            for f in futures:
                f.cancel()
            raise

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """Batches as tasks on a Dask distributed scheduler (``tcp://host:port``) or a given Client."""

    def __init__(self, scheduler=None, client=None):
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover - dask is a dependency
            raise StudyError("Dask distributed is not installed; pip install 'dask[distributed]'") from None
        self._own = client is None
        if client is None:
            try:
                client = Client(scheduler, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise StudyError(f"cannot reach the Dask scheduler at {scheduler} ({exc}); start it with "
                                 "`dask scheduler` or check the address") from None
        self.client = client
        self.description = f"dask ({client.scheduler.address})"

    def map(self, path: str, robot: RobotProfile, batches: list[np.ndarray]) -> list[Evaluation]:
        futures = [self.client.submit(evaluate_batch, path, robot, b, True, pure=False) for b in batches]
        try:
            return self.client.gather(futures)
        except BaseException:
            self.client.cancel(futures)
            raise

    def close(self) -> None:
        if self._own:
            self.client.close()


def make_executor(workers: int | None = None, scheduler=None):
    """Dask when ``scheduler`` (address or Client) is given; else a pool of ``workers`` processes
    (default: the CPU count); ``workers=1`` evaluates in-process."""
    if scheduler is not None:
        if isinstance(scheduler, str):
            return DaskExecutor(scheduler=scheduler)
        return DaskExecutor(client=scheduler)
    if workers is None:
        workers = os.cpu_count() or 1
    if workers < 1:
        raise StudyError(f"workers must be >= 1, got {workers}")
    return SerialExecutor() if workers == 1 else PoolExecutor(workers)


def split_batches(genes: np.ndarray, n_batches: int) -> list[np.ndarray]:
    """Split (n, 6) genes into at most ``n_batches`` contiguous, nearly equal batches."""
    n_batches = max(1, min(n_batches, len(genes)))
    return [b for b in np.array_split(genes, n_batches) if len(b)]
