"""STEP (AP214) of the fin assembly with names, materials and colours, through CadQuery.

CadQuery is imported only when this format is used (it takes seconds to load), trimesh-style.
The STEP carries the B-rep with true arcs (rounded corners, round bolt holes), so its volumes
are checked against the smooth closed-form volumes, not against the faceted mesh.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from fin_designer.errors import ExportError, GeometryError
from fin_designer.fileio import atomic_write_bytes

#: Relative volume tolerance of the STEP re-read (OCCT integrates B-rep volumes numerically).
STEP_VOLUME_RTOL = 1e-5


def write_export(path: str | Path, plan, material: None = None) -> Path:
    """Write the coloured assembly of ``plan`` (an ExportPlan) as STEP atomically; returns the path.
    Each part is named ``<part>-<material>`` and carries the material's name (see
    :func:`fin_designer.geometry.brep.build_assembly`)."""
    from fin_designer.geometry import brep

    name = plan.solution.name
    densities = {m: mat.density_kg_m3 for m, mat in plan.materials.items()}
    assy = brep.build_assembly(plan.outline, plan.layup, plan.roles, plan.colors, densities, name=name)
    try:  # OCCT writes to a path: a private one first, then the file atomically
        with tempfile.TemporaryDirectory() as tmp:
            brep.save_step(assy, Path(tmp) / "fin.step")
            data = (Path(tmp) / "fin.step").read_bytes()
    except Exception as exc:  # OCCT raises bare RuntimeErrors/StdFail
        raise ExportError(f"cadquery could not write the STEP for {name}: {exc}") from None
    return atomic_write_bytes(path, data)


def check_export(path: str | Path, plan, material: None = None) -> dict:
    """Re-read with cadquery's importStep; match every solid's volume to a closed-form one of
    ``plan``'s outline and layup. Returns {"volumes_mm3": part name -> volume read back, mm^3};
    raises GeometryError on a mismatch."""
    from fin_designer.geometry import brep

    got = sorted(brep.read_step_volumes_mm3(path))
    want = brep.expected_volumes_mm3(plan.outline, plan.layup)
    if len(got) != len(want):
        raise GeometryError(f"{path} holds {len(got)} solids, expected {len(want)}")
    out = {}
    for (part, expected), vol in zip(sorted(want.items(), key=lambda kv: kv[1]), got):
        if abs(vol - expected) > STEP_VOLUME_RTOL * expected:
            raise GeometryError(f"{path}: solid of {vol:.6f} mm^3 does not match {part} ({expected:.6f} mm^3)")
        out[part] = vol
    return {"volumes_mm3": out}
