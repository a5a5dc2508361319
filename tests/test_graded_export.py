"""Issue 22 part 3: graded fins printed. A stepped core (one calibrated core per segment, steps at
the model's segment joints), its bodies and files, the build sheet, and the solutions file that
carries the graded genes. Nothing here runs the simulator: predictions are stored in the
solutions file or switched off (``predict=False``)."""

from __future__ import annotations

import io
import json
import math
import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fin_designer.calibration import Calibration, Source, save_calibration
from fin_designer.design import FinDesign
from fin_designer.errors import DataFileError, GeometryError
from fin_designer.fileio import sha256_file
from fin_designer.geometry import Planform, build_solid, layout, load_mount, validate_solid
from fin_designer.geometry.bodies import band_area_mm2, clip_band, segment_edges_mm, to_mm
from fin_designer.geometry.composite import (
    GradedLayup,
    fin_layup,
    graded_layup_from_calibration,
    layup_from_calibration,
)
from fin_designer.robot import RobotProfile
from fin_designer.optimize.solutions import NamedSolution, Part, load_solutions, save_solutions

CHECKOUT = Path(__file__).resolve().parents[1]
CORE_NS = "{http://schemas.microsoft.com/3dmanufacturing/core/2015/02}"
LOADCELL_SHA256 = sha256_file(CHECKOUT / "data" / "loadcell.csv")
#: a known three-layer law: E_eff = E_s + (E_c - E_s) (t / h)^3
CAL = Calibration(kind="three-layer", params={"E_skin_Pa": 1.0e6, "E_core_Pa": 2.5e9}, total_thickness_m=1.2e-3,
                  layer_pitch_m=30e-6, t_inner_min_m=0.3e-3, t_inner_max_m=1.05e-3, printer="connex350",
                  source=Source(path="data/loadcell.csv", sha256=LOADCELL_SHA256))
ROBOT = RobotProfile()
PITCH, H = 30e-6, 1.2e-3
MATS = {"skin": "TangoBlackPlus", "core": "VeroWhitePlus"}
MODULI = (1.2e9, 1.0e9, 0.6e9, 0.3e9, 0.1e9)


def graded(moduli=MODULI, zetas=None, L=0.13, d=0.04) -> FinDesign:
    zetas = zetas or (0.05,) * len(moduli)
    return FinDesign(0.3, 1.2, L, d, moduli[0], zetas[0], per_segment={"modulus_Pa": moduli, "damping_ratio": zetas})


def e_of_layers(n: int) -> float:
    return 1.0e6 + (2.5e9 - 1.0e6) * (n * PITCH / H) ** 3


# --- the layup ----------------------------------------------------------------------------------

def test_each_segment_gets_the_core_the_uniform_rule_gives_its_modulus():
    lay = graded_layup_from_calibration(graded(), ROBOT, CAL)
    assert isinstance(lay, GradedLayup) and len(lay.steps) == 5
    for step, e in zip(lay.steps, MODULI):
        alone = layup_from_calibration(FinDesign(0.3, 1.2, 0.13, 0.04, e, 0.05), ROBOT, CAL)
        assert step.core_layers == alone.core_layers and step.modulus_achieved_Pa == alone.modulus_achieved_Pa
        assert step.modulus_achieved_Pa == pytest.approx(e_of_layers(step.core_layers), rel=1e-12)
    # by the closed form: the core of 10..34 layers (3-layer skins) whose E is nearest each segment's
    nearest = tuple(min(range(10, 35), key=lambda n: abs(e_of_layers(n) - e)) for e in MODULI)
    assert lay.segment_core_layers == nearest and len(set(nearest)) == 5
    # segment 1's numbers are the layup's own
    assert (lay.core_layers, lay.t_inner_m, lay.modulus_achieved_Pa) == (nearest[0], lay.steps[0].t_inner_m,
                                                                         lay.steps[0].modulus_achieved_Pa)


