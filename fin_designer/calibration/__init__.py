"""Printer calibration: from cantilever load-cell data to the modulus curve E(t_inner) and back.

Public API::

    from fin_designer.calibration import Calibration, CoreChoice, load_calibration, calibrate_file
    cal = load_calibration()              # calibration/calibration.toml
    cal.modulus_at(t_inner_m) -> E_Pa     # over [cal.t_inner_min_m, cal.t_inner_max_m]
    cal.thickness_for(E_Pa) -> t_inner_m  # exact inverse; OutOfRangeError outside the range
    cal.allowed_cores(printer) -> [CoreChoice]   # cores with whole-layer skins >= the printer's minimum
    cal.allowed_modulus_range_Pa(printer)        # (E thinnest, E thickest allowed core)
    cal.snap(E_Pa, printer) -> CoreChoice        # nearest allowed core, modulus achieved
    cal.has_damping -> bool               # a ring-down damping curve is included
    cal.damping_ratio_at(t_inner_m)       # zeta over the tested cores; OutOfRangeError outside

Modules: beam (Eq. 7, three-layer law), curves (the E(t_inner) and zeta(t_inner) curve kinds,
their fit and the model choice), model (Calibration, its damping part and its file), loadcell
(load-cell CSV reader, ramp fits, specimen means), ringdown (ring-down CSV reader,
damped-oscillation fit, dynamic modulus, specimen means), prediction_error (a printed part's
spread about the prediction), plot (Fig. 6 and the damping panel), run (calibrate_file: the
whole command), synthetic (the shipped example data).
"""

from fin_designer.calibration.model import (
    Calibration,
    CoreChoice,
    Source,
    SpecimenSummary,
    calibration_to_toml_dict,
    load_calibration,
    save_calibration,
)
from fin_designer.calibration.run import CalibrationResult, calibrate_file

__all__ = [
    "Calibration",
    "CalibrationResult",
    "calibrate_file",
    "CoreChoice",
    "Source",
    "SpecimenSummary",
    "calibration_to_toml_dict",
    "load_calibration",
    "save_calibration",
]
