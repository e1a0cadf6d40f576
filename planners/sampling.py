"""Dense deterministic surface sampling of a triangle mesh (sub-triangle centroids)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import trimesh

from planners.errors import MeshError
from planners.params import MAX_OBJECT_SIZE_M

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
            :data:`planners.params.MAX_OBJECT_SIZE_M` (usually a mesh in millimetres).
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

    Thin triangles are first cut into well-shaped ones (see :func:`_split_slivers`; longest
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
    tri, owner = _split_slivers(tri[good], spacing_m)
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    cr = np.cross(e1, e2)
    dbl_area = np.sqrt(np.einsum("ij,ij->i", cr, cr))
    area = 0.5 * dbl_area
    expected = area / spacing_m**2
    n = np.where(expected < 1.0, 0, np.rint(np.sqrt(expected))).astype(np.int64)
    # Triangles smaller than about h^2 get 0 or 1 sample by error diffusion along the
    # (spatially coherent) triangle order; a kept one stands for the area since the last.
    tiny = np.flatnonzero(n == 0)
    tri_w = area / np.maximum(n, 1) ** 2
    if len(tiny):
        acc = np.floor(np.cumsum(expected[tiny]) + 0.5).astype(np.int64)
        keep = np.diff(np.concatenate([[0], acc])) > 0
        if not keep.any():
            keep[-1] = True
        group = np.maximum(np.cumsum(keep) - 1, 0)
        kept = tiny[keep]
        tri_w[tiny] = 0.0
        tri_w[kept] = np.bincount(group, weights=area[tiny], minlength=len(kept))
        n[kept] = 1
    counts = n * n
    total = int(counts.sum())
    if total > MAX_SAMPLES:
        raise MeshError(_too_many(total_area, spacing_m, total))
    centroid = (tri[:, 0] + tri[:, 1] + tri[:, 2]) / 3.0
    vd2 = [np.einsum("ij,ij->i", tri[:, k] - centroid, tri[:, k] - centroid) for k in range(3)]
    vdist = np.sqrt(np.maximum(np.maximum(vd2[0], vd2[1]), vd2[2]))
    tri_cover = vdist / np.maximum(n, 1)
    covering = float(tri_cover[n > 0].max())

    # group triangles by subdivision count: one broadcast per group
    order = np.argsort(n, kind="stable")
    n_sorted = n[order]
    cuts = np.flatnonzero(np.diff(n_sorted)) + 1
    groups = np.split(order, cuts)
    pts, scl, tid = [], [], []
    for g in groups:
        if n[g[0]] == 0:
            continue
        m = int(n[g[0]])
        uv, up = centroid_pattern(m)  # (m^2, 2), (m^2,)
        p = (
            tri[g, 0][:, None, :]
            + uv[None, :, 0, None] * e1[g][:, None, :]
            + uv[None, :, 1, None] * e2[g][:, None, :]
        )
        pts.append(p.reshape(-1, 3))
        scl.append(np.tile(np.where(up, 1.0, -1.0) / m, len(g)))
        tid.append(np.repeat(g, m * m))
    t = np.concatenate(tid)
    return SurfaceSamples(
        points=np.concatenate(pts),
        normals=np.take(normals_f[owner], t, axis=0),
        weights=tri_w[t],
        triangle=face_ids[owner][t],
        sub_triangle=t,
        sub_scale=np.concatenate(scl),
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


def _split_slivers(
    tri: npt.NDArray[np.float64], spacing_m: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Cut thin triangles into well-shaped ones, keeping orientation.

    Caps (an angle over 120 deg) are first split at the foot of their altitude; slivers
    (``L**2 > 3 * 2A`` and ``L > 2h``) are then cut into strips by lines parallel to their
    shortest edge, ``k = ceil(long side / max(short edge, 2h))`` strips.

    Returns:
        (T', 3, 3) triangles and (T',) int64 index of the input triangle each came from.
    """
    owner = np.arange(len(tri), dtype=np.int64)
    # --- caps: split at the altitude foot of the obtuse vertex
    lens = _edge_lengths_sq(tri)  # edge k is opposite vertex k
    k = lens.argmax(axis=1)
    rolled = _roll(tri, k)  # v0 opposite the longest edge
    d1, d2 = rolled[:, 1] - rolled[:, 0], rolled[:, 2] - rolled[:, 0]
    cosang = (d1 * d2).sum(1) / np.sqrt((d1**2).sum(1) * (d2**2).sum(1))
    cap = cosang < -0.5
    if cap.any():
        v0, v1, v2 = rolled[cap, 0], rolled[cap, 1], rolled[cap, 2]
        e = v2 - v1
        s = ((v0 - v1) * e).sum(1) / (e**2).sum(1)
        foot = v1 + s[:, None] * e
        tri = np.concatenate([tri[~cap], np.stack([v0, v1, foot], 1), np.stack([v0, foot, v2], 1)])
        owner = np.concatenate([owner[~cap], owner[cap], owner[cap]])
    # --- slivers: strips parallel to the shortest edge
    lens = _edge_lengths_sq(tri)
    l2 = lens.max(axis=1)
    dbl = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    thin = (l2 > 3.0 * dbl) & (l2 > 4.0 * spacing_m**2)
    if not thin.any():
        return tri, owner
    ts = _roll(tri[thin], lens[thin].argmin(axis=1))  # v0: the sharpest vertex
    a, b, c = ts[:, 0], ts[:, 1], ts[:, 2]
    short = np.sqrt(((c - b) ** 2).sum(1))
    long_ = np.sqrt(np.maximum(((b - a) ** 2).sum(1), ((c - a) ** 2).sum(1)))
    ks = np.clip(np.ceil(long_ / np.maximum(short, 2.0 * spacing_m)), 1, 100_000).astype(np.int64)
    cnt = 2 * ks - 1
    rep = np.repeat(np.arange(len(ts)), cnt)
    j = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    q = (j + 1) // 2  # strip index: points P_q, Q_q at fraction q/k from the apex
    kk = ks[rep].astype(np.float64)
    t0, t1 = q / kk, (q + 1 - (j == 0)) / kk
    t1 = np.where(j == 0, 1.0 / kk, t1)
    ar, br, cr = a[rep], b[rep], c[rep]
    p0, p1 = ar + t0[:, None] * (br - ar), ar + t1[:, None] * (br - ar)
    q0, q1 = ar + t0[:, None] * (cr - ar), ar + t1[:, None] * (cr - ar)
    odd = (j % 2 == 1)[:, None]
    first = p0  # apex (j == 0: t0 = 0, p0 = a), or P_q
    second = np.where(odd | (j == 0)[:, None], p1, q1)
    third = np.where(odd | (j == 0)[:, None], q1, q0)
    pieces = np.stack([first, second, third], 1)
    return np.concatenate([tri[~thin], pieces]), np.concatenate([owner[~thin], owner[thin][rep]])


def _edge_lengths_sq(tri: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(T, 3) squared edge lengths; edge k is opposite vertex k."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    return np.stack([((c - b) ** 2).sum(1), ((a - c) ** 2).sum(1), ((b - a) ** 2).sum(1)], 1)


def _roll(tri: npt.NDArray[np.float64], first: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
    """Cyclically reorder each triangle's vertices to start at ``first`` (keeps winding)."""
    rows = np.arange(len(tri))[:, None]
    return tri[rows, (first[:, None] + np.arange(3)[None, :]) % 3]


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
