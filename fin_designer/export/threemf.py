"""3MF writer and strict re-reader, with lib3mf (the 3MF Consortium's library).

Layout (docs/export.md "The 3MF that slicers keep whole"): ONE mesh object holding the bodies
(skin_bottom, core, skin_top, mount_tab) as consecutive closed shells of triangles, each triangle
carrying its body's material into one ``basematerials`` group; one build item; unit millimetre;
model metadata under a fin-designer namespace; and ``Metadata/Slic3r_PE_model.config`` listing
each body as a volume (triangle range, ``<body> (<material>)``, extruder), the only layout that
PrusaSlicer and its forks load as one object with its materials. A reader that ignores the
config file still gets the whole fin at its true heights with a material on every triangle.

trimesh and cadquery 3MF exports are not used: their files fail lib3mf strict mode.
"""

from __future__ import annotations

import contextlib
import json
import locale
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import lib3mf
import numpy as np

from fin_designer.errors import ExportError, GeometryError
from fin_designer.fileio import atomic_write_bytes
from fin_designer.geometry.bodies import FinSolid
from fin_designer.geometry.meshcheck import signed_volume

NAMESPACE = "https://github.com/fin-designer/fin-designer/3mf/2024"
_TITLE_KEYS = ("Title", "Designer", "Description", "Application")  # 3MF core's well-known names
#: PrusaSlicer's per-object/per-volume metadata file inside the package (its own name for it).
SLICER_CONFIG_PATH = "/Metadata/Slic3r_PE_model.config"
_SLICER_CONFIG_REL = "http://schemas.slic3r.org/3mf/2017/06/model-config"  # relationship type, informational


def _structs(make, attr: str, rows: np.ndarray) -> list:
    """One lib3mf struct per row of ``rows``, its 3-array ``attr`` set from the row (a Position's
    Coordinates from a vertex, a Triangle's Indices from a face, a TriangleProperties' PropertyIDs
    from a triangle's material at its three corners)."""
    out = []
    for row in rows.tolist():
        s = make()
        getattr(s, attr)[:] = row
        out.append(s)
    return out


