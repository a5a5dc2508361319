"""The robot profile: every physical constant of the fish that is not a gene (docs/model.md section 7).

A profile is a TOML file (``profiles/robot-14cm.toml`` is the shipped default) loaded into the
frozen :class:`RobotProfile`. Users replace the robot by copying and editing that file.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import msgspec
import numpy as np

from fin_designer import paths
from fin_designer.errors import DataFileError, FinDesignerError, InputError
from fin_designer.fileio import read_toml
from fin_designer.genome import MAX_SEGMENTS
from fin_designer.ownership import Kind, schema_key
from fin_designer.schema import (Model, at, count, extras, file_keys, from_nested, load, nested_format, quantity,
                                 spelt_as_in_file, to_nested)


class RobotProfile(Model, frozen=True, kw_only=True):
    """Physical constants of the robot, SI: the runtime model and, through each field's ``file=``
    (its ``table.key`` in the file), the file format of :func:`load_robot` too. Defaults are the
    14 cm robot of profiles/robot-14cm.toml (sources there; docs/model.md section 7). ``kernel=``
    is the field's place in the simulator's packed vector (:data:`fin_designer.simulate.params.ROBOT_FIELDS`);
    ``optional=True``: a profile file may leave the key out (tolerances added after the first
    profiles; the default below, the shipped profile's value). Zero is allowed where it means
    something: water density 0 = vacuum (energy tests), C_f 0 = paper mode."""

    __owner__ = "robot"

    water_density_kg_m3: quantity("kg/m^3", ge=0.0, le=2000.0, file="water.density_kg_m3", kernel=0) = 1000.0
    body_length_m: quantity("m", ge=1e-3, le=10.0, file="body.length_m") = 0.14
    peduncle_offset_m: quantity("m", ge=1e-4, le=10.0, file="body.peduncle_offset_m", kernel=1) = 0.07
    body_mass_kg: quantity("kg", ge=1e-3, le=1000.0, file="body.mass_kg", kernel=2) = 0.20
    added_mass_surge_kg: quantity("kg", ge=0.0, le=1000.0, file="body.added_mass_surge_kg", kernel=3) = 0.01
    added_mass_sway_kg: quantity("kg", ge=0.0, le=1000.0, file="body.added_mass_sway_kg", kernel=4) = 0.32
    body_inertia_kg_m2: quantity("kg m^2", ge=1e-9, le=1000.0, file="body.inertia_kg_m2", kernel=5) = 2.0e-4
    added_inertia_kg_m2: quantity("kg m^2", ge=0.0, le=1000.0, file="body.added_inertia_kg_m2", kernel=6) = 5.0e-4
    wetted_area_m2: quantity("m^2", ge=1e-6, le=100.0, file="body.wetted_area_m2", kernel=7) = 0.025
    drag_coefficient: quantity("", ge=0.0, le=100.0, file="body.drag_coefficient", kernel=8) = 0.3
    lift_coefficient: quantity("", ge=0.0, le=100.0, file="body.lift_coefficient", kernel=9) = 4.0
    yaw_drag_coefficient_kg_m2: quantity("kg m^2", ge=0.0, le=1000.0, file="body.yaw_drag_coefficient_kg_m2",
                                         kernel=10) = 7.0e-4
    n_segments: count(ge=1, le=MAX_SEGMENTS, example=5, file="fin.segments", kernel=12) = 5
    fin_thickness_m: quantity("m", ge=1e-5, le=0.1, file="fin.thickness_m", kernel=13) = 1.2e-3
    fin_density_kg_m3: quantity("kg/m^3", ge=10.0, le=20000.0, file="fin.density_kg_m3", kernel=14) = 1170.0
    virtual_mass_coefficient: quantity("", ge=0.0, le=100.0, file="fin.virtual_mass_coefficient", kernel=15) = 1.0
    crossflow_drag_coefficient: quantity("", ge=0.0, le=100.0, file="fin.crossflow_drag_coefficient", kernel=11) = 0.3
    max_power_W: quantity("W", ge=1e-12, le=1e4, file="limits.max_power_W") = 2.66e-3  # fitted, see the profile
    servo_regenerative: at(bool, file="servo.regenerative") = False
    servo_stall_torque_N_m: quantity("N m", ge=1e-4, le=1000.0, file="servo.stall_torque_N_m") = 0.35
    servo_no_load_speed_rad_s: quantity("rad/s", ge=1e-2, le=1e4, file="servo.no_load_speed_rad_s") = 6.2
    servo_envelope_constraint: at(bool, file="servo.envelope_constraint") = False
    # tolerances (fin_designer/robustness.py): tank water 30 deg C .. fresh water at 4 deg C, its densest
    water_density_min_kg_m3: quantity("kg/m^3", ge=0.0, le=2000.0, file="water.density_min_kg_m3",
                                      optional=True) = 995.65
    water_density_max_kg_m3: quantity("kg/m^3", ge=0.0, le=2000.0, file="water.density_max_kg_m3",
                                      optional=True) = 1000.0
    servo_amplitude_resolution_rad: quantity("rad", ge=0.0, le=1.0, file="servo.amplitude_resolution_rad",
                                             optional=True) = 0.0035  # estimate, see the profile
    servo_frequency_resolution_Hz: quantity("Hz", ge=0.0, le=10.0, file="servo.frequency_resolution_Hz",
                                            optional=True) = 0.01  # estimate
    # The covariance of fitted coefficients (`validate --fit --out`): [fit] coefficients =
    # ["table.key", ...], covariance = [[...]] in the coefficients' SI units squared.
    fit_coefficients: at(tuple[str, ...], file="fit.coefficients", tolerance=True) = ()
    fit_covariance: at(tuple[tuple[float, ...], ...], file="fit.covariance", tolerance=True) = ()
    name: str = "robot-14cm"

    def check(self):
        if self.water_density_min_kg_m3 > self.water_density_max_kg_m3:
            raise InputError(f"robot water density range is reversed, {self.water_density_min_kg_m3} > "
                             f"{self.water_density_max_kg_m3}; write [min, max]")
        n = len(self.fit_coefficients)
        cov = np.array(self.fit_covariance, dtype=float)
        if (cov.shape != (n, n)) if n else cov.size:
            raise InputError(f"robot [fit] covariance is not a {n} x {n} matrix; write one row of {n} numbers "
                             "per coefficient")
        if not np.all(np.isfinite(cov)) or not np.allclose(cov, cov.T, rtol=1e-9, atol=0) \
                or (n and np.min(np.linalg.eigvalsh(cov)) < -1e-12 * max(np.max(np.abs(cov)), 1e-300)):
            raise InputError("robot [fit] covariance is not a finite symmetric positive semi-definite matrix; "
                             "write the one `validate --fit --out` wrote")

    def varied(self, **changes) -> RobotProfile:
        """A copy with the numbers ``changes`` (field -> value), each checked as the profile checks
        it (a tolerance sample's robot)."""
        for name in changes:
            if name not in _NUMBER_FIELDS:
                raise InputError(f"varied() changes numbers only; {name!r} is not a number of the robot profile")
        return msgspec.structs.replace(self, **changes)

    def as_dict(self) -> dict:
        return msgspec.structs.asdict(self)


_EXTRAS = extras(RobotProfile)
#: "table.key" of the file -> field name (the file layout, read from the declaration).
FILE_KEYS = file_keys(RobotProfile)
#: The fields the simulator packs, in the order of its vector.
KERNEL_FIELDS = tuple(sorted((n for n, e in _EXTRAS.items() if "kernel" in e), key=lambda n: _EXTRAS[n]["kernel"]))
#: Fields that only describe tolerances (what robustness samples), never the nominal swim: a study
#: resumes with a profile that differs only in them (a robust study stores its own tolerances).
TOLERANCE_FIELDS = frozenset(n for n, e in _EXTRAS.items() if e.get("optional") or e.get("tolerance"))
#: Fields that hold one real number (what :meth:`RobotProfile.varied` may change).
_NUMBER_FIELDS = frozenset(n for n, tp in typing.get_type_hints(RobotProfile).items() if tp is float)


def swim_fields(robot: RobotProfile) -> dict:
    """The profile without its :data:`TOLERANCE_FIELDS`: what a nominal swim depends on."""
    return {k: v for k, v in robot.as_dict().items() if k not in TOLERANCE_FIELDS}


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


#: The robot profile's file format (``profiles/robot-14cm.toml``; :mod:`fin_designer.schema`): one
#: table per ``file=`` prefix of :class:`RobotProfile`; servo (older profiles) and fit may be left out.
RobotFile = nested_format(RobotProfile, "RobotFile", [
    ("schema", Literal["fin-designer/robot@1"], "fin-designer/robot@1"), ("name", str | None, None),
    ("description", str, ""), ("provenance", dict[str, Any] | None, None)],  # written by `validate --fit`
    optional_tables=("servo", "fit"))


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
    try:
        name = parsed.name if parsed.name is not None else path.stem
        robot = RobotProfile(**from_nested(parsed, RobotProfile), name=name)
        _check_nominal_water(robot)
        return robot
    except InputError as exc:
        raise DataFileError(path, spelt_as_in_file(str(exc), "robot", RobotProfile)) from None


def _fitted(path: Path) -> bool:
    """A robot profile written by ``validate --fit`` (its ``[provenance] fitted_by``)."""
    if not schema_key("fin-designer/robot@")(path):
        return False
    try:
        prov = read_toml(path, "robot profile").get("provenance")
    except (OSError, FinDesignerError):
        return False
    return isinstance(prov, dict) and isinstance(prov.get("fitted_by"), str)


#: The output kind of a profile ``validate --fit --out`` writes (:mod:`fin_designer.ownership`).
FITTED_ROBOT = Kind("fitted-robot", "a robot profile fitted by `validate --fit`", _fitted)


def robot_to_toml_dict(robot: RobotProfile) -> dict:
    """The profile in the file layout of :func:`load_robot` (for writing a copy)."""
    return {"schema": "fin-designer/robot@1", "name": robot.name,
            **to_nested(robot, skip=lambda table, r: table == "fit" and not r.fit_coefficients)}
