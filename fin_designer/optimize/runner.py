"""Run a design study: replicates of NSGA-II advanced in lockstep, stored, resumable exactly.

Each generation every replicate asks pymoo for offspring, all offspring are evaluated together
(split into batches for the executor), each replicate is told its results, and the generation is
committed to the store in one transaction. Generation 0 is the random initial population;
generations 1..G are the evolved ones, so a study evaluates about population * (G + 1) designs
per replicate.

Exact resume (docs/study.md "Resume guarantee"): all randomness comes from
:func:`generation_rng`, and the survivors with their rank and crowding are rebuilt bit for bit
from the store.

Always finishing: one process at a time writes a study (:class:`~fin_designer.optimize.store.StudyLock`);
SIGTERM is turned into an orderly stop (the generation in flight is dropped, the workers are
terminated, exit status 143); a study that fails before its first generation is committed is
removed again rather than left empty; an evaluator that raises is reported in one line.
"""

from __future__ import annotations

import contextlib
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fin_designer.errors import FinDesignerError, StudyError, Terminated
from fin_designer.evaluation import DEFAULT_EVALUATOR, Evaluation
from fin_designer.genome import DISPLAY_UNITS, GENE_NAMES, gene_index
from fin_designer.optimize import pymoo_adapter
from fin_designer.optimize.executors import (NO_WORKERS_S, ClusterLost, SerialExecutor, check_scheduler_address,
                                             make_executor, split_batches)
from fin_designer.optimize.problem import FinProblem, hypervolume_unit, objectives_and_constraints, objectives_of
from fin_designer.optimize.scale import PAPER_SCALE
from fin_designer.optimize.state import (StudyRequest, StudySettings, combined_stats, evaluation_of, open_or_create,
                                         rebuild_population, set_results)
from fin_designer.optimize.store import LOCK_NAME, StudyLock, db_path, remove_study_files
from fin_designer.ownership import check_name_length, check_not_reference, foreign_sqlite, study_store
from fin_designer.paths import env_seconds
from fin_designer.simulate.evaluate import shown

DEFAULTS = PAPER_SCALE  # the paper's scale (fin_designer.optimize.scale)


@dataclass(frozen=True)
class StudyInfo:
    """Summary of a study after :func:`run_study` (SI)."""

    study_dir: Path
    settings: StudySettings
    generations_done: int
    resumed_from: int
    n_evaluated: int
    best_speed_m_s: float
    best_efficiency: float
    hypervolume: float
    executor: str
    elapsed_s: float
    best: dict  #: objective field -> best feasible value (SI), None if none

    @property
    def complete(self) -> bool:
        return self.generations_done >= self.settings.generations

    def as_dict(self) -> dict:
        """The summary as `optimize --json` prints it (SI, the unit in every key): the settings'
        genome bounds by gene name, the damping table as {modulus_Pa: [...], damping_ratio: [...]}."""
        s = self.settings
        problem = s.problem.as_dict()
        problem |= {side: dict(zip(GENE_NAMES, problem[side])) for side in ("lower", "upper")}
        if table := problem["damping_table"]:
            problem["damping_table"] = {"modulus_Pa": [r[0] for r in table], "damping_ratio": [r[1] for r in table]}
        return {"study_dir": self.study_dir, "settings": {**s.as_dict(), "problem": problem},
                "generations_done": self.generations_done,
                "resumed_from": self.resumed_from, "complete": self.complete, "n_evaluated": self.n_evaluated,
                "best_speed_m_s": self.best_speed_m_s, "best_efficiency": self.best_efficiency,
                "best": self.best,
                "hypervolume": self.hypervolume, "hypervolume_unit": hypervolume_unit(s.problem.objectives),
                "executor": self.executor, "elapsed_s": self.elapsed_s,
                "stiffness_mode": "printable_cores" if s.problem.printable else "continuous_modulus",
                "stiffness": s.problem.stiffness.kind}

    def summary_lines(self) -> list[str]:
        """The summary as `optimize` prints it (display units), ending with the next command."""
        s, best = self.settings, self.best
        objectives = objectives_of(s.problem.objectives)
        E, E_i, Z = DISPLAY_UNITS["modulus_Pa"], gene_index("modulus_Pa"), gene_index("damping_ratio")
        lo, hi = s.problem.lower[E_i], s.problem.upper[E_i]
        limit = "none" if s.problem.max_power_W is None else f"{shown('power_W', s.problem.max_power_W):.4g} mW"
        zlo, zhi = s.problem.lower[Z], s.problem.upper[Z]
        zeta = (f"damping from the core ({zlo:.3g}-{zhi:.3g}, calibrated)" if s.problem.damping_derived
                else f"damping {zlo:.3g}-{zhi:.3g} (searched)")
        margin = s.problem.max_joint_angle_rad
        bests = []
        for o in objectives:
            v = best.get(o.field)
            bests.append(f"{o.display} " + ("-" if v is None else f"{v * o.scale:.4g}" + (f" {o.unit}" if o.unit else "")))
        return [
            f"study        {self.study_dir}",
            f"settings     population {s.population}, generations {s.generations}, replicates {s.replicates}, seed {s.seed}",
            f"problem      E {E.show(lo):.4g}-{E.show(hi):.4g} {E.unit}, {zeta}, MAX_POWER {limit}, evaluator {s.evaluator}",
            f"stiffness    {s.problem.stiffness.mode}",
            "objectives   " + ", ".join(f"{o.sense} {o.label}" for o in objectives)
            + (f" (robust: 10th percentile speed and mean efficiency over {s.problem.robust_samples} tolerance samples, "
               f"every sample valid)" if s.problem.robust_samples else ""),
            "margin       " + (f"largest joint angle <= {margin:.3g} rad (fold cliff margin)" if margin is not None
                               else "none (validity only)"),
            f"progress     generation {self.generations_done}/{s.generations}"
            + (f" (resumed after {self.resumed_from})" if self.resumed_from >= 0 else "")
            + f", {self.n_evaluated} designs evaluated, {self.elapsed_s:.1f} s on {self.executor}",
            f"best         {', '.join(bests)}, hypervolume {self.hypervolume:.4g} {hypervolume_unit(s.problem.objectives)}",
            f"next         fin-designer front {self.study_dir} --figures {self.study_dir}/figures"]