def test_every_step_is_whole_layers_centred_with_skins_above_the_minimum():
    lay = graded_layup_from_calibration(graded(), ROBOT, CAL)
    for s in lay.steps:
        layers = [s.skin_bottom_m / PITCH, s.core_layers, s.skin_top_m / PITCH]
        assert all(abs(v - round(v)) < 1e-6 for v in layers) and round(sum(layers)) == 40
        assert min(layers[0], layers[2]) >= 3 - 1e-6  # the Connex350's minimum skin
        assert round(layers[0] - layers[2]) == (s.core_layers % 2)  # centred; an odd core's extra layer below
        assert s.total_thickness_m == lay.total_thickness_m


def test_joint_stiffness_is_each_segments_own_closed_form():
    d = graded()
    lay = graded_layup_from_calibration(d, ROBOT, CAL)
    l = d.length_m / 5
    for i, (s, e) in enumerate(zip(lay.steps, MODULI)):
        assert lay.stiffness_target_N_m_rad[i] == pytest.approx(e * d.height_m * H**3 / (12 * l), rel=1e-12)
        assert lay.stiffness_achieved_N_m_rad[i] == pytest.approx(
            e_of_layers(s.core_layers) * d.height_m * H**3 / (12 * l), rel=1e-12)
    assert lay.segment_x_m()[2] == pytest.approx((2 * l, 3 * l))


def test_equal_segments_give_the_uniform_layup_in_every_step():
    lay = graded_layup_from_calibration(graded((0.5e9,) * 5), ROBOT, CAL)
    uni = layup_from_calibration(FinDesign(0.3, 1.2, 0.13, 0.04, 0.5e9, 0.05), ROBOT, CAL)
    assert all(s == uni for s in lay.steps)
    assert lay.stiffness_achieved_N_m_rad == uni.stiffness_achieved_N_m_rad


def test_stated_segment_cores_are_honoured_and_unprintable_ones_refused():
    lay = fin_layup(graded(), ROBOT, CAL, part=Part(segment_core_layers=[30, 30, 24, 20, 16]))
    assert lay.segment_core_layers == (30, 30, 24, 20, 16)
    assert lay.steps[0].modulus_target_Pa == MODULI[0]
    assert lay.steps[0].relative_error == pytest.approx(e_of_layers(30) / MODULI[0] - 1)
    with pytest.raises(GeometryError, match=r"a 36-layer core is not one the printer allows") as exc:
        fin_layup(graded(), ROBOT, CAL, part=Part(segment_core_layers=[36, 30, 24, 20, 16]))  # 2-layer skins
    assert "\n" not in str(exc.value)
    with pytest.raises(GeometryError, match="has 3 entries; the fin has 5 segments"):
        fin_layup(graded(), ROBOT, CAL, part=Part(segment_core_layers=[30, 30, 24]))


# --- the bodies ---------------------------------------------------------------------------------

def _plan_solid(design, radius=0.0, mount=True, part=None):
    lay = fin_layup(design, ROBOT, CAL, part=part)
    outline = layout(Planform(design.length_m, design.height_m, radius), load_mount() if mount else None)
    return lay, outline, build_solid(outline, lay, MATS)


