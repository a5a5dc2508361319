"""Robot-profile coefficients by their file names (``body.drag_coefficient``), for ``--fit``.

The names are the profile file's ``[table] key`` pairs, as :func:`fin_designer.robot.robot_to_toml_dict`
writes them, so a profile that gains fields (a new table, a new key) gains fit-able names with no
change here. The field behind a name is the one declared with that ``file=`` location
(:data:`fin_designer.robot.FILE_KEYS`).
"""

from __future__ import annotations

from fin_designer.errors import InputError
from fin_designer.robot import FILE_KEYS, RobotProfile, robot_to_toml_dict


def continuous_names(robot: RobotProfile) -> list[str]:
    """Every ``table.key`` of the profile file that holds a real number (not a count, not text)."""
    out = []
    for table, section in robot_to_toml_dict(robot).items():
        if isinstance(section, dict):
            out += [f"{table}.{key}" for key, v in section.items() if isinstance(v, float)]
    return out


def field_of(robot: RobotProfile, name: str) -> str:
    """The :class:`RobotProfile` field a ``table.key`` name sets; InputError if there is none."""
    known = continuous_names(robot)
    if name not in known:
        raise InputError(f"--fit: {name!r} is not a coefficient of the robot profile; use table.key names "
                         f"from the profile file, e.g. {', '.join(known)}")
    return FILE_KEYS[name]


def parse_names(robot: RobotProfile, text: str) -> list[tuple[str, str]]:
    """``"body.drag_coefficient,fin.crossflow_drag_coefficient"`` -> [(name, field), ...]."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise InputError("--fit needs at least one coefficient, e.g. --fit body.drag_coefficient")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"--fit names {', '.join(dup)} more than once; name each coefficient once")
    return [(n, field_of(robot, n)) for n in names]
