"""The Calibration contract: curve kinds, exact inverse, layer snapping, file round trip."""

import math
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fin_designer.calibration import Calibration, CoreChoice, load_calibration, save_calibration
from fin_designer.calibration.beam import (
    cantilever_modulus_Pa,
    cantilever_stiffness_N_m,
    three_layer_modulus_Pa,
    three_layer_thickness_m,
)
from fin_designer.errors import CalibrationError, DataFileError, NotFoundError, OutOfRangeError

T = 1.2e-3
COMMON = dict(total_thickness_m=T, layer_pitch_m=30e-6, t_inner_min_m=0.3e-3, t_inner_max_m=1.05e-3)
CALS = {
    "three-layer": Calibration(kind="three-layer", params={"E_skin_Pa": 1e6, "E_core_Pa": 2.5e9}, **COMMON),
    "linear": Calibration(kind="linear", params={"intercept_Pa": -6e8, "slope_Pa_per_m": 2.2e12}, **COMMON),
    "monotone": Calibration(kind="monotone", params={"t_inner_m": [0.3e-3, 0.6e-3, 0.8e-3, 1.05e-3],
                                                     "modulus_Pa": [4e7, 3.1e8, 7.5e8, 1.6e9]}, **COMMON),
}


def test_fabrication_md_worked_numbers():
    # docs/fabrication.md: t = 1.2 mm, E_s ~ 1 MPa, E_c = 2.5 GPa: 100 MPa needs ~0.41 mm, 1 GPa ~0.88 mm
    assert three_layer_thickness_m(1e8, T, 1e6, 2.5e9) == pytest.approx(0.41e-3, abs=0.005e-3)
    assert three_layer_thickness_m(1e9, T, 1e6, 2.5e9) == pytest.approx(0.88e-3, abs=0.005e-3)
    assert three_layer_modulus_Pa(T, T, 1e6, 2.5e9) == pytest.approx(2.5e9)  # all core
    assert three_layer_modulus_Pa(0.0, T, 1e6, 2.5e9) == pytest.approx(1e6)  # all skin


def test_eq7_round_trip_and_closed_form():
    k = cantilever_stiffness_N_m(2e9, 0.1, 0.02, 1.2e-3)
    assert k == pytest.approx(3 * 2e9 * (0.02 * 1.2e-3**3 / 12) / 0.1**3)
    assert cantilever_modulus_Pa(k, 0.1, 0.02, 1.2e-3) == pytest.approx(2e9)
    assert cantilever_modulus_Pa(k, 0.1, 0.02, 1.2e-3) == pytest.approx(4 * k * 0.1**3 / (0.02 * 1.2e-3**3))


@pytest.mark.parametrize("kind", sorted(CALS))
@settings(max_examples=60, deadline=None)
@given(u=st.floats(0.0, 1.0))
def test_inverse_round_trips(kind, u):
    cal = CALS[kind]
    lo, hi = cal.printable_range_Pa
    E = lo + u * (hi - lo)
    t = cal.thickness_for(E)
    assert cal.t_inner_min_m <= t <= cal.t_inner_max_m
    assert cal.modulus_at(t) == pytest.approx(E, rel=1e-9)


@pytest.mark.parametrize("kind", sorted(CALS))
@settings(max_examples=60, deadline=None)
@given(u=st.floats(0.0, 1.0))
def test_snap_is_whole_layers_and_nearest(kind, u):
    cal = CALS[kind]
    lo, hi = cal.printable_range_Pa
    E = lo + u * (hi - lo)
    c = cal.snap(E)
    assert isinstance(c, CoreChoice) and isinstance(c.layers, int)
    assert c.t_inner_m == pytest.approx(c.layers * cal.layer_pitch_m, rel=1e-12)
    assert cal.layer_range[0] <= c.layers <= cal.layer_range[1]
    assert c.modulus_achieved_Pa == pytest.approx(cal.modulus_at(c.t_inner_m), rel=1e-12)
    assert c.relative_error == pytest.approx((c.modulus_achieved_Pa - E) / E)
    # both skins whole layers, at least the shipped printer's 3 (issue 10), equal or (odd core,
    # the shipped printers allow it) one layer apart with the thicker at the bottom; n <= 34
    assert c.skin_layers_bottom + c.layers + c.skin_layers_top == 40 and c.skin_layers >= 3
    assert c.skin_layers_bottom - c.skin_layers_top == c.layers % 2
    assert c.skin_layers == min(c.skin_layers_bottom, c.skin_layers_top) and c.symmetric == (c.layers % 2 == 0)
    assert c.skin_thickness_m == pytest.approx(c.skin_layers * cal.layer_pitch_m, rel=1e-12)
    assert c.skin_bottom_m + c.t_inner_m + c.skin_top_m == pytest.approx(T, rel=1e-12)
    for other in cal.allowed_cores():  # no other allowed core is closer
        assert abs(c.modulus_achieved_Pa - E) <= abs(other.modulus_achieved_Pa - E) * (1 + 1e-12)


@pytest.mark.parametrize("kind", sorted(CALS))
@settings(max_examples=40, deadline=None)
@given(u=st.floats(0.0, 1.0), min_skin=st.integers(1, 8))
def test_snap_always_leaves_whole_layer_skins_of_at_least_the_minimum(kind, u, min_skin):
    cal = CALS[kind]
    lo, hi = cal.printable_range_Pa
    c = cal.snap(lo + u * (hi - lo), min_skin)
    skins = (T - c.t_inner_m) / 2 / cal.layer_pitch_m
    assert skins == pytest.approx(round(skins), abs=1e-9) and round(skins) >= min_skin
    assert c.skin_layers == round(skins)


