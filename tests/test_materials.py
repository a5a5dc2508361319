import tomllib

import pytest

from fin_designer.errors import DataFileError, NotFoundError
from fin_designer.materials import Material, Printer, load_material, load_printer, load_printer_materials


def test_shipped_materials_match_the_fabrication_facts():
    core, skin = load_material("VeroWhitePlus"), load_material("TangoBlackPlus")
    assert core.role == "core" and skin.role == "skin"
    assert 1170 <= core.density_kg_m3 <= 1180 and 1120 <= skin.density_kg_m3 <= 1130
    assert 2.0e9 <= core.youngs_modulus_Pa <= 3.0e9
    assert skin.youngs_modulus_Pa is None  # its data sheet gives none
    assert core.display_color != skin.display_color
    for m in (core, skin):
        assert m.display_color.startswith("#") and len(m.display_color) == 7


def test_shipped_printer():
    p = load_printer("connex350")
    assert p.layer_pitch_m == pytest.approx(30e-6) and p.fine_layer_pitch_m == pytest.approx(16e-6)
    assert p.tray_size_m == pytest.approx((0.342, 0.342, 0.200))
    assert 0.25e-3 <= p.min_feature_m <= 0.4e-3
    assert p.materials == ("TangoBlackPlus", "VeroWhitePlus")
    assert p.skin_material == "TangoBlackPlus" and p.core_material == "VeroWhitePlus"
    assert p.min_skin_layers == 3 and p.min_skin_m == pytest.approx(90e-6)


def test_every_number_in_the_shipped_files_has_a_source(in_tmp_root):
    for path in (in_tmp_root / "materials").glob("*.toml"):
        data = tomllib.loads(path.read_text())
        for key, value in data.items():
            if isinstance(value, (int, float, list)) and not isinstance(value, bool) and key != "materials":
                assert data["sources"].get(key), f"{path.name}: {key} has no source"


def test_unsourced_number_is_refused(in_tmp_root):
    path = in_tmp_root / "materials" / "VeroWhitePlus.toml"
    path.write_text(path.read_text().replace('density_kg_m3 = "', 'old_density = "'))
    with pytest.raises(DataFileError, match="density_kg_m3 has no source"):
        load_material("VeroWhitePlus")


def test_unknown_name_lists_the_known_ones(in_tmp_root):
    with pytest.raises(NotFoundError, match="VeroWhitePlus"):
        load_material("VeroWhite")


def test_bad_values_are_refused(in_tmp_root):
    src = {"density_kg_m3": "x", "display_color": "x"}
    with pytest.raises(ValueError, match="display_color"):
        Material(name="m", display_color="white", density_kg_m3=1000, role="core", sources=src)
    with pytest.raises(ValueError, match="role"):
        Material(name="m", display_color="#FFFFFF", density_kg_m3=1000, role="middle", sources=src)
    with pytest.raises(ValueError, match="density_kg_m3"):
        Material(name="m", display_color="#FFFFFF", density_kg_m3=-1, role="core", sources=src)
    good = dict(name="p", layer_pitch_m=3e-5, fine_layer_pitch_m=1.6e-5, tray_size_m=(0.3, 0.3, 0.2),
                min_feature_m=3e-4, accuracy_m=8.5e-5, min_skin_layers=3, skin_material="S", core_material="C",
                dimension_step_m=1e-5,
                sources={k: "s" for k in ("layer_pitch_m", "fine_layer_pitch_m", "tray_size_m", "min_feature_m",
                                          "accuracy_m", "min_skin_layers", "dimension_step_m")})
    assert Printer(**good).tray_size_m == (0.3, 0.3, 0.2)
    with pytest.raises(ValueError, match="tray_size_m"):
        Printer(**{**good, "tray_size_m": (0.3, 0.3)})
    with pytest.raises(ValueError, match="flexible skin and a rigid core"):
        Printer(**{**good, "core_material": "S"})
    with pytest.raises(ValueError, match="core_material must be the name of a material file"):
        Printer(**{**good, "core_material": ""})
    for bad in (0, 2.5, True, "3"):
        with pytest.raises(ValueError, match="min_skin_layers must be (a whole number|at least 1)"):
            Printer(**{**good, "min_skin_layers": bad})
    path = in_tmp_root / "materials" / "connex350.toml"
    path.write_text(path.read_text().replace('schema = "fin-designer/printer@1"', 'schema = "x"'))
    with pytest.raises(DataFileError, match="schema"):
        load_printer("connex350")


def test_j_series_profile_names_agilus_skins_on_a_vero_core():
    p = load_printer("j750")
    assert p.layer_pitch_m == pytest.approx(27e-6) and p.fine_layer_pitch_m == pytest.approx(14e-6)
    assert p.tray_size_m == pytest.approx((0.490, 0.390, 0.200))
    assert p.min_skin_layers == 3
    by_role = load_printer_materials(p)
    assert by_role["skin"].name == "Agilus30" and by_role["skin"].role == "skin"
    assert by_role["core"].name == "VeroPureWhite" and by_role["core"].role == "core"
    assert 1140 <= by_role["skin"].density_kg_m3 <= 1150 and 1170 <= by_role["core"].density_kg_m3 <= 1180
    assert load_printer_materials("connex350")["skin"].name == "TangoBlackPlus"


def test_a_printer_giving_a_material_the_wrong_role_is_refused(in_tmp_root):
    path = in_tmp_root / "materials" / "j750.toml"
    path.write_text(path.read_text().replace('skin_material = "Agilus30"', 'skin_material = "VeroWhitePlus"'))
    with pytest.raises(ValueError, match="uses VeroWhitePlus as its skin material.*role = 'core'"):
        load_printer_materials("j750")


def test_a_printer_file_without_its_materials_is_refused(in_tmp_root):
    path = in_tmp_root / "materials" / "connex350.toml"
    path.write_text(path.read_text().replace('core_material = "VeroWhitePlus"\n', ""))
    with pytest.raises(DataFileError, match="incomplete printer"):
        load_printer("connex350")


def test_printer_and_material_names_come_from_the_printer_file():
    """The default printer is named once (paths.DEFAULT_PRINTER) and the plots name the printer
    file's materials: a J750 calibration's Fig. 6 says VeroPureWhite/Agilus30, never Connex's."""
    from msgspec.structs import replace
    from pathlib import Path

    import fin_designer
    from fin_designer.calibration import load_calibration
    from fin_designer.calibration.plot import draw_fig6
    from fin_designer.report.figures import fig6_calibration

    package = Path(fin_designer.__file__).parent
    assert [p.relative_to(package).as_posix() for p in sorted(package.rglob("*.py"))
            if '"connex350"' in p.read_text()] == ["paths.py"]
    cal = replace(load_calibration(), printer="j750")
    fig = draw_fig6(cal, {}, {})
    text = " ".join(ax.get_xlabel() + " " + ax.get_title() for ax in fig.axes)
    assert len(fig.axes) == 2 and text.count("VeroPureWhite") == 3 and "Agilus30" in text
    assert "VeroWhitePlus" not in text and "TangoBlackPlus" not in text
    core = load_printer("j750").core_material
    assert "VeroPureWhite" in fig6_calibration(cal, {}, core).layout.xaxis.title.text
