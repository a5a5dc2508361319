"""The build sheet: JSON is the record, the Markdown renders the same dictionary, numbers are right."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

from fin_designer.design import FinDesign
from fin_designer.export import buildsheet, export_solution
from fin_designer.robot import RobotProfile
from fin_designer.optimize.solutions import NamedSolution

DESIGN = FinDesign(0.30, 1.2, 0.10, 0.03, 1.0e9, 0.10)
PREDICTED = {"speed_m_s": 0.05, "efficiency": 0.3, "power_W": 1.5e-3}
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("exports")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FIN_DESIGNER_ROOT", str(ROOT))  # the shipped calibration, materials and mount (read only)
        rep = export_solution(NamedSolution("T", DESIGN, PREDICTED), out, step=False,
                              solution_source="studies/x/solutions.toml")
    return rep.directory


def _sheet(d):
    return json.loads((d / "T-build.json").read_text())


def test_markdown_file_is_the_rendering_of_the_json_record(exported):
    assert (exported / "T-build.md").read_text() == buildsheet.to_markdown(_sheet(exported))


def test_json_round_trips_and_refuses_nan_without_leaving_a_file(exported, tmp_path):
    sheet = _sheet(exported)
    path = buildsheet.write_json(tmp_path / "s.json", sheet)
    assert json.loads(path.read_text()) == sheet
    bad = copy.deepcopy(sheet)
    bad["predicted"]["speed_m_s"] = math.nan
    with pytest.raises(ValueError):
        buildsheet.write_json(tmp_path / "bad.json", bad)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]


def test_record_holds_the_design_and_closed_form_stiffness(exported):
    sheet = _sheet(exported)
    assert sheet["schema"] == "fin-designer/build-sheet@1" and sheet["name"] == "T"
    assert sheet["genes"]["si"] == DESIGN.as_dict()
    lay = sheet["layup"]
    h, n = RobotProfile().fin_thickness_m, RobotProfile().n_segments
    l = DESIGN.length_m / n
    for key, E in (("stiffness_target_N_m_rad", DESIGN.modulus_Pa),
                   ("stiffness_achieved_N_m_rad", lay["modulus_achieved_Pa"])):
        assert lay[key] == pytest.approx([E * DESIGN.height_m * h**3 / (12 * l)] * n, rel=1e-12)
    assert lay["t_inner_m"] == pytest.approx(lay["core_layers"] * lay["layer_pitch_m"], rel=1e-12)
    assert lay["skin_m"] == pytest.approx((h - lay["t_inner_m"]) / 2, rel=1e-12)
    for m, v in sheet["materials"].items():  # mass = volume x density, in g
        assert v["mass_g"] == pytest.approx(v["volume_mm3"] * 1e-9 * v["density_kg_m3"] * 1e3, rel=1e-12)


def test_markdown_shows_the_numbers_in_people_units(exported):
    sheet = _sheet(exported)
    md = buildsheet.to_markdown(sheet)
    lay = sheet["layup"]
    assert "| length | 10 | cm |" in md and "| modulus | 1 | GPa |" in md and "| damping_ratio | 0.1 | - |" in md
    assert "| 5.000 cm/s | 0.300 | 1.500 mW |" in md
    assert f"{lay['modulus_achieved_Pa'] / 1e9:.4f} GPa ({lay['relative_error'] * 100:+.2f} %)" in md
    assert f"= {lay['core_layers']} layers of 30 um" in md
    for i, (kt, ka) in enumerate(zip(lay["stiffness_target_N_m_rad"], lay["stiffness_achieved_N_m_rad"]), 1):
        assert f"| {i} | {kt * 1e3:.4f} | {ka * 1e3:.4f} |" in md  # N mm/rad
    assert "studies/x/solutions.toml" in md


def test_warnings_and_missing_predictions_are_rendered(exported):
    sheet = _sheet(exported)
    sheet["warnings"] = []
    assert "## Warnings" not in buildsheet.to_markdown(sheet)
    sheet["warnings"] = ["each skin is thin"]
    assert "## Warnings\n\n- each skin is thin" in buildsheet.to_markdown(sheet)
    sheet["predicted"] = {"source": "motion genes not given"}
    assert "No prediction: motion genes not given." in buildsheet.to_markdown(sheet)
    sheet["predicted"] = {"speed_m_s": 0.04, "efficiency": None, "power_W": None, "source": "s"}
    assert "| 4.000 cm/s | - | - mW |" in buildsheet.to_markdown(sheet)


def test_an_odd_core_sheet_shows_both_skins(tmp_path):
    from fin_designer.calibration import load_calibration

    cal = load_calibration(ROOT / "calibration" / "calibration.toml")
    E21 = float(cal.modulus_at(21 * cal.layer_pitch_m))  # an odd core: skins of 10 and 9 layers
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FIN_DESIGNER_ROOT", str(ROOT))
        rep = export_solution(NamedSolution("Odd", FinDesign(0.30, 1.2, 0.10, 0.03, E21, 0.10), PREDICTED),
                              tmp_path, step=False)
    sheet = json.loads((rep.directory / "Odd-build.json").read_text())
    lay = sheet["layup"]
    assert lay["core_layers"] == 21 and lay["skin_bottom_layers"] == pytest.approx(10)
    assert lay["skin_top_layers"] == pytest.approx(9) and lay["skin_m"] == pytest.approx(lay["skin_top_m"])
    assert lay["skin_bottom_m"] + lay["t_inner_m"] + lay["skin_top_m"] == pytest.approx(1.2e-3, rel=1e-12)
    md = (rep.directory / "Odd-build.md").read_text()
    assert "| bottom skin, tray side (TangoBlackPlus) | 0.300 mm = 10.0 layers |" in md
    assert "| top skin (TangoBlackPlus) | 0.270 mm = 9.0 layers (odd core: skins one layer apart) |" in md
    assert "each skin" not in md
    bodies = {b["name"]: b["volume_mm3"] for b in sheet["geometry"]["bodies"]}
    assert bodies["skin_bottom"] / bodies["skin_top"] == pytest.approx(10 / 9, rel=1e-6)


def test_the_build_sheet_shows_the_named_fins_robustness(tmp_path, monkeypatch):
    """Issue 18: a named fin's [solutions.robustness] reaches its build sheet (JSON and Markdown)."""
    import json

    from fin_designer.export import export_solution
    from fin_designer.optimize.solutions import NamedSolution

    rob = {"samples": 100, "seed": 7, "invalid_fraction": 0.0, "over_power_fraction": 0.02,
           "speed_m_s_median": 0.0512, "speed_m_s_p10": 0.0498, "efficiency_p10": 0.231}
    monkeypatch.setenv("FIN_DESIGNER_ROOT", str(ROOT))  # the shipped calibration, materials and mount (read only)
    rep = export_solution(NamedSolution("R", DESIGN, PREDICTED, robustness=rob), tmp_path, step=False)
    sheet = json.loads((rep.directory / "R-build.json").read_text())
    assert sheet["robustness"] == rob
    md = (rep.directory / "R-build.md").read_text()
    assert "Robustness over 100 tolerance samples" in md and "| 0 % | 2 % | 5.120 cm/s | 4.980 cm/s | 0.231 |" in md
