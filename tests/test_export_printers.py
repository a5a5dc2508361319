"""Issue 12: printer profiles the export honours, clean reproducible files, and PrusaSlicer keeping
the 3MF whole (one object, four volumes at their true heights)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fin_designer.calibration import Calibration, Source, calibrate_file, load_calibration, save_calibration
from fin_designer.design import FinDesign
from fin_designer.fileio import sha256_file
from fin_designer.optimize.solutions import NamedSolution, save_solutions

CORE_NS = "{http://schemas.microsoft.com/3dmanufacturing/core/2015/02}"
CHECKOUT = Path(__file__).resolve().parents[1]  # where the code and the shipped data live
LOADCELL_SHA256 = sha256_file(CHECKOUT / "data" / "loadcell.csv")  # the copied CSV's true hash


def cal_for(printer: str, pitch_m: float = 30e-6, total_m: float = 1.2e-3, synthetic: bool = False) -> Calibration:
    return Calibration(kind="three-layer", params={"E_skin_Pa": 1.0e6, "E_core_Pa": 2.5e9}, total_thickness_m=total_m,
                       layer_pitch_m=pitch_m, t_inner_min_m=0.3e-3, t_inner_max_m=1.05e-3, printer=printer,
                       synthetic=synthetic, source=Source(path="data/loadcell.csv", sha256=LOADCELL_SHA256))


@pytest.fixture
def root(in_tmp_root):
    save_calibration(in_tmp_root / "calibration" / "calibration.toml", cal_for("connex350"))
    # genes with float noise, as they come out of a study (issue 12: 149.999999 x 49.999996 mm)
    fin3 = NamedSolution("Fin3", FinDesign(0.22, 1.18, 0.14999999883, 0.049999996318, 1.2e9, 0.02),
                         {"speed_m_s": 0.048, "efficiency": 0.5, "power_W": 7e-4})
    save_solutions(in_tmp_root / "studies" / "paper" / "solutions.toml", [fin3])
    return in_tmp_root


def test_j750_export_is_refused_with_a_connex_calibration_unless_overridden(root, run_cli):
    code, _, err = run_cli("export", "--printer", "j750", "--solution", "Fin3", "--no-step")
    assert code != 0 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "made on the connex350" in err and "--allow-other-printer" in err
    assert not (root / "exports").exists() or os.listdir(root / "exports") == []
    code, out, err = run_cli("export", "--printer", "j750", "--allow-other-printer", "--solution", "Fin3", "--no-step")
    assert code == 0, err
    d = root / "exports" / "Fin3-j750"  # another printer's export has a directory of its own
    assert {"Fin3-Agilus30.stl", "Fin3-VeroPureWhite.stl"} <= set(os.listdir(d))
    assert not any("TangoBlack" in n or "VeroWhitePlus" in n for n in os.listdir(d))
    assert "warning: the calibration was made on the connex350, not the j750" in out
    sheet = json.loads((d / "Fin3-build.json").read_text())
    assert sheet["printer"]["name"] == "j750" and sheet["printer"]["skin_material"] == "Agilus30"
    assert set(sheet["materials"]) == {"Agilus30", "VeroPureWhite"}
    assert "Agilus30" in (d / "Fin3-build.md").read_text()
    with zipfile.ZipFile(d / "Fin3.3mf") as z:
        model = ET.fromstring(z.read("3D/3dmodel.model"))
    assert [b.get("name") for b in model.iter(f"{CORE_NS}base")] == ["Agilus30", "VeroPureWhite"]


def test_j750_calibration_gives_whole_27um_layers(root, run_cli):
    # 1.2 mm is 44.4 layers of 27 um: the laminate prints as 44 whole layers and both skins are whole
    save_calibration(root / "calibration" / "j750.toml", cal_for("j750", 27e-6, 44 * 27e-6))
    code, out, err = run_cli("export", "--printer", "j750", "--calibration", root / "calibration" / "j750.toml",
                             "--solution", "Fin3", "--no-step", "--json")
    assert code == 0, err
    lay = json.loads(out)["exports"][0]["layup"]
    assert lay["total_layers"] == 44 and lay["total_thickness_m"] == pytest.approx(1.188e-3)
    assert lay["skin_layers"] == pytest.approx(round(lay["skin_layers"]), abs=1e-9) and lay["skin_layers"] >= 3
    assert (lay["core_layers"] + 2 * round(lay["skin_layers"])) == 44
    assert any("prints as 44 layers = 1.188 mm" in w for w in lay["warnings"])


def test_no_absolute_path_and_dimensions_on_the_grid(root, run_cli, tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("elsewhere")  # outside the project root
    code, _, err = run_cli("export", "--solution", "Fin3", "--no-step", "--out", out_dir)
    assert code == 0, err
    d = out_dir / "Fin3"
    for path in d.iterdir():
        data = path.read_bytes()
        texts = [data]
        if path.suffix == ".3mf":
            with zipfile.ZipFile(path) as z:
                texts = [z.read(n) for n in z.namelist()]
        for text in texts:
            for prefix in (str(root), str(out_dir), os.path.expanduser("~"), str(CHECKOUT), tempfile.gettempdir() + "/"):
                assert prefix.encode() not in text, f"{path.name} holds the absolute path {prefix}"
    sheet = json.loads((d / "Fin3-build.json").read_text())
    assert sheet["calibration"]["path"] == "calibration/calibration.toml" and len(sheet["calibration"]["sha256"]) == 64
    assert sheet["solution_source"] == "studies/paper/solutions.toml"
    assert sheet["geometry"]["mount"]["profile"] == "profiles/mount-servo-horn.toml"
    assert sheet["geometry"]["length_mm"] == 150.0 and sheet["geometry"]["height_mm"] == 50.0
    with zipfile.ZipFile(d / "Fin3.3mf") as z:
        model = z.read("3D/3dmodel.model").decode()
    coords = {float(v) for v in re.findall(r' [xyz]="([^"]+)"', model)}
    assert max(coords) == 162.0 and 50.0 in coords and 1.2 in coords  # not 161.999999 / 49.999996
    assert all(abs(c * 1e3 - round(c * 1e3)) < 1e-3 for c in coords if c in (150.0, 162.0, 50.0))


def test_synthetic_calibration_is_said_in_the_file_the_output_and_the_build_sheet(root, run_cli):
    res = calibrate_file(root / "data" / "loadcell.csv", out=root / "calibration" / "calibration.toml")
    assert res.calibration.synthetic and any("SYNTHETIC" in w for w in res.warnings)
    text = (root / "calibration" / "calibration.toml").read_text()
    assert "synthetic = true" in text and load_calibration().synthetic
    code, out, err = run_cli("export", "--solution", "Fin3", "--no-step")
    assert code == 0, err
    assert "SYNTHETIC" in out
    sheet = json.loads((root / "exports" / "Fin3" / "Fin3-build.json").read_text())
    assert sheet["calibration"]["synthetic"] is True
    assert "**SYNTHETIC**" in (root / "exports" / "Fin3" / "Fin3-build.md").read_text()
    # a measured calibration says nothing of the kind
    measured = root / "measured.csv"
    lines = (root / "data" / "loadcell.csv").read_text().splitlines()
    measured.write_text("\n".join(line for line in lines if not line.startswith("#")) + "\n")
    assert not calibrate_file(measured, write=False).calibration.synthetic


def test_calibration_records_its_printer(root):
    res = calibrate_file(root / "data" / "loadcell.csv", printer="j750", write=False)
    assert res.calibration.printer == "j750" and res.calibration.layer_pitch_m == pytest.approx(27e-6)
    cal = res.calibration
    assert cal.total_thickness_m == pytest.approx(cal.total_layers() * 27e-6, rel=1e-12)  # whole 27 um layers
    assert all(c.skin_layers_bottom + c.layers + c.skin_layers_top == cal.total_layers() for c in cal.allowed_cores())
    assert all(0 <= c.skin_layers_bottom - c.skin_layers_top <= 1 for c in cal.allowed_cores())
    # issue 21: the example specimens average 1.2017 mm, which alone would round to 45 layers
    # (1.215 mm); they are the robot's 1.2 mm fin as printed, and the J750 prints that as the
    # nearest whole number of its layers: 44 = 1.188 mm, 12 um (1.0 %) thinner, said
    assert cal.total_layers() == 44 and cal.total_thickness_m == pytest.approx(1.188e-3, rel=1e-12)
    lam = res.laminate()
    assert lam["difference_m"] == pytest.approx(-12e-6) and lam["relative_difference"] == pytest.approx(-0.01)
    assert lam["stiffness_change"] == pytest.approx(0.99 ** 3 - 1)
    assert lam["specimens_measured_thickness_m"] == pytest.approx(1.2017e-3, abs=1e-6)
    assert "44 layers of 27 um = 1.188 mm, the robot's 1.200 mm fin in whole layers (-0.012 mm, -1.0%" in \
        res.laminate_text()
    # the Connex350's 30 um layers make the 1.2 mm fin exactly: 40 layers, nothing to say
    con = calibrate_file(root / "data" / "loadcell.csv", write=False)
    assert con.calibration.total_layers() == 40 and con.laminate()["difference_m"] == 0


def test_j750_path_end_to_end_from_the_readme(root, run_cli):
    """The README's J750 lines: calibrate for the J750, export Fin3 with it (issue 21 item 2)."""
    code, out, err = run_cli("calibrate", "data/loadcell.csv", "--printer", "j750", "--out", "cal-j750.toml")
    assert code == 0, err
    assert "laminate: 44 layers of 27 um = 1.188 mm" in out
    code, out, err = run_cli("export", "--solution", "Fin3", "--printer", "j750", "--calibration", "cal-j750.toml",
                             "--no-step")
    assert code == 0, err
    assert "it prints as 44 layers = 1.188 mm (-0.012 mm, -1.0% from the robot's fin" in out
    sheet = json.loads((root / "exports" / "Fin3-j750" / "Fin3-build.json").read_text())
    lay = sheet["layup"]
    assert sheet["printer"]["name"] == "j750" and lay["total_layers"] == 44
    assert lay["total_thickness_m"] == pytest.approx(1.188e-3)
    bottom, top = (round(lay[k] / lay["layer_pitch_m"]) for k in ("skin_bottom_m", "skin_top_m"))
    assert lay["core_layers"] + bottom + top == 44 and min(bottom, top) >= 3 and abs(bottom - top) <= 1
    assert lay["skin_layers"] == pytest.approx(round(lay["skin_layers"]), abs=1e-9)
    # the K_s of the print is of the 1.188 mm laminate: (1.188 / 1.2)^3 of the design's at the same E
    from fin_designer.geometry.composite import segment_stiffness

    d = sheet["genes"]["si"]
    ks = segment_stiffness(lay["modulus_achieved_Pa"], d["height_m"], 1.188e-3, d["length_m"], lay["n_segments"])
    np.testing.assert_allclose(lay["stiffness_achieved_N_m_rad"], ks, rtol=1e-9)


