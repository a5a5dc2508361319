"""3MF writer and strict re-reader, with lib3mf (the 3MF Consortium's library).

Layout (docs/fabrication.md, the one lib3mf's strict reader accepts): one ``basematerials``
group with a base per material (name + display colour), one mesh object per body carrying an
object-level pid/pindex, one components object grouping the bodies (no pid: a components object
carries none), one build item, unit millimetre, and model metadata under a fin-designer
namespace. trimesh and cadquery 3MF exports are not used: their files fail lib3mf strict mode.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import lib3mf
import numpy as np

from fin_designer.errors import ExportError, GeometryError
from fin_designer.fileio import atomic_write_bytes
from fin_designer.geometry.bodies import FinSolid

NAMESPACE = "https://github.com/fin-designer/fin-designer/3mf/2024"
_TITLE_KEYS = ("Title", "Designer", "Description", "Application")  # 3MF core's well-known names


def _rgb(hex_rgb: str) -> lib3mf.Color:
    h = hex_rgb.lstrip("#")
    c = lib3mf.Color()
    c.Red, c.Green, c.Blue, c.Alpha = int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16), 255
    return c


def _positions(vertices: np.ndarray) -> list:
    out = []
    for v in vertices:
        p = lib3mf.Position()
        p.Coordinates[0], p.Coordinates[1], p.Coordinates[2] = float(v[0]), float(v[1]), float(v[2])
        out.append(p)
    return out


def _triangles(faces: np.ndarray) -> list:
    out = []
    for f in faces:
        t = lib3mf.Triangle()
        t.Indices[0], t.Indices[1], t.Indices[2] = int(f[0]), int(f[1]), int(f[2])
        out.append(t)
    return out


def model_bytes(solid: FinSolid, colors: dict[str, str], name: str, metadata: dict[str, str]) -> bytes:
    """The 3MF package as bytes.

    colors : material name -> "#RRGGBB"; metadata : key -> text (well-known 3MF names such as
    Title go unqualified, everything else under :data:`NAMESPACE`).
    """
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    model.SetUnit(lib3mf.ModelUnit.MilliMeter)
    group = model.AddBaseMaterialGroup()
    pindex = {m: group.AddMaterial(m, _rgb(colors[m])) for m in solid.materials()}
    components = model.AddComponentsObject()
    components.SetName(name)
    identity = wrapper.GetIdentityTransform()
    for body in solid.bodies:
        vertices, faces = body.mesh_mm()
        mesh = model.AddMeshObject()
        mesh.SetName(f"{name}-{body.name}")
        mesh.SetGeometry(_positions(vertices), _triangles(faces))
        mesh.SetObjectLevelProperty(group.GetUniqueResourceID(), pindex[body.material])
        components.AddComponent(mesh, identity)
    model.AddBuildItem(components, identity)
    meta = model.GetMetaDataGroup()
    for key, value in metadata.items():
        ns = "" if key in _TITLE_KEYS else NAMESPACE
        meta.AddMetaData(ns, key, str(value), "string", False)
    writer = model.QueryWriter("3mf")
    return bytes(writer.WriteToBuffer())


def write_3mf(path: str | Path, solid: FinSolid, colors: dict[str, str], name: str,
              metadata: dict[str, str]) -> Path:
    """Write the fin's 3MF atomically; returns the path."""
    try:
        data = model_bytes(solid, colors, name, metadata)
    except lib3mf.ELib3MFException as exc:
        raise ExportError(f"lib3mf could not write the 3MF for {name}: {exc}") from None
    return atomic_write_bytes(path, data)


@dataclass(frozen=True)
class ThreeMFCheck:
    """What a strict lib3mf re-read found (volumes in mm^3 from the triangles read back)."""

    unit: str
    warnings: tuple[str, ...]
    materials: dict[str, str]
    objects: dict[str, dict]
    components: int
    build_items: int
    metadata: dict[str, str]


def _mesh_volume_mm3(mesh) -> float:
    verts = np.array([list(p.Coordinates) for p in mesh.GetVertices()], dtype=float)
    tris = np.array([list(t.Indices) for t in mesh.GetTriangleIndices()], dtype=np.int64)
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def read_3mf_strict(path: str | Path) -> ThreeMFCheck:
    """Re-read a 3MF with lib3mf in strict mode; raise GeometryError on any warning or bad mesh."""
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    reader = model.QueryReader("3mf")
    reader.SetStrictModeActive(True)
    try:
        reader.ReadFromFile(str(path))
    except lib3mf.ELib3MFException as exc:
        raise GeometryError(f"lib3mf strict reader rejected {path}: {exc}") from None
    warnings = tuple(reader.GetWarning(i)[0] for i in range(reader.GetWarningCount()))
    if warnings:
        raise GeometryError(f"lib3mf strict reader warned about {path}: {warnings[0]}")
    materials = {}
    groups = model.GetBaseMaterialGroups()
    while groups.MoveNext():
        g = groups.GetCurrentBaseMaterialGroup()
        for pid in g.GetAllPropertyIDs():
            c = g.GetDisplayColor(pid)
            materials[g.GetName(pid)] = f"#{c.Red:02X}{c.Green:02X}{c.Blue:02X}"
    objects = {}
    meshes = model.GetMeshObjects()
    while meshes.MoveNext():
        mesh = meshes.GetCurrentMeshObject()
        if not mesh.IsManifoldAndOriented():
            raise GeometryError(f"3MF object {mesh.GetName()} is not manifold and oriented")
        res_id, prop_id, has = mesh.GetObjectLevelProperty()
        material = model.GetBaseMaterialGroupByID(res_id).GetName(prop_id) if has else None
        objects[mesh.GetName()] = {"material": material, "triangles": mesh.GetTriangleCount(),
                                   "volume_mm3": _mesh_volume_mm3(mesh)}
    n_components = 0
    comps = model.GetComponentsObjects()
    while comps.MoveNext():
        n_components += 1
    items = model.GetBuildItems()
    n_items = 0
    while items.MoveNext():
        n_items += 1
    meta = model.GetMetaDataGroup()
    metadata = {}
    for i in range(meta.GetMetaDataCount()):
        md = meta.GetMetaData(i)
        metadata[md.GetName()] = md.GetValue()
    return ThreeMFCheck(unit=model.GetUnit().name, warnings=warnings, materials=materials, objects=objects,
                        components=n_components, build_items=n_items, metadata=metadata)
