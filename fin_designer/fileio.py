"""Atomic file writes, reading, and the one place I/O failures become clear errors
(docs/robustness.md, "Writing" and "Stale temporaries").

A failed or interrupted command must never leave a half-written file: everything is written to a
temporary sibling ``.NAME.PID.XXXX.tmp`` first and moved into place with :func:`os.replace`,
atomic on POSIX within one filesystem; one left behind by a killed process is removed by the next
write to the same place. Every :class:`OSError` of a write goes through :func:`io_error`, every
failure to read an input through :func:`read_bytes` and :func:`read_text`: one line naming the
file and the fix.
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import hashlib
import json
import math
import os
import re
import shutil
import sqlite3
import stat
import time
import tempfile
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import tomli_w

from fin_designer.errors import DataFileError, ExportError

#: errno -> the fix the message suggests
_FIXES = {
    errno.ENOSPC: "the disk is full; free space or choose another location",
    errno.EDQUOT: "the disk quota is exhausted; free space or choose another location",
    errno.EROFS: "the filesystem is read-only; choose a writable location",
    errno.EACCES: "permission denied; choose a location you may write to, or fix the permissions",
    errno.EPERM: "operation not permitted; choose a location you may write to, or fix the permissions",
    errno.EISDIR: "it is a directory; give a file name",
    errno.ENOTDIR: "a part of the path is a file, not a directory; fix the path",
    errno.ENAMETOOLONG: "the name is too long for the filesystem; choose a shorter name",
    errno.ENOENT: "no such file or directory; check the path",
    errno.EEXIST: "it already exists; remove it or choose another name",
    errno.ENOTEMPTY: "the directory is not empty; remove it or choose another name",
    errno.EIO: "input/output error; check the disk",
}


def disk_full(exc: BaseException) -> bool:
    """True when ``exc`` says the disk (or the user's quota) is full: an :class:`OSError` with
    ``ENOSPC``/``EDQUOT``, or SQLite's ``SQLITE_FULL`` ("database or disk is full"). The one test
    every layer uses, so a full disk is never reported as damage."""
    if isinstance(exc, OSError):
        return exc.errno in (errno.ENOSPC, errno.EDQUOT)
    if isinstance(exc, sqlite3.Error):
        return getattr(exc, "sqlite_errorcode", None) == 13 or "full" in str(exc).lower()  # 13: SQLITE_FULL
    return False


def io_error(path, exc: OSError, action: str = "write", cls=ExportError) -> Exception:
    """The one-line error for an :class:`OSError` on ``path`` (or on the file ``exc`` names).

    ``action`` is what was attempted ("write", "create directory"). Returns an exception of ``cls``
    (:class:`ExportError` for output, :class:`~fin_designer.errors.StudyError` for a study's) to raise."""
    fix = _FIXES.get(exc.errno, "check the path and the disk")
    return cls(f"cannot {action} {getattr(exc, 'filename', None) or path}: {exc.strerror or exc}; {fix}")


class _Transaction:
    """What the writes of one :func:`transaction` replaced, to undo or to finish."""

    def __init__(self):
        self.entries: dict[Path, tuple[Path, Path | None, object]] = {}  # absolute final: (final, old, kind)

    def set_aside(self, final: Path, kind=None) -> None:
        """Keep an existing ``final`` aside before it is replaced (once per transaction): a
        directory is moved, a file hard-linked (so the file itself is replaced atomically)."""
        key = Path(os.path.abspath(final))
        if key in self.entries:
            return  # this transaction wrote it already: its first original is kept
        old = None
        if os.path.lexists(final):
            old = final.with_name(f".{final.name}.old-{os.getpid()}")
            if os.path.lexists(old):
                _remove(old)
            if final.is_dir() and not final.is_symlink():
                os.replace(final, old)
            else:
                try:
                    os.link(final, old, follow_symlinks=False)
                except OSError:
                    shutil.copy2(final, old, follow_symlinks=False)
        self.entries[key] = (final, old, kind)

    def commit(self) -> None:
        for final, old, kind in self.entries.values():
            if old is None:
                continue
            if kind is not None and old.is_dir():
                try:
                    carry_over(old, final)
                except OSError as exc:
                    raise ExportError(f"wrote {final}, but could not move your files from the old one into it "
                                      f"({exc.strerror or exc}); they are in {old}") from None
            _remove(old)
        self.entries.clear()

    def rollback(self) -> None:
        for final, old, _ in reversed(self.entries.values()):
            with contextlib.suppress(OSError):
                if os.path.lexists(final):
                    _remove(final)
                if old is not None:
                    os.replace(old, final)
        self.entries.clear()


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


_TRANSACTION: contextvars.ContextVar[_Transaction | None] = contextvars.ContextVar("fin_designer_transaction",
                                                                                    default=None)


@contextlib.contextmanager
def transaction() -> Iterator[None]:
    """All or nothing for every :func:`atomic_write_bytes` and :func:`atomic_directory` inside:
    each replaced file or directory is set aside (``.NAME.old-PID``) instead of deleted; on an
    exception (including Ctrl-C) every new output is removed and the old ones are put back, on
    success the old ones are deleted. Nested transactions join the outer one."""
    if _TRANSACTION.get() is not None:
        yield
        return
    txn = _Transaction()
    token = _TRANSACTION.set(txn)
    try:
        yield
    except BaseException:
        txn.rollback()
        raise
    finally:
        _TRANSACTION.reset(token)
    txn.commit()


def _replace_into(tmp: str | Path, final: Path, kind=None) -> None:
    """``os.replace(tmp, final)``, the old ``final`` set aside by the active transaction (or by
    one of its own, finished at once)."""
    if _TRANSACTION.get() is None and not Path(tmp).is_dir():
        os.replace(tmp, final)  # a file on its own: the rename is the whole transaction
        return
    with transaction():
        _TRANSACTION.get().set_aside(final, kind)
        os.replace(tmp, final)


def _tmp_prefix(name: str) -> str:
    return f".{name}.{os.getpid()}."


_TMP = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[^.]+\.tmp$")
_LEGACY_TMP_AGE_S = 3600.0  # temporaries from before the pid naming: removed when this old


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)  # signal 0: only asks whether the process exists
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # it exists, and is another user's
    return True


def recover_set_aside(final: Path, old: Path) -> None:
    """Finish the swap of a process killed between setting ``final`` aside as ``old``
    (``.NAME.old-PID``) and committing, never losing data (the two cases: docs/robustness.md,
    "Stale temporaries"): ``final`` absent, ``old`` is the only copy and is put back; ``final``
    present, ``old`` is removed after a user's files in an old directory are moved into the new
    one (kept when one cannot be moved)."""
    if not os.path.lexists(final):
        os.replace(old, final)
        return
    if old.is_dir() and not old.is_symlink():
        if not (final.is_dir() and not final.is_symlink()):
            return  # a directory replaced by a file: not a swap this module makes; keep it
        carry_over(old, final)  # raises OSError when a file cannot be moved: old is kept
    _remove(old)


def remove_stale_temporaries(final: str | os.PathLike) -> list[Path]:
    """Delete temporaries of ``final`` (``.NAME.PID.XXXX.tmp`` files or directories) whose process
    no longer runs, and recover a ``.NAME.old-PID`` a dead process's swap set aside
    (:func:`recover_set_aside`: put back when the new ``final`` never landed, else removed);
    returns what was removed or put back. Temporaries of a running process are kept, so two
    commands writing side by side are safe."""
    final = Path(final)
    removed = []
    try:
        entries = list(final.parent.iterdir())
    except OSError:
        return removed
    for entry in entries:
        n = entry.name
        tmp = _TMP.match(n)
        old = re.fullmatch(rf"\.{re.escape(final.name)}\.old-(?P<pid>\d+)", n)
        if not n.startswith(f".{final.name}.") or (tmp and tmp["name"] != final.name):
            continue  # not ours, or a temporary of another file whose name starts like this one
        try:
            if tmp or old:
                stale = not _pid_alive(int((tmp or old)["pid"]))
            elif n.endswith(".tmp"):  # a temporary of an older version (no pid in the name)
                stale = time.time() - entry.lstat().st_mtime > _LEGACY_TMP_AGE_S
            else:
                continue
            if not stale:
                continue
            if old:
                recover_set_aside(final, entry)
            else:
                _remove(entry)
            removed.append(entry)
        except OSError:
            continue
    return removed


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _check_parent(path: Path) -> None:
    parent = path.parent
    if os.path.exists(parent) and not os.path.isdir(parent):  # an unusable name: the write reports it
        raise ExportError(f"cannot write {path}: {parent} is a file, not a directory; choose another location")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise io_error(parent, exc, "create directory") from None
    if not os.access(parent, os.W_OK):
        raise ExportError(f"directory {parent} is not writable; choose a writable location")


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same directory, then rename).
    Any :class:`OSError` becomes one :class:`ExportError` naming the file and the fix."""
    path = Path(path)
    if os.path.isdir(path):
        raise ExportError(f"cannot write {path}: it is a directory; give a file name")
    _check_parent(path)
    remove_stale_temporaries(path)
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(path.name), suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp creates 0600; a finished file gets the permissions a plain open() would give
        os.chmod(tmp, 0o666 & ~_umask())
        _replace_into(tmp, path)
    except BaseException as exc:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        if isinstance(exc, OSError):
            raise io_error(path, exc) from None
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


@contextlib.contextmanager
def atomic_directory(final: str | os.PathLike, kind=None) -> Iterator[Path]:
    """Build a directory's contents in a temporary sibling and swap it in only on success.

    Yields the temporary directory to write into. On normal exit it replaces ``final`` (an older
    ``final`` is removed only after the new one is complete); on any exception, including
    KeyboardInterrupt, the temporary directory is deleted and ``final`` is untouched.
    ``kind`` (a :class:`fin_designer.ownership.Kind`): mark the new directory as that kind with
    the files written into it, and move every other file of the old one (a user's) into the new.
    The caller checks first (:class:`fin_designer.ownership.Outputs`) that ``final`` may be rebuilt.
    """
    final = Path(final)
    if os.path.exists(final) and not os.path.isdir(final):
        raise ExportError(f"cannot write directory {final}: a file of that name exists; remove it or choose another name")
    _check_parent(final)
    remove_stale_temporaries(final)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=_tmp_prefix(final.name), suffix=".tmp", dir=final.parent))
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp creates 0700; the result should look like mkdir's
    except OSError as exc:
        raise io_error(final, exc, "create directory") from None
    try:
        yield tmp
        if kind is not None:
            mark(tmp, kind, (p.name for p in tmp.iterdir()))
        _replace_into(tmp, final, kind)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError) and not isinstance(exc, ExportError):
            raise io_error(final, exc) from None  # names the file the OSError names, else final
        raise


def file_kind(mode: int) -> str:
    """What a non-regular file is, in words (``st_mode`` of :func:`os.stat`)."""
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a named pipe (FIFO)"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return "not a regular file"


def _unreadable(path: Path, exc: OSError, what: str) -> DataFileError:
    """The one line for an input that cannot be opened or read."""
    if isinstance(exc, FileNotFoundError):
        return DataFileError(path, f"{what} not found; check the path")
    if isinstance(exc, IsADirectoryError):
        return DataFileError(path, f"is a directory, not a {what}; give the file's path")
    return DataFileError(path, f"cannot read the {what} ({exc.strerror or exc}); "
                         f"{_FIXES.get(exc.errno, 'check the path and its permissions')}")


def _refuse_irregular(path: Path, mode: int, what: str) -> None:
    """Refuse an input whose ``mode`` is not a regular file's (a directory, FIFO, socket, device)."""
    if stat.S_ISDIR(mode):
        raise DataFileError(path, f"is a directory, not a {what}; give the file's path")
    if not stat.S_ISREG(mode):
        raise DataFileError(path, f"is {file_kind(mode)}, not a {what}; give a regular file")


def read_bytes(path: str | os.PathLike, what: str, limit: int | None = None) -> bytes:
    """The bytes of the regular file ``path``: THE one way fin-designer opens an input. It is
    checked with :func:`os.stat` first (a socket cannot even be opened: it is named before the
    open), then opened with ``O_NONBLOCK`` (opening a FIFO never waits for a writer) and checked
    with :func:`os.fstat` on the open descriptor (no race with a swap of the name): a directory,
    FIFO, socket or device is one :class:`DataFileError`, as is every :class:`OSError`.
    ``limit``: read at most that many bytes (the head of a file)."""
    path = Path(path)
    try:
        _refuse_irregular(path, os.stat(path).st_mode, what)
        with open(path, "rb", opener=lambda name, flags: os.open(name, flags | os.O_NONBLOCK)) as fh:
            _refuse_irregular(path, os.fstat(fh.fileno()).st_mode, what)
            return fh.read(limit)
    except OSError as exc:
        raise _unreadable(path, exc, what) from None


def read_text(path: str | os.PathLike, what: str, save_as: str = "UTF-8 text") -> str:
    """Read a UTF-8 text file (a BOM is dropped) through :func:`read_bytes`, turning every failure
    into one :class:`DataFileError` that names ``what`` the file is and how to fix it."""
    path = Path(path)
    data = read_bytes(path, what)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataFileError(path, f"the {what} is not UTF-8 (at byte offset {exc.start}); save it as {save_as}") from None


def read_toml(path: str | os.PathLike, what: str = "file") -> dict[str, Any]:
    """Read a TOML file, turning every failure into one clear :class:`DataFileError`."""
    path = Path(path)
    text = read_text(path, what, "UTF-8 TOML")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(path, f"not valid TOML ({exc}); fix the syntax") from None
    where = _huge_integer(data)
    if where is not None:
        key, value = where
        digits = len(str(abs(value)))
        raise DataFileError(path, f"{key} is a {digits}-digit integer, too large for TOML's 64-bit integers and for "
                                  "any quantity; fix the value")
    return data


def _huge_integer(data, key: str = ""):
    """(dotted key, value) of the first integer outside TOML's 64-bit range, or ``None``."""
    if isinstance(data, int) and not isinstance(data, bool) and not -2**63 <= data < 2**63:
        return key, data
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for k, v in items:
        found = _huge_integer(v, f"{key}.{k}" if key and isinstance(k, str) else f"{key}[{k}]" if key else str(k))
        if found is not None:
            return found
    return None


def toml_text(data: dict[str, Any], header: str = "") -> str:
    """The text :func:`write_toml` writes: ``header`` as ``#`` comment lines, then ``data``."""
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    return comment + tomli_w.dumps(data)


def write_toml(path: str | os.PathLike, data: dict[str, Any], header: str = "") -> Path:
    """Write ``data`` as TOML, with ``header`` as leading ``#`` comment lines, atomically."""
    return atomic_write_text(path, toml_text(data, header))


#: Relative tolerance within which two floats of a written file are "the same value"
#: (:func:`first_difference`): far below any measurement or model error, far above the last-digit
#: differences another machine's BLAS, libm or SIMD width leaves in a fit (1e-16 to 1e-13).
VALUE_RTOL = 1e-9


def si_abs_floor(key: str) -> float:
    """The absolute tolerance of a value named ``key``, by the unit its name ends in: 1e-3 for a
    pressure (``_Pa``), 1e-12 for anything else. A value that is round-off of a larger quantity (an
    interpolating fit's residuals: 1e-7 Pa of a 1e9 Pa curve, a relative error of 2e-16) has no
    relative digits to agree in."""
    return 1e-3 if key.endswith("_Pa") else 1e-12


def first_difference(old: Any, new: Any, *, rel_tol: float = VALUE_RTOL, abs_tol=si_abs_floor,
                     where: str = "") -> str | None:
    """Where ``old`` and ``new`` (parsed TOML/JSON/CSV: dicts, lists, strings, ints, bools, floats)
    differ beyond the tolerance, as ``"key.path: old != new"``; ``None`` when they agree.

    The one rule every keep-if-unchanged writer uses: floats agree when
    ``|a - b| <= max(rel_tol * max(|a|, |b|), abs_tol)`` (:func:`math.isclose`; NaN agrees with NaN, an infinity only with
    itself); ``abs_tol`` is a number or a function of the key (default :func:`si_abs_floor`).
    Everything else is compared exactly and of the same type: strings, ints (layer counts),
    bools, the keys of a table, the length of an array. So a file written on another machine from
    the same inputs, its fit differing in the last digits, agrees; a changed input does not."""
    label = where or "(top level)"
    if isinstance(old, dict) and isinstance(new, dict):
        if set(old) != set(new):
            return f"{label}: keys {sorted(set(old) - set(new))} != {sorted(set(new) - set(old))}"
        pairs = ((f"{where}.{k}" if where else str(k), old[k], new[k]) for k in old)
    elif isinstance(old, (list, tuple)) and isinstance(new, (list, tuple)):
        if len(old) != len(new):
            return f"{label}: {len(old)} items != {len(new)}"
        pairs = ((f"{where}[{i}]", a, b) for i, (a, b) in enumerate(zip(old, new)))
    else:
        pairs = None
    if pairs is not None:
        found = (first_difference(a, b, rel_tol=rel_tol, abs_tol=abs_tol, where=w) for w, a, b in pairs)
        return next((f for f in found if f is not None), None)
    if type(old) is float and type(new) is float:
        key = where.rsplit(".", 1)[-1].split("[", 1)[0]
        floor = abs_tol(key) if callable(abs_tol) else abs_tol
        if (math.isnan(old) and math.isnan(new)) or math.isclose(old, new, rel_tol=rel_tol, abs_tol=floor):
            return None
    elif type(old) is type(new) and old == new:
        return None
    return f"{label}: {old!r} != {new!r}"


def sha256_file(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes (the provenance hash recorded in calibrations and exports)."""
    return hashlib.sha256(read_bytes(path, "file")).hexdigest()


# The marker of a directory fin-designer builds (the ownership rule, fin_designer/ownership.py,
# reads it; it is written and carried over here, where directories are built and swapped).

#: The marker file inside every directory fin-designer makes: ``kind = "NAME"`` and its files.
MARKER = ".fin-designer.toml"


def mark(directory: Path, kind, files=()) -> Path:
    """Write the marker into ``directory`` (being built): its kind (a
    :class:`fin_designer.ownership.Kind`) and the files the tool wrote."""
    names = sorted({str(f) for f in files} - {MARKER})
    text = (f"# written by fin-designer: this directory is {kind.what}; fin-designer replaces only the\n"
            f"# files listed here and keeps any other file you add.\n"
            f"kind = {json.dumps(kind.name)}\nfiles = [{', '.join(json.dumps(n) for n in names)}]\n")
    return atomic_write_text(Path(directory) / MARKER, text)


def read_marker(directory: Path) -> dict:
    """``directory``'s marker, parsed (empty when there is none or it cannot be read)."""
    try:
        return tomllib.loads(read_bytes(Path(directory) / MARKER, "file").decode("utf-8"))
    except (DataFileError, ValueError):
        return {}


def marked_files(directory: Path) -> set[str] | None:
    """The names of the files fin-designer wrote into ``directory`` (its marker), or ``None``."""
    files = read_marker(directory).get("files")
    return {f for f in files if isinstance(f, str)} if isinstance(files, list) else None


def carry_over(old: Path, new: Path) -> list[str]:
    """Move the files of ``old`` that fin-designer did not write (not in its marker; without a
    marker: not a name ``new`` holds) into ``new``, the directory that replaced it. Returns their
    names; raises :class:`OSError` when one cannot be moved (``old`` must then be kept)."""
    own = marked_files(old) or set()
    written = {p.name for p in new.iterdir()}
    kept = []
    for entry in list(old.iterdir()):
        n = entry.name
        if n == MARKER or n in written or n in own:
            continue
        os.replace(entry, new / n)
        kept.append(n)
    return kept