def slicer_config_xml(object_id: int, name: str, volumes: list[tuple[str, str, int, int, int]]) -> bytes:
    """``Metadata/Slic3r_PE_model.config``: the object's name and each volume (body, material,
    first and last triangle (inclusive), extruder): its triangle range, name (``<body>
    (<material>)``) and extruder (1-based, one per material)."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<config>",
             f' <object id="{object_id}" instances_count="1">',
             f'  <metadata type="object" key="name" value={quoteattr(name)}/>']
    for body, material, first, last, extruder in volumes:
        lines += [f'  <volume firstid="{first}" lastid="{last}">',
                  f'   <metadata type="volume" key="name" value={quoteattr(f"{body} ({material})")}/>',
                  '   <metadata type="volume" key="volume_type" value="ModelPart"/>',
                  f'   <metadata type="volume" key="extruder" value="{extruder}"/>',
                  "  </volume>"]
    lines += [" </object>", "</config>", ""]
    return "\n".join(lines).encode("utf-8")


@contextlib.contextmanager
def _locale_kept():
    """Put the process locale back after a lib3mf call: its writer and reader set the C locale
    (``setlocale(LC_ALL, "C")``) and leave it, which turns the default text encoding of the rest of
    the process into ASCII (a later ``open()`` of UTF-8 text would fail)."""
    saved = locale.setlocale(locale.LC_ALL)
    try:
        yield
    finally:
        locale.setlocale(locale.LC_ALL, saved)


def _model_bytes(solid: FinSolid, colors: dict[str, str], name: str, metadata: dict[str, str]) -> bytes:
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    model.SetUnit(lib3mf.ModelUnit.MilliMeter)
    group = model.AddBaseMaterialGroup()
    materials = solid.materials()
    pindex = {m: group.AddMaterial(m, wrapper.RGBAToColor(*bytes.fromhex(colors[m].lstrip("#")), 255))
              for m in materials}
    verts, faces, props, volumes = [], [], [], []
    n_verts = n_tris = 0
    for body in solid.bodies:
        v, f = body.mesh_mm()
        verts.append(v)
        faces.append(f + n_verts)
        props += [pindex[body.material]] * len(f)
        volumes.append((body.name, body.material, n_tris, n_tris + len(f) - 1, materials.index(body.material) + 1))
        n_verts += len(v)
        n_tris += len(f)
    mesh = model.AddMeshObject()
    mesh.SetName(name)
    mesh.SetGeometry(_structs(lib3mf.Position, "Coordinates", np.concatenate(verts)),
                     _structs(lib3mf.Triangle, "Indices", np.concatenate(faces)))
    rid = group.GetUniqueResourceID()
    mesh.SetObjectLevelProperty(rid, pindex[solid.bodies[0].material])
    mesh.SetAllTriangleProperties(_structs(lambda: lib3mf.TriangleProperties(ResourceID=rid), "PropertyIDs",
                                           np.repeat(np.array(props, np.int64)[:, None], 3, axis=1)))
    model.AddBuildItem(mesh, wrapper.GetIdentityTransform())
    meta = model.GetMetaDataGroup()
    for key, value in metadata.items():
        ns = "" if key in _TITLE_KEYS else NAMESPACE
        meta.AddMetaData(ns, key, str(value), "string", False)
    model.AddCustomContentType("config", "text/xml")  # OPC: every part needs a content type
    config = model.AddAttachment(SLICER_CONFIG_PATH, _SLICER_CONFIG_REL)
    config.ReadFromBuffer(list(slicer_config_xml(mesh.GetModelResourceID(), name, volumes)))
    writer = model.QueryWriter("3mf")
    with _locale_kept():
        return bytes(writer.WriteToBuffer())


def write_3mf(path: str | Path, solid: FinSolid, colors: dict[str, str], name: str,
              metadata: dict[str, str]) -> Path:
    """Write the fin's 3MF atomically; returns the path.

    colors : material name -> "#RRGGBB"; metadata : key -> text (well-known 3MF names such as
    Title go unqualified, everything else under :data:`NAMESPACE`).
    """
    try:
        data = _model_bytes(solid, colors, name, metadata)
    except lib3mf.ELib3MFException as exc:
        raise ExportError(f"lib3mf could not write the 3MF for {name}: {exc}") from None
    return atomic_write_bytes(path, data)


def write_export(path: str | Path, plan, material: None = None) -> Path:
    """The export's 3MF of ``plan`` (an ExportPlan, :data:`fin_designer.export.formats.FORMATS`), its
    model metadata naming the fin, its layup, printer and calibration."""
    name, layup, cal = plan.solution.name, plan.layup, plan.calibration_info
    skin, core = plan.roles["skin"], plan.roles["core"]
    meta = {"Title": name, "Application": "fin-designer",
            "Description": f"three-layer caudal fin {name}: {skin} / {core} / {skin} on a {plan.printer.name}",
            "genes_si": json.dumps(plan.solution.design.as_dict()), "t_inner_mm": f"{layup.t_inner_m * 1e3:.3f}",
            "core_layers": str(layup.core_layers), "modulus_achieved_GPa": f"{layup.modulus_achieved_Pa / 1e9:.4f}",
            "printer": plan.printer.name, "calibration": cal["path"], "calibration_sha256": cal["sha256"],
            "calibration_synthetic": "true" if cal["synthetic"] else "false",
            **layup.meta_fields()}  # a stepped core's, root first
    return write_3mf(path, plan.solid, plan.colors, name, meta)


@dataclass(frozen=True)
class ThreeMFCheck:
    """What a strict lib3mf re-read found.

    objects : mesh object name -> {material (object level), triangles, volume_mm3}.
    volumes : slicer-config volume name -> {material, triangles, volume_mm3, z_mm: [min, max]},
        each measured from its own triangle range and checked to carry one material.
    """

    unit: str
    warnings: tuple[str, ...]
    materials: dict[str, str]
    objects: dict[str, dict]
    volumes: dict[str, dict]
    components: int
    build_items: int
    metadata: dict[str, str]


_VOLUME_NAME = re.compile(r"^(?P<body>.+) \((?P<material>.+)\)$")


def _parse_config(data: bytes, path) -> list[tuple[str, int, int, str]]:
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise GeometryError(f"{path}: {SLICER_CONFIG_PATH} is not XML ({exc})") from None
    out = []
    for vol in root.iter("volume"):
        meta = {m.get("key"): m.get("value") for m in vol.iter("metadata")}
        out.append((meta.get("name", ""), int(vol.get("firstid")), int(vol.get("lastid")), meta.get("extruder", "")))
    return out


def read_3mf_strict(path: str | Path) -> ThreeMFCheck:
    """Re-read a 3MF with lib3mf in strict mode; raise GeometryError on any warning or bad mesh."""
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    reader = model.QueryReader("3mf")
    reader.SetStrictModeActive(True)
    reader.AddRelationToRead(_SLICER_CONFIG_REL)
    try:
        with _locale_kept():
            reader.ReadFromFile(str(path))
    except lib3mf.ELib3MFException as exc:
        raise GeometryError(f"lib3mf strict reader rejected {path}: {exc}") from None
    warnings = tuple(reader.GetWarning(i)[0] for i in range(reader.GetWarningCount()))
    if warnings:
        raise GeometryError(f"lib3mf strict reader warned about {path}: {warnings[0]}")
    materials, names_by_id = {}, {}
    groups = model.GetBaseMaterialGroups()
    while groups.MoveNext():
        g = groups.GetCurrentBaseMaterialGroup()
        for pid in g.GetAllPropertyIDs():
            c = g.GetDisplayColor(pid)
            materials[g.GetName(pid)] = f"#{c.Red:02X}{c.Green:02X}{c.Blue:02X}"
            names_by_id[(g.GetResourceID(), pid)] = g.GetName(pid)
    config = []
    for i in range(model.GetAttachmentCount()):
        att = model.GetAttachment(i)
        if att.GetPath() == SLICER_CONFIG_PATH:
            config = _parse_config(bytes(att.WriteToBuffer()), path)
    objects, volumes = {}, {}
    meshes = model.GetMeshObjects()
    while meshes.MoveNext():
        mesh = meshes.GetCurrentMeshObject()
        if not mesh.IsManifoldAndOriented():
            raise GeometryError(f"3MF object {mesh.GetName()} is not manifold and oriented")
        res_id, prop_id, has = mesh.GetObjectLevelProperty()
        verts = np.array([list(p.Coordinates) for p in mesh.GetVertices()], dtype=float)
        tris = np.array([list(t.Indices) for t in mesh.GetTriangleIndices()], dtype=np.int64)
        tri_props = mesh.GetAllTriangleProperties()
        tri_material = [names_by_id.get((p.ResourceID, p.PropertyIDs[0])) for p in tri_props]
        objects[mesh.GetName()] = {"material": names_by_id.get((res_id, prop_id)) if has else None,
                                   "triangles": len(tris), "volume_mm3": signed_volume(verts, tris)}
        for label, first, last, extruder in config:
            if not 0 <= first <= last < len(tris):
                raise GeometryError(f"{path}: volume {label!r} has triangles {first}-{last} outside 0-{len(tris) - 1}")
            found = set(tri_material[first:last + 1])
            match = _VOLUME_NAME.match(label)
            if len(found) != 1 or match is None or match["material"] not in found:
                raise GeometryError(f"{path}: volume {label!r} carries materials {sorted(map(str, found))}")
            part = tris[first:last + 1]
            z = verts[np.unique(part), 2]
            volumes[match["body"]] = {"material": match["material"], "triangles": len(part), "extruder": extruder,
                                      "volume_mm3": signed_volume(verts, part),
                                      "z_mm": [float(z.min()), float(z.max())]}
    meta = model.GetMetaDataGroup()
    metadata = {md.GetName(): md.GetValue() for md in map(meta.GetMetaData, range(meta.GetMetaDataCount()))}
    return ThreeMFCheck(unit=model.GetUnit().name, warnings=warnings, materials=materials, objects=objects,
                        volumes=volumes, components=model.GetComponentsObjects().Count(),
                        build_items=model.GetBuildItems().Count(), metadata=metadata)


#: Re-read tolerance of a body's volume: lib3mf stores coordinates as 32-bit floats in text.
VOLUME_RTOL = 1e-4


def check_export(path: Path, plan, material: None = None) -> dict:
    """Re-read with lib3mf (strict): one mesh object, one build item, and one volume per body of
    ``plan.solid`` at its true height with its material and volume."""
    check = read_3mf_strict(path)
    if check.unit != "MilliMeter" or len(check.objects) != 1 or check.build_items != 1 or check.components:
        raise GeometryError(f"{path}: expected mm, 1 mesh object and 1 build item, got {check.unit}, "
                            f"{len(check.objects)}, {check.build_items} (and {check.components} components objects)")
    if set(check.volumes) != {b.name for b in plan.solid.bodies}:
        raise GeometryError(f"{path}: volumes {sorted(check.volumes)} != bodies {[b.name for b in plan.solid.bodies]}")
    for body in plan.solid.bodies:
        vol = check.volumes[body.name]
        z_lo, z_hi = body.solid.bounding_box()[2], body.solid.bounding_box()[5]
        if vol["material"] != body.material:
            raise GeometryError(f"{path}: body {body.name} has material {vol['material']}, not {body.material}")
        if abs(vol["volume_mm3"] - body.volume_mm3) > VOLUME_RTOL * body.volume_mm3:
            raise GeometryError(f"{path}: body {body.name} re-read volume {vol['volume_mm3']:.4f} mm^3 != "
                                f"{body.volume_mm3:.4f} mm^3")
        if not np.allclose(vol["z_mm"], [z_lo, z_hi], atol=1e-5):
            raise GeometryError(f"{path}: body {body.name} re-read at z {vol['z_mm']} mm, not [{z_lo}, {z_hi}] mm")
    return {"strict_warnings": len(check.warnings), "objects": check.objects, "volumes": check.volumes,
            "materials": check.materials}
