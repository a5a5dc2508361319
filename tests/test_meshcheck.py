"""The numpy mesh checks and the numpy STL reader/writer, against closed forms and broken meshes."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import trimesh

from fin_designer.errors import GeometryError
from fin_designer.export.stl import read_stl, stl_bytes
from fin_designer.geometry.meshcheck import mesh_facts


def box(x0=0.0, size=(2.0, 3.0, 4.0)):
    m = trimesh.creation.box(extents=size)
    m.apply_translation(np.array(size) / 2 + [x0, 0, 0])
    return np.asarray(m.vertices), np.asarray(m.faces)


def test_closed_box_volume_bounds_and_shells():
    v, f = box()
    facts = mesh_facts(v, f)
    assert facts.closed and facts.shells == 1 and facts.triangles == 12
    assert facts.volume == pytest.approx(24.0, rel=1e-12)
    assert facts.bounds == [[0, 0, 0], [2, 3, 4]]
    v2, f2 = box(x0=10.0)
    two = mesh_facts(np.vstack([v, v2]), np.vstack([f, f2 + len(v)]))
    assert two.closed and two.shells == 2 and two.volume == pytest.approx(48.0)


def test_open_flipped_and_inverted_meshes_are_caught():
    v, f = box()
    assert not mesh_facts(v, f[1:]).closed  # a hole
    flipped = f.copy()
    flipped[0] = flipped[0][::-1]
    assert not mesh_facts(v, flipped).closed  # one triangle wound the wrong way
    assert mesh_facts(v, f[:, ::-1]).volume == pytest.approx(-24.0)  # all inverted: negative volume


def test_stl_round_trip_against_trimesh(tmp_path):
    v, f = box()
    path = tmp_path / "b.stl"
    path.write_bytes(stl_bytes(v, f, "test"))
    theirs = trimesh.load(path)  # an independent reader of our writer
    assert theirs.is_watertight and theirs.volume == pytest.approx(24.0, rel=1e-6)
    ours = read_stl(path)
    assert ours.shells == 1 and ours.volume == pytest.approx(24.0, rel=1e-6)
    path.write_bytes(path.read_bytes()[:-10])
    with pytest.raises(GeometryError, match="do not hold the 12 triangles"):
        read_stl(path)
    path.write_bytes(stl_bytes(v, f[1:]))
    with pytest.raises(GeometryError, match="open or inconsistently wound"):
        read_stl(path)


def test_export_without_step_imports_no_heavy_library(in_tmp_root):
    # issue 12: the --no-step export must not pay for trimesh, scipy, matplotlib or cadquery
    code = (
        "import sys\n"
        "from fin_designer.cli import main\n"
        "rc = main(['export', '--length', '8', '--height', '2.5', '--modulus', '0.3', '--no-step', '--out', 'o'])\n"
        "heavy = sorted(m for m in ('trimesh', 'scipy', 'matplotlib', 'cadquery') if m in sys.modules)\n"
        "print(rc, heavy)\n"
    )
    import os
    from pathlib import Path

    import fin_designer

    env = {**os.environ, "PYTHONPATH": str(Path(fin_designer.__file__).resolve().parents[1])}  # this checkout
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=in_tmp_root,
                         env=env)
    assert out.stdout.strip().splitlines()[-1] == "0 []", out.stdout + out.stderr
