"""Checks a fin solid must pass before any file is reported written (raise GeometryError).

Two independent views of every body: manifold3d (status, volume, booleans) and plain numpy on the
exported triangles (:mod:`fin_designer.geometry.meshcheck`: closed, consistently wound, signed
volume). The checks:

- every body closed, consistently oriented, positive volume equal to its closed-form volume;
- the layer bodies (stepped for a graded fin) sum to the plate, outline area x thickness;
- pairwise intersection volume of the bodies ~ 0 (touching layers, no overlap);
- union volume = sum of volumes, and the union is ONE connected solid (interfaces coincide);
- total thickness along z equals the layup's; every coordinate >= 0; fits the printer tray.
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass

import manifold3d as m3
import numpy as np

from fin_designer.errors import GeometryError
from fin_designer.geometry.bodies import MM_PER_M, FinSolid
from fin_designer.geometry.meshcheck import mesh_facts

#: Relative volume tolerance: manifold3d and numpy sum float64 triangles, far tighter than this.
VOLUME_RTOL = 1e-6


@dataclass(frozen=True)
class SolidReport:
    """What validation measured, mm / mm^3 (JSON-able through :meth:`as_dict`)."""

    body_volumes_mm3: dict[str, float]
    expected_volumes_mm3: dict[str, float]
    max_pair_intersection_mm3: float
    union_volume_mm3: float
    union_pieces: int
    bounds_mm: list[list[float]]
    thickness_mm: float
    tray_size_mm: list[float]

    def as_dict(self) -> dict:
        return asdict(self)


def _check_body(body) -> None:
    if body.solid.status() != m3.Error.NoError:
        raise GeometryError(f"body {body.name} is not a valid manifold ({body.solid.status()})")
    facts = mesh_facts(*body.mesh_mm())
    if not facts.closed:
        raise GeometryError(f"body {body.name} is not watertight with consistent winding")
    for label, vol in (("manifold3d", body.volume_mm3), ("triangles", facts.volume)):
        if not vol > 0:
            raise GeometryError(f"body {body.name} has non-positive volume {vol:.6g} mm^3 ({label}): inverted normals")
        if abs(vol - body.expected_volume_mm3) > VOLUME_RTOL * body.expected_volume_mm3:
            raise GeometryError(f"body {body.name} volume {vol:.6f} mm^3 ({label}) differs from the analytic "
                                f"{body.expected_volume_mm3:.6f} mm^3")


def validate_solid(solid: FinSolid, tray_size_mm=(342.0, 342.0, 200.0)) -> SolidReport:
    """Run every check on ``solid``; raise :class:`GeometryError` on the first failure."""
    for body in solid.bodies:
        _check_body(body)
    total = sum(b.volume_mm3 for b in solid.bodies)
    worst = 0.0
    for a, b in itertools.combinations(solid.bodies, 2):
        overlap = float((a.solid ^ b.solid).volume())
        worst = max(worst, overlap)
        if overlap > VOLUME_RTOL * total:
            raise GeometryError(f"bodies {a.name} and {b.name} overlap by {overlap:.6g} mm^3")
    layers = [b for b in solid.bodies if b.name != "mount_tab"]
    plate = solid.outline.planform.ideal_area_m2() * MM_PER_M**2 * solid.thickness_mm
    if abs(sum(b.volume_mm3 for b in layers) - plate) > VOLUME_RTOL * plate:
        raise GeometryError(f"the layer bodies hold {sum(b.volume_mm3 for b in layers):.6f} mm^3, not the "
                            f"{plate:.6f} mm^3 plate (outline area x thickness): gaps or overlaps")
    union = m3.Manifold.batch_boolean([b.solid for b in solid.bodies], m3.OpType.Add)
    pieces = len(union.decompose())
    if abs(union.volume() - total) > VOLUME_RTOL * total:
        raise GeometryError(f"union volume {union.volume():.6f} mm^3 != sum of bodies {total:.6f} mm^3")
    if pieces != 1:
        raise GeometryError(f"the bodies form {pieces} separate pieces; layer interfaces do not coincide")
    bounds = solid.bounds_mm()
    if bounds[0].min() < -1e-9:
        raise GeometryError(f"negative coordinates {bounds[0].tolist()} mm; Objet Studio needs them >= 0")
    if abs(bounds[0][2]) > 1e-9 or abs(bounds[1][2] - solid.thickness_mm) > 1e-9:
        raise GeometryError(f"z extent {bounds[0][2]:.6f}..{bounds[1][2]:.6f} mm is not 0..{solid.thickness_mm} mm")
    size = bounds[1] - np.minimum(bounds[0], 0.0)
    if np.any(size > np.asarray(tray_size_mm, dtype=float)):
        raise GeometryError(f"fin {size.round(2).tolist()} mm does not fit the tray {list(tray_size_mm)} mm")
    return SolidReport(
        body_volumes_mm3={b.name: b.volume_mm3 for b in solid.bodies},
        expected_volumes_mm3={b.name: b.expected_volume_mm3 for b in solid.bodies},
        max_pair_intersection_mm3=worst,
        union_volume_mm3=float(union.volume()),
        union_pieces=pieces,
        bounds_mm=bounds.tolist(),
        thickness_mm=float(bounds[1][2] - bounds[0][2]),
        tray_size_mm=[float(v) for v in tray_size_mm],
    )