@pytest.mark.parametrize("radius, L, segments", [(0.0, 0.13, 5), (0.01, 0.13, 5), (0.02, 0.06, 7)])
def test_stepped_bodies_tile_the_plate_and_match_the_analytic_stepped_volumes(radius, L, segments):
    moduli = tuple(np.linspace(1.2e9, 0.1e9, segments))
    robot = RobotProfile(n_segments=segments)
    lay = fin_layup(graded(moduli, L=L), robot, CAL)
    outline = layout(Planform(L, 0.04, radius), load_mount())
    solid = build_solid(outline, lay, MATS)
    report = validate_solid(solid)  # closed, analytic volumes, no overlaps, one piece, plate filled
    assert report.union_pieces == 1 and report.max_pair_intersection_mm3 < 1e-6
    edges = segment_edges_mm(outline, segments)
    areas = [band_area_mm2(outline, a, b) for a, b in zip(edges[:-1], edges[1:])]
    assert sum(areas) == pytest.approx(outline.planform.ideal_area_m2() * 1e6, rel=1e-10)
    core = sum(a * s.t_inner_m * 1e3 for a, s in zip(areas, lay.steps))
    skins = sum(a * (H - s.t_inner_m) * 1e3 for a, s in zip(areas, lay.steps))
    vol = solid.volume_by_material_mm3()
    tab = outline.mount.ideal_area_m2() * 1e6 * 1.2
    assert vol["VeroWhitePlus"] == pytest.approx(core + tab, rel=1e-8)
    assert vol["TangoBlackPlus"] == pytest.approx(skins, rel=1e-8)
    layers = sum(b.volume_mm3 for b in solid.bodies if b.name != "mount_tab")
    assert layers == pytest.approx(outline.planform.ideal_area_m2() * 1e6 * 1.2, rel=1e-9)


def test_bands_either_side_of_a_joint_share_their_cut_vertices_bit_for_bit():
    outline = layout(Planform(0.06, 0.04, 0.02, corner_segments=5), None)
    fin = to_mm(outline.fin_polygon_m)
    edges = segment_edges_mm(outline, 7)
    for a, b, c in zip(edges[:-2], edges[1:-1], edges[2:]):
        left, right = clip_band(fin, a, b), clip_band(fin, b, c)
        on_left = {tuple(p) for p in left if p[0] == b}
        on_right = {tuple(p) for p in right if p[0] == b}
        assert len(on_left) == 2 and on_left == on_right


def test_a_graded_layup_whose_steps_differ_in_thickness_is_refused():
    lay = graded_layup_from_calibration(graded(), ROBOT, CAL)
    thick = replace(lay.steps[1], total_layers=41)
    with pytest.raises(GeometryError, match="same total thickness"):
        replace(lay, steps=(lay.steps[0], thick) + lay.steps[2:])


# --- the files ----------------------------------------------------------------------------------

def _allowed_graded(cores=(30, 28, 24, 19, 14)) -> FinDesign:
    """A graded fin whose segment moduli are exactly printable cores (so the printed part is the design)."""
    return graded(tuple(e_of_layers(n) for n in cores))


@pytest.fixture
def root(in_tmp_root):
    save_calibration(in_tmp_root / "calibration" / "calibration.toml", CAL)
    g1 = NamedSolution("G1", _allowed_graded(), {"speed_m_s": 0.04, "efficiency": 0.45, "power_W": 6e-4},
                       part=Part(core_layers=30, segment_core_layers=[30, 28, 24, 19, 14]))
    u1 = NamedSolution("U1", FinDesign(0.37, 1.28, 0.13, 0.042, 0.5e9, 0.05),
                       {"speed_m_s": 0.048, "efficiency": 0.5, "power_W": 7e-4})
    save_solutions(in_tmp_root / "studies" / "paper" / "solutions.toml", [g1, u1])
    return in_tmp_root


def _section_z(verts: np.ndarray, tris: np.ndarray, x: float) -> tuple[float, float]:
    """The z extent of a closed mesh cut by the plane at ``x``: the edges that straddle it,
    interpolated (a measurement of the mesh, independent of how it was built)."""
    zs = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        p, q = verts[tris[:, a]], verts[tris[:, b]]
        cross = (p[:, 0] - x) * (q[:, 0] - x) < 0
        t = (x - p[cross, 0]) / (q[cross, 0] - p[cross, 0])
        zs.append(p[cross, 2] + t * (q[cross, 2] - p[cross, 2]))
    z = np.concatenate(zs)
    return float(z.min()), float(z.max())


