"""Bending of a three-layer laminate whose two skins may differ in thickness (odd cores).

The research module behind the odd-core decision (docs/fabrication.md, "Odd cores"), imported
by scripts/odd_cores.py and scripts/graded_steps.py beside it and tested by
tests/test_calibration_laminate.py; the package itself prints odd cores with the symmetric law.

Pure functions on SI floats (per unit width; lengths in m, moduli in Pa). The section, bottom
to top, is a skin of thickness ``a``, a core of thickness ``c`` and a skin of thickness ``b``,
total ``h = a + c + b``; both skins have modulus E_s, the core E_c, perfectly bonded (plane
sections stay plane). A core of an odd number of print layers in a laminate of an even number
(40 x 30 um) leaves skins that differ by one layer: ``a - b = +-1`` layer.

Derivation (transformed section), with z measured from the laminate's mid-plane:

- the core's centre sits at ``e = (a - b) / 2`` above the mid-plane;
- axial stiffness ``A = E_s h + (E_c - E_s) c``; first moment about the mid-plane
  ``(E_c - E_s) c e`` (the skins alone would be symmetric about it), so the neutral axis, where
  the first moment of E(z) vanishes, is at ``delta = (E_c - E_s) c e / A``;
- bending stiffness about the mid-plane ``D_mid = E_s h^3 / 12 + (E_c - E_s) (c^3 / 12 + c e^2)``,
  and about the neutral axis (parallel axes) ``D = D_mid - A delta^2``, which gives

      D = E_s h^3 / 12 + (E_c - E_s) c^3 / 12  +  (E_c - E_s) c e^2 * E_s h / A
        = D_sym(c)                             +  asymmetric term.

  ``D_sym(c)`` is the symmetric laminate's stiffness at the same core, so the effective modulus
  ``E_eff = 12 D / h^3`` is the symmetric law ``E_s + (E_c - E_s)(c / h)^3`` times
  ``1 + (asymmetric term) / D_sym``. The asymmetric term is positive and carries the factor
  ``E_s h / A`` (the skins' share of the axial stiffness, about 1e-3 for Tango on Vero): the
  neutral axis follows the stiff core almost exactly, so moving the core off the mid-plane by
  half a layer barely changes the stiffness.

Curl from a shrinkage mismatch (Timoshenko's bimetal argument, generalised to three layers):
when the skins' free (cure or thermal) strain differs from the core's by ``-s`` (``s > 0``: the
skins shrink more), a free strip takes the curvature that makes both the net force and the net
moment of ``E(z) (eps_0 + kappa (z - z_n) - eps*(z))`` vanish:

    kappa = -s E_s S_skins / D,   S_skins = a (z_a - z_n) + b (z_b - z_n),

with ``z_a``, ``z_b`` the skins' centres and ``z_n`` the neutral axis (measured from the bottom
face). ``S_skins`` is zero for equal skins (no curl); for skins a layer apart it is about
``-h e``, so ``kappa ~ s E_s h e / D``. ``kappa > 0`` means the top fibres lengthen relative to
the bottom ones (the strip is concave towards its bottom face): with ``s > 0`` the strip curls
towards its thicker skin. For one skin of zero thickness the formula is Timoshenko's
(1925) two-layer result, :func:`bimetal_curvature_1_m` (tests check both).
"""

from __future__ import annotations

import math

from fin_designer.errors import CalibrationError, require


def _check(skin_bottom_m: float, core_m: float, skin_top_m: float, E_skin_Pa: float, E_core_Pa: float):
    for name, value in (("skin_bottom_m", skin_bottom_m), ("core_m", core_m), ("skin_top_m", skin_top_m)):
        require(math.isfinite(value) and value >= 0, f"laminate {name}", "finite and >= 0", value, error=CalibrationError)
    if skin_bottom_m + core_m + skin_top_m <= 0:
        raise CalibrationError("laminate has no thickness; give at least one layer a positive thickness")
    for name, value in (("E_skin_Pa", E_skin_Pa), ("E_core_Pa", E_core_Pa)):
        require(math.isfinite(value) and value >= 0, f"laminate {name}", "finite and >= 0", value, error=CalibrationError)
    if E_skin_Pa * (skin_bottom_m + skin_top_m) + E_core_Pa * core_m <= 0:
        raise CalibrationError("laminate has no stiffness; give a layer a positive modulus")


def neutral_axis_m(skin_bottom_m: float, core_m: float, skin_top_m: float, E_skin_Pa: float,
                   E_core_Pa: float) -> float:
    """Height of the neutral axis above the bottom face, m: ``sum E_i t_i z_i / sum E_i t_i``."""
    _check(skin_bottom_m, core_m, skin_top_m, E_skin_Pa, E_core_Pa)
    a, c, b = skin_bottom_m, core_m, skin_top_m
    layers = ((E_skin_Pa, a, a / 2), (E_core_Pa, c, a + c / 2), (E_skin_Pa, b, a + c + b / 2))
    return sum(E * t * z for E, t, z in layers) / sum(E * t for E, t, _ in layers)


