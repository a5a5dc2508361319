"""The asymmetric three-layer laminate (odd cores; scripts/laminate.py, the research module behind the
odd-core decision): closed forms against integration through the thickness."""

import math

import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from fin_designer.calibration.beam import three_layer_modulus_Pa
from fin_designer.errors import CalibrationError
from tests.conftest import load_script

laminate = load_script("scripts/laminate.py")

PITCH = 30e-6
E_S, E_C = 1.42e6, 2.35e9  # about the shipped calibration's fit

# (bottom skin, core, top skin) in layers: odd cores of the 40-layer laminate, an even one, and
# layups far from the printable ones (a lopsided one, a core at one face) to exercise the algebra
LAYUPS = [(15, 11, 14), (4, 33, 3), (9, 23, 8), (13, 14, 13), (20, 5, 15), (1, 30, 9), (0, 20, 20)]
MODULI = [(E_S, E_C), (1.0e6, 2.5e9), (0.3e9, 2.0e9), (2.0e9, 0.5e9)]  # incl. a stiff skin on a soft core


def _integrated(a, c, b, Es, Ec):
    """z_n from the zero of the first moment and D = int E(z)(z - z_n)^2 dz, by adaptive quadrature."""
    h = a + c + b
    breaks = [a, a + c]

    def E(z):
        return Ec if a <= z < a + c else Es

    def moment(zn):
        return sum(quad(lambda z: E(z) * (z - zn), lo, hi)[0] for lo, hi in zip([0, *breaks], [*breaks, h]) if hi > lo)

    zn = brentq(moment, 0.0, h, xtol=1e-18, rtol=1e-15)
    D = sum(quad(lambda z: E(z) * (z - zn) ** 2, lo, hi, epsabs=0, epsrel=1e-13)[0]
            for lo, hi in zip([0, *breaks], [*breaks, h]) if hi > lo)
    return zn, D


@pytest.mark.parametrize("layers", LAYUPS)
@pytest.mark.parametrize("moduli", MODULI)
def test_neutral_axis_and_stiffness_match_integration_through_the_thickness(layers, moduli):
    a, c, b = (n * PITCH for n in layers)
    zn_num, D_num = _integrated(a, c, b, *moduli)
    assert laminate.neutral_axis_m(a, c, b, *moduli) == pytest.approx(zn_num, rel=1e-10, abs=1e-15)
    assert laminate.bending_stiffness_N_m(a, c, b, *moduli) == pytest.approx(D_num, rel=1e-10)
    h = a + b + c
    assert laminate.effective_modulus_Pa(a, c, b, *moduli) == pytest.approx(12 * D_num / h**3, rel=1e-10)


@pytest.mark.parametrize("core_layers", [2, 10, 13, 20, 34, 38])
@pytest.mark.parametrize("moduli", MODULI)
def test_equal_skins_give_the_symmetric_closed_form(core_layers, moduli):
    skin = (40 - core_layers) / 2 * PITCH
    c, h = core_layers * PITCH, 40 * PITCH
    expected = three_layer_modulus_Pa(c, h, *moduli)
    assert laminate.effective_modulus_Pa(skin, c, skin, *moduli) == pytest.approx(expected, rel=1e-13)
    assert laminate.neutral_axis_m(skin, c, skin, *moduli) == pytest.approx(h / 2, rel=1e-14)
    assert laminate.asymmetry_correction(skin, c, skin, *moduli) == 0.0
    assert laminate.mismatch_curvature_1_m(skin, c, skin, *moduli, 0.01) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("layers", LAYUPS)
def test_asymmetry_correction_is_the_ratio_to_the_symmetric_law(layers):
    a, c, b = (n * PITCH for n in layers)
    h = a + b + c
    sym = three_layer_modulus_Pa(c, h, E_S, E_C)
    ratio = laminate.effective_modulus_Pa(a, c, b, E_S, E_C) / sym - 1
    assert laminate.asymmetry_correction(a, c, b, E_S, E_C) == pytest.approx(ratio, rel=1e-6, abs=1e-15)
    assert laminate.asymmetry_correction(a, c, b, E_S, E_C) >= 0
    # a homogeneous plate is the same however it is split into layers
    assert laminate.effective_modulus_Pa(a, c, b, 1e9, 1e9) == pytest.approx(1e9, rel=1e-14)