def _prusa():
    exe = shutil.which("prusa-slicer")
    if exe is None:
        pytest.skip("prusa-slicer is not installed (Debian: apt-get install prusa-slicer)")
    return exe


def test_prusaslicer_reads_a_graded_fin_as_one_object_with_whole_layer_steps(root, run_cli, tmp_path):
    exe = _prusa()
    code, out, err = run_cli("export", "--solution", "G1", "--no-step", "--json")
    assert code == 0, err
    lay = json.loads(out)["exports"][0]["layup"]
    assert lay["segment_core_layers"] == [30, 28, 24, 19, 14]
    src = root / "exports" / "G1" / "G1.3mf"
    env = {**os.environ, "HOME": str(tmp_path)}
    info = subprocess.run([exe, "--info", str(src)], capture_output=True, text=True, timeout=300, env=env,
                          stdin=subprocess.DEVNULL)
    assert info.returncode == 0, info.stderr
    assert len(re.findall(r"^\[G1\.3mf\]$", info.stdout, flags=re.M)) == 1  # one object
    fields = dict(re.findall(r"^(\w+) = +(\S+)$", info.stdout, flags=re.M))
    assert int(fields["number_of_parts"]) == 4 and fields["manifold"] == "yes"
    back = tmp_path / "roundtrip.3mf"
    rt = subprocess.run([exe, "--export-3mf", "-o", str(back), str(src)], capture_output=True, text=True,
                        timeout=300, env=env, stdin=subprocess.DEVNULL)
    assert rt.returncode == 0 and back.is_file(), rt.stderr
    with zipfile.ZipFile(back) as z:
        model = ET.fromstring(z.read("3D/3dmodel.model"))
        config = ET.fromstring(z.read("Metadata/Slic3r_PE_model.config"))
    objects = model.find(f"{CORE_NS}resources").findall(f"{CORE_NS}object")
    assert len(objects) == 1
    vols = config.find("object").findall("volume")
    names = [{m.get("key"): m.get("value") for m in v.findall("metadata")}["name"] for v in vols]
    assert names == ["skin_bottom (TangoBlackPlus)", "core (VeroWhitePlus)", "skin_top (TangoBlackPlus)",
                     "mount_tab (VeroWhitePlus)"]
    verts = np.array([[float(v.get(k)) for k in "xyz"] for v in objects[0].iter(f"{CORE_NS}vertex")])
    tris = np.array([[int(t.get(k)) for k in ("v1", "v2", "v3")] for t in objects[0].iter(f"{CORE_NS}triangle")])
    item = model.find(f"{CORE_NS}build").find(f"{CORE_NS}item")
    shift = np.array([float(v) for v in item.get("transform", "1 0 0 0 1 0 0 0 1 0 0 0").split()[9:12]])
    verts = verts + shift  # PrusaSlicer may move the object on the bed; undo it
    parts = {n.split()[0]: tris[int(v.get("firstid")):int(v.get("lastid")) + 1] for n, v in zip(names, vols)}
    x_root = verts[np.unique(parts["core"]), 0].min()
    assert verts[np.unique(parts["mount_tab"]), 0].max() == pytest.approx(x_root, abs=1e-4)  # the fin root
    l_mm = 130.0 / 5
    for i, cores in enumerate(lay["segment_core_layers"]):
        x_mid = x_root + (i + 0.5) * l_mm
        bottom = _section_z(verts, parts["skin_bottom"], x_mid)
        core = _section_z(verts, parts["core"], x_mid)
        top = _section_z(verts, parts["skin_top"], x_mid)
        # the three volumes tile the plate at this x, each at its true height
        assert bottom[0] == pytest.approx(0.0, abs=1e-5) and top[1] == pytest.approx(1.2, abs=1e-5)
        assert bottom[1] == pytest.approx(core[0], abs=1e-5) and core[1] == pytest.approx(top[0], abs=1e-5)
        measured = (core[1] - core[0]) / 0.030
        assert measured == pytest.approx(round(measured), abs=1e-3) and round(measured) == cores
        for lo, hi in (bottom, top):
            assert (hi - lo) / 0.030 == pytest.approx(round((hi - lo) / 0.030), abs=1e-3)
            assert round((hi - lo) / 0.030) >= 3
        assert abs(round((bottom[1] - bottom[0]) / 0.03) - round((top[1] - top[0]) / 0.03)) == cores % 2
    # the steps sit at the joints: just either side of joint 1 the core differs by 2 layers
    left = _section_z(verts, parts["core"], x_root + l_mm - 0.01)
    right = _section_z(verts, parts["core"], x_root + l_mm + 0.01)
    assert round((left[1] - left[0]) / 0.03) == 30 and round((right[1] - right[0]) / 0.03) == 28


