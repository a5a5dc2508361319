"""Issue 27 part 3: a planform fin printed. The outline is straight-edged through each segment's
height at its centre station, symmetric about the mid-line (docs/export.md "Planform outline");
the three layers (and a graded fin's stepped core) are that outline extruded. Nothing here runs the
simulator (``predict=False``)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
import trimesh

from fin_designer.calibration import save_calibration
from fin_designer.design import FinDesign
from fin_designer.errors import InputError
from fin_designer.export import export_solution
from fin_designer.export.threemf import read_3mf_strict
from fin_designer.geometry import Planform, layout, load_mount
from fin_designer.geometry.meshcheck import mesh_facts
from fin_designer.geometry.outline import polygon_area
from fin_designer.optimize.solutions import NamedSolution

from tests.test_graded_export import CAL, e_of_layers

CORE_NS = "{http://schemas.microsoft.com/3dmanufacturing/core/2015/02}"
L, N = 0.12, 5
TAPER = (0.03, 0.035, 0.04, 0.045, 0.05)  # root 3 cm, tip 5 cm, straight between
CORES = (30, 28, 24, 19, 14)


def taper(graded=False) -> FinDesign:
    per = {"height_m": TAPER}
    if graded:
        per |= {"modulus_Pa": tuple(e_of_layers(n) for n in CORES), "damping_ratio": (0.05,) * N}
    return FinDesign(0.3, 1.5, L, TAPER[0], e_of_layers(CORES[0] if graded else 24), 0.05, per_segment=per)


@pytest.fixture
def root(in_tmp_root):
    save_calibration(in_tmp_root / "calibration" / "calibration.toml", CAL)
    return in_tmp_root


def test_outline_passes_through_each_segments_height_at_its_centre_symmetric_about_the_mid_line():
    pl = Planform.of_heights(L, TAPER)
    poly = layout(pl, load_mount()).fin_polygon_m
    mid = None
    for i, d in enumerate(TAPER):
        x = poly[:, 0].min() + (i + 0.5) * L / N
        ys = [np.interp(x, *edge) for edge in _edges(poly)]
        assert max(ys) - min(ys) == pytest.approx(d, abs=1e-12)
        mid = (max(ys) + min(ys)) / 2 if mid is None else mid
        assert (max(ys) + min(ys)) / 2 == pytest.approx(mid, abs=1e-12)
    # a linear taper: the outline's area is the strip model's sum of l d_i exactly
    assert pl.ideal_area_m2() == pytest.approx(sum(TAPER) * L / N, rel=1e-12)
    assert polygon_area(poly) == pytest.approx(pl.ideal_area_m2(), rel=1e-12)
    assert pl.height_m == pytest.approx(TAPER[-1] + (TAPER[-1] - TAPER[-2]) / 2)  # the tip end, the widest
    assert Planform.of_heights(L, (0.04,) * N) == Planform(L, 0.04)  # equal heights: the rectangle


def _edges(poly):
    """The bottom and top edges of an outline symmetric about its mid-line, as (x, y) sorted by x."""
    mid = poly[:, 1].mean()
    out = []
    for side in (poly[:, 1] < mid, poly[:, 1] > mid):
        p = poly[side]
        order = np.argsort(p[:, 0])
        out.append((p[order, 0], p[order, 1]))
    return out


def test_a_planform_that_would_reach_zero_span_or_wants_round_corners_is_refused_in_one_line():
    with pytest.raises(InputError, match="span reaches"):
        Planform.of_heights(L, (0.01, 0.05))
    with pytest.raises(InputError, match="--corner-radius 0"):
        Planform.of_heights(L, TAPER, corner_radius_m=0.002)


def _read_volumes(path):
    """The one object's vertices and each volume's triangles, read from the 3MF's XML directly."""
    with zipfile.ZipFile(path) as z:
        model = ET.fromstring(z.read("3D/3dmodel.model"))
        config = ET.fromstring(z.read("Metadata/Slic3r_PE_model.config"))
    objects = model.find(f"{CORE_NS}resources").findall(f"{CORE_NS}object")
    verts = np.array([[float(v.get(k)) for k in "xyz"] for v in objects[0].iter(f"{CORE_NS}vertex")])
    tris = np.array([[int(t.get(k)) for k in ("v1", "v2", "v3")] for t in objects[0].iter(f"{CORE_NS}triangle")])
    item = model.find(f"{CORE_NS}build").find(f"{CORE_NS}item")
    verts = verts + np.array([float(v) for v in item.get("transform", "1 0 0 0 1 0 0 0 1 0 0 0").split()[9:12]])
    vols = {}
    for v in config.find("object").findall("volume"):
        name = {m.get("key"): m.get("value") for m in v.findall("metadata")}["name"].split()[0]
        vols[name] = tris[int(v.get("firstid")):int(v.get("lastid")) + 1]
    return len(objects), verts, vols