def test_allowed_cores_are_the_whole_layer_counts_inside_the_range():
    cal = CALS["three-layer"]
    # 1.2 mm = 40 layers of 30 um; calibrated 10-35 layers; 3-layer skins allow up to 34; the
    # shipped printer allows odd cores (docs/fabrication.md, "Odd cores"): 25 cores, not 13
    assert [c.layers for c in cal.allowed_cores()] == list(range(10, 35))
    assert [c.layers for c in cal.allowed_cores(odd_cores=False)] == list(range(10, 35, 2))
    # a bare number of skin layers keeps the symmetric rule unless told otherwise
    assert [c.layers for c in cal.allowed_cores(5)] == list(range(10, 31, 2))
    assert [c.layers for c in cal.allowed_cores(5, odd_cores=True)] == list(range(10, 31))
    from msgspec.structs import replace

    from fin_designer.materials import load_printer

    printer = load_printer("connex350")
    assert printer.min_skin_layers == 3 and printer.odd_cores is True
    assert cal.allowed_cores(printer) == cal.allowed_cores()
    assert cal.allowed_cores(replace(printer, odd_cores=False)) == cal.allowed_cores(odd_cores=False)
    odd = [c for c in cal.allowed_cores() if not c.symmetric]
    assert [c.layers for c in odd] == list(range(11, 35, 2))
    assert all(c.skin_layers_bottom == c.skin_layers_top + 1 == c.skin_layers + 1 for c in odd)
    lo, hi = cal.allowed_modulus_range_Pa()
    assert lo == pytest.approx(cal.modulus_at(10 * 30e-6), rel=1e-12)
    # the top of the printable range is E at t_inner = total - 2 * minimum skin = 1.02 mm
    assert hi == pytest.approx(1e6 + (2.5e9 - 1e6) * (1.02 / 1.2) ** 3, rel=1e-12)
    # above it (but inside the calibrated range) snapping gives the thickest allowed core
    assert cal.snap(cal.printable_range_Pa[1]).layers == 34


def test_no_allowed_core_is_a_clear_error_and_caliper_scatter_is_whole_layers():
    cal = CALS["three-layer"]
    with pytest.raises(CalibrationError, match="no core in the calibrated range"):
        cal.allowed_cores(16)
    measured = Calibration(kind="three-layer", params={"E_skin_Pa": 1e6, "E_core_Pa": 2.5e9},
                           total_thickness_m=1.2017e-3, layer_pitch_m=30e-6, t_inner_min_m=0.3e-3, t_inner_max_m=1.05e-3)
    assert measured.total_layers() == 40
    assert [c.layers for c in measured.allowed_cores(odd_cores=False)] == list(range(10, 35, 2))
    assert [c.layers for c in measured.allowed_cores()] == list(range(10, 35))


def test_snap_quantization_matches_3dt_over_t():
    cal = CALS["three-layer"]
    E = cal.modulus_at(0.435e-3)  # half a layer off a 30 um grid point
    err = abs(cal.snap(E).relative_error)
    assert err == pytest.approx(3 * 15e-6 / 0.435e-3, rel=0.15)


def test_out_of_range_names_gpa_and_fix():
    cal = CALS["three-layer"]
    with pytest.raises(OutOfRangeError, match=r"3 GPa is outside the calibrated range 0\.04\d*-1\.6\d* GPa.*choose E"):
        cal.thickness_for(3e9)
    with pytest.raises(OutOfRangeError):
        cal.snap(1e6)
    with pytest.raises(OutOfRangeError, match="t_inner 0.1 mm"):
        cal.modulus_at(0.1e-3)
    assert np.asarray(cal.thickness_for(np.array([1e8, 1e9]))).shape == (2,)


def test_invalid_calibrations_are_refused():
    with pytest.raises(CalibrationError, match="E_skin < E_core"):
        Calibration(kind="three-layer", params={"E_skin_Pa": 3e9, "E_core_Pa": 1e9}, **COMMON)
    with pytest.raises(CalibrationError, match="params must be exactly"):
        Calibration(kind="three-layer", params={"E_skin_Pa": 1e6}, **COMMON)
    with pytest.raises(CalibrationError, match="positive and strictly increasing"):
        Calibration(kind="linear", params={"intercept_Pa": -2e9, "slope_Pa_per_m": 2e12}, **COMMON)
    with pytest.raises(CalibrationError, match="no whole number"):
        Calibration(kind="three-layer", params={"E_skin_Pa": 1e6, "E_core_Pa": 2.5e9}, total_thickness_m=T,
                    layer_pitch_m=30e-6, t_inner_min_m=0.301e-3, t_inner_max_m=0.305e-3)
    with pytest.raises(CalibrationError, match="unknown calibration kind"):
        Calibration(kind="cubic", params={}, **COMMON)


@pytest.mark.parametrize("kind", sorted(CALS))
def test_file_round_trip_with_independent_reader(tmp_path, kind):
    cal = CALS[kind]
    path = save_calibration(tmp_path / "c.toml", cal)
    raw = tomllib.loads(path.read_text())
    assert raw["kind"] == kind and raw["layer_pitch_m"] == 30e-6 and raw["extrapolation"] is False
    assert raw["printable_range_Pa"] == pytest.approx(list(cal.printable_range_Pa))
    back = load_calibration(path)
    assert back == cal
    assert back.thickness_for(5e8) == pytest.approx(cal.thickness_for(5e8), rel=1e-12)


def test_missing_and_malformed_files(tmp_path, in_tmp_root):
    with pytest.raises(NotFoundError, match="fin-designer calibrate data/loadcell.csv"):
        load_calibration(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('schema = "fin-designer/calibration@1"\nkind = "linear"\n')
    with pytest.raises(DataFileError, match="missing key"):
        load_calibration(bad)
    assert math.isfinite(CALS["linear"].printable_range_Pa[0])