def test_graded_export_writes_checked_files_a_segment_table_and_a_stepped_preview(root, run_cli):
    from PIL import Image

    from fin_designer.export import preview

    code, out, err = run_cli("export", "--solution", "G1")  # with STEP, and predict on (stored prediction)
    assert code == 0, err
    assert "graded: 5 steps at the segment joints" in out and "cores 30/28/24/19/14 layers" in out
    d = root / "exports" / "G1"
    sheet = json.loads((d / "G1-build.json").read_text())
    lay = sheet["layup"]
    assert lay["graded"] and [s["core_layers"] for s in lay["segments"]] == [30, 28, 24, 19, 14]
    assert sheet["predicted"]["source"].startswith("solutions file")  # the genes are the printed part
    assert sheet["genes"]["si"]["modulus_5_Pa"] == pytest.approx(e_of_layers(14))
    step_vols = sheet["validation"]["step"]["volumes_mm3"]
    area = 130.0 * 40.0
    assert step_vols["core"] == pytest.approx(sum(area / 5 * n * 0.03 for n in (30, 28, 24, 19, 14)), rel=1e-5)
    md = (d / "G1-build.md").read_text()
    rows = [r for r in md.splitlines() if re.match(r"^\| [1-5] \| \d+\.\d\d-\d+\.\d\d \|", r)]
    assert len(rows) == 5
    cells = [c.strip() for c in rows[3].strip("|").split("|")]
    assert cells[1] == "78.00-104.00" and cells[2] == "19" and cells[3] == "0.570"
    assert cells[4] == "0.330 mm = 11 layers" and cells[5] == "0.300 mm = 10 layers"
    k4 = e_of_layers(19) * 0.04 * H**3 / (12 * 0.026) * 1e3
    assert float(cells[10]) == pytest.approx(k4, abs=1e-4)
    with zipfile.ZipFile(d / "G1.3mf") as z:
        assert "14" in z.read("3D/3dmodel.model").decode().split("segment_core_layers")[1][:80]
    # the preview's side section: at each segment's middle, the core's height in pixels
    img = np.asarray(Image.open(io.BytesIO((d / "G1.png").read_bytes())).convert("RGB")).astype(int)
    core_rgb = np.array([int(sheet["materials"]["VeroWhitePlus"]["display_color"][i:i + 2], 16) for i in (1, 3, 5)])
    sec_top, sec_bottom = int(preview.HEIGHT * 0.60) + 70, preview.HEIGHT - preview.MARGIN
    px_per_mm = (sec_bottom - sec_top) / 1.2
    scale = min((preview.WIDTH - 2 * preview.MARGIN) / 142.0, (int(preview.HEIGHT * 0.60) - 2 * preview.MARGIN) / 40.0)
    for i, n in enumerate((30, 28, 24, 19, 14)):
        col = int(preview.MARGIN + (12.0 + (i + 0.5) * 26.0) * scale)
        run = np.all(np.abs(img[sec_top:sec_bottom + 1, col] - core_rgb) <= 8, axis=1).sum()
        assert run == pytest.approx(n * 0.03 * px_per_mm, abs=2.5)


