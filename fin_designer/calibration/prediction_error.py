"""How far a printed fin's modulus and damping may lie from what the calibration predicts.

A new print at a core differs from the calibration's prediction by two independent things the
calibration measured (docs/calibration.md, "Prediction error"): the chosen curve's error at a
core it was not fitted to (its leave-one-out error: ``[fit] loo_relative_rmse`` for E, relative;
``[damping.fit] loo_rmse`` for zeta, absolute) and the specimen's replicate scatter there
(``E_std_Pa / E_Pa``, ``zeta_std``). Their root sum of squares, at each specimen's core::

    sd_E / E (t_j) = sqrt(loo_relative_rmse^2 + (E_std_j / E_j)^2)
    sd_zeta  (t_j) = sqrt(loo_rmse^2 + zeta_std_j^2)

and linear in t_inner between specimens (the nearest specimen's value outside them).
:func:`prediction_error_of` computes it in ``fin-designer calibrate``, which writes it into the
calibration file as ``[prediction_error]``; :mod:`fin_designer.robustness` samples it.
"""

from __future__ import annotations

import math

import numpy as np

from fin_designer.errors import CalibrationError
from fin_designer.schema import Model, quantity

SOURCE = ("fin-designer calibrate: root sum of squares of the chosen curve's leave-one-out error and each "
          "specimen's replicate scatter (fin_designer/calibration/prediction_error.py)")


_Core = quantity("m", ge=0.0, le=0.1)
_Sd = quantity("", ge=0.0, le=1.0)  # at most 1: a 5000 % error is not a calibration


class PredictionError(Model, kw_only=False):
    """Standard deviation of a printed part about the calibration's prediction, at the specimens' cores (SI);
    also the ``[prediction_error]`` table of the calibration file.

    modulus_t_inner_m, modulus_relative_sd : cores (increasing) and sd(E) / E there.
    damping_t_inner_m, damping_sd : cores and sd(zeta) there (empty without a damping calibration).
    source : how the numbers were made.
    """

    __owner__ = "[prediction_error]"
    __error__ = CalibrationError

    modulus_t_inner_m: tuple[_Core, ...]
    modulus_relative_sd: tuple[_Sd, ...]
    damping_t_inner_m: tuple[_Core, ...] = ()
    damping_sd: tuple[_Sd, ...] = ()
    source: str = SOURCE

    def check(self):
        for grid, values in (("modulus_t_inner_m", "modulus_relative_sd"), ("damping_t_inner_m", "damping_sd")):
            t, v = getattr(self, grid), getattr(self, values)
            if len(t) != len(v) or (grid.startswith("modulus") and not t) or np.any(np.diff(t) <= 0):
                raise CalibrationError(f"prediction_error {grid} and {values} are not lists of equal length "
                                       f"with {grid} increasing; re-run `fin-designer calibrate`")

    @property
    def has_damping(self) -> bool:
        return bool(self.damping_t_inner_m)

    def as_toml_dict(self) -> dict:
        return {"source": self.source, "modulus_t_inner_m": list(self.modulus_t_inner_m),
                "modulus_relative_sd": list(self.modulus_relative_sd),
                **({"damping_t_inner_m": list(self.damping_t_inner_m), "damping_sd": list(self.damping_sd)}
                   if self.has_damping else {})}


def prediction_error_of(specimens, loo_relative_rmse: float, damping=None) -> PredictionError:
    """The prediction error from a calibration's specimens (SpecimenSummary), the chosen curve's
    leave-one-out relative RMSE and, optionally, its DampingCalibration (module docstring).

    A leave-one-out error that could not be computed (NaN: too few specimens) is refused, since
    the prediction error would then be only the scatter and look better than it is."""
    if not math.isfinite(loo_relative_rmse):
        raise CalibrationError("the calibration's leave-one-out error is unknown (too few specimens), so its "
                               "prediction error cannot be given; test at least 3 core thicknesses")
    order = sorted(specimens, key=lambda s: s.t_inner_m)
    t, sd = _merge([(s.t_inner_m, math.hypot(loo_relative_rmse, s.E_std_Pa / s.E_Pa)) for s in order])
    dt, dsd = (), ()
    if damping is not None:
        loo = float(damping.fit_quality.get("loo_rmse", math.nan))
        if not math.isfinite(loo):
            raise CalibrationError("the damping curve's leave-one-out error is unknown (too few ring-down "
                                   "specimens); test at least 3 core thicknesses")
        dt, dsd = _merge([(s.t_inner_m, math.hypot(loo, s.zeta_std))
                          for s in sorted(damping.specimens, key=lambda s: s.t_inner_m)])
    return PredictionError(t, sd, dt, dsd)


def _merge(rows):
    """Rows (t, sd) sorted by t; specimens at one core merged by their largest sd (the worse is kept)."""
    out: dict[float, float] = {}
    for t, sd in rows:
        out[t] = max(out.get(t, 0.0), sd)
    return tuple(out), tuple(out.values())
