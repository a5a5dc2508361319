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
from fin_designer.geometry.composite import Layup
from fin_designer.geometry.outline import FinOutline

#: Relative volume tolerance of the STEP re-read (OCCT integrates B-rep volumes numerically).
STEP_VOLUME_RTOL = 1e-5


def write_step(path: str | Path, outline: FinOutline, layup: Layup, materials: dict[str, str],
               colors: dict[str, str], densities_kg_m3: dict[str, float], name: str) -> Path:
    """Write the coloured assembly as STEP atomically; returns the path.

    materials : role -> material name; each part is named ``<part>-<material>`` and carries the
    material's name (see :func:`fin_designer.geometry.brep.build_assembly`)."""
    from fin_designer.geometry import brep

    assy = brep.build_assembly(outline, layup, materials, colors, densities_kg_m3, name=name)
    try:  # OCCT writes to a path: a private one first, then the file atomically
        with tempfile.TemporaryDirectory() as tmp:
            brep.save_step(assy, Path(tmp) / "fin.step")
            data = (Path(tmp) / "fin.step").read_bytes()
    except Exception as exc:  # OCCT raises bare RuntimeErrors/StdFail
        raise ExportError(f"cadquery could not write the STEP for {name}: {exc}") from None
    return atomic_write_bytes(path, data)


def write_export(path: str | Path, plan, material: None = None) -> Path:
    """The export's STEP of ``plan`` (:data:`fin_designer.export.formats.FORMATS`)."""
    densities = {m: mat.density_kg_m3 for m, mat in plan.materials.items()}
    return write_step(path, plan.outline, plan.layup, plan.roles, plan.colors, densities, plan.solution.name)


def check_step(path: str | Path, outline: FinOutline, layup: Layup) -> dict[str, float]:
    """Re-read with cadquery's importStep; match every solid's volume to a closed-form one.

    Returns part name -> volume read back, mm^3. Raises GeometryError on a mismatch.
    """
    from fin_designer.geometry import brep

    got = sorted(brep.read_step_volumes_mm3(path))
    want = brep.expected_volumes_mm3(outline, layup)
    if len(got) != len(want):
        raise GeometryError(f"{path} holds {len(got)} solids, expected {len(want)}")
    out = {}
    for (part, expected), vol in zip(sorted(want.items(), key=lambda kv: kv[1]), got):
        if abs(vol - expected) > STEP_VOLUME_RTOL * expected:
            raise GeometryError(f"{path}: solid of {vol:.6f} mm^3 does not match {part} ({expected:.6f} mm^3)")
        out[part] = vol
    return out


def check_export(path: Path, plan, material: None = None) -> dict:
    """{"volumes_mm3": :func:`check_step`} of the export's STEP."""
    return {"volumes_mm3": check_step(path, plan.outline, plan.layup)}