def _section(verts, tris, x, axis):
    """The extent along ``axis`` of a closed mesh cut by the plane at ``x`` (edges straddling it)."""
    vals = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        p, q = verts[tris[:, a]], verts[tris[:, b]]
        cross = (p[:, 0] - x) * (q[:, 0] - x) < 0
        t = (x - p[cross, 0]) / (q[cross, 0] - p[cross, 0])
        vals.append(p[cross, axis] + t * (q[cross, axis] - p[cross, axis]))
    v = np.concatenate(vals)
    return float(v.min()), float(v.max())


@pytest.mark.parametrize("graded", [False, True], ids=["taper", "graded-taper"])
def test_a_taper_exports_one_object_whose_volumes_have_the_true_spans_and_volumes(root, graded, tmp_path):
    rep = export_solution(NamedSolution("T1", taper(graded)), root / "exports", predict=False, step=not graded)
    d = rep.directory
    n_objects, verts, vols = _read_volumes(d / "T1.3mf")
    assert n_objects == 1 and list(vols) == ["skin_bottom", "core", "skin_top", "mount_tab"]
    strict = read_3mf_strict(d / "T1.3mf")  # lib3mf, strict
    assert set(strict.volumes) == set(vols)
    x_root = verts[np.unique(vols["mount_tab"]), 0].max()
    l_mm = L * 1e3 / N
    steps = rep.layup.segment_layups()
    for name, k in (("skin_bottom", 0), ("core", 1), ("skin_top", 2)):
        tris = vols[name]
        for i, h in enumerate(TAPER):
            x = x_root + (i + 0.5) * l_mm + 1e-4  # just past the station's vertices, where edges straddle
            lo, hi = _section(verts, tris, x, 1)
            assert hi - lo == pytest.approx(h * 1e3, abs=1e-4)  # the segment's height at its station
            z = [v * 1e3 for v in steps[i].z_levels_m()]
            assert _section(verts, tris, x, 2) == pytest.approx((z[k], z[k + 1]), abs=1e-5)
        # watertight, and its volume is the outline's area times its thickness, segment by segment
        mesh = trimesh.Trimesh(verts, tris, process=True)
        facts = mesh_facts(np.asarray(mesh.vertices), np.asarray(mesh.faces))
        assert facts.closed and facts.shells == 1
        band = [l_mm * (h * 1e3) for h in TAPER]  # linear span: each band's area is l d_i exactly
        want = sum(a * (s.z_levels_m()[k + 1] - s.z_levels_m()[k]) * 1e3 for a, s in zip(band, steps))
        assert abs(mesh.volume) == pytest.approx(want, rel=1e-6)
    if graded:  # the core steps at the joints: 30 layers left of joint 1, 28 right of it
        lo, hi = _section(verts, vols["core"], x_root + l_mm - 0.01, 2)
        lo2, hi2 = _section(verts, vols["core"], x_root + l_mm + 0.01, 2)
        assert (round((hi - lo) / 0.03), round((hi2 - lo2) / 0.03)) == (30, 28)
    else:  # the STEP's solids have the same volumes
        from fin_designer.geometry.brep import read_step_volumes_mm3

        solid_vols = sorted(read_step_volumes_mm3(d / "T1.step"))
        assert solid_vols == pytest.approx(sorted(rep.checks["step"]["volumes_mm3"].values()), rel=1e-6)
        assert sum(solid_vols) == pytest.approx(sum(b.expected_volume_mm3 for b in _bodies(rep)), rel=1e-4)
    import json

    sheet = json.loads((d / "T1-build.json").read_text())
    assert sheet["geometry"]["segment_heights_mm"] == pytest.approx([h * 1e3 for h in TAPER])
    assert "segment heights 30.00/35.00/40.00/45.00/50.00 mm" in (d / "T1-build.md").read_text()


def _bodies(rep):
    from fin_designer.export import prepare

    return prepare(NamedSolution("T1", taper()), predict=False).solid.bodies


