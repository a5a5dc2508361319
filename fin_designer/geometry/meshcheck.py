"""Triangle-mesh checks in plain numpy, independent of the library that built the mesh.

Used by validation (on manifold3d's meshes) and by the STL re-reader (on the triangles read back
from the file). Vertices are welded by exact coordinates first, so a mesh that repeats its
vertices per triangle (STL) and one that shares them (manifold3d) are judged alike.

- closed and consistently wound: every directed edge (a, b) occurs exactly once and its reverse
  (b, a) exactly once, so each edge joins exactly two triangles that traverse it oppositely;
- signed volume: the divergence theorem, sum of a . (b x c) / 6 over the triangles (positive
  for outward normals);
- shells: connected components of triangles sharing a vertex.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MeshFacts:
    """What the triangles say: closed and consistently wound, signed volume (input units^3), shells, bounds."""

    closed: bool
    volume: float
    shells: int
    bounds: list[list[float]]
    triangles: int


def weld(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices with identical coordinates; returns (unique vertices, re-indexed faces)."""
    unique, inverse = np.unique(np.asarray(vertices, float), axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)[np.asarray(faces, np.int64)]


def _closed(faces: np.ndarray) -> bool:
    if len(faces) < 4 or np.any(faces[:, 0] == faces[:, 1]) or np.any(faces[:, 1] == faces[:, 2]) \
            or np.any(faces[:, 0] == faces[:, 2]):
        return False
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    n = int(faces.max()) + 1
    key = edges[:, 0] * n + edges[:, 1]
    rev = edges[:, 1] * n + edges[:, 0]
    if len(np.unique(key)) != len(key):  # a directed edge used twice: flipped triangle or non-manifold edge
        return False
    return bool(np.array_equal(np.sort(key), np.sort(rev)))  # every edge has its reverse


def _shells(faces: np.ndarray, n_vertices: int) -> int:
    """Connected components of the vertex graph restricted to used vertices (min-label propagation)."""
    label = np.arange(n_vertices)
    while True:
        tri_min = label[faces].min(axis=1)
        new = label.copy()
        np.minimum.at(new, faces.reshape(-1), np.repeat(tri_min, 3))
        new = new[new]  # pointer jumping speeds convergence
        if np.array_equal(new, label):
            break
        label = new
    return len(np.unique(label[np.unique(faces)]))


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """The divergence theorem's volume of a closed mesh (positive for outward normals)."""
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def mesh_facts(vertices: np.ndarray, faces: np.ndarray) -> MeshFacts:
    """Weld, then measure (see the module docstring)."""
    v, f = weld(vertices, faces)
    return MeshFacts(closed=_closed(f), volume=signed_volume(v, f), shells=_shells(f, len(v)),
                     bounds=[v.min(axis=0).tolist(), v.max(axis=0).tolist()], triangles=len(f))
