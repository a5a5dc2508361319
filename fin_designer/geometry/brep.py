"""The fin as a CadQuery B-rep assembly (for STEP), with true arcs for corners and bolt holes.

All CadQuery/OpenCascade use is isolated here (cf. CadQuery's own ``occ_impl``); importing this
module costs seconds, so callers import it lazily. Geometry is the same placed outline and the
same layup interface heights as the mesh bodies, in millimetres.
"""

from __future__ import annotations

import functools
import math

import cadquery as cq

from fin_designer.geometry.bodies import LAYER_ROLES, MM_PER_M, TAB_ROLE, band_area_mm2, segment_slabs_mm, to_mm
from fin_designer.geometry.composite import GradedLayup, Layup
from fin_designer.geometry.outline import FinOutline


def _fin_face_wire(outline: FinOutline, z_mm: float) -> cq.Workplane:
    """The fin outline (true arcs at the trailing-edge corners) as a closed wire at height z."""
    pl = outline.planform
    x0 = to_mm(outline.fin_root_x_m)
    y0 = to_mm(float(outline.fin_polygon_m[:, 1].min()))
    L, d, r = to_mm(pl.length_m), to_mm(pl.height_m), to_mm(pl.corner_radius_m)
    if pl.segment_heights_m is not None:  # a planform: its straight-edged polygon
        return cq.Workplane("XY", origin=(0, 0, z_mm)).polyline([tuple(p) for p in to_mm(outline.fin_polygon_m)]).close()
    wp = cq.Workplane("XY", origin=(0, 0, z_mm)).moveTo(x0, y0)
    if r == 0:
        return wp.lineTo(x0 + L, y0).lineTo(x0 + L, y0 + d).lineTo(x0, y0 + d).close()
    c45 = math.cos(math.pi / 4)
    wp = wp.lineTo(x0 + L - r, y0)
    wp = wp.threePointArc((x0 + L - r + r * c45, y0 + r - r * c45), (x0 + L, y0 + r))
    if d - 2 * r > 0:
        wp = wp.lineTo(x0 + L, y0 + d - r)
    wp = wp.threePointArc((x0 + L - r + r * c45, y0 + d - r + r * c45), (x0 + L - r, y0 + d))
    return wp.lineTo(x0, y0 + d).close()


def _slab(outline: FinOutline, z_lo_mm: float, z_hi_mm: float) -> cq.Shape:
    return _fin_face_wire(outline, z_lo_mm).extrude(z_hi_mm - z_lo_mm).val()


def _stepped(outline: FinOutline, layup: Layup, k: int) -> cq.Shape:
    """Layer ``k`` (0 bottom skin, 1 core, 2 top skin) of a graded fin: each segment's band of the
    outline slab between that segment's heights, fused at the joints."""
    y0 = to_mm(float(outline.fin_polygon_m[:, 1].min()))
    d = to_mm(outline.planform.height_m)
    solid = None
    for lo, hi, z in segment_slabs_mm(outline, layup):
        box = cq.Solid.makeBox(hi - lo, d + 2.0, z[k + 1] - z[k] + 2.0, cq.Vector(lo, y0 - 1.0, z[k] - 1.0))
        piece = _slab(outline, z[k], z[k + 1]).intersect(box)
        solid = piece if solid is None else solid.fuse(piece).clean()
    return solid


def _tab(outline: FinOutline, z_hi_mm: float) -> cq.Shape:
    tab = to_mm(outline.tab_polygon_m)
    solid = cq.Workplane("XY").polyline([tuple(p) for p in tab]).close().extrude(z_hi_mm).val()
    mount = outline.mount
    y_mid = float(tab[:, 1].mean()) / MM_PER_M
    for cx, cy in to_mm(mount.hole_centres_m(0.0, y_mid)):
        cyl = cq.Solid.makeCylinder(to_mm(mount.hole_diameter_m / 2), z_hi_mm + 2.0,
                                    cq.Vector(cx, cy, -1.0), cq.Vector(0, 0, 1))
        solid = solid.cut(cyl)
    return solid


def _color(hex_rgb: str) -> cq.Color:
    return cq.Color(*(c / 255 for c in bytes.fromhex(hex_rgb.lstrip("#"))))