def test_a_bad_segment_core_in_a_batch_writes_nothing(root, run_cli):
    sols = load_solutions(root / "studies" / "paper" / "solutions.toml")
    bad = replace(sols.get("G1"), name="G2", part=Part(segment_core_layers=[30, 28, 24, 19, 37]))
    save_solutions(root / "mine.toml", [sols.get("U1"), bad])
    code, _, err = run_cli("export", "--solutions", str(root / "mine.toml"), "--all", "--no-step")
    assert code != 0 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "G2" in err and "37-layer core" in err
    assert not (root / "exports").exists() or os.listdir(root / "exports") == []


def test_uniform_export_is_unchanged_by_graded_support(root, run_cli):
    """The uniform fin's layup is not a GradedLayup and its build sheet has no segment table."""
    code, out, err = run_cli("export", "--solution", "U1", "--no-step")
    assert code == 0, err
    sheet = json.loads((root / "exports" / "U1" / "U1-build.json").read_text())
    assert "segments" not in sheet["layup"] and "graded" not in sheet["layup"]
    assert list(sheet["genes"]["si"]) == ["amplitude_rad", "frequency_Hz", "length_m", "height_m", "modulus_Pa",
                                          "damping_ratio"]
    assert "Graded layup" not in (root / "exports" / "U1" / "U1-build.md").read_text()


# --- the solutions file -------------------------------------------------------------------------

def test_graded_solutions_round_trip_and_old_files_read_unchanged(tmp_path):
    g = NamedSolution("G1", graded(zetas=(0.05, 0.06, 0.07, 0.08, 0.09)), {"speed_m_s": 0.05},
                      part=Part(core_layers=32, segment_core_layers=[32, 30, 25, 20, 14]))
    save_solutions(tmp_path / "s.toml", [g])
    text = (tmp_path / "s.toml").read_text()
    assert "modulus_5_Pa = 100000000.0" in text and "damping_ratio_2 = 0.06" in text
    back = load_solutions(tmp_path / "s.toml").get("G1")
    assert back == g and back.design.graded
    shipped = load_solutions(CHECKOUT / "studies" / "paper" / "solutions.toml")
    assert shipped.solutions and not any(s.design.graded for s in shipped.solutions)


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("damping_ratio_4 = 0.08\n", ""),
     r"missing column\(s\) damping_ratio_4 of a fin of 5 segments .*; give every segment's value .*or none of them$"),
    (lambda t: t.replace("damping_ratio_5 = 0.09\n", ""),
     r"missing column\(s\) damping_ratio_5 .*did you mean a fin of 4 segments, without modulus_5_Pa\?"),
    (lambda t: t.replace("modulus_3_Pa", "modulus3_Pa"), r"did you mean 'modulus_3_Pa'\?"),
    (lambda t: re.sub(r"segment_core_layers = \[[^]]*\]", "segment_core_layers = [32, 30]", t),
     r"segment_core_layers has 2 entries; the fin has 5 segments"),
    (lambda t: re.sub(r"segment_core_layers = \[[^]]*\]", "segment_core_layers = [31, 30, 25, 20, 14]", t),
     r"core_layers 32 must be segment 1's core"),
    (lambda t: re.sub(r"segment_core_layers = \[[^]]*\]", "segment_core_layers = [32, 30.5, 25, 20, 14]", t),
     r"segment_core_layers"),
])
def test_bad_graded_entries_are_refused_in_one_line(tmp_path, edit, message):
    g = NamedSolution("G1", graded(zetas=(0.05, 0.06, 0.07, 0.08, 0.09)), {"speed_m_s": 0.05},
                      part=Part(core_layers=32, segment_core_layers=[32, 30, 25, 20, 14]))
    save_solutions(tmp_path / "s.toml", [g])
    path = tmp_path / "s.toml"
    path.write_text(edit(path.read_text()))
    with pytest.raises(DataFileError, match=message) as exc:
        load_solutions(path)
    assert "\n" not in str(exc.value)


