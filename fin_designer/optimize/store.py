"""The SQLite study store: settings, every evaluated design, and the state a resume needs.

One file ``study.sqlite`` per study directory (stdlib ``sqlite3``, WAL journal). One transaction
is committed per generation (all replicates advance in lockstep), so a killed run loses at most
the generation in flight. The tables (``meta``, ``individuals``, ``population``, ``generations``)
and the schemas @2..@6 this version reads and continues (:data:`READABLE_SCHEMAS`; what a file
lacks derived on read; @1, before the servo shaft power, refused) are described in docs/study.md
"Store schema". A study's schema, its columns and its settings must agree
(:meth:`StudyStore._check_layout`). The ``population`` table with each survivor's rank and
crowding is the whole algorithm state besides the random generator, which is re-derived per
(seed, replicate, generation) and so needs no storing. SQLite REAL is IEEE binary64, so genes and
objectives round-trip bit for bit; NULL = NaN.

Failures: every :class:`sqlite3.Error` (disk full, read-only, locked, damaged) becomes one
:class:`~fin_designer.errors.StudyError` naming the file and the fix. A resume first runs
``PRAGMA integrity_check``; every read checks that the values are finite where they have to be and
inside their range (genes in the stored bounds, replicate and generation in the study's), so a
damaged store is reported with how to recover instead of being continued. Only one process may
write a study: :class:`StudyLock` holds ``STUDY/study.lock`` (an ``flock``, released by the
kernel when its process dies, so a killed run never leaves a stale lock) and names the holder.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import functools
import json
import os
import re
import shutil
import socket
import sqlite3
import stat
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from fin_designer.errors import FinDesignerError, StudyError
from fin_designer.evaluation import FIELDS, Evaluation
from fin_designer.fileio import disk_full, file_kind, io_error
from fin_designer.genome import FAMILIES, GENE_NAMES, Layout
from fin_designer.ownership import Kind, is_reference, study_store
from fin_designer.quantities import METRICS
from fin_designer.stiffness import GRADED_STUDY_SCHEMA as GRADED_SCHEMA
from fin_designer.stiffness import STUDY_SCHEMA as SCHEMA  # @4: core_layers; @3: one column per objective
from fin_designer.stiffness import PLANFORM_STUDY_SCHEMA, stored_layout, strategy_class

#: Every schema this version reads and continues, newest first (missing columns are derived on read).
READABLE_SCHEMAS = (PLANFORM_STUDY_SCHEMA, GRADED_SCHEMA, SCHEMA, "fin-designer/study@3", "fin-designer/study@2")
DB_NAME = "study.sqlite"
LOCK_NAME = "study.lock"
#: The database and SQLite's side files beside it.
DB_FILES = (DB_NAME, DB_NAME + "-wal", DB_NAME + "-shm", DB_NAME + "-journal")
#: The output kind of the store (fin_designer/ownership.py): its ``meta`` table names a study schema.
STUDY = Kind("study", "a study store", study_store)
# g_margin (the fold-cliff margin) and g_robust (optimize --robust) were appended later: a file made
# before them lacks the columns, and its studies have neither constraint (inserts keep the file's columns).
CONSTRAINT_COLUMNS = ("g_geometry", "g_power", "g_validity", "g_servo", "g_settled", "g_margin", "g_robust")


def _is_segment_column(name: str) -> bool:
    """A segment's column of any gene family, or a segment's core layers (core_layers_2 ..)."""
    return any(f.segment(name) is not None for f in FAMILIES) or re.fullmatch(r"core_layers_\d+", name) is not None


def objective_columns(n_objectives: int) -> tuple[str, ...]:
    """pymoo's minimised objectives as stored: ``f1`` .. ``fN``, one per study objective."""
    return tuple(f"f{j + 1}" for j in range(n_objectives))