def build_assembly(outline: FinOutline, layup: Layup, materials: dict[str, str], colors: dict[str, str],
                   densities_kg_m3: dict[str, float], name: str = "fin") -> cq.Assembly:
    """A coloured assembly: skin_bottom, core, skin_top (and mount_tab), in mm.

    materials : role -> material name (``{"skin": ..., "core": ...}``, from the printer profile);
    colors : material name -> "#RRGGBB" display colour; densities_kg_m3 : material name -> density.
    Each part is named ``<part>-<material>`` (e.g. ``core-VeroWhitePlus``) and carries its
    material (name and density, AP214 material properties) as a cadquery Material, so the STEP
    names the material of every body, not only its colour. (cadquery would otherwise write its
    default density, steel's 7.85 g/cm^3.)
    """
    z = [to_mm(v) for v in layup.z_levels_m()]
    assy = cq.Assembly(name=name)
    parts = [(part, role, shape) for (part, role), shape in zip(LAYER_ROLES, _layer_shapes(layup, outline))]
    if outline.mount is not None:
        parts.append(("mount_tab", TAB_ROLE, _tab(outline, z[3])))
    for part, role, shape in parts:
        material = materials[role]
        density = cq.Material(material, density=densities_kg_m3[material] / 1000.0, densityUnit="g/cm^3")
        assy.add(shape, name=f"{part}-{material}", color=_color(colors[material]), material=density)
    return assy


@functools.singledispatch
def _layer_shapes(layup: Layup, outline: FinOutline) -> list[cq.Shape]:
    """The skin, core and skin solids of a laminate: slabs of the outline (a :class:`GradedLayup`'s
    are stepped, :func:`_stepped`)."""
    z = [to_mm(v) for v in layup.z_levels_m()]
    return [_slab(outline, lo, hi) for lo, hi in zip(z[:-1], z[1:])]


@_layer_shapes.register
def _(layup: GradedLayup, outline: FinOutline) -> list[cq.Shape]:
    return [_stepped(outline, layup, k) for k in range(len(LAYER_ROLES))]


@functools.singledispatch
def _layer_volumes_mm3(layup: Layup, outline: FinOutline) -> list[float]:
    """Closed-form volume of each layer of a laminate (true arcs), mm^3."""
    z = [to_mm(v) for v in layup.z_levels_m()]
    a = outline.planform.smooth_area_m2() * MM_PER_M**2
    return [a * (hi - lo) for lo, hi in zip(z[:-1], z[1:])]


@_layer_volumes_mm3.register
def _(layup: GradedLayup, outline: FinOutline) -> list[float]:
    out = [0.0] * len(LAYER_ROLES)
    for lo, hi, zs in segment_slabs_mm(outline, layup):
        area = smooth_band_area_mm2(outline, lo, hi)
        for k in range(len(LAYER_ROLES)):
            out[k] += area * (zs[k + 1] - zs[k])
    return out


def expected_volumes_mm3(outline: FinOutline, layup: Layup) -> dict[str, float]:
    """Closed-form volume of each B-rep part (true arcs), mm^3."""
    out = {part: v for (part, _), v in zip(LAYER_ROLES, _layer_volumes_mm3(layup, outline))}
    if outline.mount is not None:
        out["mount_tab"] = outline.mount.smooth_area_m2() * MM_PER_M**2 * to_mm(layup.z_levels_m()[3])
    return out


def smooth_band_area_mm2(outline: FinOutline, x_lo_mm: float, x_hi_mm: float) -> float:
    """Area of the outline with true circular corners between two x, mm^2 (closed form): the band
    of the L x d rectangle less, for each of the two corners of radius r centred at x_c = x_end - r,
    the integral over the band of r - sqrt(r^2 - (x - x_c)^2) for x > x_c."""
    pl = outline.planform
    if pl.segment_heights_m is not None:
        return band_area_mm2(outline, x_lo_mm, x_hi_mm)
    d, r = pl.height_m * MM_PER_M, pl.corner_radius_m * MM_PER_M
    area = d * (x_hi_mm - x_lo_mm)
    if r == 0:
        return area
    xc = (outline.fin_root_x_m + pl.length_m) * MM_PER_M - r

    def primitive(u):  # integral of r - sqrt(r^2 - u^2) du from 0 to u
        u = min(max(u, 0.0), r)
        return r * u - 0.5 * (u * math.sqrt(max(r * r - u * u, 0.0)) + r * r * math.asin(u / r))

    return area - 2.0 * (primitive(x_hi_mm - xc) - primitive(x_lo_mm - xc))


def save_step(assy: cq.Assembly, path) -> None:
    """Write the assembly as STEP (AP214 with colours and names), mm."""
    assy.export(str(path), exportType="STEP")


def read_step_volumes_mm3(path) -> list[float]:
    """Re-read a STEP file with CadQuery's importer: the volume of every solid in it, mm^3."""
    shape = cq.importers.importStep(str(path))
    return [float(s.Volume()) for s in shape.solids().vals()]
