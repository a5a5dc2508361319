"""The robot profile: every physical constant of the fish that is not a gene (docs/model.md section 7).

A profile is a TOML file (``profiles/robot-14cm.toml`` is the shipped default) loaded into the
frozen :class:`RobotProfile`. Users replace the robot by copying and editing that file.
"""

from __future__ import annotations

import copy
import math
import numbers
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from fin_designer import paths
from fin_designer.errors import DataFileError, InputError
from fin_designer.fileio import read_toml
from fin_designer.schema import Section, count, load, quantity

# (table, key in file) -> field name. Kept in one place so file and dataclass cannot drift.
_FILE_LAYOUT: dict[str, tuple[str, str]] = {
    "water_density_kg_m3": ("water", "density_kg_m3"),
    "water_density_min_kg_m3": ("water", "density_min_kg_m3"),
    "water_density_max_kg_m3": ("water", "density_max_kg_m3"),
    "body_length_m": ("body", "length_m"),
    "peduncle_offset_m": ("body", "peduncle_offset_m"),
    "body_mass_kg": ("body", "mass_kg"),
    "added_mass_surge_kg": ("body", "added_mass_surge_kg"),
    "added_mass_sway_kg": ("body", "added_mass_sway_kg"),
    "body_inertia_kg_m2": ("body", "inertia_kg_m2"),
    "added_inertia_kg_m2": ("body", "added_inertia_kg_m2"),
    "wetted_area_m2": ("body", "wetted_area_m2"),
    "drag_coefficient": ("body", "drag_coefficient"),
    "lift_coefficient": ("body", "lift_coefficient"),
    "yaw_drag_coefficient_kg_m2": ("body", "yaw_drag_coefficient_kg_m2"),
    "n_segments": ("fin", "segments"),
    "fin_thickness_m": ("fin", "thickness_m"),
    "fin_density_kg_m3": ("fin", "density_kg_m3"),
    "virtual_mass_coefficient": ("fin", "virtual_mass_coefficient"),
    "crossflow_drag_coefficient": ("fin", "crossflow_drag_coefficient"),
    "max_power_W": ("limits", "max_power_W"),
    "servo_regenerative": ("servo", "regenerative"),
    "servo_stall_torque_N_m": ("servo", "stall_torque_N_m"),
    "servo_no_load_speed_rad_s": ("servo", "no_load_speed_rad_s"),
    "servo_envelope_constraint": ("servo", "envelope_constraint"),
    "servo_amplitude_resolution_rad": ("servo", "amplitude_resolution_rad"),
    "servo_frequency_resolution_Hz": ("servo", "frequency_resolution_Hz"),
}

# Tolerances (fin_designer/robustness.py) added after the first profiles: a profile without them
# takes the defaults below, which are the shipped profile's values.
_OPTIONAL = {"water_density_min_kg_m3", "water_density_max_kg_m3", "servo_amplitude_resolution_rad",
             "servo_frequency_resolution_Hz"}

# The covariance of fitted coefficients (`validate --fit --out`): [fit] coefficients = ["table.key", ...],
# covariance = [[...]] in the coefficients' SI units squared. Not numbers of the model itself.
_FIT_FIELDS = {"fit_coefficients", "fit_covariance"}

#: Fields that only describe tolerances (what robustness samples), never the nominal swim: a study
#: resumes with a profile that differs only in them (a robust study stores its own tolerances).
TOLERANCE_FIELDS = frozenset(_OPTIONAL | _FIT_FIELDS)


def swim_fields(robot: RobotProfile) -> dict:
    """The profile without its :data:`TOLERANCE_FIELDS`: what a nominal swim depends on."""
    return {k: v for k, v in robot.as_dict().items() if k not in TOLERANCE_FIELDS}

# True/false switches (every other field is a number).
_BOOL_FIELDS = {"servo_regenerative", "servo_envelope_constraint"}

# Fields that may be zero (water density 0 = vacuum for energy tests; C_f 0 = paper mode).
_MAY_BE_ZERO = {
    "water_density_kg_m3",
    "added_mass_surge_kg",
    "added_mass_sway_kg",
    "added_inertia_kg_m2",
    "drag_coefficient",
    "lift_coefficient",
    "yaw_drag_coefficient_kg_m2",
    "crossflow_drag_coefficient",
    "virtual_mass_coefficient",
    "servo_amplitude_resolution_rad",
    "servo_frequency_resolution_Hz",
}


