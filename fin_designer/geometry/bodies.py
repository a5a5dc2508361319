"""The fin's solid bodies (manifold3d), built from ONE outline so layer interfaces coincide.

Every layer is the same :class:`~fin_designer.geometry.outline.FinOutline` fin polygon extruded
at unit height, its two vertex planes then *set* to two of the layup's interface heights, so
neighbouring layers share bit-identical coordinates (docs/export.md "Geometry"); the optional
mount tab is the full-thickness tab polygon minus its bolt holes. A graded fin's bodies are
stepped: the outline is cut into N bands at the segment joints (:func:`clip_band` computes each
cut from the original edge, so the bands at a joint share their vertices), each band extruded
between its own segment's heights, each layer body the union of its N slabs
(docs/fabrication.md "Graded fins").

Solids are in millimetres, the unit of every print format, converted here once and rounded to
:data:`MM_DECIMALS` decimals of a millimetre (1 pm) so float noise from the SI conversion
(0.13 m -> 129.99999999999997 mm) never reaches a file. Materials come from the printer by role
(``{"skin": name, "core": name}``): nothing here names a material.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import manifold3d as m3
import numpy as np

from fin_designer.errors import GeometryError
from fin_designer.geometry.composite import GradedLayup, Layup
from fin_designer.geometry.outline import FinOutline, polygon_area

MM_PER_M = 1000.0
MM_DECIMALS = 9
#: The layer bodies bottom to top and the role of the material each is made of; the mount tab is
#: made of the core's (rigid) material.
LAYER_ROLES = (("skin_bottom", "skin"), ("core", "core"), ("skin_top", "skin"))
TAB_ROLE = "core"


def to_mm(values_m):
    """SI metres -> millimetres, rounded to :data:`MM_DECIMALS` decimals (a float or an array)."""
    out = np.round(np.asarray(values_m, dtype=float) * MM_PER_M, MM_DECIMALS) + 0.0  # + 0.0: no -0.0
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True, eq=False)
class Body:
    """One printable body: a closed manifold solid of one material, mm.

    name : 'skin_bottom', 'core', 'skin_top' or 'mount_tab'.
    material : the material's name (from the printer profile); role : "skin" or "core".
    expected_volume_mm3 : analytic volume (outline area x layer thickness), mm^3.
    """

    name: str
    material: str
    solid: m3.Manifold = field(repr=False)
    expected_volume_mm3: float
    role: str = ""

    @property
    def volume_mm3(self) -> float:
        return float(self.solid.volume())

    def mesh_mm(self) -> tuple[np.ndarray, np.ndarray]:
        """(vertices (n, 3) float64 mm, triangles (m, 3) int64), outward-oriented."""
        mesh = self.solid.to_mesh64()
        return np.asarray(mesh.vert_properties[:, :3], dtype=float), np.asarray(mesh.tri_verts, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class FinSolid:
    """All bodies of one fin in one frame (mm, every coordinate >= 0, thickness along z)."""

    bodies: tuple[Body, ...]
    thickness_mm: float
    outline: FinOutline = field(repr=False)

    def materials(self) -> list[str]:
        """Material names in first-use order (the skin's first)."""
        return list(dict.fromkeys(b.material for b in self.bodies))

    def material_of(self, role: str) -> str:
        """The name of the material playing ``role`` ("skin" or "core")."""
        return next(b.material for b in self.bodies if b.role == role)

    def by_material(self, material: str) -> list[Body]:
        return [b for b in self.bodies if b.material == material]

    def material_solid(self, material: str) -> m3.Manifold:
        """Union of a material's bodies (touching core + tab merge into one solid)."""
        return m3.Manifold.batch_boolean([b.solid for b in self.by_material(material)], m3.OpType.Add)

    def volume_by_material_mm3(self) -> dict[str, float]:
        return {m: sum(b.volume_mm3 for b in self.by_material(m)) for m in self.materials()}

    def bounds_mm(self, material: str | None = None) -> np.ndarray:
        """[[xmin, ymin, zmin], [xmax, ymax, zmax]] over all bodies (or those of ``material``), mm."""
        boxes = np.array([b.solid.bounding_box() for b in self.bodies if material in (None, b.material)])
        return np.array([boxes[:, :3].min(axis=0), boxes[:, 3:].max(axis=0)])


def _slab(polygons_mm: list[np.ndarray], z_lo_mm: float, z_hi_mm: float) -> m3.Manifold:
    """Extrude polygons (outer CCW, holes CW) between two exact heights."""
    section = m3.CrossSection([np.ascontiguousarray(p, dtype=float) for p in polygons_mm], m3.FillRule.Positive)

    def place(v):
        v = np.array(v, dtype=float)
        v[:, 2] = np.where(v[:, 2] < 0.5, z_lo_mm, z_hi_mm)
        return v

    solid = m3.Manifold.extrude(section, 1.0).warp_batch(place)
    if solid.status() != m3.Error.NoError or solid.is_empty():
        raise GeometryError(f"manifold3d could not build a slab ({solid.status()}); check the outline")
    return solid


def _cut(p, q, x_mm: float) -> tuple[float, float]:
    """Where the edge p-q crosses x = x_mm, computed from its endpoints in a fixed order, so the
    bands either side of a joint get the same point."""
    (x0, y0), (x1, y1) = sorted((tuple(p), tuple(q)))
    return x_mm, float(np.round(y0 + (x_mm - x0) * (y1 - y0) / (x1 - x0), MM_DECIMALS)) + 0.0


def clip_band(polygon_mm: np.ndarray, x_lo_mm: float, x_hi_mm: float) -> np.ndarray:
    """The part of a convex CCW polygon with x_lo <= x <= x_hi, CCW (n, 2)."""
    out: list[tuple[float, float]] = []
    pts = np.asarray(polygon_mm, dtype=float)
    for p, q in zip(pts, np.roll(pts, -1, axis=0)):
        (px, py), (qx, qy) = p, q
        if px == qx:  # a vertical edge: inside or outside as a whole
            if x_lo_mm <= px <= x_hi_mm:
                out += [(px, py), (qx, qy)]
            continue
        # the parametric range of the edge inside the band, and the boundary that bounds each end
        ta, tb = (x_lo_mm - px) / (qx - px), (x_hi_mm - px) / (qx - px)
        (t_first, x_first), (t_last, x_last) = sorted(((ta, x_lo_mm), (tb, x_hi_mm)))
        if max(t_first, 0.0) > min(t_last, 1.0):
            continue
        out.append((px, py) if t_first <= 0.0 else _cut(p, q, x_first))
        out.append((qx, qy) if t_last >= 1.0 else _cut(p, q, x_last))
    keep = [pt for i, pt in enumerate(out) if pt != out[i - 1]] if out else []
    return np.array(keep, dtype=float)


def segment_edges_mm(outline: FinOutline, n_segments: int) -> tuple[float, ...]:
    """The x of the segment joints and the fin's two ends, mm: root + i L / N, i = 0..N."""
    x0, length = outline.fin_root_x_m, outline.planform.length_m
    return tuple(to_mm(x0 + i * length / n_segments) for i in range(n_segments + 1))


def segment_slabs_mm(outline: FinOutline, layup: Layup) -> list[tuple[float, float, list[float]]]:
    """(x_lo, x_hi, the four interface heights) of every segment, root first, mm: between the
    joints of :func:`segment_edges_mm`, at the heights of its own laminate (a graded fin's step)."""
    steps = layup.segment_layups()
    edges = segment_edges_mm(outline, len(steps))
    return [(lo, hi, [to_mm(v) for v in step.z_levels_m()]) for step, lo, hi in zip(steps, edges[:-1], edges[1:])]


def band_area_mm2(outline: FinOutline, x_lo_mm: float, x_hi_mm: float) -> float:
    """Area of the printed outline between two x, mm^2: d (x_hi - x_lo) where the band lies before
    the rounded trailing-edge corners (closed form; a planform's, :meth:`Planform.band_area_m2`), else the shoelace area of the band of the SI
    polygon (the corners are chord fans)."""
    pl = outline.planform
    if pl.segment_heights_m is not None:  # a planform: its span's exact integral
        x0 = outline.fin_root_x_m * MM_PER_M
        return pl.band_area_m2((x_lo_mm - x0) / MM_PER_M, (x_hi_mm - x0) / MM_PER_M) * MM_PER_M**2
    corner_start_mm = to_mm(outline.fin_root_x_m + pl.length_m - pl.corner_radius_m)
    if x_hi_mm <= corner_start_mm or pl.corner_radius_m == 0:
        return (x_hi_mm - x_lo_mm) * pl.height_m * MM_PER_M
    return polygon_area(clip_band(outline.fin_polygon_m * MM_PER_M, x_lo_mm, x_hi_mm))


@functools.singledispatch
def _layer_bodies(layup: Layup, outline: FinOutline, materials: dict[str, str]) -> list[Body]:
    """The skin, core and skin bodies of a laminate: slabs of the outline (a :class:`GradedLayup`'s
    are stepped). Expected volumes come from the closed-form areas, not from the polygons, so
    validation compares manifold3d's volume against an independent number."""
    z = [to_mm(v) for v in layup.z_levels_m()]
    fin_mm = to_mm(outline.fin_polygon_m)
    area_mm2 = outline.planform.ideal_area_m2() * MM_PER_M**2
    return [Body(name, materials[role], _slab([fin_mm], lo, hi), area_mm2 * (hi - lo), role)
            for (name, role), lo, hi in zip(LAYER_ROLES, z[:-1], z[1:])]


@_layer_bodies.register
def _stepped_bodies(layup: GradedLayup, outline: FinOutline, materials: dict[str, str]) -> list[Body]:
    fin_mm = to_mm(outline.fin_polygon_m)
    bands = [(clip_band(fin_mm, lo, hi), band_area_mm2(outline, lo, hi), z)
             for lo, hi, z in segment_slabs_mm(outline, layup)]
    bodies = []
    for k, (name, role) in enumerate(LAYER_ROLES):
        slabs, expected = [], 0.0
        for band, area, z in bands:
            slabs.append(_slab([band], z[k], z[k + 1]))
            expected += float(area) * (z[k + 1] - z[k])
        solid = m3.Manifold.batch_boolean(slabs, m3.OpType.Add)
        if solid.status() != m3.Error.NoError or len(solid.decompose()) != 1:
            raise GeometryError(f"the stepped {name} body is not one solid ({solid.status()})")
        bodies.append(Body(name, materials[role], solid, expected, role))
    return bodies


def build_solid(outline: FinOutline, layup: Layup, materials: dict[str, str]) -> FinSolid:
    """The three layer bodies (skin, core, skin) and, with a mount, the tab, in mm (stepped
    bodies for a graded layup, see the module docstring).

    materials : role -> material name, ``{"skin": ..., "core": ...}`` (the printer profile's
        ``skin_material`` and ``core_material``).
    """
    z = [to_mm(v) for v in layup.z_levels_m()]
    bodies = _layer_bodies(layup, outline, materials)
    if outline.mount is not None:
        tab_polys = [to_mm(outline.tab_polygon_m)] + [to_mm(h) for h in outline.hole_polygons_m]
        tab_area = outline.mount.ideal_area_m2() * MM_PER_M**2
        bodies.append(Body("mount_tab", materials[TAB_ROLE], _slab(tab_polys, z[0], z[3]), tab_area * (z[3] - z[0]),
                           TAB_ROLE))
    return FinSolid(tuple(bodies), z[3], outline)