def test_another_laminate_is_refused_with_a_command_that_makes_the_right_calibration(root):
    from fin_designer.errors import CalibrationError
    from fin_designer.export import prepare
    from fin_designer.optimize.solutions import load_solutions

    thick = cal_for("j750", 27e-6, 45 * 27e-6)  # 1.215 mm: more than half a layer from the 1.2 mm fin
    with pytest.raises(CalibrationError, match=r"1\.215 mm laminate \(45 layers of 27 um\).*"
                                               r"`fin-designer calibrate LOADCELL.csv --printer j750 "):
        prepare(load_solutions().get("Fin3"), calibration=thick, printer="j750", predict=False)


def _prusa_slicer():
    exe = shutil.which("prusa-slicer")
    if exe is None:
        pytest.skip("prusa-slicer is not installed (Debian: apt-get install prusa-slicer); "
                    "the PrusaSlicer round trip of the 3MF is not tested")
    return exe


def _run(argv, tmp_path):
    env = {**os.environ, "HOME": str(tmp_path)}  # PrusaSlicer writes its settings under HOME
    return subprocess.run(argv, capture_output=True, text=True, timeout=300, env=env, stdin=subprocess.DEVNULL)


def test_prusaslicer_keeps_the_fin_as_one_object_with_four_volumes_at_their_heights(root, run_cli, tmp_path):
    exe = _prusa_slicer()
    code, out, err = run_cli("export", "--solution", "Fin3", "--no-step", "--json")
    assert code == 0, err
    lay = json.loads(out)["exports"][0]["layup"]
    skin, core = lay["skin_bottom_m"] * 1e3, lay["t_inner_m"] * 1e3  # the bottom skin: the thicker for an odd core
    src = root / "exports" / "Fin3" / "Fin3.3mf"

    info = _run([exe, "--info", str(src)], tmp_path)
    assert info.returncode == 0, info.stderr
    blocks = re.findall(r"^\[Fin3\.3mf\]$", info.stdout, flags=re.M)
    assert len(blocks) == 1, info.stdout  # one object, not one per body
    fields = dict(re.findall(r"^(\w+) = +(\S+)$", info.stdout, flags=re.M))
    assert int(fields["number_of_parts"]) == 4
    assert float(fields["min_z"]) == pytest.approx(0.0, abs=1e-6) and float(fields["max_z"]) == pytest.approx(1.2)
    assert fields["manifold"] == "yes"

    back = tmp_path / "roundtrip.3mf"
    rt = _run([exe, "--export-3mf", "-o", str(back), str(src)], tmp_path)
    assert rt.returncode == 0 and back.is_file(), rt.stderr
    with zipfile.ZipFile(back) as z:
        model = ET.fromstring(z.read("3D/3dmodel.model"))
        config = ET.fromstring(z.read("Metadata/Slic3r_PE_model.config"))
    objects = model.find(f"{CORE_NS}resources").findall(f"{CORE_NS}object")
    assert len(objects) == 1 and len(model.find(f"{CORE_NS}build").findall(f"{CORE_NS}item")) == 1
    (obj_cfg,) = config.findall("object")
    vols = obj_cfg.findall("volume")
    names = [{m.get("key"): m.get("value") for m in v.findall("metadata")}["name"] for v in vols]
    assert names == ["skin_bottom (TangoBlackPlus)", "core (VeroWhitePlus)", "skin_top (TangoBlackPlus)",
                     "mount_tab (VeroWhitePlus)"]
    extruders = [{m.get("key"): m.get("value") for m in v.findall("metadata")}["extruder"] for v in vols]
    assert extruders == ["1", "2", "1", "2"]
    verts = np.array([[float(v.get(k)) for k in "xyz"] for v in objects[0].iter(f"{CORE_NS}vertex")])
    tris = np.array([[int(t.get(k)) for k in ("v1", "v2", "v3")] for t in objects[0].iter(f"{CORE_NS}triangle")])
    item = model.find(f"{CORE_NS}build").find(f"{CORE_NS}item")
    dz = float(item.get("transform", "1 0 0 0 1 0 0 0 1 0 0 0").split()[11])
    want = [(0.0, skin), (skin, skin + core), (skin + core, 1.2), (0.0, 1.2)]
    for v, (lo, hi) in zip(vols, want):
        part = tris[int(v.get("firstid")):int(v.get("lastid")) + 1]
        z = verts[np.unique(part), 2] + dz
        assert (z.min(), z.max()) == pytest.approx((lo, hi), abs=1e-5)  # each at its true height


