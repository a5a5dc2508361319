"""The one error hierarchy of fin-designer.

Every error a user can cause is a :class:`FinDesignerError`; the CLI prints its message as one
line and exits non-zero. Messages name the problem *and* the fix. Following pint, each error also
inherits the matching builtin so library callers can catch ``ValueError`` and friends.
"""

from __future__ import annotations

import math
import warnings


class FinDesignerError(Exception):
    """Base of every error fin-designer raises on purpose.

    ``detail``: a longer text (an integrity report, a third-party traceback) that the CLI prints
    only with ``--debug``; the message itself stays one line."""

    exit_code = 1
    detail: str | None = None


class InputError(FinDesignerError, ValueError):
    """A value or flag given by the user is invalid (out of range, wrong unit, unknown name)."""


class DataFileError(InputError):
    """A data file (CSV, TOML, JSON) is missing, unreadable or malformed.

    Parameters
    ----------
    path : file the problem is in.
    message : what is wrong and how to fix it.
    row, column : optional location (1-based row as a text editor shows it).
    """

    def __init__(self, path, message: str, *, row: int | None = None, column: str | None = None):
        where = str(path) + (f", row {row}" if row is not None else "")
        super().__init__(where + (f", column '{column}'" if column is not None else "") + f": {message}")
        self.path = path
        self.row = row
        self.column = column


class NotFoundError(InputError, LookupError):
    """A named thing (solution, calibration, study, profile) does not exist."""


class CalibrationError(FinDesignerError, ValueError):
    """The calibration data cannot be fitted, or a requested modulus is not printable."""


class OutOfRangeError(CalibrationError):
    """A requested modulus lies outside the printable range of the calibration."""


class StudyError(FinDesignerError, RuntimeError):
    """A design study cannot be started, resumed or read."""


class GeometryError(FinDesignerError, RuntimeError):
    """A fin's solid model failed validation (non-manifold, overlapping, off the tray)."""


class ExportError(FinDesignerError, OSError):
    """Print files could not be written (unwritable directory, failed re-read)."""


class Terminated(StudyError):
    """The process was asked to stop (SIGTERM); finished work is kept. Exit status 128 + 15."""

    exit_code = 143


class StaleSourceWarning(UserWarning):
    """A derived file no longer matches the file it was derived from (a calibration whose
    load-cell CSV changed, a solutions file whose fins are not designs of its study). Not an
    error: the derived file is self-contained and still means what it meant when written, but the
    user should know. The CLI prints each one once, as one line ``fin-designer: warning: ...``;
    a library caller gets an ordinary :mod:`warnings` warning."""


def warn_stale(message: str) -> None:
    """Issue a :class:`StaleSourceWarning` (one line: both files and the fix)."""
    warnings.warn(message, StaleSourceWarning, stacklevel=3)


def require(ok: bool, what: str, want: str, got, fix: str = "", error: type[Exception] = None) -> None:
    """Raise ``error`` (default :class:`InputError`) with the one line every check of a value says,
    (``what``, ``want``, ``got``, then the ``fix``) unless ``ok``. Checks that a schema
    (:mod:`fin_designer.schema`) cannot declare use it, so the wording stays one."""
    if not ok:
        raise (error or InputError)(f"{what} must be {want}, got {got!r}" + (f"; {fix}" if fix else ""))


def positive(value, what: str, error: type[Exception] = None) -> float:
    """``value`` as a positive finite float, else :func:`require`'s one line naming ``what``."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    require(not isinstance(value, bool) and math.isfinite(number) and number > 0, what, "a positive finite number",
            value, error=error)
    return number
