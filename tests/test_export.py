"""Export: every file re-read by an independent reader; atomicity; one-line errors for bad input."""

from __future__ import annotations

import json
import math
import os
import re
import zipfile
from pathlib import Path
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fin_designer.calibration import Calibration, Source, save_calibration
from fin_designer.fileio import sha256_file
from fin_designer.design import FinDesign
from fin_designer.errors import ExportError, OutOfRangeError
from fin_designer.ownership import MARKER, marked_files, marked_kind
from fin_designer.export import export_solution, export_solutions
from fin_designer.export.threemf import read_3mf_strict
from fin_designer.optimize.solutions import NamedSolution, save_solutions

# the shipped load-cell CSV the test root copies: its calibration records its true hash (else a
# stale-source warning, tests/test_derived_sources.py)
LOADCELL_SHA256 = sha256_file(Path(__file__).resolve().parents[1] / "data" / "loadcell.csv")
CORE_NS = "{http://schemas.microsoft.com/3dmanufacturing/core/2015/02}"
MATS = {"skin": "TangoBlackPlus", "core": "VeroWhitePlus"}
CAL = Calibration(kind="three-layer", params={"E_skin_Pa": 1.0e6, "E_core_Pa": 2.5e9}, total_thickness_m=1.2e-3,
                  layer_pitch_m=30e-6, t_inner_min_m=0.3e-3, t_inner_max_m=1.05e-3,
                  source=Source(path="data/loadcell.csv", sha256=LOADCELL_SHA256))


@pytest.fixture
def root(in_tmp_root):
    """A scratch root whose calibration is a known three-layer law (E_core 2.5 GPa, E_skin 1 MPa)."""
    save_calibration(in_tmp_root / "calibration" / "calibration.toml", CAL)
    # known solutions with a stored prediction, so no test runs the simulator
    save_solutions(in_tmp_root / "studies" / "paper" / "solutions.toml", [fin("Fin1", E=0.5e9), fin("Fin3")])
    return in_tmp_root


def fin(name="Fin3", L=0.13, d=0.042, E=1.22e9):
    return NamedSolution(name, FinDesign(0.37, 1.28, L, d, E, 0.16), {"speed_m_s": 0.048, "efficiency": 0.5,
                                                                     "power_W": 7e-4})


def _read_3mf_xml(path):
    """Independent 3MF reader: the zip and its XML, without lib3mf."""
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        assert {"[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model"} <= names
        return ET.fromstring(z.read("3D/3dmodel.model"))


def _read_slicer_config(path):
    """Independent read of Metadata/Slic3r_PE_model.config (PrusaSlicer's volume list)."""
    with zipfile.ZipFile(path) as z:
        types = z.read("[Content_Types].xml").decode()
        assert 'Extension="config"' in types  # OPC: the part has a content type
        root = ET.fromstring(z.read("Metadata/Slic3r_PE_model.config"))
    out = []
    for vol in root.iter("volume"):
        meta = {m.get("key"): m.get("value") for m in vol.iter("metadata")}
        out.append({"first": int(vol.get("firstid")), "last": int(vol.get("lastid")), "name": meta["name"],
                    "extruder": meta["extruder"]})
    return out


