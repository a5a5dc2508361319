"""Which outputs a command may replace: only what fin-designer wrote itself, never its inputs.

Every writing command checks all its outputs with one :class:`Outputs` before it writes anything
(the rule in full: docs/robustness.md, "Ownership of outputs"): a file may be replaced when it is
of the :class:`Kind` fin-designer writes there (``Kind.recognise``: its schema key, header or
figure tag) or byte-identical to what will be written; a directory when it is empty or carries
the marker :data:`MARKER` naming that kind (:func:`fin_designer.fileio.mark`; a rebuild keeps
every other file); never an input, and nothing inside a reference study (a marker with
``reference = true``) unless ``--force``. Each :class:`Kind` is one line beside its file's writer
and reader; this module holds only the rule and the recognisers kinds are built from. A refusal is
one line naming the path and the way out (another ``--out``, or ``--force``).
"""

from __future__ import annotations

import contextlib
import json
import os
import sqlite3
import stat
import struct
import tomllib
import zlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from fin_designer.errors import DataFileError, ExportError
from fin_designer.fileio import MARKER, file_kind, marked_files, read_bytes, read_marker, remove_stale_temporaries

#: The tag in the metadata of every figure fin-designer writes (PNG tEXt, PDF/SVG creator).
FIGURE_TAG = "fin-designer figure"
_HEAD_BYTES = 1 << 16


@dataclass(frozen=True)
class Kind:
    """A kind of output: its name (as in the marker), what a user calls it, and how a file of
    this kind written by fin-designer is recognised (``None`` for directories: the marker)."""

    name: str
    what: str
    recognise: Callable[[Path], bool] | None = None


def _read(path, limit: int | None = None) -> bytes | None:
    """The bytes of an existing output (to recognise it), through the one input reader
    (:func:`fin_designer.fileio.read_bytes`: a FIFO or device is never read); ``None`` when it
    cannot be read as a regular file."""
    try:
        return read_bytes(path, "file", limit)
    except DataFileError:
        return None


def _parsed(path, parse=json.loads):
    """``parse`` (:func:`json.loads`, :func:`tomllib.loads`) of the UTF-8 text of an existing
    output, or ``None`` when it cannot be read or parsed."""
    try:
        return parse((_read(path) or b"").decode("utf-8-sig"))
    except ValueError:  # not UTF-8, not JSON, not TOML
        return None


def _schema(data) -> str:
    """The top-level ``schema`` of a parsed file ("" when there is none)."""
    schema = data.get("schema") if isinstance(data, dict) else None
    return schema if isinstance(schema, str) else ""


def schema_key(prefix: str, parse=tomllib.loads) -> Callable[[Path], bool]:
    """Recognise a TOML file (``parse=json.loads``: a JSON file) whose top-level ``schema`` starts with ``prefix``."""
    return lambda path: _schema(_parsed(path, parse)).startswith(prefix)


def tagged(tag: str, whole: bool = False) -> Callable[[Path], bool]:
    """Recognise a file whose first 64 KiB (``whole``: all of it, for small figures whose metadata
    sits at the end) contain ``tag``."""
    raw = tag.encode("utf-8")

    def recognise(path: Path) -> bool:
        if not whole:
            return raw in (_read(path, _HEAD_BYTES) or b"")
        try:
            small = Path(path).stat().st_size <= 64 << 20
        except OSError:
            return False
        return small and raw in (_read(path) or b"")

    return recognise


def csv_header(required: Iterable[str], first: Iterable[str] = ()) -> Callable[[Path], bool]:
    """Recognise a CSV whose header starts with the columns ``first`` and has every ``required``."""
    required, first = tuple(required), tuple(first)

    def recognise(path: Path) -> bool:
        line = (_read(path, _HEAD_BYTES) or b"").decode("utf-8", "replace").lstrip("\ufeff").split("\n", 1)[0]
        names = [c.strip() for c in line.rstrip("\r").split(",")]
        return tuple(names[:len(first)]) == first and set(required) <= set(names)

    return recognise


def json_keys(*keys: str) -> Callable[[Path], bool]:
    """Recognise a JSON object holding every one of ``keys``."""
    return lambda path: isinstance(data := _parsed(path), dict) and all(k in data for k in keys)


