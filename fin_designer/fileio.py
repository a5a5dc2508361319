"""Atomic file writes and TOML reading shared by every stage.

A failed or interrupted command must never leave a half-written file: everything is written to a
temporary sibling first and moved into place with :func:`os.replace`, which is atomic on POSIX
within one filesystem.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import tempfile
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import tomli_w

from fin_designer.errors import DataFileError, ExportError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _check_parent(path: Path) -> None:
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExportError(f"cannot create directory {parent}: {exc.strerror}; choose a writable location") from exc
    if not os.access(parent, os.W_OK):
        raise ExportError(f"directory {parent} is not writable; choose a writable location")


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same directory, then rename)."""
    path = Path(path)
    _check_parent(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp creates 0600; a finished file gets the permissions a plain open() would give
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


@contextlib.contextmanager
def atomic_directory(final: str | os.PathLike) -> Iterator[Path]:
    """Build a directory's contents in a temporary sibling and swap it in only on success.

    Yields the temporary directory to write into. On normal exit it replaces ``final`` (an older
    ``final`` is removed only after the new one is complete); on any exception, including
    KeyboardInterrupt, the temporary directory is deleted and ``final`` is untouched.
    """
    final = Path(final)
    _check_parent(final)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp creates 0700; the result should look like mkdir's
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if final.exists():
        old = final.with_name(f".{final.name}.old-{os.getpid()}")
        os.replace(final, old)
    try:
        os.replace(tmp, final)
    except BaseException:
        if old is not None:
            os.replace(old, final)
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def read_text(path: str | os.PathLike, what: str, save_as: str = "UTF-8 text") -> str:
    """Read a UTF-8 text file (a BOM is dropped), turning every failure into one
    :class:`DataFileError` that names ``what`` the file is and how to fix it."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise DataFileError(path, f"{what} not found; check the path") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(path, f"cannot read the {what} ({exc}); save it as {save_as}") from None


def read_toml(path: str | os.PathLike, what: str = "file") -> dict[str, Any]:
    """Read a TOML file, turning every failure into one clear :class:`DataFileError`."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise DataFileError(path, f"{what} not found; check the path") from None
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(path, f"not valid TOML ({exc}); fix the syntax") from None
    except OSError as exc:
        raise DataFileError(path, f"cannot read {what}: {exc.strerror}") from None


def write_toml(path: str | os.PathLike, data: dict[str, Any], header: str = "") -> Path:
    """Write ``data`` as TOML, with ``header`` as leading ``#`` comment lines, atomically."""
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    return atomic_write_text(path, comment + tomli_w.dumps(data))


def sha256_file(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes (the provenance hash recorded in calibrations and exports)."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 16), b""):
            digest.update(chunk)
    return digest.hexdigest()