def individual_columns(n_objectives: int, layout: Layout = Layout()) -> tuple[str, ...]:
    """The individuals table's columns (besides ``id``) of a study with ``n_objectives`` whose rows
    have ``layout`` (its genes, then its core layers)."""
    return ("replicate", "generation", *layout.names, *layout.layer_columns, *FIELDS,
            *objective_columns(n_objectives), *CONSTRAINT_COLUMNS, "cv", "feasible")


def _problem(meta: dict) -> dict:
    return (meta.get("settings") or {}).get("problem") or {}


def _columns(meta: dict) -> tuple[str, ...]:
    """:func:`individual_columns` of the study ``meta`` describes (the default objectives' count
    when its settings name none)."""
    from fin_designer.optimize.problem import DEFAULT_OBJECTIVES

    problem = _problem(meta)
    return individual_columns(len(problem.get("objectives") or DEFAULT_OBJECTIVES), stored_layout(problem))


def _ddl(columns: tuple[str, ...]) -> str:
    real = columns[2:-1]  # the REAL columns: not replicate, generation, feasible
    return f"""
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS individuals (
    id INTEGER PRIMARY KEY, replicate INTEGER NOT NULL, generation INTEGER NOT NULL,
    {", ".join(f"{c} REAL" for c in real)},
    feasible INTEGER NOT NULL);
CREATE INDEX IF NOT EXISTS individuals_rep_gen ON individuals (replicate, generation);
CREATE TABLE IF NOT EXISTS population (
    replicate INTEGER NOT NULL, slot INTEGER NOT NULL,
    individual_id INTEGER NOT NULL REFERENCES individuals(id), rank INTEGER, crowding REAL,
    PRIMARY KEY (replicate, slot));
CREATE TABLE IF NOT EXISTS generations (
    replicate INTEGER NOT NULL, generation INTEGER NOT NULL, n_evaluated INTEGER NOT NULL,
    n_feasible INTEGER NOT NULL, best_speed_m_s REAL, best_efficiency REAL, hypervolume REAL,
    finished_utc TEXT NOT NULL, PRIMARY KEY (replicate, generation));
"""


#: Stored magnitudes beyond these are damage, not physics (SI): the metrics' plausible magnitudes
#: (fin_designer.quantities.METRICS, ``most``: no fin swims 100 m/s) and the constraint violations.
#: |f_j| is checked against its objective's field's bound (none: only infinities are damage; a
#: cost of transport grows without bound as the speed goes to 0).
_PLAUSIBLE = {**{q.name: q.most for q in METRICS.values() if q.most is not None}, "violation": 1e300, "cv": 1e300}


def implausible(name: str, values: np.ndarray) -> int | None:
    """Index of the first value of column ``name`` no swim can give (infinite, or beyond
    :data:`_PLAUSIBLE`), or ``None``: the check every reader of stored results shares (the store,
    front.csv)."""
    col = np.asarray(values, dtype=float)
    bound = _PLAUSIBLE.get(name)
    bad = np.isinf(col) if bound is None else np.isinf(col) | (np.abs(np.nan_to_num(col)) > bound)
    if name in GENE_NAMES:
        bad = bad | np.isnan(col) | (col < 0)
    hits = np.flatnonzero(bad)
    return int(hits[0]) if len(hits) else None


def db_path(study_dir) -> Path:
    return Path(study_dir) / DB_NAME


def damaged_advice(study_dir) -> str:
    """How to recover from a damaged store: never "resume", which is what failed."""
    study_dir = Path(study_dir)
    return (f"the study cannot be continued or read; move it aside (mv {study_dir / DB_NAME} "
            f"{study_dir / 'study.damaged.sqlite'}) and run the study again with "
            f"`fin-designer optimize --out {study_dir}`, or restore {DB_NAME} from a backup")