def test_cli_export_fin3_with_step_writes_checked_files(root, run_cli):
    code, out, err = run_cli("export", "--solution", "Fin3", "--json")
    assert code == 0, err
    rep = json.loads(out)["exports"][0]
    d = root / "exports" / "Fin3"
    expected = {"Fin3.3mf", "Fin3-TangoBlackPlus.stl", "Fin3-VeroWhitePlus.stl", "Fin3.step", "Fin3-build.json",
                "Fin3-build.md", "Fin3.png"}
    assert set(os.listdir(d)) == expected | {MARKER}  # the marker: a directory fin-designer made
    assert {os.path.basename(p) for p in rep["files"].values()} == expected
    assert marked_kind(d) == "export" and marked_files(d) == expected
    lay = rep["layup"]
    t_in, skin, skin_top = lay["t_inner_m"] * 1e3, lay["skin_bottom_m"] * 1e3, lay["skin_top_m"] * 1e3
    assert skin + t_in + skin_top == pytest.approx(1.2, rel=1e-12)
    assert lay["skin_bottom_layers"] - lay["skin_top_layers"] == pytest.approx(lay["core_layers"] % 2, abs=1e-9)

    # 3MF through plain zip + XML
    model = _read_3mf_xml(d / "Fin3.3mf")
    assert model.get("unit") == "millimeter"
    res = model.find(f"{CORE_NS}resources")
    bases = res.find(f"{CORE_NS}basematerials")
    names = [b.get("name") for b in bases]
    assert names == ["TangoBlackPlus", "VeroWhitePlus"]
    assert bases[0].get("displaycolor").upper().startswith("#1C1C1C")
    objects = res.findall(f"{CORE_NS}object")
    # ONE mesh object holding every body, so slicers keep the fin whole (issue 12)
    assert len(objects) == 1 and objects[0].get("name") == "Fin3" and objects[0].find(f"{CORE_NS}components") is None
    obj = objects[0]
    assert obj.get("pid") == bases.get("id")
    items = model.find(f"{CORE_NS}build").findall(f"{CORE_NS}item")
    assert len(items) == 1 and items[0].get("objectid") == obj.get("id") and items[0].get("transform") is None
    verts = np.array([[float(v.get(k)) for k in "xyz"] for v in obj.iter(f"{CORE_NS}vertex")])
    tris = obj.find(f"{CORE_NS}mesh").find(f"{CORE_NS}triangles").findall(f"{CORE_NS}triangle")
    volumes = _read_slicer_config(d / "Fin3.3mf")
    assert [v["name"] for v in volumes] == ["skin_bottom (TangoBlackPlus)", "core (VeroWhitePlus)",
                                            "skin_top (TangoBlackPlus)", "mount_tab (VeroWhitePlus)"]
    assert volumes[0]["first"] == 0 and volumes[-1]["last"] == len(tris) - 1
    assert all(a["last"] + 1 == b["first"] for a, b in zip(volumes, volumes[1:]))  # consecutive ranges
    assert [v["extruder"] for v in volumes] == ["1", "2", "1", "2"]
    z_want = {"skin_bottom": (0, skin), "core": (skin, skin + t_in), "skin_top": (skin + t_in, 1.2),
              "mount_tab": (0, 1.2)}
    vol_want = {"skin_bottom": 130 * 42 * skin, "core": 130 * 42 * t_in, "skin_top": 130 * 42 * skin_top}
    for v in volumes:
        body, material = v["name"].split(" (")
        part = tris[v["first"]:v["last"] + 1]
        # every triangle of the volume carries the volume's material (triangle-level pid/p1)
        assert {(t.get("pid") or obj.get("pid"), t.get("p1") or obj.get("pindex")) for t in part} == \
            {(bases.get("id"), str(names.index(material.rstrip(")"))))}
        idx = np.array([[int(t.get(k)) for k in ("v1", "v2", "v3")] for t in part])
        z = verts[np.unique(idx), 2]
        assert (z.min(), z.max()) == pytest.approx(z_want[body], abs=1e-6)
        if body in vol_want:
            a, b, c = verts[idx[:, 0]], verts[idx[:, 1]], verts[idx[:, 2]]
            assert np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6 == pytest.approx(vol_want[body], rel=1e-5)
    # and lib3mf's strict reader, with its own topology check
    strict = read_3mf_strict(d / "Fin3.3mf")
    assert strict.warnings == () and strict.metadata["Title"] == "Fin3" and strict.components == 0
    assert set(strict.volumes) == {"skin_bottom", "core", "skin_top", "mount_tab"}
    assert strict.volumes["skin_top"]["z_mm"] == pytest.approx([skin + t_in, 1.2], abs=1e-6)
    assert strict.metadata["calibration"] == "calibration/calibration.toml"

    # STL per material, re-read with trimesh, one frame, positive coordinates
    skin_stl = trimesh.load(d / "Fin3-TangoBlackPlus.stl")
    core_stl = trimesh.load(d / "Fin3-VeroWhitePlus.stl")
    assert skin_stl.is_watertight and core_stl.is_watertight
    assert np.allclose(skin_stl.bounds, [[12, 0, 0], [142, 42, 1.2]], atol=1e-5)
    assert np.allclose(core_stl.bounds, [[0, 0, 0], [142, 42, 1.2]], atol=1e-5)  # the tab is full thickness
    tab = 12 * 10 * 1.2 - 2 * 1.2 * 16 * 1.1**2 * math.sin(2 * math.pi / 32)  # two 32-gon holes
    assert skin_stl.volume == pytest.approx(130 * 42 * (skin + skin_top), rel=1e-6)
    assert core_stl.volume == pytest.approx(130 * 42 * t_in + tab, rel=1e-6)
    assert len(core_stl.split(only_watertight=False)) == 1  # core and tab fused
    assert len(skin_stl.split(only_watertight=False)) == 2

    # STEP re-read by cadquery
    import cadquery as cq

    vols = sorted(s.Volume() for s in cq.importers.importStep(str(d / "Fin3.step")).solids().vals())
    tab_round = 12 * 10 * 1.2 - 2 * math.pi * 1.1**2 * 1.2  # true circular holes in the B-rep
    assert vols == pytest.approx(sorted([130 * 42 * skin, 130 * 42 * skin_top, 130 * 42 * t_in, tab_round]), rel=1e-6)
    text = (d / "Fin3.step").read_text()
    for part, material in (("skin_bottom", "TangoBlackPlus"), ("core", "VeroWhitePlus"),
                           ("skin_top", "TangoBlackPlus"), ("mount_tab", "VeroWhitePlus")):
        assert f"PRODUCT('{part}-{material}'" in text  # the STEP names each body's material
    # ... also as AP214 material properties, with the material file's density (not cadquery's 7.85)
    assert "DESCRIPTIVE_REPRESENTATION_ITEM('TangoBlackPlus'" in text
    assert "DESCRIPTIVE_REPRESENTATION_ITEM('VeroWhitePlus'" in text
    densities = sorted(float(x) for x in re.findall(r"MEASURE_REPRESENTATION_ITEM\('MassDensity',([0-9.E+-]+)", text))
    assert densities and set(densities) == {1.125, 1.175}  # g/cm^3, materials/*.toml
    assert "COLOUR_RGB('',0.1098" in text and "COLOUR_RGB('',0.9490" in text  # #1C1C1C and #F2F2EE

    # build sheet numbers against their closed forms
    sheet = json.loads((d / "Fin3-build.json").read_text())
    assert sheet["layup"]["t_inner_m"] == pytest.approx(sheet["layup"]["core_layers"] * 30e-6)
    assert sheet["layup"]["modulus_achieved_Pa"] == pytest.approx(float(CAL.modulus_at(lay["t_inner_m"])))
    ks = sheet["layup"]["stiffness_achieved_N_m_rad"]
    assert ks == pytest.approx([lay["modulus_achieved_Pa"] * 0.042 * 1.2e-3**3 / (12 * 0.026)] * 5)
    m = sheet["materials"]["VeroWhitePlus"]
    assert m["mass_g"] == pytest.approx(m["volume_mm3"] * 1e-3 * m["density_kg_m3"] * 1e-3)
    assert sheet["calibration"]["sha256"] == _sha(root / "calibration" / "calibration.toml")
    # the file's genes are not a printed part: the sheet predicts the printed part, the file's numbers beside it
    assert sheet["predicted"]["printed_part"] and sheet["predicted"]["as_designed"]["speed_m_s"] == 0.048
    assert sheet["predicted"]["speed_m_s"] != 0.048 and "printed part" in sheet["predicted"]["source"]
    assert sheet["solution_source"].endswith("solutions.toml")
    assert sheet["files"]["Fin3.3mf"] == _sha(d / "Fin3.3mf")
    assert "Fin3" in (d / "Fin3-build.md").read_text()
    assert (d / "Fin3.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _sha(path):
    from fin_designer.fileio import sha256_file

    return sha256_file(path)


def test_failing_writer_leaves_nothing_and_keeps_the_previous_export(root, monkeypatch):
    out = root / "out"
    first = export_solution(fin(), out, step=False, mount=None)
    before = {p.name: p.read_bytes() for p in first.directory.iterdir()}

    from fin_designer.export import preview

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(preview, "write_png", boom)
    with pytest.raises(RuntimeError):
        export_solution(fin(), out, step=False)
    with pytest.raises(RuntimeError):
        export_solution(fin("Fin5"), out, step=False)
    assert sorted(os.listdir(out)) == ["Fin3"]  # no Fin5, no temporary leftovers
    assert {p.name: p.read_bytes() for p in (out / "Fin3").iterdir()} == before


def test_out_of_range_modulus_in_a_batch_writes_nothing(root):
    with pytest.raises(OutOfRangeError, match="Fin9: modulus 2.9 GPa is outside the calibrated range"):
        export_solutions([fin(), fin("Fin9", E=2.9e9)], root / "out", step=False)
    assert not (root / "out").exists()


def test_all_exports_every_solution_without_step(root, run_cli):
    sols = root / "sols.toml"
    save_solutions(sols, [fin("A", L=0.05, d=0.012, E=0.3e9), fin("B", L=0.15, d=0.05, E=1.5e9)])
    code, out, err = run_cli("export", "--all", "--solutions", sols, "--no-step", "--out", root / "o")
    assert code == 0, err
    assert sorted(os.listdir(root / "o")) == ["A", "B"]
    assert not (root / "o" / "B" / "B.step").exists()
    assert "A: wrote" in out and "B: wrote" in out


def test_explicit_genes_no_mount_rounded(root, run_cli):
    code, out, err = run_cli("export", "--length", "8", "--height", "2.5", "--modulus", "0.6", "--name", "Mine",
                             "--no-mount", "--no-step", "--corner-radius", "5", "--json")
    assert code == 0, err
    sheet = json.loads((root / "exports" / "Mine" / "Mine-build.json").read_text())
    assert sheet["genes"]["si"]["length_m"] == pytest.approx(0.08)
    assert sheet["genes"]["not_given"] == ["amplitude_rad", "frequency_Hz", "damping_ratio"]
    assert "speed_m_s" not in sheet["predicted"]
    assert sheet["geometry"]["mount"] is None
    assert sheet["geometry"]["bounds_mm"][1][:2] == pytest.approx([80, 25])
    assert [b["name"] for b in sheet["geometry"]["bodies"]] == ["skin_bottom", "core", "skin_top"]


@pytest.mark.parametrize("argv, message", [
    (("--solution", "Fin9"), "no solution named 'Fin9'"),
    (("--solution", "Fin9"), "known: Fin1, Fin3"),
    (("--length", "10", "--height", "3", "--modulus", "2.9"), "outside the calibrated range"),
    (("--length", "10", "--height", "3"), "need --modulus"),
    (("--solution", "Fin3", "--mount", "nope.toml"), "mount profile not found"),
])
def test_bad_input_is_one_line_and_writes_nothing(root, run_cli, argv, message):
    code, out, err = run_cli("export", *argv, "--no-step")
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fin-designer: error:") and message in lines[0]
    assert "Traceback" not in err
    assert not (root / "exports").exists() or os.listdir(root / "exports") == []


def test_missing_calibration_is_a_clear_error(root, run_cli):
    (root / "calibration" / "calibration.toml").unlink()
    code, _, err = run_cli("export", "--solution", "Fin3", "--no-step")
    assert code != 0 and "no calibration at" in err and "fin-designer calibrate" in err
    assert not (root / "exports").exists() or os.listdir(root / "exports") == []


def test_unwritable_output_directory(root, run_cli):
    blocker = root / "file"
    blocker.write_text("not a directory")
    code, _, err = run_cli("export", "--solution", "Fin3", "--no-step", "--out", blocker / "sub")
    assert code != 0 and "cannot create directory" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(ExportError):
        export_solution(fin(), blocker, step=False)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(L=st.floats(0.03, 0.15), d=st.floats(0.01, 0.05), E=st.floats(0.1e9, 1.6e9), mount=st.booleans())
def test_random_genomes_round_trip_through_3mf_and_stl(tmp_path, L, d, E, mount):
    from fin_designer.export import stl, threemf
    from fin_designer.geometry import Planform, build_solid, layout, layup_from_calibration, load_mount
    from fin_designer.robot import RobotProfile

    sol = fin(L=L, d=d, E=E)
    lay = layup_from_calibration(sol.design, RobotProfile(), CAL)
    solid = build_solid(layout(Planform(L, d), load_mount() if mount else None), lay, MATS)
    colors = {"TangoBlackPlus": "#1C1C1C", "VeroWhitePlus": "#F2F2EE"}
    path = threemf.write_3mf(tmp_path / "f.3mf", solid, colors, "F", {"Title": "F"})
    check = threemf.read_3mf_strict(path)
    assert check.warnings == () and check.build_items == 1 and len(check.objects) == 1
    assert set(check.volumes) == {b.name for b in solid.bodies}
    area = L * d * 1e6
    assert check.volumes["core"]["volume_mm3"] == pytest.approx(area * lay.t_inner_m * 1e3, rel=1e-4)
    assert check.objects["F"]["volume_mm3"] == pytest.approx(sum(b.volume_mm3 for b in solid.bodies), rel=1e-4)
    model = _read_3mf_xml(path)
    assert all(o.get("pid") for o in model.iter(f"{CORE_NS}object") if o.find(f"{CORE_NS}mesh") is not None)
    skin = trimesh.load(stl.write_stl(tmp_path / "s.stl", solid, "TangoBlackPlus"))
    x0 = 12.0 if mount else 0.0
    assert skin.is_watertight
    assert skin.volume == pytest.approx(area * (lay.skin_bottom_m + lay.skin_top_m) * 1e3, rel=1e-5)
    assert lay.skin_bottom_m + lay.t_inner_m + lay.skin_top_m == pytest.approx(1.2e-3, rel=1e-12)
    assert skin.bounds[0][0] == pytest.approx(x0, abs=1e-4) and skin.bounds[1][0] == pytest.approx(x0 + L * 1e3, rel=1e-6)


def test_export_reports_the_damping_the_print_will_have(in_tmp_root, run_cli):
    from fin_designer.calibration import load_calibration

    cal = load_calibration()
    code, out, err = run_cli("export", "--length", "10", "--height", "3", "--modulus", "0.8", "--damping", "0.2",
                             "--amplitude", "0.3", "--frequency", "1.2", "--name", "Damp", "--no-step", "--json")
    assert code == 0, err
    sheet = json.loads((in_tmp_root / "exports" / "Damp" / "Damp-build.json").read_text())
    lay = sheet["layup"]
    assert lay["damping_ratio"] == pytest.approx(float(cal.damping_ratio_at(lay["t_inner_m"])), rel=1e-12)
    # the design's 0.2 is not what the printed core damps: said so
    assert any("printed core's measured damping" in w for w in sheet["warnings"])
    assert "damping ratio of the print" in (in_tmp_root / "exports" / "Damp" / "Damp-build.md").read_text()


def test_hand_given_genes_predict_the_printed_part_with_the_cores_damping(in_tmp_root, run_cli):
    """Issue 17/21: with no --damping the design takes the printed core's calibrated damping (no
    'box midpoint' warning), the sheet names the printed core and predicts that part, and shows
    the design as asked beside it."""
    from fin_designer.calibration import load_calibration
    from fin_designer.design import FinDesign
    from fin_designer.robot import load_robot
    from fin_designer.simulate import swim

    cal = load_calibration()
    code, out, err = run_cli("export", "--length", "10", "--height", "3", "--modulus", "0.8", "--amplitude", "0.3",
                             "--frequency", "1.2", "--name", "Mine", "--no-step")
    assert code == 0, err
    assert "assumes damping ratio" not in out + err
    sheet = json.loads((in_tmp_root / "exports" / "Mine" / "Mine-build.json").read_text())
    lay, pred = sheet["layup"], sheet["predicted"]
    zeta = float(cal.damping_ratio_at(lay["t_inner_m"]))
    assert sheet["genes"]["si"]["damping_ratio"] == pytest.approx(zeta, rel=1e-12)
    printed = FinDesign(**{**sheet["genes"]["si"], "modulus_Pa": lay["modulus_achieved_Pa"], "damping_ratio": zeta})
    r = swim(printed, load_robot())
    assert pred["printed_part"] and pred["speed_m_s"] == pytest.approx(r.speed_m_s, rel=1e-12)
    asked = swim(FinDesign(**sheet["genes"]["si"]), load_robot())
    assert pred["as_designed"]["speed_m_s"] == pytest.approx(asked.speed_m_s, rel=1e-12)
    assert pred["as_designed"]["modulus_Pa"] == pytest.approx(0.8e9)
    md = (in_tmp_root / "exports" / "Mine" / "Mine-build.md").read_text()
    assert f"{lay['core_layers']}-layer core" in md and "as designed (E 0.8000 GPa" in md


def test_preview_is_readable_and_has_a_scale_bar(tmp_path, run_cli, in_tmp_root):
    """Issue 21 item 10: the preview had ~10 px text and no scale."""
    import io as _io

    from PIL import Image

    from fin_designer.export import preview

    assert [preview.scale_bar_mm(s) for s in (162.0, 60.0, 30.0, 3.0)] == [20, 10, 5, 1]
    assert preview.FONT_PX >= 20
    code, _, err = run_cli("export", "--solution", "Fin1", "--no-step", "--out", tmp_path)
    assert code == 0, err
    img = Image.open(_io.BytesIO((tmp_path / "Fin1" / "Fin1.png").read_bytes())).convert("L")
    a = np.asarray(img) < 60  # black: text, the bar and the black skin
    sheet = json.loads((tmp_path / "Fin1" / "Fin1-build.json").read_text())
    span_x = max(sheet["geometry"]["length_mm"] + 12.0, 0)  # fin + the 12 mm mount tab
    scale = min((preview.WIDTH - 2 * preview.MARGIN) / span_x,
                (int(preview.HEIGHT * 0.60) - 2 * preview.MARGIN) / sheet["geometry"]["height_mm"])
    want = preview.scale_bar_mm(span_x) * scale
    # the bar: a black horizontal run of its length, right-aligned with the drawing, below the top view
    top = int(preview.HEIGHT * 0.60)
    runs = []
    for row in a[top - preview.MARGIN: top + 40]:
        cols = np.flatnonzero(row)
        if len(cols) and cols[-1] >= preview.WIDTH - preview.MARGIN - 3:
            right = cols[cols > preview.WIDTH / 2]
            if len(right) and np.all(np.diff(right) == 1):
                runs.append(len(right))
    assert runs and abs(max(runs) - want) <= 4, (runs, want)  # +- the end ticks, 3 px wide


def test_writing_and_reading_a_3mf_leaves_the_process_locale_alone(tmp_path):
    """lib3mf sets the C locale in its writer and reader; the export puts it back, so text I/O
    after an export stays UTF-8 (a report written after an export in one process)."""
    import locale

    from fin_designer.design import FinDesign
    from fin_designer.export import export_solution
    from fin_designer.optimize.solutions import NamedSolution

    before = locale.setlocale(locale.LC_ALL)
    export_solution(NamedSolution("Loc", FinDesign(0.2, 1.0, 0.1, 0.03, 0.3e9, 0.03)), tmp_path, step=False)
    assert locale.setlocale(locale.LC_ALL) == before
    assert locale.getpreferredencoding(False).lower().replace("-", "") == "utf8"