def test_swapping_the_skins_mirrors_the_section():
    a, c, b = 15 * PITCH, 11 * PITCH, 14 * PITCH
    h = a + b + c
    assert laminate.neutral_axis_m(b, c, a, E_S, E_C) == pytest.approx(h - laminate.neutral_axis_m(a, c, b, E_S, E_C))
    assert laminate.bending_stiffness_N_m(b, c, a, E_S, E_C) == pytest.approx(
        laminate.bending_stiffness_N_m(a, c, b, E_S, E_C), rel=1e-14)
    k = laminate.mismatch_curvature_1_m(a, c, b, E_S, E_C, 0.01)
    assert laminate.mismatch_curvature_1_m(b, c, a, E_S, E_C, 0.01) == pytest.approx(-k, rel=1e-12)
    assert k > 0  # skins that shrink more curl the strip towards its thicker (bottom) skin


@pytest.mark.parametrize("t_layers", [(10, 30), (30, 10), (20, 20), (3, 37)])
@pytest.mark.parametrize("moduli", MODULI)
def test_curvature_of_a_two_layer_strip_is_timoshenkos(t_layers, moduli):
    """With the top skin of zero thickness the laminate is a bimetal strip: skin (bottom) on core."""
    Es, Ec = moduli
    a, c = (n * PITCH for n in t_layers)
    got = laminate.mismatch_curvature_1_m(a, c, 0.0, Es, Ec, 0.004)
    # the skin (layer 1) shrinks 0.4 % more: it ends up on the concave side, |kappa| from Timoshenko
    assert abs(got) == pytest.approx(laminate.bimetal_curvature_1_m(a, c, Es, Ec, 0.004), rel=1e-11)
    assert got > 0


@pytest.mark.parametrize("layers", LAYUPS[:3] + LAYUPS[4:6])
def test_curvature_matches_integrated_equilibrium(layers):
    """kappa from zero net force and moment of E(z)(eps0 + kappa (z - zn) - eps*(z)), integrated numerically."""
    a, c, b = (n * PITCH for n in layers)
    s = 0.01
    zn, D = _integrated(a, c, b, E_S, E_C)
    h = a + b + c
    # eigenstrain -s in the skins: kappa D = int E eps* (z - zn) dz over the skins
    rhs = sum(quad(lambda z: E_S * (-s) * (z - zn), lo, hi)[0] for lo, hi in ((0, a), (a + c, h)) if hi > lo)
    assert laminate.mismatch_curvature_1_m(a, c, b, E_S, E_C, s) == pytest.approx(rhs / D, rel=1e-9)


def test_bad_layups_are_refused():
    with pytest.raises(CalibrationError, match="core_m"):
        laminate.bending_stiffness_N_m(1e-4, -1e-4, 1e-4, E_S, E_C)
    with pytest.raises(CalibrationError, match="no thickness"):
        laminate.effective_modulus_Pa(0.0, 0.0, 0.0, E_S, E_C)
    with pytest.raises(CalibrationError, match="E_skin_Pa"):
        laminate.neutral_axis_m(1e-4, 1e-4, 1e-4, math.nan, E_C)


def test_the_shipped_calibration_predicts_odd_cores_far_inside_its_own_error():
    """The decision of docs/fabrication.md ("Odd cores"): the asymmetric correction of every odd
    core is far below the calibration's leave-one-out error, so symmetric specimens suffice."""
    from pathlib import Path

    from fin_designer.calibration import load_calibration

    cal = load_calibration(Path(__file__).resolve().parent.parent / "calibration" / "calibration.toml")
    Es, Ec = cal.params["E_skin_Pa"], cal.params["E_core_Pa"]
    odd = [c for c in cal.allowed_cores() if not c.symmetric]
    assert len(odd) == 12 and len(cal.allowed_cores()) == 25
    loo = cal.fit_quality["loo_relative_rmse"]
    for c in odd:
        corr = laminate.asymmetry_correction(c.skin_bottom_m, c.t_inner_m, c.skin_top_m, Es, Ec)
        assert 0 < corr < loo / 100
        # the bound quoted in the docs: 12 (e/c)^2 E_s h / ((E_c - E_s) c)
        e, h = (c.skin_bottom_m - c.skin_top_m) / 2, cal.total_thickness_m
        assert corr <= 12 * (e / c.t_inner_m) ** 2 * Es * h / ((Ec - Es) * c.t_inner_m)


def test_odd_cores_script_prints_every_core_and_both_grids():
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    out = subprocess.run([sys.executable, str(root / "scripts" / "odd_cores.py"), "--mismatch", "0.02"],
                         capture_output=True, text=True, env={**os.environ, "FIN_DESIGNER_ROOT": str(root)}, check=True)
    lines = out.stdout.splitlines()
    rows = [ln.split() for ln in lines if ln[:6].strip().isdigit()]
    assert [int(r[0]) for r in rows] == list(range(10, 35))
    assert [r[1] for r in rows[:2]] == ["15/15", "15/14"]
    assert any(ln.startswith("equal skins only: 13 cores") for ln in lines)
    assert any(ln.startswith("with odd cores: 25 cores") for ln in lines)
