"""Dense deterministic surface sampling of a triangle mesh (sub-triangle centroids)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import trimesh

from planners.dmg.kernels import sampling as _ks
from planners.dmg.params import MAX_OBJECT_SIZE_M
from planners.errors import MeshError

#: Refuse to sample more points than this (memory and time stay bounded).
MAX_SAMPLES = 3_000_000

#: Default sample spacing is ``area_res_m / SAMPLES_PER_AREA_RES`` (about that many squared
#: samples per surface area), so the work per area is the same at every resolution.
SAMPLES_PER_AREA_RES = 5.0

#: Triangles with less area than this (m^2) are degenerate and not sampled.
_MIN_TRIANGLE_AREA_M2 = 1e-14


@dataclass(frozen=True, eq=False)
class SurfaceSamples:
    """Samples of a mesh surface: one per sub-triangle of a regular triangle subdivision.

    Each mesh triangle ``t`` is cut into ``n_t**2`` similar sub-triangles (``n_t`` from its
    area and longest edge, so that each sub-triangle has about ``spacing_m**2`` of area) and
    carries one sample at each sub-triangle's centroid. No sample lies on a mesh edge, so
    neighbouring triangles never produce duplicates.

    Attributes:
        points: (N, 3) float64, sample positions, metres.
        normals: (N, 3) float64, unit outward normals (of the sample's mesh face).
        weights: (N,) float64, surface area each sample stands for, m^2 (sums to the area).
        triangle: (N,) int64, mesh face of each sample.
        sub_triangle: (N,) int64, the (sliver-bisected) triangle the sample was cut from.
        sub_scale: (N,) float64, ``+1/n`` or ``-1/n``: the sample's sub-triangle has edge
            vectors ``sub_scale * tri_edge1[sub_triangle]`` and ``... * tri_edge2[...]``
            (negative for the point-reflected "down" sub-triangles).
        tri_edge1: (T, 3) float64, first edge of each bisected triangle, metres.
        tri_edge2: (T, 3) float64, second edge of each bisected triangle, metres.
        cover: (N,) float64, every point of the sample's sub-triangle is within this
            distance of the sample (its largest centroid-to-vertex distance), metres.
        spacing_m: Nominal spacing ``h`` (``sqrt`` of the mean area per sample), metres.
        covering_radius_m: Every point of a sampled triangle is within this distance of a
            sample (the largest centroid-to-vertex distance of any sub-triangle), metres.
    """

    points: npt.NDArray[np.float64]
    normals: npt.NDArray[np.float64]
    weights: npt.NDArray[np.float64]
    triangle: npt.NDArray[np.int64]
    sub_triangle: npt.NDArray[np.int64]
    sub_scale: npt.NDArray[np.float64]
    tri_edge1: npt.NDArray[np.float64]
    tri_edge2: npt.NDArray[np.float64]
    cover: npt.NDArray[np.float64]
    spacing_m: float
    covering_radius_m: float

    def __post_init__(self) -> None:
        n = self.points.shape[0]
        if self.normals.shape != (n, 3):
            raise ValueError(f"normals must have shape ({n}, 3)")
        for name in ("weights", "triangle", "sub_triangle", "sub_scale", "cover"):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"{name} must have shape ({n},)")

    @property
    def n_samples(self) -> int:
        """Number of samples ``N``."""
        return int(self.points.shape[0])

    def refine(
        self, subdiv: int, which: npt.NDArray[np.int64] | None = None
    ) -> npt.NDArray[np.float64]:
        """Finer samples: each sub-triangle cut again into ``subdiv**2`` similar ones.

        The children of sample ``s`` are rows ``s*subdiv**2 ... (s+1)*subdiv**2 - 1`` (for
        ``which`` given, of the selected samples in that order); their covering radius is
        ``covering_radius_m / subdiv`` and each lies within ``covering_radius_m`` of its
        parent sample.

        Args:
            subdiv: Subdivision factor ``m >= 1``.
            which: (S,) int64, samples to refine; all when ``None``.

        Returns:
            (S * m**2, 3) float64, metres.
        """
        idx = np.arange(self.n_samples) if which is None else np.asarray(which)
        if subdiv == 1:
            return self.points[idx]
        uv, _ = centroid_pattern(subdiv)  # (m^2, 2) in units of the parent sub-triangle
        t = self.sub_triangle[idx]
        s = self.sub_scale[idx, None]
        e1 = self.tri_edge1[t] * s
        e2 = self.tri_edge2[t] * s
        origin = self.points[idx] - (e1 + e2) / 3.0
        out = (
            origin[:, None, :]
            + uv[None, :, 0, None] * e1[:, None, :]
            + uv[None, :, 1, None] * e2[:, None, :]
        )
        return out.reshape(-1, 3)


def default_spacing_m(area_res_m: float) -> float:
    """Sample spacing ``h`` used when ``DmgParams.sample_spacing_m`` is ``None``, metres."""
    return area_res_m / SAMPLES_PER_AREA_RES


def check_mesh(mesh: trimesh.Trimesh) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Validate a mesh for DMG generation and return its vertices and faces.

    Returns:
        (V, 3) float64 vertices in metres and (F, 3) int64 faces.

    Raises:
        MeshError: not a triangle mesh, empty, non-finite, or larger than
            :data:`planners.dmg.params.MAX_OBJECT_SIZE_M` (usually a mesh in millimetres).
    """
    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshError(
            f"expected a trimesh.Trimesh, got {type(mesh).__name__}; load the file with "
            "trimesh.load(path, force='mesh')"
        )
    vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshError("mesh has no triangles; give a triangle mesh with at least one face")
    if len(faces) == 0 or len(vertices) == 0:
        raise MeshError("mesh is empty (no faces); give a triangle mesh with at least one face")
    if not np.isfinite(vertices).all():
        raise MeshError("mesh has NaN or infinite vertices; repair the mesh file")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError("mesh faces index missing vertices; repair the mesh file")
    diag = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    if diag > MAX_OBJECT_SIZE_M:
        raise MeshError(
            f"object is {diag:.3g} m across (over {MAX_OBJECT_SIZE_M:g} m); a gripper cannot "
            "hold it. Is the mesh in millimetres? Scale it to metres (e.g. --units mm)"
        )
    if diag == 0.0:
        raise MeshError("mesh has zero size (all vertices coincide); give a real object")
    return vertices, faces


def sample_surface(mesh: trimesh.Trimesh, spacing_m: float) -> SurfaceSamples:
    """Sample a mesh surface densely and deterministically (no randomness).

    Thin triangles are first cut into well-shaped ones (see
    :func:`planners.dmg.kernels.sampling.split_slivers`; longest
    edge ``L``, area ``A``). Triangle ``t`` is then subdivided ``n_t = round(sqrt(A_t)/h)``
    times per edge into similar sub-triangles, each giving one sample at its centroid with the
    face's normal. Triangles with ``n_t = 0`` (area under about ``h**2/4``) get 0 or 1 sample
    by deterministic error diffusion. Density is about one sample per ``h**2``; the covering
    radius (reported) is about ``h`` on sampled triangles, and unsampled tiny triangles are
    covered by the samples of their neighbours (within a few ``h``).

    Args:
        mesh: The object, metres, outward-oriented faces.
        spacing_m: Spacing ``h``, metres.

    Returns:
        The samples, ordered by (bisected) triangle then sub-triangle (deterministic).

    Raises:
        MeshError: invalid mesh (see :func:`check_mesh`) or more than :data:`MAX_SAMPLES`
            samples would be needed.
    """
    vertices, faces = check_mesh(mesh)
    if not (math.isfinite(spacing_m) and spacing_m > 0):
        raise MeshError(f"sample spacing must be positive, got {spacing_m!r}")
    tri = vertices[faces]  # (F, 3, 3)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    dbl_area = np.linalg.norm(cross, axis=1)
    good = dbl_area > 2.0 * _MIN_TRIANGLE_AREA_M2
    if not good.any():
        raise MeshError("every face of the mesh is degenerate (zero area); repair the mesh")
    face_ids = np.flatnonzero(good)
    normals_f = cross[good] / dbl_area[good, None]
    total_area = 0.5 * float(dbl_area[good].sum())
    estimate = total_area / spacing_m**2
    if estimate > MAX_SAMPLES:
        raise MeshError(_too_many(total_area, spacing_m, int(estimate)))
    tri, owner = _ks.split_slivers(np.ascontiguousarray(tri[good]), float(spacing_m))
    e1, e2, n, tri_w, tri_cover = _ks.subdivide(tri, float(spacing_m))
    counts = n * n
    total = int(counts.sum())
    if total > MAX_SAMPLES:
        raise MeshError(_too_many(total_area, spacing_m, total))
    covering = float(tri_cover[n > 0].max())

    # triangles by subdivision count, each giving its sub-triangle centroids
    points, scale, t = _ks.emit_samples(tri, e1, e2, n)
    return SurfaceSamples(
        points=points,
        normals=np.take(normals_f[owner], t, axis=0),
        weights=tri_w[t],
        triangle=face_ids[owner][t],
        sub_triangle=t,
        sub_scale=scale,
        tri_edge1=e1,
        tri_edge2=e2,
        cover=tri_cover[t],
        spacing_m=float(math.sqrt(total_area / total)),
        covering_radius_m=covering,
    )


def _too_many(area_m2: float, spacing_m: float, count: int) -> str:
    return (
        f"sampling {area_m2 * 1e4:.3g} cm^2 of surface at {spacing_m * 1e3:.3g} mm spacing "
        f"needs about {count:,} samples (limit {MAX_SAMPLES:,}); use a coarser area "
        "resolution or a larger sample_spacing_m"
    )


def centroid_pattern(m: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """Sub-triangle centroids of the unit triangle cut ``m`` times per edge.

    Returns:
        (m**2, 2) barycentric (u, v) of the centroids and (m**2,) bool, True for the "up"
        sub-triangles (translates of the parent), False for the point-reflected ones.
    """
    k = np.arange(m * m)
    i, j = k // m, k % m
    up = (i + j) < m
    # up (i, j): centroid ((i+1/3)/m, (j+1/3)/m); the other half of the parallelogram cell
    # maps (i, j) to the down triangle (m-1-i, m-1-j) with centroid ((m-i-1/3)/m, ...).
    fu = np.where(up, i + 1.0 / 3.0, m - i - 1.0 / 3.0) / m
    fv = np.where(up, j + 1.0 / 3.0, m - j - 1.0 / 3.0) / m
    return np.stack([fu, fv], axis=1), up