def generation_rng(seed: int, replicate: int, generation: int) -> np.random.Generator:
    """The random generator of one (replicate, generation): independent of any earlier draw."""
    return np.random.default_rng([seed, replicate, generation])


def run_study(out_dir, *, workers: int | None = None, scheduler=None, resume: bool = False,
              progress: bool | None = True, batches_per_worker: int = 4, force: bool = False, fresh: bool = False,
              **settings) -> StudyInfo:
    """Run (or with ``resume=True`` continue) the study stored in ``out_dir``.

    ``settings``: the study's, as keywords (population, generations, ..., planform: the fields of
    :class:`~fin_designer.optimize.state.StudyRequest`, which says what each means and defaults to).
    ``workers``/``scheduler`` choose where batches run and never change the results.
    ``progress``: ``True`` shows a bar on a terminal, ``None``/``False`` never.
    ``force``: write into a shipped reference study (``studies/paper``, ``studies/graded``; refused
    otherwise, :func:`fin_designer.ownership.check_not_reference`).
    ``fresh``: delete a study already stored in ``out_dir`` and start over; done only once the
    study's lock is held, so a study another process is running is refused before anything is
    removed.
    """
    requested = StudyRequest(**settings)
    if isinstance(scheduler, str):
        scheduler = check_scheduler_address(scheduler)  # before anything is written
    for name, default in (("FIN_DESIGNER_PROGRESS_S", 5.0), ("FIN_DESIGNER_DASK_NO_WORKERS_S", NO_WORKERS_S)):
        env_seconds(name, default)  # read mid-run: a bad value is refused now, before anything is written
    out_dir = check_name_length(Path(out_dir), "--out")
    check_not_reference(out_dir, force, "--out")
    db = db_path(out_dir)
    if fresh and db.is_file() and not study_store(db):
        raise StudyError(f"{db} is not a fin-designer study; --fresh removes only a study, so nothing was "
                         "removed: choose another --out")
    if db.is_file() and not fresh and ((not resume and not study_store(db)) or foreign_sqlite(db)):  # before the lock
        holder = StudyLock(out_dir).holder()
        if holder is not None:  # a study being created this instant: its schema is not written yet
            raise StudyError(f"{out_dir} is in use by {holder}; wait for it to finish or stop it, then continue "
                             "with --resume")
        raise StudyError(f"{db} exists and is not a fin-designer study (another program's file, or "
                         "a damaged study); nothing was changed: choose another --out")
    if resume and not db.exists():
        raise StudyError(_nothing_to_resume(out_dir, requested))
    lock_existed = (out_dir / LOCK_NAME).exists()
    lock = StudyLock(out_dir).acquire()
    try:
        if fresh:  # only now that the lock is held: a study another process runs is never removed
            remove_study_files(out_dir, keep_dir=True)
            resume = False
        with _sigterm_stops():
            new_store = not db_path(out_dir).exists()
            store, settings, robot, start = open_or_create(out_dir, requested, resume, DEFAULTS)
            try:
                return _run(store, settings, robot, start, workers, scheduler, progress, batches_per_worker)
            except BaseException as exc:
                if new_store and _nothing_committed(store):
                    store.close()
                    remove_study_files(out_dir)  # a study that never ran leaves nothing behind
                    if getattr(exc, "disk_full", False):  # nothing to resume: say so, not "--resume"
                        raise StudyError(f"the disk under {out_dir} is full; nothing was stored (the study stopped "
                                         "before its first generation); free space and run the same command "
                                         "again, without --resume") from None
                raise
            finally:
                store.close()
    finally:
        lock.release()
        if not db_path(out_dir).exists():
            with contextlib.suppress(OSError):
                lock.path.unlink()
                out_dir.rmdir()
        elif not lock_existed and not study_store(db_path(out_dir)):  # not our file: leave no trace beside it
            with contextlib.suppress(OSError):
                lock.path.unlink()