def sqlite_error(path, exc: sqlite3.Error) -> StudyError:
    """One line for an :class:`sqlite3.Error` on the study file ``path``, with the fix. A full disk
    is NOT damage (SQLite rolls back the generation in flight): its fix is to free space and
    resume, never to move the store aside."""
    text = str(exc)
    low = text.lower()
    study_dir = Path(path).parent
    if disk_full(exc) or ("disk i/o error" in low and _little_space(study_dir)):
        err = StudyError(f"{path}: the disk is full ({text}); free space, then continue the study with "
                         f"`fin-designer optimize --out {study_dir} --resume` (committed generations are kept; "
                         "a pipeline: run the same pipeline command again)")
        err.disk_full = True
        return err
    elif "readonly" in low or "read-only" in low or "attempt to write" in low:
        fix = f"the study is read-only; make {study_dir} writable or copy the study somewhere writable"
    elif "locked" in low or "busy" in low:
        fix = "another process is using the study; wait for it to finish"
    elif "unable to open" in low:
        fix = f"check that {study_dir} exists and is writable, or choose another --out"
    elif "malformed" in low or "not a database" in low or "corrupt" in low or "integrity" in low:
        return StudyError(f"{path} is not a readable study database ({text}); {damaged_advice(study_dir)}")
    elif isinstance(exc, sqlite3.IntegrityError):
        fix = "two runs wrote the study at once or it is damaged; " + damaged_advice(study_dir)
    else:
        fix = "check the disk; " + damaged_advice(study_dir)
    return StudyError(f"{path}: {text}; {fix}")


def _little_space(directory, least_bytes: int = 1 << 20) -> bool:
    """True when the filesystem of ``directory`` has less than ``least_bytes`` free: SQLite reports
    some writes on a full disk as a "disk I/O error" rather than as full."""
    try:
        return shutil.disk_usage(directory).free < least_bytes
    except OSError:
        return False


def _integrity_error(path: Path, problems: list[str], study_dir) -> StudyError:
    """One line for SQLite's integrity report (its first problem and how many more); the full
    report goes behind ``--debug``."""
    lines = [ln.strip() for p in problems for ln in str(p).splitlines() if ln.strip()]
    first = lines[0][:120] if lines else "unknown damage"
    more = f" and {len(lines) - 1} more problem(s)" if len(lines) > 1 else ""
    err = StudyError(f"{path} is damaged (integrity check: {first}{more}; --debug shows the full report); "
                     f"{damaged_advice(study_dir)}")
    err.detail = "\n".join(lines)
    return err