def test_prusaslicer_reads_a_taper_as_one_object_with_its_volumes(root, tmp_path):
    exe = shutil.which("prusa-slicer")
    if exe is None:
        pytest.skip("prusa-slicer is not installed (Debian: apt-get install prusa-slicer)")
    rep = export_solution(NamedSolution("T1", taper(True)), root / "exports", predict=False, step=False)
    env = {**os.environ, "HOME": str(tmp_path)}  # PrusaSlicer writes its settings under HOME
    info = subprocess.run([exe, "--info", str(rep.directory / "T1.3mf")], capture_output=True, text=True,
                          timeout=300, env=env, stdin=subprocess.DEVNULL)
    assert info.returncode == 0, info.stderr
    assert len(re.findall(r"^\[T1\.3mf\]$", info.stdout, flags=re.M)) == 1  # one object
    fields = dict(re.findall(r"^(\w+) = +(\S+)$", info.stdout, flags=re.M))
    assert int(fields["number_of_parts"]) == 4 and fields["manifold"] == "yes"
    widest = (TAPER[-1] + (TAPER[-1] - TAPER[-2]) / 2) * 1e3
    assert float(fields["size_y"]) == pytest.approx(widest, abs=1e-3)


def test_the_report_card_draws_a_planform_to_scale_and_a_rectangle_as_before():
    from fin_designer.report.cards import card_columns
    from fin_designer.robot import RobotProfile

    rows = [taper().as_dict(), FinDesign(0.3, 1.5, L, 0.04, e_of_layers(24), 0.05).as_dict()]
    genes = {k: np.array([r.get(k, np.nan) for r in rows]) for k in rows[0]}
    cols = card_columns(genes, RobotProfile(), None, None, load_mount())
    xs, ys = (np.array(v) for v in cols["fin_outline_mm"][0])
    assert np.ptp(xs) == pytest.approx(L * 1e3) and np.ptp(ys) == pytest.approx(Planform.of_heights(L, TAPER).height_m * 1e3)
    assert cols["fin_outline_mm"][1] is None and cols["fin_y0_mm"][1] == 0.0


def test_a_taper_studys_named_fin_exports_from_its_solutions_file_and_its_card_draws(in_tmp_root, run_cli):
    """End to end: a tiny taper study, select, `export --solution`, and the report's cards."""
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.select import select_solutions
    from fin_designer.report.browser import find_chromium, render

    study = in_tmp_root / "studies" / "mytaper"
    run_study(study, generations=2, population=8, replicates=1, seed=7, progress=False, workers=1,
              planform="taper")
    _, sols, _ = select_solutions(study, count=1, min_speed_m_s=None, robust=False, record_as=None)
    code, out, err = run_cli("export", "--solutions", sols, "--all", "--no-step", "--json")
    assert code == 0, err
    code, out, err = run_cli("front", study)
    assert code == 0, err
    code, out, err = run_cli("report", study)
    assert code == 0, err
    if find_chromium() is not None:
        shown = render(study / "report.html")
        assert shown.console == () and 'data-errors="[]"' in shown.dom
        assert "fin planform (skin/core/skin)" in shown.dom  # the card drew the outline, not L x d


def test_export_takes_a_planform_from_the_command_line_and_refuses_a_wrong_segment_count(in_tmp_root, run_cli):
    """`export --segment-height` prints a planform from its genes (e.g. a front.csv row): the sheet
    carries the heights and predicts the same swim as `simulate --segment-height`; a list for
    another robot's segment count is one error line and writes nothing."""
    import json

    from fin_designer.simulate import swim

    heights_cm = "3,3.5,4,4.5,5"
    genes = ["--length", "15", "--modulus", "0.4", "--amplitude", "0.2", "--frequency", "2", "--damping", "0.1"]
    code, out, err = run_cli("export", *genes, "--segment-height", heights_cm, "--name", "P1", "--no-step",
                             "--out", "exp")
    assert code == 0, err
    sheet = json.loads((in_tmp_root / "exp" / "P1" / "P1-build.json").read_text())
    assert sheet["geometry"]["segment_heights_mm"] == pytest.approx([30, 35, 40, 45, 50])
    lay = sheet["layup"]  # the printed part: its core's achieved modulus and calibrated damping, these heights
    design = FinDesign(0.2, 2.0, 0.15, 0.03, lay["modulus_achieved_Pa"], lay["damping_ratio"],
                       per_segment={"height_m": (0.03, 0.035, 0.04, 0.045, 0.05)})
    assert sheet["predicted"]["speed_m_s"] == pytest.approx(swim(design).speed_m_s, rel=1e-9)
    code, out, err = run_cli("export", *genes, "--segment-height", "3,4,5", "--name", "P2", "--no-step", "--out", "exp")
    assert code == 1 and not (in_tmp_root / "exp" / "P2").exists()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "3 segments" in lines[0] and "the robot has 5" in lines[0]
    code, out, err = run_cli("export", *genes, "--height", "4", "--segment-height", heights_cm, "--name", "P3",
                             "--no-step", "--out", "exp")
    assert code == 1 and "disagree" in err and not (in_tmp_root / "exp" / "P3").exists()