def test_issue10_whole_layer_skin_is_not_warned_and_unknown_printer_is_one_line(root, run_cli):
    # a 0.3 GPa fin gets a 20-layer core and 10-layer (0.300 mm) skins: no skin warning
    code, out, err = run_cli("export", "--length", "8", "--height", "2.5", "--modulus", "0.3", "--no-step")
    assert code == 0, err
    assert "warning" not in out, out
    code, _, err = run_cli("export", "--printer", "nope", "--solution", "Fin3", "--no-step")
    assert code != 0 and len(err.strip().splitlines()) == 1 and "no printer named 'nope'" in err
    assert "connex350" in err and "j750" in err  # the known ones are listed


def test_exports_for_two_printers_never_replace_each_other(root, run_cli):
    """Issue 30: a J750 export of Fin3 removed the Connex350 files of exports/Fin3/."""
    assert run_cli("export", "--solution", "Fin3", "--no-step")[0] == 0
    connex = root / "exports" / "Fin3"
    before = {p.name: p.read_bytes() for p in connex.iterdir()}
    save_calibration(root / "cal-j750.toml", cal_for("j750", 27e-6, 44 * 27e-6))
    code, out, err = run_cli("export", "--solution", "Fin3", "--printer", "j750", "--calibration", "cal-j750.toml",
                             "--no-step")
    assert code == 0, err
    assert "exports/Fin3-j750" in out
    assert {p.name: p.read_bytes() for p in connex.iterdir()} == before
    # a directory that holds another printer's export (an older version's layout) is refused
    out_dir = root / "mixed"
    out_dir.mkdir()
    shutil.copytree(root / "exports" / "Fin3-j750", out_dir / "Fin3")
    held = {p.name: p.read_bytes() for p in (out_dir / "Fin3").iterdir()}
    code, _, err = run_cli("export", "--solution", "Fin3", "--no-step", "--out", out_dir)
    assert code == 1 and len(err.strip().splitlines()) == 1
    assert "export for the j750" in err and "--force" in err
    assert {p.name: p.read_bytes() for p in (out_dir / "Fin3").iterdir()} == held
    assert run_cli("export", "--solution", "Fin3", "--no-step", "--out", out_dir, "--force")[0] == 0