def _nothing_to_resume(out_dir: Path, requested: StudyRequest) -> str:
    """--resume with no stored study: never start one silently (at the paper's scale, when the
    scale flags were left out); name the command that starts it, with the scale it would have."""
    scale = {name: getattr(requested, name) for name in ("population", "generations", "replicates")}
    flags = [f"--{name} {DEFAULTS[name] if value is None else value}" for name, value in scale.items()]
    if requested.seed is not None:
        flags.append(f"--seed {requested.seed}")
    left = [name for name, value in scale.items() if value is None]
    note = (f" ({', '.join(left)} as the defaults, the paper's scale; give smaller ones for a quick study)"
            if left else "")
    return (f"--resume: {out_dir} holds no study to continue (no study.sqlite; a study stopped "
            f"before its first generation was stored keeps nothing); start it without --resume: "
            f"`fin-designer optimize --out {out_dir} {' '.join(flags)}`{note}")


def _nothing_committed(store) -> bool:
    try:
        return store.conn.execute("SELECT COUNT(*) FROM generations").fetchone()[0] == 0
    except Exception:
        return False


@contextlib.contextmanager
def _sigterm_stops():
    """While active (main thread only), SIGTERM raises :class:`Terminated`, so the study stops like
    on Ctrl-C: the workers are terminated and every committed generation is kept."""

    def stop(signum, frame):
        raise Terminated("stopped by SIGTERM; committed generations are kept, continue with --resume")

    old = None
    if threading.current_thread() is threading.main_thread():
        with contextlib.suppress(ValueError, OSError):  # pragma: no cover - not the main interpreter
            old = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)


def _run(store, settings, robot, start, workers, scheduler, progress, batches_per_worker) -> StudyInfo:
    t0 = time.perf_counter()
    executor = make_executor(workers, scheduler)
    try:
        n_workers = executor.slots()
        n_batches = 1 if isinstance(executor, SerialExecutor) else n_workers * batches_per_worker
        algs = _algorithms(settings, store, start)
        if progress is True and study_swims(settings, start):  # nothing left to run: nothing to announce
            print(announcement(settings, start, n_workers, store.path.parent), file=sys.stderr, flush=True)
        from fin_designer.progress import PeriodicLines, progress as make_bar

        bar = make_bar(total=settings.replicates * (settings.generations + 1), desc="optimize",
                       enabled=None if progress is True else False, unit="rep-gen")
        bar.update(settings.replicates * (start + 1))
        # plain progress lines when there is no terminal for a bar (CI, nohup, a log file)
        log = PeriodicLines() if progress is True and not sys.stderr.isatty() else None
        try:
            for gen in range(start + 1, settings.generations + 1):
                t_gen = time.perf_counter()
                try:
                    records = _advance(settings, robot, algs, gen, executor, n_batches)
                except ClusterLost as exc:
                    raise _lost_cluster(exc, store, settings, gen - 1) from None
                store.commit_generation(gen, records)
                if progress is True and gen == start + 2 and gen < settings.generations:
                    # the second generation of this run: the first timed without the start-up
                    estimate = measured_estimate(settings, gen, time.perf_counter() - t_gen)
                    if bar.disable:
                        print(estimate, file=sys.stderr, flush=True)
                    else:
                        bar.write(estimate)
                for rec, alg in zip(records, algs):  # freshly stored survivors get their database ids
                    for ind in alg.pop:
                        if (i := ind.get("db_id")) < 0:
                            ind.set("db_id", rec["new_ids"][-1 - i])
                bar.update(settings.replicates)
                if not bar.disable or log is not None:
                    text = _postfix(settings, algs, gen)
                    bar.set_postfix_str(text)
                    if log is not None:
                        log.line(f"optimize: {text}", final=gen == settings.generations)
        finally:
            bar.close()
        info = _info(store, settings, start, executor.description, time.perf_counter() - t0)
    except BaseException:  # an error, Ctrl-C or SIGTERM: the workers are terminated, not waited for
        executor.abort()
        raise
    executor.close()
    return info