def test_segment_cores_on_a_uniform_fin_are_refused(tmp_path):
    save_solutions(tmp_path / "s.toml", [NamedSolution("U", FinDesign(0.3, 1.2, 0.13, 0.04, 0.5e9, 0.05),
                                                       part=Part(segment_core_layers=[20, 20]))])
    with pytest.raises(DataFileError, match="segment_core_layers is for a graded fin"):
        load_solutions(tmp_path / "s.toml")


# --- the report card ----------------------------------------------------------------------------

def test_report_card_draws_a_graded_fins_stepped_section(in_tmp_root, run_cli):
    """A graded named fin beside the (uniform) paper front: its card has the stepped layup the
    export would print, and the page draws it without a script error."""
    from fin_designer.calibration import load_calibration
    from tests.test_report import parse

    shipped = load_solutions(in_tmp_root / "studies" / "paper" / "solutions.toml")
    g = NamedSolution("G1", graded((1.0e9, 0.8e9, 0.5e9, 0.3e9, 0.1e9), L=0.13, d=0.04),
                      {"speed_m_s": 0.04, "efficiency": 0.4, "power_W": 6e-4, "front_distance": 0.01})
    mine = in_tmp_root / "mine.toml"
    save_solutions(mine, list(shipped.solutions) + [g], source=shipped.source)
    out = in_tmp_root / "out" / "paper.html"
    code, _, err = run_cli("report", "studies/paper", "--solutions", str(mine), "--out", str(out))
    assert code == 0, err
    page = parse(out.read_text())
    card = page.payload["designs"]["card"]
    cal = load_calibration(in_tmp_root / "calibration" / "calibration.toml")
    want = fin_layup(g.design, ROBOT, cal).segment_core_layers
    i = card["segment_core_layers"].index(list(want))  # the graded fin's row
    assert sum(c is not None for c in card["segment_core_layers"]) == 1
    assert card["segment_length_mm"][i] == pytest.approx(26.0)
    assert card["core_layers"][i] == want[0]
    from fin_designer.report.browser import find_chromium, render

    if find_chromium() is None:
        pytest.skip("no Chromium: the page's drawing of the graded card is not checked")
    shown = render(out, fragment="G1")
    assert shown.console == (), f"the page logged: {shown.console}"
    assert 'data-errors="[]"' in shown.dom
    assert "graded: side section along the fin" in shown.dom


def test_prediction_swims_the_printed_graded_part_segment_by_segment(root, monkeypatch):
    """The prediction calls the simulator with the graded part as printed: each segment's
    calibrated E (the simulator itself is not run here)."""
    import types

    import fin_designer.simulate as simulate
    from fin_designer.export import prepare

    seen = []

    def fake_swim(design, robot):
        seen.append(design)
        return types.SimpleNamespace(speed_m_s=0.03, efficiency=0.3, power_W=5e-4, valid=True)

    monkeypatch.setattr(simulate, "swim", fake_swim)
    sol = NamedSolution("G3", graded((1.0e9, 0.8e9, 0.5e9, 0.3e9, 0.1e9)), {"speed_m_s": 0.04, "efficiency": 0.4,
                                                                            "power_W": 6e-4})
    plan = prepare(sol, calibration=CAL, mount=None, predict=True)
    printed = seen[0]
    assert printed.graded and printed.segment_moduli_Pa == tuple(s.modulus_achieved_Pa for s in plan.layup.steps)
    assert printed.segment_damping_ratios == sol.design.segment_damping_ratios  # no ring-down data: as designed
    assert plan.predicted["printed_part"] and plan.predicted["speed_m_s"] == 0.03
    assert plan.predicted["as_designed"]["segment_moduli_Pa"] == list(sol.design.segment_moduli_Pa)