def test_a_no_step_reexport_keeps_a_step_of_the_same_part_and_says_when_it_removes_one(root, run_cli):
    pytest.importorskip("cadquery")
    d = root / "exports" / "Fin3"
    assert run_cli("export", "--solution", "Fin3")[0] == 0
    step = (d / "Fin3.step").read_bytes()
    code, out, err = run_cli("export", "--solution", "Fin3", "--no-step")
    assert code == 0, err
    assert (d / "Fin3.step").read_bytes() == step and "kept the earlier Fin3.step" in out
    assert "Fin3.step" in (d / ".fin-designer.toml").read_text()  # still fin-designer's own file
    sheet = json.loads((d / "Fin3-build.json").read_text())
    assert sheet["files"]["Fin3.step"] == sha256_file(d / "Fin3.step")
    # another part under the same name: its STEP would describe the wrong fin, so it goes, said so
    other = NamedSolution("Fin3", FinDesign(0.22, 1.18, 0.12, 0.04, 1.2e9, 0.02),
                          {"speed_m_s": 0.04, "efficiency": 0.5, "power_W": 7e-4})
    save_solutions(root / "studies" / "paper" / "solutions.toml", [other])
    code, out, err = run_cli("export", "--solution", "Fin3", "--no-step")
    assert code == 0, err
    assert not (d / "Fin3.step").exists() and "removed the earlier Fin3.step" in out
