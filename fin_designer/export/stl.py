"""One binary STL per material, all in the fin's frame (mm, coordinates >= 0): what Objet Studio takes.

Objet Studio reads STL only and assigns one material per inserted file, so each material's
bodies are merged (manifold3d union: the core and the mount tab touch and fuse into one solid;
the two skins stay two shells of one file). Insert the files together "as an assembly" so they
keep the shared frame; STL carries no unit, answer "mm" in the insert dialog.

The binary STL layout (80-byte header, uint32 triangle count, then per triangle a float32 normal,
three float32 vertices and a uint16 attribute) is written and read here with numpy: no mesh
library is imported for it, and the re-read measures the file's own triangles
(:mod:`fin_designer.geometry.meshcheck`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fin_designer.errors import GeometryError
from fin_designer.fileio import atomic_write_bytes
from fin_designer.geometry.bodies import FinSolid
from fin_designer.geometry.meshcheck import MeshFacts, mesh_facts

_RECORD = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])


def stl_bytes(vertices: np.ndarray, faces: np.ndarray, header: str = "") -> bytes:
    """Binary STL of a triangle mesh (unit normals from the winding)."""
    tri = vertices[faces]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    records = np.zeros(len(faces), dtype=_RECORD)
    records["normal"] = normals
    records["vertices"] = tri
    head = header.encode("ascii", "replace")[:80].ljust(80, b" ")
    return head + np.uint32(len(faces)).tobytes() + records.tobytes()


def write_stl(path: str | Path, solid: FinSolid, material: str) -> Path:
    """Write one material's binary STL atomically (the union of its bodies, mm, outward-oriented);
    returns the path."""
    mesh = solid.material_solid(material).to_mesh64()
    vertices, faces = np.asarray(mesh.vert_properties[:, :3], float), np.asarray(mesh.tri_verts, np.int64)
    return atomic_write_bytes(path, stl_bytes(vertices, faces, f"fin-designer {material} mm"))


def write_export(path: str | Path, plan, material: str) -> Path:
    """The export's STL of ``material`` (:data:`fin_designer.export.formats.FORMATS`)."""
    return write_stl(path, plan.solid, material)


def read_stl(path: str | Path) -> MeshFacts:
    """Re-read a binary STL (welding its per-triangle vertices) and measure it (mm, mm^3);
    GeometryError if the file is truncated or the mesh is open or inconsistently wound."""
    data = Path(path).read_bytes()
    if len(data) < 84:
        raise GeometryError(f"{path} is too short for a binary STL")
    count = int(np.frombuffer(data, "<u4", 1, 80)[0])
    if len(data) != 84 + count * _RECORD.itemsize:
        raise GeometryError(f"{path}: {len(data)} bytes do not hold the {count} triangles its header announces")
    tri = np.frombuffer(data, _RECORD, count, 84)["vertices"].astype(float)
    facts = mesh_facts(tri.reshape(-1, 3), np.arange(3 * count).reshape(-1, 3))
    if not facts.closed:
        raise GeometryError(f"{path} re-read as an open or inconsistently wound mesh")
    return facts


def check_export(path: Path, plan, material: str) -> dict:
    """Re-read one material's STL and match its bounds and volume to that material's bodies."""
    check = read_stl(path)
    want_vol = plan.solid.volume_by_material_mm3()[material]
    want = plan.solid.bounds_mm(material).tolist()
    if not np.allclose(check.bounds, want, atol=1e-4) or abs(check.volume - want_vol) > 1e-5 * want_vol:
        raise GeometryError(f"{path}: re-read bounds {check.bounds} / volume {check.volume:.4f} mm^3 do not "
                            f"match {want} / {want_vol:.4f} mm^3")
    return {"bounds_mm": check.bounds, "volume_mm3": check.volume, "shells": check.shells}