@dataclass(frozen=True)
class RobotProfile:
    """Physical constants of the robot, SI. Defaults are the 14 cm robot of profiles/robot-14cm.toml
    (sources there; docs/model.md section 7)."""

    water_density_kg_m3: float = 1000.0
    body_length_m: float = 0.14
    peduncle_offset_m: float = 0.07
    body_mass_kg: float = 0.20
    added_mass_surge_kg: float = 0.01
    added_mass_sway_kg: float = 0.32
    body_inertia_kg_m2: float = 2.0e-4
    added_inertia_kg_m2: float = 5.0e-4
    wetted_area_m2: float = 0.025
    drag_coefficient: float = 0.3
    lift_coefficient: float = 4.0
    yaw_drag_coefficient_kg_m2: float = 7.0e-4
    n_segments: int = 5
    fin_thickness_m: float = 1.2e-3
    fin_density_kg_m3: float = 1170.0
    virtual_mass_coefficient: float = 1.0
    crossflow_drag_coefficient: float = 0.3
    max_power_W: float = 2.66e-3  # fitted, see profiles/robot-14cm.toml
    servo_regenerative: bool = False
    servo_stall_torque_N_m: float = 0.35
    servo_no_load_speed_rad_s: float = 6.2
    servo_envelope_constraint: bool = False
    water_density_min_kg_m3: float = 995.65  # tank water 30 deg C (profiles/robot-14cm.toml)
    water_density_max_kg_m3: float = 1000.0  # fresh water at 4 deg C, its densest (the nominal 1000.0)
    servo_amplitude_resolution_rad: float = 0.0035  # estimate, see profiles/robot-14cm.toml
    servo_frequency_resolution_Hz: float = 0.01  # estimate
    fit_coefficients: tuple[str, ...] = ()
    fit_covariance: tuple[tuple[float, ...], ...] = ()
    name: str = "robot-14cm"

    def __post_init__(self):
        for f in fields(self):
            if f.name == "name":
                continue
            if f.name in _FIT_FIELDS:
                continue
            object.__setattr__(self, f.name, _checked_field(f.name, getattr(self, f.name)))
        if self.water_density_min_kg_m3 > self.water_density_max_kg_m3:
            raise InputError(f"robot water density range must be [min, max], got {self.water_density_min_kg_m3} > "
                             f"{self.water_density_max_kg_m3}")
        self._check_fit()

    def varied(self, **changes) -> RobotProfile:
        """A copy with the numbers ``changes`` (field -> value), each checked as the profile checks
        it; the rest is this profile's, already checked (a tolerance sample's robot, made cheaply:
        ``dataclasses.replace`` re-checks every field and the fit's covariance)."""
        out = copy.copy(self)
        for name, value in changes.items():
            if name not in _NUMBER_FIELDS:
                raise InputError(f"varied() changes numbers only; {name!r} is not a number of the robot profile")
            object.__setattr__(out, name, _checked_field(name, value))
        if out.water_density_min_kg_m3 > out.water_density_max_kg_m3:
            raise InputError(f"robot water density range must be [min, max], got {out.water_density_min_kg_m3} > "
                             f"{out.water_density_max_kg_m3}")
        return out

    def _check_fit(self):
        names = self.fit_coefficients
        if isinstance(names, str) or not all(isinstance(n, str) for n in names):
            raise InputError(f"robot [fit] coefficients must be a list of table.key names, got {names!r}")
        try:
            cov = np.array(self.fit_covariance, dtype=float).reshape(len(names), len(names))
        except (TypeError, ValueError):
            raise InputError(f"robot [fit] covariance must be a {len(names)} x {len(names)} matrix of numbers, "
                             f"one row per coefficient") from None
        if not np.all(np.isfinite(cov)) or not np.allclose(cov, cov.T, rtol=1e-9, atol=0) \
                or (len(names) and np.min(np.linalg.eigvalsh(cov)) < -1e-12 * max(np.max(np.abs(cov)), 1e-300)):
            raise InputError("robot [fit] covariance must be a finite symmetric positive semi-definite matrix")
        object.__setattr__(self, "fit_coefficients", tuple(names))
        object.__setattr__(self, "fit_covariance", tuple(tuple(float(v) for v in row) for row in cov))

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class RobotRows:
    """A robot per design row of a batch: row i is swum on ``robots[index[i]]``.

    What varies between tolerance samples (water, fin thickness, fitted coefficients) is the
    robot, so every sample of every design a command checks is one batch with this in place of
    one :class:`RobotProfile` (:func:`fin_designer.simulate.swim_batch`, an evaluator).
    Every robot has the same number of fin segments (the rows' genes have one layout)."""

    robots: tuple[RobotProfile, ...]
    index: np.ndarray  #: (n,) int: the robot of each row

    def __post_init__(self):
        robots = tuple(self.robots)
        index = np.asarray(self.index, dtype=np.int64).reshape(-1)
        if not robots or not all(isinstance(r, RobotProfile) for r in robots):
            raise InputError("RobotRows needs at least one RobotProfile")
        if len({r.n_segments for r in robots}) > 1:
            raise InputError("every robot of one batch must have the same number of fin segments")
        if index.size and (index.min() < 0 or index.max() >= len(robots)):
            raise InputError(f"RobotRows index must name robots 0..{len(robots) - 1}")
        object.__setattr__(self, "robots", robots)
        object.__setattr__(self, "index", index)

    @classmethod
    def stacked(cls, robots, rows_each: int) -> RobotRows:
        """``rows_each`` rows on each robot in turn: the rows of ``np.concatenate`` of equal blocks."""
        return cls(tuple(robots), np.repeat(np.arange(len(robots)), rows_each))

    def __len__(self) -> int:
        return len(self.index)

    @property
    def n_segments(self) -> int:
        return self.robots[0].n_segments

    def take(self, rows) -> RobotRows:
        """The robots of rows ``rows`` (a slice or indices), same table."""
        return RobotRows(self.robots, self.index[rows])

    def groups(self):
        """(robot, row indices) for each robot some row swims on, in table order."""
        for k, robot in enumerate(self.robots):
            rows = np.flatnonzero(self.index == k)
            if rows.size:
                yield robot, rows

    def column(self, name: str) -> np.ndarray:
        """Field ``name`` of each row's robot, (n,)."""
        return np.array([getattr(r, name) for r in self.robots])[self.index]


