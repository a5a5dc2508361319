"""Where fin-designer finds its data files (materials, profiles, calibrations, studies).

The data directories live at the top of the repository, beside the package, so they stay
readable and editable. The root is, in order: ``$FIN_DESIGNER_ROOT``; the directory above this
package when it holds ``materials/`` (a clone or an editable install); the current directory.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

from fin_designer.errors import InputError


def env_seconds(name: str, default: float, at_most: float = 86_400.0) -> float:
    """A number of seconds from the environment variable ``name`` (``default`` when unset), parsed
    into its range like a flag: anything but a finite number in 0..``at_most`` is one line
    (:class:`~fin_designer.errors.InputError`) naming the variable, never a traceback mid-run."""
    text = os.environ.get(name)
    if text is None or not text.strip():
        return float(default)
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 <= value <= at_most):
        raise InputError(f"{name}={text[:40]!r} is not a number of seconds in 0-{at_most:g}; fix it or unset it")
    return value


def project_root() -> Path:
    """The directory that holds ``materials/``, ``profiles/``, ``calibration/``, ``studies/``."""
    env = os.environ.get("FIN_DESIGNER_ROOT")
    if env:
        return Path(env).expanduser().resolve()
    here = Path(__file__).resolve().parent.parent
    if (here / "materials").is_dir():
        return here
    return Path.cwd()


def materials_dir() -> Path:
    return project_root() / "materials"


#: The printer file (``materials/<name>.toml``) used when neither the command nor a calibration
#: names one: the paper's Connex350. The one place its name is written; every printer and material
#: name a run shows is read from the printer file.
DEFAULT_PRINTER = "connex350"


def profiles_dir() -> Path:
    return project_root() / "profiles"


def default_calibration_path() -> Path:
    """The calibration geometry and export use unless told otherwise."""
    return project_root() / "calibration" / "calibration.toml"


def default_solutions_path() -> Path:
    """The shipped named-solutions file (the paper study's Fin1..Fin4): what `simulate --solution`,
    `export --solution` and `validate` read when no --solutions is given and no `select` or
    `pipeline` has written one in this project (fin_designer.optimize.solutions.resolve_solutions)."""
    return project_root() / "studies" / "paper" / "solutions.toml"


def latest_solutions_record() -> Path:
    """The one-line file in which `select` and `pipeline` record the solutions file they wrote
    last (``$FIN_DESIGNER_LATEST_SOLUTIONS``, else ``runs/latest-solutions.txt``)."""
    env = os.environ.get("FIN_DESIGNER_LATEST_SOLUTIONS")
    if env:
        return Path(env).expanduser()
    return project_root() / "runs" / "latest-solutions.txt"


def exports_dir() -> Path:
    return project_root() / "exports"


def default_robot_path() -> Path:
    return profiles_dir() / "robot-14cm.toml"


def _under(path: str | Path, base: Callable[[], Path]) -> str | None:
    """``path`` relative to the directory ``base()`` (POSIX slashes) when inside it, else ``None``."""
    try:
        return Path(path).resolve().relative_to(base().resolve()).as_posix()
    except (ValueError, OSError):
        return None


def portable_name(path: str | Path) -> str:
    """How a written file names another file without a local absolute path: relative to the
    project root (POSIX slashes) when inside it, else just its file name (pair it with a hash)."""
    return relative_name(path, None)


def relative_name(path: str | Path, base_dir: str | Path | None) -> str:
    """How a written file at ``base_dir`` names another file: relative to the project root (POSIX)
    when the file is inside it, else relative to ``base_dir`` (``../other/solutions.toml``; with
    no ``base_dir``, or on another drive, its file name); never a local absolute path."""
    inside = _under(path, project_root)
    if inside is None and base_dir is not None:
        try:
            inside = Path(os.path.relpath(Path(path).resolve(), Path(base_dir).resolve())).as_posix()
        except (ValueError, OSError):  # another drive on Windows
            pass
    return inside if inside is not None else Path(path).name


def shown(path: str | Path) -> str:
    """A path as printed to the user: relative to the current directory when inside it, else as given."""
    inside = _under(path, Path.cwd)
    return inside if inside is not None else str(Path(path))