def _read_sqlite(path: Path, sql: str):
    """All rows of ``sql`` on the SQLite file ``path`` opened read-only, or None when ``path`` is
    not a readable SQLite database."""
    path = Path(path)
    if not (_read(path, 16) or b"").startswith(b"SQLite format 3\x00"):
        return None
    try:
        with contextlib.closing(sqlite3.connect(f"file:{path.resolve()}?mode=ro", uri=True)) as conn:
            return conn.execute(sql).fetchall()
    except (sqlite3.Error, OSError):
        return None


def study_store(path: Path) -> bool:
    """A SQLite file whose ``meta`` table names a fin-designer study schema."""
    rows = _read_sqlite(path, "SELECT value FROM meta WHERE key = 'schema'")
    try:
        return bool(rows) and json.loads(rows[0][0]).startswith("fin-designer/study@")
    except (ValueError, TypeError, AttributeError):
        return False


def foreign_sqlite(path: Path) -> bool:
    """A readable SQLite database without a study's ``meta`` table: another program's (not a
    damaged study, which is reported as damaged)."""
    rows = _read_sqlite(path, "SELECT name FROM sqlite_master WHERE type = 'table'")
    return rows is not None and "meta" not in {r[0] for r in rows}


def figure_metadata(kind: Kind, suffix: str = ".png") -> dict:
    """The ``metadata`` to pass to matplotlib's ``savefig`` so the figure is recognised as ours."""
    key = "Software" if suffix.lower() == ".png" else "Creator"
    return {key: f"{FIGURE_TAG}: {kind.name}"}


def marked_kind(directory: Path) -> str | None:
    """The kind named by ``directory``'s marker, or ``None``."""
    kind = read_marker(directory).get("kind")
    return kind if isinstance(kind, str) else None


def is_reference(directory: Path) -> bool:
    """True when ``directory`` carries a marker with ``reference = true`` (a shipped study)."""
    return read_marker(directory).get("reference") is True


def reference_study_of(path) -> Path | None:
    """The reference study ``path`` lies in (``path`` itself or one of its parents), or ``None``."""
    path = Path(path)
    try:
        full = Path(os.path.abspath(path))
    except (OSError, ValueError):
        return None
    for i, d in enumerate((full, *full.parents)):
        if is_reference(d):
            shown = path
            for _ in range(i):
                shown = shown.parent
            return shown if str(shown) not in ("", ".") else d
    return None


def check_not_reference(path, force: bool, flag: str = "--out") -> None:
    """Refuse ``path`` inside a reference study unless ``force`` (see the module's rule), in one line."""
    study = None if force else reference_study_of(path)
    if study is not None:
        where = "a study of your own (e.g. --out studies/mine)" if flag == "--out" else \
            f"another {flag}, or a study of your own"
        raise ExportError(f"{study} is a shipped reference study (its {MARKER} says reference = true), never written "
                          f"to unless asked: use {where}, or pass --force to update the reference on purpose")


#: The longest name of one path component on common filesystems (ext4, APFS, NTFS), in bytes.
NAME_MAX_BYTES = 255
#: What a temporary sibling adds to a name (``.NAME.PID.XXXXXXXX.tmp``).
_TMP_EXTRA_BYTES = 30


def check_name_length(path, flag: str = "--out") -> Path:
    """Refuse a path with a component too long for the filesystem (counted in bytes of UTF-8,
    with room for the temporary written beside it), before anything is written."""
    path = Path(path)
    for part in path.parts:
        n = len(part.encode("utf-8", "surrogateescape"))
        if n + _TMP_EXTRA_BYTES > NAME_MAX_BYTES:
            raise ExportError(f"{flag} {str(path)[:40]}...: the name {part[:20]}... is {n} bytes; file names may "
                              f"have at most {NAME_MAX_BYTES - _TMP_EXTRA_BYTES} here; choose a shorter name")
    return path


def _refuse_special(path: Path, flag: str) -> None:
    """An output path that is a FIFO, socket or device is refused, with --force too: reading it to
    recognise it would block, and replacing it is never what was meant."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return  # a dangling symlink: the atomic write replaces the link
    if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
        raise ExportError(f"{path} is {file_kind(mode)}, not a regular file; choose another {flag}")


def _same_file(a: Path, b: Path) -> bool:
    """``a`` and ``b`` are one file (by inode when both exist, else by absolute path)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.normcase(os.path.abspath(a)) == os.path.normcase(os.path.abspath(b))


def _inside(path: Path, directory: Path) -> bool:
    try:
        return path.resolve().is_relative_to(directory.resolve())
    except (ValueError, OSError):
        return False