def _checked_field(name: str, value):
    """One field of a profile, checked and normalised (InputError naming it otherwise)."""
    if name in _BOOL_FIELDS:
        if not isinstance(value, bool):
            raise InputError(f"robot {name} must be true or false, got {value!r}")
        return value
    if name == "n_segments":
        ok = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
        if not ok or not math.isfinite(value) or int(value) != value or value < 1:
            raise InputError(f"robot n_segments must be a whole number >= 1 (e.g. 5), got {value!r}")
        if value > MAX_SEGMENTS:
            raise InputError(f"robot n_segments must be at most {MAX_SEGMENTS} (the paper's fin has 5; "
                             f"each swim's cost grows with it), got {int(value)}")
        return int(value)
    # a TOML `true` is not 1 kg, and "0.2" is not a number: only real numbers are accepted
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise InputError(f"robot {name} must be a number, got {value!r}; write a plain decimal number")
    value = float(value)
    if not math.isfinite(value) or value < 0 or (value == 0 and name not in _MAY_BE_ZERO):
        raise InputError(f"robot {name} must be a positive finite number, got {value}")
    return value


#: Fields that hold one real number (what :meth:`RobotProfile.varied` may change).
_NUMBER_FIELDS = frozenset(f.name for f in fields(RobotProfile)) - _BOOL_FIELDS - _FIT_FIELDS - {"name", "n_segments"}


#: The most fin segments a profile may ask for: a swim's cost grows with it (1,000 segments ran
#: one simulate for 10 minutes); the paper's fin has 5.
MAX_SEGMENTS = 50


class _Water(Section):
    density_kg_m3: quantity("kg/m^3", ge=0.0, le=2000.0)  # 0: vacuum (energy tests)
    density_min_kg_m3: quantity("kg/m^3", ge=0.0, le=2000.0) | None = None  # the tank's range (tolerances)
    density_max_kg_m3: quantity("kg/m^3", ge=0.0, le=2000.0) | None = None


class _Body(Section):
    length_m: quantity("m", ge=1e-3, le=10.0)
    peduncle_offset_m: quantity("m", ge=1e-4, le=10.0)
    mass_kg: quantity("kg", ge=1e-3, le=1000.0)
    added_mass_surge_kg: quantity("kg", ge=0.0, le=1000.0)
    added_mass_sway_kg: quantity("kg", ge=0.0, le=1000.0)
    inertia_kg_m2: quantity("kg m^2", ge=1e-9, le=1000.0)
    added_inertia_kg_m2: quantity("kg m^2", ge=0.0, le=1000.0)
    wetted_area_m2: quantity("m^2", ge=1e-6, le=100.0)
    drag_coefficient: quantity("", ge=0.0, le=100.0)
    lift_coefficient: quantity("", ge=0.0, le=100.0)
    yaw_drag_coefficient_kg_m2: quantity("kg m^2", ge=0.0, le=1000.0)


