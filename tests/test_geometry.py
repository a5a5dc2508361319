"""Composite layup and solid geometry: closed forms, invariants and validation failures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fin_designer.calibration import Calibration
from fin_designer.design import FinDesign
from fin_designer.errors import CalibrationError, DataFileError, GeometryError, InputError, OutOfRangeError
from fin_designer.geometry import (
    Body,
    FinSolid,
    MountProfile,
    Planform,
    build_solid,
    layout,
    layup_from_calibration,
    load_mount,
    make_layup,
    segment_stiffness,
    validate_solid,
)
from fin_designer.geometry.outline import polygon_area
from fin_designer.robot import RobotProfile

ROBOT = RobotProfile()
MATS = {"skin": "TangoBlackPlus", "core": "VeroWhitePlus"}
CAL = Calibration(kind="three-layer", params={"E_skin_Pa": 1.0e6, "E_core_Pa": 2.5e9}, total_thickness_m=1.2e-3,
                  layer_pitch_m=30e-6, t_inner_min_m=0.3e-3, t_inner_max_m=1.05e-3)
MOUNT = MountProfile("test", tab_length_m=0.012, tab_width_m=0.010, hole_diameter_m=0.0022, hole_count=2,
                     hole_pitch_m=0.006)


def design(L=0.13, d=0.042, E=1.22e9):
    return FinDesign(0.37, 1.28, L, d, E, 0.16)


def test_segment_stiffness_is_paper_eq6():
    # E d h^3 / (12 l): 1 GPa, 4 cm, 1.2 mm, 10 cm in 5 segments -> 1e9*0.04*1.728e-9/(12*0.02) = 0.288 N m/rad
    k = segment_stiffness(1e9, 0.04, 1.2e-3, 0.10, 5)
    assert k.shape == (5,)
    assert np.allclose(k, 0.288, rtol=1e-12)
    # shorter segments are stiffer in proportion: doubling N doubles K_s
    assert np.allclose(segment_stiffness(1e9, 0.04, 1.2e-3, 0.10, 10), 2 * k[0])


def test_layup_from_calibration_snaps_to_layers_and_reports_achieved_modulus():
    lay = layup_from_calibration(design(), ROBOT, CAL)
    assert lay.t_inner_m == pytest.approx(lay.core_layers * 30e-6, abs=1e-15)
    assert lay.modulus_achieved_Pa == pytest.approx(float(CAL.modulus_at(lay.t_inner_m)), rel=1e-12)
    assert lay.skin_bottom_m + lay.t_inner_m + lay.skin_top_m == pytest.approx(1.2e-3, abs=1e-15)
    assert lay.skin_bottom_layers - lay.skin_top_layers == pytest.approx(lay.core_layers % 2, abs=1e-9)
    assert lay.skin_m == min(lay.skin_bottom_m, lay.skin_top_m) and lay.z_levels_m()[1] == lay.skin_bottom_m
    # snapping to the nearer layer keeps the error below the one-layer modulus step 3 dt / t
    assert abs(lay.relative_error) < 3 * 30e-6 / lay.t_inner_m
    k = np.array(lay.stiffness_achieved_N_m_rad)
    assert np.allclose(k, lay.modulus_achieved_Pa * 0.042 * 1.2e-3**3 / (12 * 0.026), rtol=1e-12)
    assert np.allclose(np.array(lay.stiffness_target_N_m_rad) / k, 1.22e9 / lay.modulus_achieved_Pa)


def test_thin_skins_warn_and_thick_skins_do_not():
    stiff = make_layup(design(), ROBOT, t_inner_m=1.05e-3, core_layers=35, modulus_achieved_Pa=1.5e9,
                       layer_pitch_m=30e-6, min_skin_layers=3)
    assert len(stiff.warnings) == 2
    assert "2.50 print layers, not a whole number" in stiff.warnings[0]
    assert "2.5 print layers (< the printer's minimum 3)" in stiff.warnings[1]
    soft = make_layup(design(E=0.1e9), ROBOT, t_inner_m=0.3e-3, core_layers=10, modulus_achieved_Pa=0.1e9,
                      layer_pitch_m=30e-6, min_skin_layers=3)
    assert soft.warnings == ()


def test_a_whole_layer_skin_of_any_thickness_is_not_flagged():
    # issue 10: a 0.300 mm skin (10 layers) was compared with the 0.30 mm in-plane minimum feature
    # without a tolerance and flagged; the rule is in whole layers, so it must not be
    lay = make_layup(design(E=0.3e9), ROBOT, t_inner_m=20 * 30e-6, core_layers=20, modulus_achieved_Pa=0.3e9,
                     layer_pitch_m=30e-6, min_skin_layers=3)
    assert lay.skin_m == pytest.approx(0.3e-3) and lay.warnings == ()
    odd = make_layup(design(E=0.3e9), ROBOT, t_inner_m=21 * 30e-6, core_layers=21, modulus_achieved_Pa=0.3e9,
                     layer_pitch_m=30e-6, min_skin_layers=3)
    assert len(odd.warnings) == 1 and "between print layers" in odd.warnings[0]
    four = make_layup(design(), ROBOT, t_inner_m=32 * 30e-6, core_layers=32, modulus_achieved_Pa=1.2e9,
                      layer_pitch_m=30e-6, min_skin_layers=5)
    assert len(four.warnings) == 1 and "4.0 print layers (< the printer's minimum 5)" in four.warnings[0]


def test_core_filling_the_fin_is_refused():
    with pytest.raises(GeometryError, match="strictly inside"):
        make_layup(design(), ROBOT, t_inner_m=1.2e-3, core_layers=40, modulus_achieved_Pa=2e9, layer_pitch_m=30e-6,
                   min_skin_layers=3)


def test_out_of_range_modulus_names_the_range():
    with pytest.raises(OutOfRangeError, match="calibrated range"):
        layup_from_calibration(design(E=2.9e9), ROBOT, CAL)


def test_calibration_of_another_thickness_is_refused_but_measurement_scatter_is_not():
    thick = Calibration(kind="three-layer", params=CAL.params, total_thickness_m=1.5e-3, layer_pitch_m=30e-6,
                        t_inner_min_m=0.3e-3, t_inner_max_m=1.05e-3)
    with pytest.raises(CalibrationError, match="robot's fin"):
        layup_from_calibration(design(E=0.5e9), ROBOT, thick)
    measured = Calibration(kind="three-layer", params=CAL.params, total_thickness_m=1.2017e-3, layer_pitch_m=30e-6,
                           t_inner_min_m=0.3e-3, t_inner_max_m=1.05e-3)
    assert layup_from_calibration(design(), ROBOT, measured).total_thickness_m == 1.2e-3


def test_rounded_planform_area_closed_form_matches_shoelace():
    p = Planform(0.10, 0.04, 0.01, corner_segments=7)
    assert polygon_area(p.polygon_m()) == pytest.approx(p.ideal_area_m2(), rel=1e-12)
    assert p.ideal_area_m2() < p.smooth_area_m2()  # chords inscribed in the arcs cut a little more
    full = Planform(0.10, 0.04, 0.02)  # r = d/2: a fully rounded trailing edge
    assert polygon_area(full.polygon_m()) == pytest.approx(full.ideal_area_m2(), rel=1e-12)
    assert Planform(0.10, 0.04).ideal_area_m2() == 0.10 * 0.04
    with pytest.raises(InputError):
        Planform(0.10, 0.04, 0.03)


def _z_values(body):
    return set(np.unique(body.mesh_mm()[0][:, 2]).tolist())


def test_three_bodies_from_one_outline_share_exact_interfaces():
    lay = layup_from_calibration(design(), ROBOT, CAL)
    solid = build_solid(layout(Planform(0.13, 0.042), None), lay, MATS)
    skin_b, core, skin_t = solid.bodies
    assert [b.material for b in solid.bodies] == ["TangoBlackPlus", "VeroWhitePlus", "TangoBlackPlus"]
    # bit-identical interface planes, and identical footprints
    assert max(_z_values(skin_b)) == min(_z_values(core)) and max(_z_values(core)) == min(_z_values(skin_t))
    foot = [np.unique(b.mesh_mm()[0][:, :2].round(12), axis=0) for b in solid.bodies]
    assert all(np.array_equal(foot[0], f) for f in foot[1:])
    rep = validate_solid(solid)
    skin_mm, core_mm = lay.skin_m * 1e3, lay.t_inner_m * 1e3
    assert rep.body_volumes_mm3["core"] == pytest.approx(130 * 42 * core_mm, rel=1e-9)
    assert rep.body_volumes_mm3["skin_top"] == pytest.approx(130 * 42 * skin_mm, rel=1e-9)
    assert rep.union_volume_mm3 == pytest.approx(130 * 42 * 1.2, rel=1e-9)
    assert rep.max_pair_intersection_mm3 <= 1e-9 and rep.union_pieces == 1
    assert np.allclose(rep.bounds_mm, [[0, 0, 0], [130, 42, 1.2]], atol=1e-9, rtol=0)


def test_mount_tab_sits_before_the_hydrodynamic_length():
    lay = layup_from_calibration(design(d=0.02), ROBOT, CAL)
    outline = layout(Planform(0.13, 0.02), MOUNT)
    solid = build_solid(outline, lay, MATS)
    rep = validate_solid(solid)
    assert outline.fin_root_x_m == pytest.approx(0.012)
    assert rep.bounds_mm[1][0] == pytest.approx(142.0) and rep.bounds_mm[1][1] == pytest.approx(20.0)
    r = 1.1
    tab = 12 * 10 * 1.2 - 2 * 1.2 * 0.5 * 32 * r**2 * math.sin(2 * math.pi / 32)
    assert rep.body_volumes_mm3["mount_tab"] == pytest.approx(tab, rel=1e-9)
    assert solid.bodies[-1].material == "VeroWhitePlus"
    assert solid.bodies[-1].solid.genus() == 2  # two through holes
    # core and tab fuse into one VeroWhitePlus solid for its STL
    assert len(solid.material_solid("VeroWhitePlus").decompose()) == 1


def test_overlapping_bodies_fail_validation():
    lay = layup_from_calibration(design(), ROBOT, CAL)
    good = build_solid(layout(Planform(0.13, 0.042), None), lay, MATS)
    shifted = good.bodies[2].solid.translate((0.0, 0.0, -0.05))
    bad = FinSolid(good.bodies[:2] + (Body("skin_top", "TangoBlackPlus", shifted,
                                          good.bodies[2].expected_volume_mm3),), good.thickness_mm, good.outline)
    with pytest.raises(GeometryError, match="overlap"):
        validate_solid(bad)


def test_fin_off_the_tray_fails_validation():
    lay = layup_from_calibration(design(), ROBOT, CAL)
    solid = build_solid(layout(Planform(0.13, 0.042), MOUNT), lay, MATS)
    with pytest.raises(GeometryError, match="tray"):
        validate_solid(solid, tray_size_mm=(100.0, 342.0, 200.0))


def test_wrong_expected_volume_fails_validation():
    lay = layup_from_calibration(design(), ROBOT, CAL)
    good = build_solid(layout(Planform(0.13, 0.042), None), lay, MATS)
    core = good.bodies[1]
    bad = FinSolid((good.bodies[0], Body("core", core.material, core.solid, core.expected_volume_mm3 * 1.01),
                    good.bodies[2]), good.thickness_mm, good.outline)
    with pytest.raises(GeometryError, match="analytic"):
        validate_solid(bad)


def test_shipped_mount_profile_loads_and_bad_ones_are_refused(tmp_path):
    m = load_mount()
    assert m.hole_count == 2 and 0 < m.hole_diameter_m < m.tab_width_m
    bad = tmp_path / "m.toml"
    bad.write_text('schema = "fin-designer/mount@1"\n[tab]\nlength_m = 0.005\nwidth_m = 0.01\n'
                   '[holes]\ncount = 2\ndiameter_m = 0.0022\npitch_m = 0.006\n')
    with pytest.raises(DataFileError, match="do not fit"):
        load_mount(bad)
    bad.write_text('schema = "other"\n')
    with pytest.raises(DataFileError, match="schema"):
        load_mount(bad)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(L=st.floats(0.03, 0.15), d=st.floats(0.01, 0.05), E=st.floats(0.1e9, 1.6e9),
       mount=st.booleans(), rounded=st.floats(0.0, 1.0))
def test_any_valid_genome_gives_a_valid_solid(L, d, E, mount, rounded):
    lay = layup_from_calibration(design(L, d, E), ROBOT, CAL)
    planform = Planform(L, d, rounded * min(L, d / 2))
    solid = build_solid(layout(planform, MOUNT if mount else None), lay, MATS)
    rep = validate_solid(solid)
    want = planform.ideal_area_m2() * 1e6 * 1.2 + (MOUNT.ideal_area_m2() * 1e6 * 1.2 if mount else 0.0)
    assert rep.union_volume_mm3 == pytest.approx(want, rel=1e-6)
    assert rep.thickness_mm == pytest.approx(1.2, abs=1e-12)
    assert min(rep.bounds_mm[0]) >= 0.0


def test_exactly_three_skin_layers_is_not_flagged():
    # 1.2 mm with a 34-layer core leaves exactly 3 layers of 30 um per skin (floating point puts
    # (1.2e-3 - 34 * 30e-6) / 2 a hair below 3 * 30e-6); 35 layers leaves 2.5 and is flagged
    from fin_designer.design import FinDesign
    from fin_designer.geometry.composite import make_layup
    from fin_designer.robot import RobotProfile

    design = FinDesign(0.3, 1.2, 0.15, 0.05, 1.5e9, 0.02)
    kw = dict(modulus_achieved_Pa=1.5e9, layer_pitch_m=30e-6, total_thickness_m=1.2e-3, min_skin_layers=3)
    three = make_layup(design, RobotProfile(), t_inner_m=34 * 30e-6, core_layers=34, **kw)
    assert not any("print layers" in w for w in three.warnings)
    thin = make_layup(design, RobotProfile(), t_inner_m=35 * 30e-6, core_layers=35, **kw)
    assert any("2.5 print layers" in w for w in thin.warnings)


def test_odd_core_layup_has_whole_layer_skins_one_layer_apart():
    kw = dict(modulus_achieved_Pa=0.34e9, layer_pitch_m=30e-6, total_thickness_m=1.2e-3, min_skin_layers=3)
    lay = make_layup(design(E=0.34e9), ROBOT, t_inner_m=21 * 30e-6, core_layers=21, skin_bottom_layers=10, **kw)
    assert lay.warnings == () and not lay.symmetric
    assert lay.skin_bottom_m == pytest.approx(10 * 30e-6) and lay.skin_top_m == pytest.approx(9 * 30e-6)
    assert lay.skin_m == lay.skin_top_m and lay.skin_layers == pytest.approx(9)
    assert lay.z_levels_m() == pytest.approx((0.0, 0.30e-3, 0.93e-3, 1.2e-3), abs=1e-15)
    d = lay.as_dict()
    assert d["skin_bottom_layers"] == pytest.approx(10) and d["skin_top_layers"] == pytest.approx(9)
    solid = build_solid(layout(Planform(0.13, 0.042), None), lay, MATS)
    area_mm2 = Planform(0.13, 0.042).ideal_area_m2() * 1e6
    vols = {b.name: b.volume_mm3 for b in solid.bodies}
    assert vols["skin_bottom"] == pytest.approx(area_mm2 * 0.30, rel=1e-6)
    assert vols["skin_top"] == pytest.approx(area_mm2 * 0.27, rel=1e-6)
    assert vols["core"] == pytest.approx(area_mm2 * 0.63, rel=1e-6)
    assert validate_solid(solid).thickness_mm == pytest.approx(1.2, abs=1e-12)
    # the same core split equally leaves half-layer skins, which is warned about
    half = make_layup(design(E=0.34e9), ROBOT, t_inner_m=21 * 30e-6, core_layers=21, **kw)
    assert half.symmetric and any("9.50 print layers, not a whole number" in w for w in half.warnings)
    # the thinner skin below the printer's minimum is named
    thin = make_layup(design(), ROBOT, t_inner_m=35 * 30e-6, core_layers=35, skin_bottom_layers=3, **kw)
    assert [w for w in thin.warnings if "print layers" in w] == [
        "the top skin is 0.060 mm = 2.0 print layers (< the printer's minimum 3); it may print patchy: "
        "consider a lower modulus"]
    with pytest.raises(GeometryError, match="leave no top skin"):
        make_layup(design(), ROBOT, t_inner_m=21 * 30e-6, core_layers=21, skin_bottom_layers=19, **kw)
    with pytest.raises(GeometryError, match="whole number of layers"):
        make_layup(design(), ROBOT, t_inner_m=21 * 30e-6, core_layers=21, skin_bottom_layers=9.5, **kw)


def test_layup_from_calibration_follows_the_printers_odd_core_setting():
    from msgspec.structs import replace

    from fin_designer.materials import load_printer

    printer = load_printer("connex350")
    E21 = float(CAL.modulus_at(21 * 30e-6))
    odd = layup_from_calibration(design(E=E21), ROBOT, CAL, printer)
    assert odd.core_layers == 21 and odd.relative_error == pytest.approx(0.0, abs=1e-12)
    assert (round(odd.skin_bottom_layers), round(odd.skin_top_layers)) == (10, 9) and odd.warnings == ()
    even = layup_from_calibration(design(E=E21), ROBOT, CAL, replace(printer, odd_cores=False))
    assert even.core_layers in (20, 22) and even.symmetric
    assert even.skin_bottom_m == even.skin_top_m == pytest.approx((1.2e-3 - even.t_inner_m) / 2, rel=1e-12)
