"""One binary STL per material, all in the fin's frame (mm, coordinates >= 0): what Objet Studio takes.

Objet Studio reads STL only and assigns one material per inserted file, so each material's
bodies are merged (manifold3d union: the core and the mount tab touch and fuse into one solid;
the two skins stay two shells of one file). Insert the files together "as an assembly" so they
keep the shared frame; STL carries no unit, answer "mm" in the insert dialog.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from fin_designer.errors import GeometryError
from fin_designer.fileio import atomic_write_bytes
from fin_designer.geometry.bodies import FinSolid


def material_mesh(solid: FinSolid, material: str) -> trimesh.Trimesh:
    """The union of one material's bodies as a trimesh, mm."""
    mesh = solid.material_solid(material).to_mesh64()
    return trimesh.Trimesh(np.asarray(mesh.vert_properties[:, :3], float), np.asarray(mesh.tri_verts), process=False)


def write_stl(path: str | Path, solid: FinSolid, material: str) -> Path:
    """Write one material's binary STL atomically; returns the path."""
    data = material_mesh(solid, material).export(file_type="stl")
    return atomic_write_bytes(path, data)


@dataclass(frozen=True)
class STLCheck:
    """What re-reading an STL with trimesh found (mm, mm^3)."""

    bounds_mm: list[list[float]]
    volume_mm3: float
    shells: int
    watertight: bool


def read_stl(path: str | Path) -> STLCheck:
    """Re-read an STL with trimesh (merging the duplicated STL vertices) and measure it."""
    with open(path, "rb") as fh:
        mesh = trimesh.load(io.BytesIO(fh.read()), file_type="stl", force="mesh")
    if not (mesh.is_watertight and mesh.is_winding_consistent):
        raise GeometryError(f"{path} re-read as an open or inconsistently wound mesh")
    return STLCheck(bounds_mm=mesh.bounds.tolist(), volume_mm3=float(mesh.volume),
                    shells=len(mesh.split(only_watertight=False)), watertight=bool(mesh.is_watertight))