def _guarded(method):
    """Turn :class:`sqlite3.Error` raised by a store method into :func:`sqlite_error`."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except sqlite3.Error as exc:
            raise sqlite_error(self.path, exc) from None

    return wrapper


def _holder_line(fd: int, wait_s: float = 1.0) -> str:
    """The holder's note of a lock held elsewhere: a holder that has just taken the lock writes its
    line a moment later, so an empty note is read again for up to ``wait_s`` (never longer)."""
    end = time.monotonic() + wait_s
    while True:
        text = os.pread(fd, 4096, 0).decode("utf-8", "replace").strip()
        if text or time.monotonic() >= end:
            return text or "another process"
        time.sleep(0.02)


class StudyLock:
    """Exclusive hold of a study directory for one writing process (``with StudyLock(dir):``).

    The lock file records who holds it (pid, host, command, start time) so the refusal can say
    which process to wait for. The ``flock`` is the lock; the text is only for the message."""

    def __init__(self, study_dir):
        self.study_dir = Path(study_dir)
        self.path = self.study_dir / LOCK_NAME
        self._fh = None

    def acquire(self) -> StudyLock:
        if self.study_dir.exists() and not self.study_dir.is_dir():
            raise StudyError(f"{self.study_dir} is a file, not a study directory; choose another --out")
        try:
            self.study_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise io_error(self.study_dir, exc, "create the study directory", StudyError) from None
        fh = self._open()
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _holder_line(fh.fileno())
            fh.close()
            raise StudyError(f"{self.study_dir} is in use by {holder}; wait for it to finish or stop it, "
                             "then continue with --resume") from None
        cmd = " ".join(os.path.basename(a) if i == 0 else a for i, a in enumerate(sys.argv[:6]))
        try:
            fh.seek(0)
            fh.truncate()
            fh.write(f"process {os.getpid()} on {socket.gethostname()} ({cmd}, started {utc_now()})\n")
            fh.flush()
        except OSError as exc:  # a full disk: the lock is held all the same, the note is only for messages
            if not disk_full(exc):
                fh.close()
                raise io_error(self.path, exc, "write the study lock", StudyError) from None
        self._fh = fh
        return self

    def _open(self):
        """The lock file, opened without following a symbolic link and without blocking (a
        symlinked or non-regular lock is refused in one line: truncating it would truncate
        whatever it points to)."""
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | \
            getattr(os, "O_CLOEXEC", 0)
        fix = f"a study's lock is a plain file fin-designer makes: remove {self.path} and run again"
        try:
            fd = os.open(self.path, flags, 0o644)
        except OSError as exc:
            if exc.errno == errno.ELOOP or os.path.islink(self.path):
                raise StudyError(f"{self.path} is a symbolic link; {fix}") from None
            if exc.errno == errno.ENXIO:  # a FIFO with no reader
                raise StudyError(f"{self.path} is not a regular file; {fix}") from None
            raise io_error(self.path, exc, "create the study lock", StudyError) from None
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise StudyError(f"{self.path} is not a regular file; {fix}")
            os.set_blocking(fd, True)
            return os.fdopen(fd, "a+", encoding="utf-8")
        except BaseException:
            os.close(fd)
            raise

    def release(self) -> None:
        if self._fh is not None:
            with contextlib.suppress(OSError):
                self._fh.seek(0)
                self._fh.truncate()
            self._fh.close()  # closing drops the flock
            self._fh = None

    def holder(self) -> str | None:
        """Who holds this study's lock, when another process does (its recorded line), else
        ``None``; never creates, writes or follows a symlinked lock file, never waits."""
        try:
            fd = os.open(self.path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))
        except OSError:
            return None
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                return None
            try:
                fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except OSError:
                return _holder_line(fd)
            fcntl.flock(fd, fcntl.LOCK_UN)
            return None
        finally:
            os.close(fd)

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()


def utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


class StudyStore:
    """An open study database. Use :meth:`create` or :meth:`open`; close with :meth:`close`."""

    def __init__(self, path: Path, conn: sqlite3.Connection):
        self.path = path
        self.conn = conn
        self._table_columns: tuple[str, ...] | None = None

    @_guarded
    def table_columns(self) -> tuple[str, ...]:
        """The individuals table's columns as this file has them (a @2 study: f1..f3 and no
        cost_of_transport; @3: one f per objective)."""
        if self._table_columns is None:
            self._table_columns = tuple(r[1] for r in self.conn.execute("PRAGMA table_info(individuals)"))
        return self._table_columns

    def layout(self) -> Layout:
        """The genome layout of this study's rows (the graded ones' genes included), read from its
        stored settings."""
        return stored_layout(_problem(self.meta()))

    @classmethod
    def create(cls, study_dir, meta: dict) -> StudyStore:
        """Create a new study in ``study_dir`` (which must not hold one yet)."""
        path = db_path(study_dir)
        if path.exists():
            raise StudyError(f"{study_dir} already holds a study; pass --resume to continue it or choose another --out")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise io_error(path.parent, exc, "create the study directory", StudyError) from None
        try:
            store = cls(path, cls._connect(path))
            with store.conn:
                store.conn.executescript(_ddl(_columns(meta)))
                store.conn.executemany("INSERT INTO meta (key, value) VALUES (?, ?)",
                                       [(k, json.dumps(v)) for k, v in
                                        {"schema": strategy_class(stored_layout(_problem(meta))).schema,
                                         **meta}.items()])
        except sqlite3.Error as exc:
            err = sqlite_error(path, exc)
            remove_study_files(study_dir)  # nothing was stored: leave no empty study behind
            if getattr(err, "disk_full", False):
                err = StudyError(f"{path}: the disk is full ({exc}); nothing was stored; free space and run the "
                                 "same command again, without --resume")
            raise err from None
        return store

    @classmethod
    def open(cls, study_dir, *, writable: bool = False) -> StudyStore:
        """Open an existing study; a missing, foreign or damaged file is a one-line :class:`StudyError`."""
        path = db_path(study_dir)
        if not Path(study_dir).is_dir():
            raise StudyError(f"no study directory {study_dir}; run `fin-designer optimize --out {study_dir}` first")
        if path.exists() and not path.is_file():
            raise StudyError(f"{path} is {file_kind(os.stat(path).st_mode)}, not a study store; move it aside, or "
                             f"choose another study")
        if not path.is_file():
            if is_reference(study_dir):  # a clean clone: never point at a run into the shipped study
                raise StudyError(f"{study_dir} is a shipped reference study without its {DB_NAME} (not in the "
                                 f"repository): its front.csv, solutions.toml and figures are the results, and "
                                 f"`fin-designer report {study_dir} --out report.html` shows them; to run front or "
                                 f"select, make a study of your own: `fin-designer optimize --out studies/mine "
                                 f"--population 40 --generations 20 --replicates 2`")
            raise StudyError(f"{study_dir} holds no {DB_NAME}; run `fin-designer optimize --out {study_dir}` first")
        store = None
        try:
            store = cls(path, cls._connect(f"file:{path.resolve()}?mode={'rw' if writable else 'ro'}", uri=True))
            # a resume never continues a damaged file, and a read (front, select) never plots one:
            # the full check before writing, SQLite's quicker structural check before reading
            check = "integrity_check" if writable else "quick_check"
            problems = [r[0] for r in store.conn.execute(f"PRAGMA {check}(100)")]
            if problems != ["ok"]:
                raise _integrity_error(path, problems, study_dir)
            meta = store.meta()
            if meta.get("schema") not in READABLE_SCHEMAS:
                raise StudyError(f"{path} has schema {meta.get('schema')!r}; this fin-designer reads "
                                 f"{', '.join(READABLE_SCHEMAS)} (@1 predates the servo shaft power, a newer one was "
                                 "written by a newer fin-designer); open it with the version that wrote it, or run "
                                 "the study again into a new --out")
            store._check_layout(meta)
        except BaseException as exc:
            if store is not None:
                store.close()
            if isinstance(exc, sqlite3.Error):
                raise sqlite_error(path, exc) from None
            if isinstance(exc, ValueError) and not isinstance(exc, FinDesignerError):
                raise StudyError(f"{path}: the study settings cannot be read ({exc}); "
                                 f"{damaged_advice(study_dir)}") from None
            raise
        return store

    def _check_layout(self, meta: dict) -> None:
        """A store is read as the kind its columns and settings agree on, never as another:
        a graded store (schema @5, per-segment columns) whose settings lost ``graded_segments``
        is damage, not a uniform study; so is a graded store missing one of its columns
        (``core_layers_N``), which every later read would trip over."""
        schema, layout = meta["schema"], stored_layout(_problem(meta))
        want = strategy_class(layout).schema
        have = self.table_columns()
        segment_cols = sorted(c for c in have if _is_segment_column(c))
        ours = [*layout.names, *layout.layer_columns]
        if layout.n_segments == 1:
            if segment_cols or schema in (GRADED_SCHEMA, PLANFORM_STUDY_SCHEMA):
                what = f"columns {', '.join(segment_cols[:3])}..." if segment_cols else f"schema {schema}"
                raise self._damaged(f"it is a graded study ({what}) whose settings lack graded_segments, so it "
                                    "would read as a uniform one")
            return
        if schema != want:
            raise self._damaged(f"its settings have {layout.n_segments} segments but its schema is {schema!r}, "
                                f"not {want}")
        if lost := [c for c in ours if c not in have]:
            raise self._damaged(f"the graded study's individuals table lacks column{'s' if len(lost) > 1 else ''} "
                                f"{', '.join(lost[:3])}{'...' if len(lost) > 3 else ''}")
        if extra := [c for c in segment_cols if c not in ours]:
            raise self._damaged(f"the individuals table has {', '.join(extra[:3])}, beyond the {layout.n_segments} "
                                "segments its settings name")

    @staticmethod
    def _connect(target, uri: bool = False) -> sqlite3.Connection:
        conn = sqlite3.connect(str(target), uri=uri, timeout=30.0, isolation_level="DEFERRED")
        if not str(target).endswith("mode=ro"):
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("PRAGMA synchronous=NORMAL")
        return conn

    def close(self) -> None:
        self.conn.close()

    @_guarded
    def meta(self) -> dict:
        try:
            meta = {k: json.loads(v) for k, v in self.conn.execute("SELECT key, value FROM meta")}
        except (ValueError, TypeError) as exc:
            raise self._damaged(f"the study settings are damaged ({exc})")
        settings = meta.get("settings")
        if meta.get("schema") in READABLE_SCHEMAS and not (isinstance(settings, dict) and isinstance(settings.get("problem"), dict)
                                                 and isinstance(meta.get("robot"), dict)):
            raise self._damaged("the study settings are damaged")
        return meta

    def _damaged(self, what: str) -> StudyError:
        return StudyError(f"{self.path}: {what}; {damaged_advice(self.path.parent)}")

    def _check_values(self, names, a: np.ndarray) -> None:
        """Refuse stored values no run could have written (flipped bytes, a foreign writer): each
        gene inside the study's bounds (a segment's, its base gene's), the counts in their range,
        the metrics and objectives plausible (:func:`implausible`)."""
        from fin_designer.optimize.objectives import OBJECTIVES

        settings = self.meta()["settings"]
        problem = settings["problem"]
        layout = self.layout()
        lo, hi = layout.bounds(problem["lower"], problem["upper"])
        slack = 1e-9 * (hi - lo)
        inside = {n: (lambda c, low=low, high=high: np.isfinite(c) & (c >= low) & (c <= high),
                      f"a stored {n} lies outside the study's bounds or is not a number")
                  for n, low, high in zip(layout.names, lo - slack, hi + slack)}
        whole = (lambda c: np.isnan(c) | ((c >= 1) & (c <= 1e4) & (c == np.round(c))),
                 "a stored core layer count is not a whole number of layers")
        checks = {**inside, **{n: whole for n in layout.layer_columns},
                  "replicate": (lambda c: (c >= 0) & (c < settings["replicates"]), "a stored replicate number is out of range"),
                  "generation": (lambda c: (c >= 0) & (c <= settings["generations"]),
                                 "a stored generation number is out of range"),
                  "feasible": (lambda c: (c == 0) | (c == 1), "a stored feasibility flag is neither 0 nor 1")}
        objectives = problem.get("objectives") or ()
        fields = {f: OBJECTIVES[o].field if o in OBJECTIVES else None
                  for f, o in zip(objective_columns(len(objectives)), objectives)}
        for j, name in enumerate(names):
            col = a[:, j]
            if name in checks:
                ok, what = checks[name]
                if not np.all(ok(col)):
                    raise self._damaged(what)
            elif re.fullmatch(r"f\d+", name):
                if implausible(fields.get(name) or name, col) is not None:
                    raise self._damaged(f"a stored objective {name} is not a value a swim can give")
            elif name in _PLAUSIBLE and (i := implausible(name, col)) is not None:
                raise self._damaged(f"a stored {name} ({col[i]:.3g}) is not a value a swim can give")

    def _read(self, names, tail: str, params: tuple, what: str, joined=()) -> np.ndarray:
        """Columns ``names`` of ``SELECT .. {tail}`` as one float array (NULL -> NaN; NULL too for a
        column this file lacks; ``joined``: columns of the table joined to the individuals), its
        values checked (``what`` holds values that are not numbers: damage)."""
        have = {*self.table_columns(), *joined}
        rows = self.conn.execute(f"SELECT {', '.join(n if n in have else 'NULL' for n in names)} {tail}",
                                 params).fetchall()
        try:
            a = np.array(rows, dtype=float).reshape(len(rows), len(names))
        except (TypeError, ValueError):
            raise self._damaged(f"{what} values that are not numbers") from None
        self._check_values(names, a)
        return a

    def _derive_missing(self, out: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``out`` with what an older store lacks: the cost of transport (@2) from power, speed and
        the mass of the study's robot."""
        if "cost_of_transport" not in self.table_columns():
            from fin_designer.simulate.evaluate import cost_of_transport

            mass = float(self.meta()["robot"]["body_mass_kg"])
            out["cost_of_transport"] = cost_of_transport(out["power_W"], out["speed_m_s"], mass)
        return out

    @_guarded
    def set_meta(self, key: str, value) -> None:
        with self.conn:
            self.conn.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, json.dumps(value)))

    @_guarded
    def last_generation(self) -> int:
        """The last generation committed for every replicate (-1 before the first)."""
        low, n_rep = self.conn.execute("SELECT MIN(g), COUNT(*) FROM (SELECT MAX(generation) AS g FROM generations "
                                       "GROUP BY replicate)").fetchone()
        return -1 if low is None or n_rep < self.meta()["settings"]["replicates"] else int(low)

    @_guarded
    def commit_generation(self, generation: int, records: list[dict]) -> None:
        """Write one generation of every replicate in ONE transaction.

        Each record: ``replicate``, ``genes`` (n, width), ``layers`` (n, core layer columns; absent:
        NULL), ``evaluation`` (:class:`Evaluation`), ``F``, ``G`` (with ``g_names``), ``cv``,
        ``feasible`` for the new designs; the survivors as ``pop_ids`` (an existing individual id,
        or ``-1 - k`` for the k-th new design), ``rank``, ``crowding``; and ``stats`` for the
        generations row. Fills ``record["new_ids"]``.
        """
        now = utc_now()
        names = _columns(self.meta())
        have = set(self.table_columns())
        keep = [j for j, n in enumerate(names) if n in have]  # a @2 file: no cost_of_transport column
        sql = (f"INSERT INTO individuals ({', '.join(names[j] for j in keep)}) "
               f"VALUES ({', '.join('?' * len(keep))})")
        with self.conn:
            for rec in records:
                ids = [self.conn.execute(sql, tuple(row[j] for j in keep)).lastrowid
                       for row in _individual_rows(rec, generation, len(names))]
                rec["new_ids"] = ids
                r = int(rec["replicate"])
                self.conn.execute("DELETE FROM population WHERE replicate = ?", (r,))
                self.conn.executemany(
                    "INSERT INTO population (replicate, slot, individual_id, rank, crowding) VALUES (?, ?, ?, ?, ?)",
                    [(r, slot, int(pid if pid >= 0 else ids[-1 - pid]), None if rank is None else int(rank),
                      _opt_float(cd)) for slot, (pid, rank, cd) in enumerate(zip(rec["pop_ids"], rec["rank"],
                                                                                  rec["crowding"]))])
                s = rec["stats"]
                self.conn.execute(
                    "INSERT INTO generations VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    (r, generation, len(ids), int(np.sum(rec["feasible"])), _opt_float(s.get("best_speed_m_s")),
                     _opt_float(s.get("best_efficiency")), _opt_float(s.get("hypervolume")), now))

    @_guarded
    def population(self, replicate: int) -> dict[str, np.ndarray]:
        """The survivors of ``replicate``'s last generation: ids, X, F, G, evaluation, rank, crowding."""
        from fin_designer.optimize.problem import ProblemSpec

        problem = self.meta()["settings"]["problem"]
        n_obj = len(problem["objectives"])
        g_cols = [f"g_{c}" for c in ProblemSpec.from_dict(problem).constraint_names]
        if lost := [c for c in g_cols if c not in self.table_columns()]:  # a store made before them names neither
            raise self._damaged(f"its settings name constraint column(s) {', '.join(lost)}, which its individuals table lacks")
        genes = self.layout().names
        a = self._read(["id", *genes, *objective_columns(n_obj), *g_cols, *FIELDS, "rank", "crowding"],
                       "FROM population p JOIN individuals i ON i.id = p.individual_id WHERE p.replicate = ? "
                       "ORDER BY p.slot", (replicate,), f"replicate {replicate}'s population holds",
                       joined=("rank", "crowding"))
        if not len(a):
            raise self._damaged(f"replicate {replicate} has no stored population")
        k = 1 + len(genes)
        m = k + n_obj + len(g_cols)
        fields = self._derive_missing({f: a[:, m + j] for j, f in enumerate(FIELDS)})
        return {"ids": a[:, 0].astype(int), "X": a[:, 1:k], "F": a[:, k:k + n_obj], "G": a[:, k + n_obj:m],
                "evaluation": Evaluation(**fields), "rank": [None if np.isnan(v) else int(v) for v in a[:, -2]],
                "crowding": [None if np.isnan(v) else float(v) for v in a[:, -1]]}

    @_guarded
    def individuals(self, where: str = "", params: tuple = ()) -> dict[str, np.ndarray]:
        """Columns of the individuals table (float arrays; ``id``, ``replicate``, ``generation``,
        ``feasible`` as int), optionally filtered by an SQL ``where`` clause."""
        names = ("id", *_columns(self.meta()))
        a = self._read(names, f"FROM individuals {where} ORDER BY id", params, "the stored designs hold")
        out = self._derive_missing({n: a[:, j] for j, n in enumerate(names)})
        for n in ("id", "replicate", "generation", "feasible"):
            out[n] = out[n].astype(int)
        return out

    @_guarded
    def generations(self) -> list[dict]:
        """The progress history: one dict per (replicate, generation) row, in order."""
        cur = self.conn.execute("SELECT * FROM generations ORDER BY generation, replicate")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, row)) for row in cur]

    @_guarded
    def final_population_ids(self) -> np.ndarray:
        return np.array([r[0] for r in self.conn.execute("SELECT individual_id FROM population ORDER BY replicate, slot")],
                        dtype=int)