def bending_stiffness_N_m(skin_bottom_m: float, core_m: float, skin_top_m: float, E_skin_Pa: float,
                          E_core_Pa: float) -> float:
    """Bending stiffness per unit width about the neutral axis, D = integral E(z) (z - z_n)^2 dz, N m.

    The closed form of the module docstring: the symmetric laminate's ``E_s h^3/12 +
    (E_c - E_s) c^3/12`` plus ``(E_c - E_s) c e^2 E_s h / A`` for a core off the mid-plane by
    ``e = (a - b) / 2``.
    """
    _check(skin_bottom_m, core_m, skin_top_m, E_skin_Pa, E_core_Pa)
    a, c, b = skin_bottom_m, core_m, skin_top_m
    h = a + c + b
    dE = E_core_Pa - E_skin_Pa
    e = (a - b) / 2.0
    axial = E_skin_Pa * h + dE * c
    return E_skin_Pa * h**3 / 12.0 + dE * c**3 / 12.0 + dE * c * e * e * E_skin_Pa * h / axial


def effective_modulus_Pa(skin_bottom_m: float, core_m: float, skin_top_m: float, E_skin_Pa: float,
                         E_core_Pa: float) -> float:
    """The modulus a homogeneous plate of the same thickness needs to bend the same: 12 D / h^3, Pa."""
    h = skin_bottom_m + core_m + skin_top_m
    return 12.0 * bending_stiffness_N_m(skin_bottom_m, core_m, skin_top_m, E_skin_Pa, E_core_Pa) / h**3


def asymmetry_correction(skin_bottom_m: float, core_m: float, skin_top_m: float, E_skin_Pa: float,
                         E_core_Pa: float) -> float:
    """(E_eff of this laminate) / (E_eff of the symmetric laminate with the same core) - 1.

    Zero for equal skins, positive otherwise: ``12 (E_c - E_s) c e^2 E_s h / (A h^3 E_sym)``.
    """
    _check(skin_bottom_m, core_m, skin_top_m, E_skin_Pa, E_core_Pa)
    a, c, b = skin_bottom_m, core_m, skin_top_m
    h = a + c + b
    dE = E_core_Pa - E_skin_Pa
    e = (a - b) / 2.0
    d_sym = E_skin_Pa * h**3 / 12.0 + dE * c**3 / 12.0
    return dE * c * e * e * E_skin_Pa * h / (E_skin_Pa * h + dE * c) / d_sym


def mismatch_curvature_1_m(skin_bottom_m: float, core_m: float, skin_top_m: float, E_skin_Pa: float,
                           E_core_Pa: float, skin_shrinkage_excess: float) -> float:
    """Free curvature of the strip when the skins shrink by ``skin_shrinkage_excess`` more than the core, 1/m.

    ``skin_shrinkage_excess`` is the difference of the linear free strains (0.01 = the skins
    shrink 1 % more than the core). Positive curvature: the top face lengthens relative to the
    bottom one (concave towards the bottom face). Zero for equal skins. See the module docstring for the derivation.
    """
    _check(skin_bottom_m, core_m, skin_top_m, E_skin_Pa, E_core_Pa)
    a, c, b = skin_bottom_m, core_m, skin_top_m
    zn = neutral_axis_m(a, c, b, E_skin_Pa, E_core_Pa)
    s_skins = a * (a / 2 - zn) + b * (a + c + b / 2 - zn)
    d = bending_stiffness_N_m(a, c, b, E_skin_Pa, E_core_Pa)
    return -skin_shrinkage_excess * E_skin_Pa * s_skins / d


def bimetal_curvature_1_m(t1_m: float, t2_m: float, E1_Pa: float, E2_Pa: float, strain_mismatch: float) -> float:
    """Timoshenko's (1925) curvature of a two-layer strip, 1/m (magnitude for a positive mismatch).

    Layer 1 (t1, E1) and layer 2 (t2, E2), free strains differing by ``strain_mismatch``, beam
    theory (no Poisson term): ``kappa = 6 d (1 + m)^2 / (h (3 (1 + m)^2 + (1 + m n)(m^2 + 1/(m n))))``
    with ``m = t1 / t2``, ``n = E1 / E2``, ``h = t1 + t2``.
    """
    if min(t1_m, t2_m, E1_Pa, E2_Pa) <= 0:
        raise CalibrationError("bimetal layers need positive thicknesses and moduli")
    m, n, h = t1_m / t2_m, E1_Pa / E2_Pa, t1_m + t2_m
    return 6.0 * strain_mismatch * (1 + m) ** 2 / (h * (3 * (1 + m) ** 2 + (1 + m * n) * (m * m + 1 / (m * n))))
