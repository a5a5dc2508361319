"""Beam mechanics of the calibration: cantilever modulus (paper Eq. 7) and the three-layer law.

Pure functions on SI floats or numpy arrays (broadcasting). Sources: Clark et al., ICES 2014,
Eq. 7; symmetric sandwich beam by the transformed-section method (docs/fabrication.md,
"Mechanics").
"""

from __future__ import annotations

import numpy as np


def second_moment_m4(width_m, thickness_m):
    """Second moment of area of a rectangular section about its neutral axis, I = b h^3 / 12, m^4."""
    return np.asarray(width_m, float) * np.asarray(thickness_m, float) ** 3 / 12.0


def cantilever_modulus_Pa(stiffness_N_m, length_m, width_m, thickness_m):
    """Young's modulus from a tip-loaded cantilever's stiffness k = dP/dw (paper Eq. 7).

    w = P L^3 / (3 E I)  =>  E = L^3 k / (3 I) = 4 k L^3 / (b h^3).  Small deflections only
    (w/L below ~0.1). Inputs in N/m and m; returns Pa.
    """
    length_m = np.asarray(length_m, float)
    return length_m**3 * np.asarray(stiffness_N_m, float) / (3.0 * second_moment_m4(width_m, thickness_m))


def cantilever_stiffness_N_m(modulus_Pa, length_m, width_m, thickness_m):
    """Tip stiffness k = 3 E I / L^3 of a cantilever, N/m (the forward form of Eq. 7)."""
    return 3.0 * np.asarray(modulus_Pa, float) * second_moment_m4(width_m, thickness_m) / np.asarray(length_m, float) ** 3


def three_layer_modulus_Pa(t_inner_m, total_thickness_m, E_skin_Pa, E_core_Pa):
    """Effective bending modulus of a symmetric skin/core/skin beam.

    E_eff = E_s + (E_c - E_s) (t_i / t)^3, from E_eff I_total = E_s I_total + (E_c - E_s) I_core
    with I proportional to thickness cubed (transformed section; perfect bonding assumed).
    """
    x = np.asarray(t_inner_m, float) / np.asarray(total_thickness_m, float)
    return E_skin_Pa + (E_core_Pa - E_skin_Pa) * x**3


def three_layer_thickness_m(modulus_Pa, total_thickness_m, E_skin_Pa, E_core_Pa):
    """Inverse of :func:`three_layer_modulus_Pa`: t_i = t ((E - E_s) / (E_c - E_s))^(1/3), m.

    Defined for E_s <= E <= E_c; the cube root of a negative ratio is returned negative (np.cbrt)
    so callers can range-check instead of getting NaN.
    """
    ratio = (np.asarray(modulus_Pa, float) - E_skin_Pa) / (E_core_Pa - E_skin_Pa)
    return np.asarray(total_thickness_m, float) * np.cbrt(ratio)