def study_inputs(study_dir) -> tuple[Path, ...]:
    """The files of a study that no command may write over: the database, its journals, the lock."""
    return tuple(Path(study_dir) / n for n in (*DB_FILES, LOCK_NAME))


def remove_study_files(study_dir, keep_dir: bool = False) -> None:
    """Delete a study's database files (and, unless ``keep_dir``, its directory when that leaves it
    empty). A caller that is not creating the study holds its :class:`StudyLock` first."""
    study_dir = Path(study_dir)
    for name in DB_FILES:
        with contextlib.suppress(OSError):
            (study_dir / name).unlink()
    if not keep_dir:
        with contextlib.suppress(OSError):
            study_dir.rmdir()


def _individual_rows(rec: dict, generation: int, n_columns: int) -> list[tuple]:
    """The stored rows of ``rec``'s new designs, in the order of :func:`individual_columns`."""
    n = len(rec["genes"])
    g_names = rec["g_names"]
    layers = np.asarray(rec.get("layers", np.full((n, 1), np.nan)), float)
    real = [*rec["genes"].T, *layers.T, *(getattr(rec["evaluation"], f) for f in FIELDS), *rec["F"].T,
            *(rec["G"][:, g_names.index(c[2:])] if c[2:] in g_names else np.full(n, np.nan) for c in CONSTRAINT_COLUMNS),
            rec["cv"]]
    if len(real) + 3 != n_columns:
        raise StudyError(f"internal: {len(real) + 3} values for the {n_columns} columns of a stored design")
    return [(int(rec["replicate"]), int(generation), *(_opt_float(c[i]) for c in real), int(bool(rec["feasible"][i])))
            for i in range(n)]


def _opt_float(v):
    if v is None:
        return None
    v = float(v)
    return None if np.isnan(v) else v
