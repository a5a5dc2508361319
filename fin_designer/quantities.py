"""The one table of quantities: each unit with its SI unit and exact factor (:data:`UNITS`), and
each quantity shown to people with its display name, display unit, symbol and plausible range
(:data:`GENES`, :data:`METRICS`).

Inside the package a number is SI with its unit in its name (``length_m``); people see display
units (``length_cm``, cm/s). A unit is written once, by its spelling in names and column headers
(``cm_s``), as people read it (``cm/s``), its SI unit and its factor to SI, the exact definition
(1 in = 0.0254 m). The SI keys of ``--json`` (``cli._common.SI_SUFFIXES``), the CSV readers' unit
tables (:func:`factors`), ``genome.DISPLAY_UNITS`` and ``simulate.evaluate.METRIC_DISPLAY`` are
views of it. A CSV cell or a ``--json`` number is multiplied by ``to_si``; a value a person types
goes to SI by one correctly rounded operation by an exact integer (:meth:`Quantity.si`).
"""

from __future__ import annotations

import math
from typing import NamedTuple


class Unit(NamedTuple):
    """A unit as people read it, the SI unit it converts to (as spelt in names) and the exact
    factor: a value in this unit times ``to_si`` is the SI value."""

    text: str
    si: str
    to_si: float = 1.0


#: Every unit a name, a column header or a display carries, keyed by its spelling in names.
UNITS: dict[str, Unit] = {
    "m": Unit("m", "m"), "cm": Unit("cm", "m", 1e-2), "mm": Unit("mm", "m", 1e-3),
    "um": Unit("um", "m", 1e-6), "in": Unit("in", "m", 0.0254),
    "m2": Unit("m^2", "m2"), "mm2": Unit("mm^2", "m2", 1e-6), "m3": Unit("m^3", "m3"), "mm3": Unit("mm^3", "m3", 1e-9),
    "m_s": Unit("m/s", "m_s"), "cm_s": Unit("cm/s", "m_s", 1e-2), "mm_s": Unit("mm/s", "m_s", 1e-3),
    "s": Unit("s", "s"), "ms": Unit("ms", "s", 1e-3), "us": Unit("us", "s", 1e-6), "Hz": Unit("Hz", "Hz"),
    "Pa": Unit("Pa", "Pa"), "MPa": Unit("MPa", "Pa", 1e6), "GPa": Unit("GPa", "Pa", 1e9),
    "W": Unit("W", "W"), "mW": Unit("mW", "W", 1e-3),
    "N": Unit("N", "N"), "mN": Unit("mN", "N", 1e-3), "kN": Unit("kN", "N", 1e3),
    "lbf": Unit("lbf", "N", 4.4482216152605),  # 1 lbf = 0.45359237 kg * 9.80665 m/s^2, exactly
    "N_m": Unit("N m", "N_m"), "mN_m": Unit("mN m", "N_m", 1e-3),
    "rad": Unit("rad", "rad"), "deg": Unit("deg", "rad", math.pi / 180), "rad_s": Unit("rad/s", "rad_s"),
    "kg": Unit("kg", "kg"), "g": Unit("g", "kg", 1e-3),
    "": Unit("", ""), "ratio": Unit("", "ratio"), "fraction": Unit("", "fraction"),
    "pct": Unit("%", "fraction", 1e-2), "percent": Unit("%", "fraction", 1e-2),
}


def factors(*units: str) -> dict[str, float]:
    """A CSV reader's unit table: each unit as written in a column name -> its factor to SI."""
    return {u: UNITS[u].to_si for u in units}


