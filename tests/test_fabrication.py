"""Facts docs/fabrication.md states as [measured], and the K_s link between simulator and build sheet."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fin_designer.design import GENE_LOWER, GENE_UPPER, FinDesign
from fin_designer.geometry.composite import make_layup, segment_stiffness
from fin_designer.robot import RobotProfile


def _strict_read(path, strict=True):
    """(model, number of warnings) from lib3mf, or raise lib3mf's exception."""
    import lib3mf

    from fin_designer.export.threemf import _locale_kept

    model = lib3mf.get_wrapper().CreateModel()
    reader = model.QueryReader("3mf")
    reader.SetStrictModeActive(strict)
    with _locale_kept():  # lib3mf leaves the C locale behind; later tests read UTF-8 text
        reader.ReadFromFile(str(path))
    return model, reader.GetWarningCount()


def test_joint_stiffness_closed_form():
    # E = 1 GPa, d = 4 cm, h = 1.2 mm, L = 10 cm, N = 5: l = 2 cm,
    # K_s = 1e9 * 0.04 * 1.728e-9 / (12 * 0.02) = 0.288 N m/rad
    np.testing.assert_allclose(segment_stiffness(1e9, 0.04, 1.2e-3, 0.10, 5), [0.288] * 5, rtol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=6, max_size=6), st.integers(1, 8), st.floats(0.5e-3, 2e-3))
def test_simulator_and_build_sheet_use_the_same_joint_stiffness(u, n_segments, thickness_m):
    from fin_designer.simulate import dynamics as dy
    from fin_designer.simulate.params import design_params, robot_vector

    genes = GENE_LOWER + np.array(u) * (GENE_UPPER - GENE_LOWER)
    design = FinDesign.from_genes(genes)
    robot = RobotProfile(n_segments=n_segments, fin_thickness_m=thickness_m)
    simulated = design_params(genes, robot_vector(robot))[dy.I_K]
    layup = make_layup(design, robot, t_inner_m=thickness_m / 2, core_layers=2,
                       modulus_achieved_Pa=design.modulus_Pa, layer_pitch_m=thickness_m / 4, min_skin_layers=1)
    assert len(layup.stiffness_target_N_m_rad) == n_segments
    np.testing.assert_allclose(layup.stiffness_target_N_m_rad, simulated, rtol=1e-14)


def test_cadquery_3mf_is_rejected_by_lib3mf_so_lib3mf_writes_ours(tmp_path):
    lib3mf = pytest.importorskip("lib3mf", reason="lib3mf is needed to read 3MF")
    cq = pytest.importorskip("cadquery", reason="cadquery is needed for this comparison")
    path = tmp_path / "cq.3mf"
    cq.exporters.export(cq.Workplane().box(2.0, 2.0, 1.0), str(path))
    model_xml = zipfile.ZipFile(path).read("3D/3dmodel.model").decode()
    assert 'id="0"' in model_xml  # 3MF resource ids must be positive
    for strict in (True, False):
        with pytest.raises(lib3mf.ELib3MFException):
            _strict_read(path, strict)


def test_lib3mf_strict_reading_does_not_check_topology(tmp_path):
    lib3mf = pytest.importorskip("lib3mf", reason="lib3mf is needed to read 3MF")
    import trimesh

    box = trimesh.creation.box((2.0, 2.0, 1.0))
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    mesh = model.AddMeshObject()
    verts = []
    for v in box.vertices + 2.0:
        p = lib3mf.Position()
        p.Coordinates[0], p.Coordinates[1], p.Coordinates[2] = (float(x) for x in v)
        verts.append(p)
    tris = []
    for f in box.faces[:-2]:  # one face of the box left out: an open mesh
        t = lib3mf.Triangle()
        t.Indices[0], t.Indices[1], t.Indices[2] = (int(i) for i in f)
        tris.append(t)
    mesh.SetGeometry(verts, tris)
    model.AddBuildItem(mesh, wrapper.GetIdentityTransform())
    path = tmp_path / "open.3mf"
    from fin_designer.export.threemf import _locale_kept

    with _locale_kept():
        model.QueryWriter("3mf").WriteToFile(str(path))

    back, n_warnings = _strict_read(path)
    assert n_warnings == 0  # strict mode is satisfied...
    meshes = back.GetMeshObjects()
    assert meshes.MoveNext()
    assert not meshes.GetCurrentMeshObject().IsManifoldAndOriented()  # ...so threemf.py checks this itself
