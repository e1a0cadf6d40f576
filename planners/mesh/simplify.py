"""Bounded-memory mesh simplification by vertex clustering on a uniform grid (numpy only)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

_KEY_BITS = 21  # grid cells per axis up to 2**21 -> three axes pack into one int64


def cluster_vertices(
    vertices: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    cell_m: float,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Snap vertices to a grid of ``cell_m`` cubes and rebuild the faces.

    Every vertex is replaced by the mean of the vertices in its grid cell; faces whose
    corners fall into fewer than three distinct cells vanish, and duplicate faces (the same
    three cells, in any order) are kept once. Works on triangle soups (unmerged vertices).

    Args:
        vertices: (V, 3) float64, metres.
        faces: (F, 3) int64 indices into ``vertices``.
        cell_m: Grid cell edge, metres (> 0).

    Returns:
        ``(vertices, faces)``: (V', 3) float64 cell means and (F', 3) int64 faces.
    """
    lo = vertices.min(axis=0)
    extent = float((vertices.max(axis=0) - lo).max())
    cell = max(cell_m, extent / (2**_KEY_BITS - 2))
    cells = np.floor((vertices - lo) / cell).astype(np.int64)
    keys = (cells[:, 0] << (2 * _KEY_BITS)) | (cells[:, 1] << _KEY_BITS) | cells[:, 2]
    del cells
    unique_keys, inverse = np.unique(keys, return_inverse=True)
    del keys
    inverse = inverse.reshape(-1)
    counts = np.bincount(inverse, minlength=len(unique_keys)).astype(np.float64)
    new_vertices = np.empty((len(unique_keys), 3), dtype=np.float64)
    for axis in range(3):
        new_vertices[:, axis] = (
            np.bincount(inverse, weights=vertices[:, axis], minlength=len(unique_keys)) / counts
        )
    new_faces = inverse[faces]
    keep = (
        (new_faces[:, 0] != new_faces[:, 1])
        & (new_faces[:, 1] != new_faces[:, 2])
        & (new_faces[:, 0] != new_faces[:, 2])
    )
    new_faces = new_faces[keep]
    # one face per unordered triple, keeping the first occurrence's winding
    _, first = np.unique(np.sort(new_faces, axis=1), axis=0, return_index=True)
    new_faces = new_faces[np.sort(first)]
    used = np.zeros(len(new_vertices), dtype=bool)
    used[new_faces.reshape(-1)] = True
    remap = np.cumsum(used) - 1
    return new_vertices[used], remap[new_faces].astype(np.int64)


def surface_area(
    vertices: npt.NDArray[np.float64], faces: npt.NDArray[np.int64], chunk: int = 1 << 20
) -> float:
    """Total triangle area (m^2), computed in chunks of faces to bound memory."""
    total = 0.0
    for start in range(0, len(faces), chunk):
        tri = vertices[faces[start : start + chunk]]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        total += 0.5 * float(np.linalg.norm(cross, axis=1).sum())
    return total


def simplify_to_face_count(
    vertices: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    max_faces: int,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], float]:
    """Vertex-cluster a mesh until it has at most ``max_faces`` faces.

    The first cell size is chosen from the surface area so that a uniform triangulation
    with that edge length would have about ``max_faces`` faces; it grows by 1.4x until the
    bound holds.

    Args:
        vertices: (V, 3) float64, metres.
        faces: (F, 3) int64.
        max_faces: Upper bound on the output face count (>= 100).

    Returns:
        ``(vertices, faces, cell_m)``: the simplified mesh and the grid cell edge used, m.
    """
    area = surface_area(vertices, faces)
    cell = math.sqrt(max(2.0 * area / max_faces, 1e-18)) * 1.2
    while True:
        out_v, out_f = cluster_vertices(vertices, faces, cell)
        if len(out_f) <= max_faces:
            return out_v, out_f, cell
        cell *= 1.4