#: Swims per second of one worker process, for the estimate a study announces when it starts:
#: measured on the 2-core reference machine nearly idle, 404,000 swims in 155.9 s on --workers 2
#: (docs/study.md "Scale and time"). A loaded machine is slower; the second generation measures it.
SWIMS_PER_S_PER_WORKER = 1300.0


def study_swims(settings: StudySettings, start: int) -> int:
    """Swims still to run: every generation after ``start`` (-1: none stored, so the initial
    population too), ``population`` designs per replicate, each K + 1 times in a robust study."""
    per_design = 1 + settings.problem.robust_samples
    return settings.population * settings.replicates * max(0, settings.generations - start) * per_design


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{max(seconds, 1.0):.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def announcement(settings: StudySettings, start: int, n_workers: int, study_dir) -> str:
    """The line a study prints when it starts: its scale, its swims and a time estimate from
    :data:`SWIMS_PER_S_PER_WORKER` (none for an evaluator other than the swimming model)."""
    swims = study_swims(settings, start)
    scale = f"population {settings.population} x {settings.generations} generations x {settings.replicates} replicates"
    K = settings.problem.robust_samples
    what = "swims" + (f" ({K + 1} per design)" if K else "")
    head = f"optimize: {study_dir}: {scale}" + (f", continuing after generation {start}" if start >= 0 else "")
    if settings.evaluator != DEFAULT_EVALUATOR:
        return f"{head}: {swims:,} evaluations by {settings.evaluator}"
    rate = SWIMS_PER_S_PER_WORKER * n_workers
    return (f"{head}: {swims:,} {what} on {n_workers} worker(s), about {_duration(swims / rate)} at "
            f"{rate:,.0f} swims/s (an idle machine's; a loaded one takes longer: measured after the second generation)")


def measured_estimate(settings: StudySettings, gen: int, seconds: float) -> str:
    """The estimate from generation ``gen``'s own time (``seconds``)."""
    swims_gen = settings.population * settings.replicates * (1 + settings.problem.robust_samples)
    rate = swims_gen / max(seconds, 1e-9)
    left = study_swims(settings, gen) / rate
    unit = "swims/s" if settings.evaluator == DEFAULT_EVALUATOR else "evaluations/s"
    return f"optimize: generation {gen} ran at {rate:,.0f} {unit}: about {_duration(left)} left"


def _lost_cluster(exc: ClusterLost, store, settings: StudySettings, done: int) -> ClusterLost:
    """One line: the cluster is lost, which generation is stored, how to continue."""
    study = store.path.parent
    if done < 0:
        return ClusterLost(f"{exc} before the first generation was stored; nothing was kept: start the scheduler and "
                           "its workers again and run the same command without --resume (or use --workers N on this "
                           "machine)")
    err = ClusterLost(f"{exc}; the study is safe: generation {done} of {settings.generations} is stored in "
                      f"{store.path}; start the scheduler and its workers again and continue with `fin-designer "
                      f"optimize --out {study} --resume --scheduler ADDRESS` (or --workers N on this machine: the "
                      "results are the same)")
    err.detail = exc.detail
    return err


def _algorithms(settings: StudySettings, store, start: int) -> list:
    from fin_designer.optimize.operators import make_algorithm

    problem = FinProblem(settings.problem, None)  # never evaluates: _advance evaluates the offspring itself
    algs = []
    for r in range(settings.replicates):
        alg = make_algorithm(settings.population)
        alg.setup(problem, seed=settings.seed)
        if start >= 0:
            stored = store.population(r)
            stored["X"] = settings.problem.stiffness.to_variables(stored["X"])  # stored genes -> pymoo's variables
            pymoo_adapter.restore(alg, rebuild_population(stored), start)
        algs.append(alg)
    return algs


def _advance(settings: StudySettings, robot, algs, gen: int, executor, n_batches: int) -> list[dict]:
    offspring = []
    for r, alg in enumerate(algs):
        pymoo_adapter.set_generation_rng(alg, generation_rng(settings.seed, r, gen))
        off = alg.ask()
        if settings.problem.damping_derived and not settings.problem.printable:
            off.set("X", settings.problem.stiffness.to_genes(off.get("X")))  # the damping of the core E snaps to
        offspring.append(off)
    # pymoo's variables -> the SI genes that are evaluated and stored (the core's E and zeta)
    genes = settings.problem.stiffness.to_genes(np.concatenate([off.get("X") for off in offspring]).astype(float))

    def run_batches(g, rob):
        return Evaluation.concat(executor.map(settings.evaluator, rob, split_batches(g, n_batches)))

    try:
        ev = run_batches(genes, robot)
    except FinDesignerError:
        raise
    except Exception as exc:
        raise StudyError(f"the evaluator {settings.evaluator} failed ({type(exc).__name__}: {exc}); it must take "
                         "(genes (n, 6), or (n, 6 + 2 (N - 1)) for a graded study, robot) and return the simulator's result fields; fix --evaluator") from None
    F, G = objectives_and_constraints(settings.problem, genes, ev)
    if settings.problem.robust_samples:
        from fin_designer.optimize.robust import apply_robust, robust_columns

        parts = np.split(genes, np.cumsum([len(off) for off in offspring])[:-1])
        stats = robust_columns(settings, robot, parts, gen, run_batches)
        F, G = apply_robust(settings.problem, F, G, ev.valid, stats)
    records, lo = [], 0
    for r, (alg, off) in enumerate(zip(algs, offspring)):
        hi = lo + len(off)
        set_results(off, F[lo:hi], G[lo:hi], ev.take(slice(lo, hi)))
        for k, ind in enumerate(off):
            ind.set("db_id", -1 - k)
        alg.tell(infills=off)
        records.append(_record(settings, r, off, alg.pop, genes[lo:hi]))
        lo = hi
    return records


def _record(settings: StudySettings, r: int, off, pop, genes) -> dict:
    cv = off.get("CV")[:, 0]
    return {"replicate": r, "genes": genes, "layers": settings.problem.stiffness.layers(genes),
            "evaluation": evaluation_of(off), "F": off.get("F"), "G": off.get("G"),
            "g_names": settings.problem.constraint_names, "cv": cv, "feasible": cv <= 0,
            "pop_ids": [int(i) for i in pop.get("db_id")], "rank": list(pop.get("rank")),
            "crowding": list(pop.get("crowding")), "stats": combined_stats(settings.problem, [pop])}


def _postfix(settings: StudySettings, algs, gen: int) -> str:
    """Generation, the best feasible value of each objective in display units and the
    hypervolume with its SI unit ('-' while none is feasible), e.g. ``gen 3/10 best speed 3.10
    cm/s best efficiency 41.2 % HV 0.0123 m/s``."""
    s = combined_stats(settings.problem, [alg.pop for alg in algs])
    parts = [f"gen {gen}/{settings.generations}"]
    for o in objectives_of(settings.problem.objectives):
        v = s["best"][o.field]
        parts.append(f"best {o.display} {_fmt(None if v is None else v * o.scale, '.4g')}" + (f" {o.unit}" if o.unit else ""))
    parts.append(f"HV {_fmt(s['hypervolume'], '.4g')} {hypervolume_unit(settings.problem.objectives)}")
    return " ".join(parts)


def _fmt(v, spec: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, spec)


def _info(store, settings: StudySettings, start: int, executor: str, elapsed: float) -> StudyInfo:
    pops = [rebuild_population(store.population(r)) for r in range(settings.replicates)]
    s = combined_stats(settings.problem, pops)
    n_eval = store.conn.execute("SELECT COUNT(*) FROM individuals").fetchone()[0]
    return StudyInfo(store.path.parent, settings, store.last_generation(), start, int(n_eval),
                     s["best_speed_m_s"], s["best_efficiency"], s["hypervolume"], executor, elapsed, s["best"])