class _Fin(Section):
    segments: count(ge=1, le=50, example=5)  # MAX_SEGMENTS: a swim's cost grows with it
    thickness_m: quantity("m", ge=1e-5, le=0.1)
    density_kg_m3: quantity("kg/m^3", ge=10.0, le=20000.0)
    virtual_mass_coefficient: quantity("", ge=0.0, le=100.0)
    crossflow_drag_coefficient: quantity("", ge=0.0, le=100.0)


class _Limits(Section):
    max_power_W: quantity("W", ge=1e-12, le=1e4)


class _Servo(Section):
    regenerative: bool
    stall_torque_N_m: quantity("N m", ge=1e-4, le=1000.0)
    no_load_speed_rad_s: quantity("rad/s", ge=1e-2, le=1e4)
    envelope_constraint: bool
    amplitude_resolution_rad: quantity("rad", ge=0.0, le=1.0) | None = None  # tolerances (robustness)
    frequency_resolution_Hz: quantity("Hz", ge=0.0, le=10.0) | None = None


class _FitTable(Section):
    coefficients: list[str]
    covariance: list[list[float]]


class RobotFile(Section, kw_only=True):
    """The robot profile's file format (``profiles/robot-14cm.toml``; :mod:`fin_designer.schema`)."""

    schema: Literal["fin-designer/robot@1"] = "fin-designer/robot@1"
    name: str | None = None
    description: str = ""
    water: _Water
    body: _Body
    fin: _Fin
    limits: _Limits
    servo: _Servo | None = None  # profiles written before the servo section: its defaults
    provenance: dict[str, Any] | None = None  # written by `validate --fit`
    fit: _FitTable | None = None  # written by `validate --fit`: the coefficients' covariance


def _check_nominal_water(self: RobotProfile) -> None:
    """A profile file's cross-field check: its nominal water is one its own tolerance range holds
    (0, a vacuum, is a test setting of its own). On the file, not the dataclass, so a study that
    stored a robot before the check (995.65-999.70 around a nominal 1000.0) still resumes, and a
    sample's water drawn from another source's range is still a robot."""
    if self.water_density_kg_m3 > 0 and not (self.water_density_min_kg_m3 <= self.water_density_kg_m3
                                             <= self.water_density_max_kg_m3):
        raise InputError(f"robot water_density_kg_m3 {self.water_density_kg_m3:g} is outside the robot's own "
                         f"tolerance range, robot water_density_min_kg_m3 {self.water_density_min_kg_m3:g} to "
                         f"robot water_density_max_kg_m3 {self.water_density_max_kg_m3:g} (kg/m^3); fix the "
                         "density or widen the range")


def load_robot(path: str | Path | None = None) -> RobotProfile:
    """Load a robot profile TOML file; ``None`` loads the shipped default (``profiles/robot-14cm.toml``)."""
    path = Path(path) if path is not None else paths.default_robot_path()
    data = read_toml(path, "robot profile")
    parsed = load(path, data, RobotFile, "copy it from profiles/robot-14cm.toml")
    kw = {field_name: getattr(getattr(parsed, table), key) for field_name, (table, key) in _FILE_LAYOUT.items()
          if getattr(parsed, table) is not None}
    kw = {k: v for k, v in kw.items() if not (v is None and k in _OPTIONAL)}  # keys added later: their defaults
    kw["name"] = parsed.name if parsed.name is not None else path.stem
    if parsed.fit is not None:
        kw["fit_coefficients"], kw["fit_covariance"] = parsed.fit.coefficients, parsed.fit.covariance
    try:
        robot = RobotProfile(**kw)
        _check_nominal_water(robot)
        return robot
    except InputError as exc:
        message = str(exc)
        for field_name, (table, key) in _FILE_LAYOUT.items():  # name the key as the file spells it
            message = message.replace(f"robot {field_name} ", f"[{table}] {key} ")
        raise DataFileError(path, message) from None


def robot_to_toml_dict(robot: RobotProfile) -> dict:
    """The profile in the file layout of :func:`load_robot` (for writing a copy)."""
    out: dict = {"schema": "fin-designer/robot@1", "name": robot.name}
    for field_name, (table, key) in _FILE_LAYOUT.items():
        out.setdefault(table, {})[key] = getattr(robot, field_name)
    if robot.fit_coefficients:
        out["fit"] = {"coefficients": list(robot.fit_coefficients),
                      "covariance": [list(row) for row in robot.fit_covariance]}
    return out
