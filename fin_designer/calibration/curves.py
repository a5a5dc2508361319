"""The curve kinds a calibration can hold: modulus E(t_inner) and its exact inverse.

Each kind is a small frozen class built from the ``params`` table of a calibration file, with
``modulus(t_inner_m) -> E_Pa`` and ``thickness(E_Pa) -> t_inner_m`` on floats or arrays (SI).
Both increase strictly over the calibrated range; :func:`build_curve` checks that.

- "three-layer": E = E_s + (E_c - E_s)(t_i/t)^3 (docs/fabrication.md), params E_skin_Pa, E_core_Pa;
  t is the calibration's total thickness.
- "linear": E = E_0 + s t_i (the paper's straight line, Fig. 6), params intercept_Pa,
  slope_Pa_per_m.
- "monotone": shape-preserving cubic (PCHIP, Fritsch-Carlson) through knots (t_inner_m,
  modulus_Pa), strictly increasing; inverse by bracketed root finding (brentq).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fin_designer.calibration.beam import three_layer_modulus_Pa, three_layer_thickness_m
from fin_designer.errors import CalibrationError, require

KINDS = ("three-layer", "linear", "monotone")

#: The keys each kind needs in ``params`` (SI, unit in the name).
PARAM_KEYS: dict[str, tuple[str, ...]] = {
    "three-layer": ("E_skin_Pa", "E_core_Pa"),
    "linear": ("intercept_Pa", "slope_Pa_per_m"),
    "monotone": ("t_inner_m", "modulus_Pa"),
}


def _out(value):
    """Return a Python float for scalar input, an array otherwise."""
    arr = np.asarray(value, float)
    return float(arr) if arr.ndim == 0 else arr


@dataclass(frozen=True)
class ThreeLayerCurve:
    total_thickness_m: float
    E_skin_Pa: float
    E_core_Pa: float

    def modulus(self, t_inner_m):
        return _out(three_layer_modulus_Pa(t_inner_m, self.total_thickness_m, self.E_skin_Pa, self.E_core_Pa))

    def thickness(self, modulus_Pa):
        return _out(three_layer_thickness_m(modulus_Pa, self.total_thickness_m, self.E_skin_Pa, self.E_core_Pa))


@dataclass(frozen=True)
class LinearCurve:
    intercept_Pa: float
    slope_Pa_per_m: float

    def modulus(self, t_inner_m):
        return _out(self.intercept_Pa + self.slope_Pa_per_m * np.asarray(t_inner_m, float))

    def thickness(self, modulus_Pa):
        return _out((np.asarray(modulus_Pa, float) - self.intercept_Pa) / self.slope_Pa_per_m)


class MonotoneCurve:
    """PCHIP through strictly increasing knots; outside the knots it is not defined (no extrapolation)."""

    def __init__(self, t_inner_m, modulus_Pa):
        self.t = np.asarray(t_inner_m, float)
        self.E = np.asarray(modulus_Pa, float)
        from scipy.interpolate import PchipInterpolator  # lazily: export loads three-layer calibrations only

        self._f = PchipInterpolator(self.t, self.E, extrapolate=True)

    def modulus(self, t_inner_m):
        return _out(self._f(np.asarray(t_inner_m, float)))

    def thickness(self, modulus_Pa):
        E = np.asarray(modulus_Pa, float)
        flat = E.ravel()
        out = np.empty_like(flat)
        lo_t, hi_t = self.t[0], self.t[-1]
        for i, e in enumerate(flat):
            if not self.E[0] <= e <= self.E[-1]:
                out[i] = np.nan  # caller range-checks against the printable range first
            elif e == self.E[0]:
                out[i] = lo_t
            elif e == self.E[-1]:
                out[i] = hi_t
            else:
                from scipy.optimize import brentq

                out[i] = brentq(lambda t: float(self._f(t)) - e, lo_t, hi_t, xtol=1e-15, rtol=1e-15)
        return _out(out.reshape(E.shape))


def checked_params(kind: str, keys: dict, params, what: str) -> dict:
    """A curve's parameters, exactly ``keys[kind]``, as finite floats (a ``monotone`` curve's as
    lists of them); one :class:`CalibrationError` otherwise (``what``: "calibration", "damping")."""
    names = keys[kind]
    require(set(params) == set(names), f"{kind} {what} params", f"exactly {', '.join(names)}", sorted(params),
            error=CalibrationError)
    try:
        out = {k: [float(v) for v in params[k]] if kind == "monotone" else float(params[k]) for k in names}
    except (TypeError, ValueError):
        out = None
    require(out is not None and all(np.all(np.isfinite(v)) for v in out.values()), f"{kind} {what} params",
            "finite numbers", dict(params), error=CalibrationError)
    return out


def build_curve(kind: str, params: dict, total_thickness_m: float):
    """The curve object of ``kind`` from ``params``; :class:`CalibrationError` on bad parameters."""
    if kind not in KINDS:
        raise CalibrationError(f"unknown calibration model {kind!r}; use one of {', '.join(KINDS)}")
    values = checked_params(kind, PARAM_KEYS, params, "calibration")
    if kind == "monotone":
        t, E = np.asarray(values["t_inner_m"]), np.asarray(values["modulus_Pa"])
        if t.shape != E.shape or t.size < 2 or np.any(np.diff(t) <= 0) or np.any(np.diff(E) <= 0):
            raise CalibrationError("monotone calibration needs matching lists t_inner_m and modulus_Pa of >= 2 knots, "
                                   "strictly increasing in both; re-run `fin-designer calibrate`")
        return MonotoneCurve(t, E)
    if kind == "three-layer":
        if values["E_skin_Pa"] < 0 or values["E_core_Pa"] <= values["E_skin_Pa"]:
            raise CalibrationError(
                f"three-layer calibration needs 0 <= E_skin < E_core, got E_skin {values['E_skin_Pa']:.4g} Pa, "
                f"E_core {values['E_core_Pa']:.4g} Pa; check the specimen data or use --model monotone")
        return ThreeLayerCurve(total_thickness_m, values["E_skin_Pa"], values["E_core_Pa"])
    if values["slope_Pa_per_m"] <= 0:
        raise CalibrationError("linear calibration slope is not positive (the modulus grows with t_inner); "
                               "check the specimen data or use --model three-layer")
    return LinearCurve(values["intercept_Pa"], values["slope_Pa_per_m"])
