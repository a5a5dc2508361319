"""Where fin-designer finds its data files (materials, profiles, calibrations, studies).

The data directories live at the top of the repository, beside the package, so they stay
readable and editable. The root is, in order: ``$FIN_DESIGNER_ROOT``; the directory above this
package when it holds ``materials/`` (a clone or an editable install); the current directory.
"""

from __future__ import annotations

import os
from pathlib import Path


def env_seconds(name: str, default: float, at_most: float = 86_400.0) -> float:
    """A number of seconds from the environment variable ``name`` (``default`` when unset), parsed
    into its range like a flag: anything but a finite number in 0..``at_most`` is one line
    (:class:`~fin_designer.errors.InputError`) naming the variable, never a traceback mid-run."""
    import math

    text = os.environ.get(name)
    if text is None or not text.strip():
        return float(default)
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 <= value <= at_most):
        from fin_designer.errors import InputError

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


def calibration_dir() -> Path:
    return project_root() / "calibration"


def default_calibration_path() -> Path:
    """The calibration geometry and export use unless told otherwise."""
    return calibration_dir() / "calibration.toml"


def studies_dir() -> Path:
    return project_root() / "studies"


def default_solutions_path() -> Path:
    """The shipped named-solutions file (the paper study's Fin1..Fin4): what `simulate --solution`,
    `export --solution` and `validate` read when no --solutions is given and no `select` or
    `pipeline` has written one in this project (fin_designer.optimize.solutions.resolve_solutions)."""
    return studies_dir() / "paper" / "solutions.toml"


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


def portable_name(path: str | Path) -> str:
    """How a written file names another file without a local absolute path: relative to the
    project root (POSIX slashes) when inside it, else just its file name (pair it with a hash)."""
    return relative_name(path, None)


def relative_name(path: str | Path, base_dir: str | Path | None) -> str:
    """How a written file at ``base_dir`` names another file: relative to the project root (POSIX)
    when the file is inside it, else relative to ``base_dir`` (``../other/solutions.toml``; with
    no ``base_dir``, or on another drive, its file name); never a local absolute path."""
    p = Path(path)
    try:
        return p.resolve().relative_to(project_root().resolve()).as_posix()
    except (ValueError, OSError):
        pass
    if base_dir is not None:
        try:
            return Path(os.path.relpath(p.resolve(), Path(base_dir).resolve())).as_posix()
        except (ValueError, OSError):  # another drive on Windows
            pass
    return p.name


def shown(path: str | Path) -> str:
    """A path as printed to the user: relative to the current directory when inside it, else as given."""
    p = Path(path)
    try:
        return p.resolve().relative_to(Path.cwd().resolve()).as_posix()
    except (ValueError, OSError):
        return str(p)