class Quantity(NamedTuple):
    """A quantity shown to people: its SI ``name`` (unit in the name), display name, display unit
    (a key of :data:`UNITS`), the paper's symbol and its ranges in SI (None: none declared):
    ``low``-``high`` the designs' range (a gene's Table I bounds), ``most`` the plausible
    magnitude, beyond which a value is damage or a unit mistake, not physics."""

    name: str
    shown: str
    display: str
    symbol: str = ""
    low: float | None = None
    high: float | None = None
    most: float | None = None

    @property
    def column(self) -> str:
        """The name with its display unit, e.g. ``length_cm`` (tables, flags, JSON)."""
        return f"{self.name.removesuffix('_' + UNITS[self.display].si)}_{self.display}" if self.display else self.name

    @property
    def factor(self) -> float:
        """SI value * factor = display value (100 for cm, 1e-9 for GPa)."""
        return 1.0 / UNITS[self.display].to_si

    @property
    def si_unit(self) -> str:
        """The SI unit as people read it, e.g. ``m/s`` ("" when dimensionless)."""
        return UNITS[UNITS[self.display].si].text

    @property
    def unit(self) -> str:
        """The display unit as people read it, e.g. ``cm/s`` ("" when dimensionless)."""
        return UNITS[self.display].text

    def si(self, display_value: float) -> float:
        """The SI value of a display value, with one correctly rounded operation by an exact
        integer: 7 cm / 100 is the float nearest 0.07 and 1.94 GPa * 1e9 the one nearest 1.94e9
        (7 * 0.01 and 1.94 / 1e-9 are not, as 0.01 and 1e-9 are inexact in binary)."""
        if self.factor >= 1:
            return display_value / self.factor
        return display_value * round(1.0 / self.factor)

    @property
    def label(self) -> str:
        """Axis label, e.g. ``L (cm)``; the bare symbol when dimensionless."""
        return f"{self.symbol} ({self.unit})" if self.unit else self.symbol

    def show(self, si_value: float) -> float:
        return si_value * self.factor


#: The six base genes, with Table I of the paper as their range (the damping-ratio range is a
#: project choice: the paper evolves a damping coefficient with no stated range; docs/model.md
#: section 2) and, as ``most``, the widest a design can be and still be a fin this model describes
#: (the calibration's modulus range is 1 kPa-1 TPa).
GENES: dict[str, Quantity] = {q.name: q for q in (
    Quantity("amplitude_rad", "amplitude", "rad", "A", 0.08, 0.50, math.pi),
    Quantity("frequency_Hz", "frequency", "Hz", "F", 0.5, 3.0, 100.0),
    Quantity("length_m", "length", "cm", "L", 0.03, 0.15, 10.0),
    Quantity("height_m", "height", "cm", "d", 0.01, 0.05, 10.0),
    Quantity("modulus_Pa", "modulus", "GPa", "E", 0.1e9, 3.0e9, 1e12),
    Quantity("damping_ratio", "damping ratio", "", "zeta", 0.02, 0.50, 10.0),
)}

#: The metrics of one evaluation (``simulate.evaluate.METRIC_NAMES``, the servo envelope and the
#: path's direction), as tables, figures, the CLI and the report show them. Without a ``most``
#: only infinities are damage (a cost of transport grows without bound as the speed goes to 0).
METRICS: dict[str, Quantity] = {q.name: q for q in (
    Quantity("speed_m_s", "speed", "cm_s", most=100.0),
    Quantity("efficiency", "efficiency", "pct", most=1e3),
    Quantity("power_W", "power", "mW", most=1e3),
    Quantity("effective_power_W", "useful power", "mW", most=1e3),
    Quantity("froude_efficiency", "Froude efficiency", "pct"),
    Quantity("fin_power_W", "fin power", "mW"),
    Quantity("wake_power_W", "wake power", "mW", most=1e3),
    Quantity("shaft_power_positive_W", "positive shaft power", "mW"),
    Quantity("shaft_power_signed_W", "signed shaft power", "mW"),
    Quantity("peak_torque_N_m", "peak torque", "mN_m"),
    Quantity("peak_shaft_speed_rad_s", "peak shaft speed", "rad_s"),
    Quantity("window_speed_change", "window speed change", "pct"),
    Quantity("cost_of_transport", "cost of transport", ""),
    Quantity("thrust_N", "thrust", "mN", most=1e4),
    Quantity("heading_drift_rad", "heading drift", "rad", most=1e4),
    Quantity("max_joint_angle_rad", "largest joint angle", "rad", most=1e4),
    Quantity("servo_envelope_use", "servo envelope use", ""),
    Quantity("path_direction_rad", "path direction", "rad"),
    Quantity("path_turn_rad", "path turn", "rad"),
)}