class Outputs:
    """The outputs one command run is about to write, checked before anything is written.

    inputs : every file the run reads (paths; ``None`` entries are ignored).
    force : replace a file or directory fin-designer did not write (never an input).
    """

    def __init__(self, inputs: Iterable = (), force: bool = False):
        self.inputs = [Path(p) for p in inputs if p is not None]
        self.force = force

    def _prepare(self, path, flag: str) -> Path:
        """The checks every output gets first: its name fits, it is no input and in no reference
        study; a killed run's swap of it is finished."""
        path = check_name_length(path, flag)
        for src in self.inputs:
            if _same_file(src, path):
                alias = "" if str(src) == str(path) else f" (as {src})"
                raise ExportError(f"{path} is an input of this command{alias}; writing there would replace it: "
                                  f"choose another {flag}")
        check_not_reference(path, self.force, flag)
        remove_stale_temporaries(path)
        return path

    def _refuse(self, path: Path, kind: Kind, flag: str, directory: bool = False) -> None:
        what = "a directory fin-designer did not make" if directory else f"not {kind.what} written by fin-designer"
        raise ExportError(f"{path} exists and is {what}; choose another {flag}, or pass --force to replace it")

    def file(self, path, kind: Kind, flag: str = "--out", content: bytes | None = None) -> Path:
        """Check that ``path`` may receive a file of ``kind`` (``content``: the bytes to be written,
        when known, for the byte-identical case). Returns the path."""
        path = self._prepare(path, flag)
        if os.path.lexists(path) and not path.is_dir():
            _refuse_special(path, flag)
            if kind.name != "study" and study_store(path):  # the one thing never to lose: refused with --force too
                raise ExportError(f"{path} is a fin-designer study; no output is ever written over a study: "
                                  f"choose another {flag}")
            own = kind.recognise is not None and kind.recognise(path)
            same = content is not None and _same_bytes(path, content)
            if not (own or same or self.force):
                self._refuse(path, kind, flag)
        return path

    def directory(self, path, kind: Kind, flag: str = "--out", legacy: Callable[[Path], bool] | None = None) -> Path:
        """Check that ``path`` may be built or rebuilt as a directory of ``kind``: absent, empty, or
        marked as that kind (``legacy``: recognises one made by a version before the marker)."""
        path = self._prepare(path, flag)
        is_dir = os.path.isdir(path)
        if not is_dir and os.path.exists(path):
            raise ExportError(f"cannot write directory {path}: a file of that name exists; remove it or choose "
                              f"another name (another {flag})")
        if is_dir:
            for src in self.inputs:
                if _inside(src, path) and not self._kept(path, src):
                    raise ExportError(f"{path} holds {src}, an input of this command, which rebuilding it would "
                                      f"replace; choose another {flag}")
            try:
                empty = not any(path.iterdir())
            except OSError:
                empty = False
            ours = marked_kind(path) == kind.name or (legacy is not None and legacy(path))
            if not (empty or ours or self.force):
                self._refuse(path, kind, flag, directory=True)
        return path

    @staticmethod
    def _kept(directory: Path, src: Path) -> bool:
        """True when a rebuild of ``directory`` would keep ``src`` (a file the tool did not write)."""
        own = marked_files(directory)
        if own is None:
            return False
        try:
            rel = src.resolve().relative_to(directory.resolve())
        except (ValueError, OSError):
            return True
        return rel.parts[0] not in own and rel.parts[0] != MARKER


def _same_bytes(path: Path, content: bytes) -> bool:
    try:
        return path.stat().st_size == len(content) and _read(path) == content
    except OSError:
        return False


def figure_kind(name: str, what: str) -> Kind:
    """A figure kind, recognised by its tag only: an untagged PNG of the same name (a user's own
    plot, matplotlib's or not) is never replaced without --force."""
    return Kind(name, what, tagged(f"{FIGURE_TAG}: {name}", whole=True))


def tag_png(data: bytes, kind: Kind) -> bytes:
    """``data`` (a PNG another program drew, e.g. Chromium's screenshot) with the figure tag of
    ``kind`` as a tEXt chunk after IHDR, so it is recognised as fin-designer's own."""
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        return data
    end_ihdr = 8 + 8 + struct.unpack(">I", data[8:12])[0] + 4
    body = b"Software\0" + f"{FIGURE_TAG}: {kind.name}".encode("latin-1")
    chunk = struct.pack(">I", len(body)) + b"tEXt" + body + struct.pack(">I", zlib.crc32(b"tEXt" + body))
    return data[:end_ihdr] + chunk + data[end_ihdr:]

