"""Ray casts on the object mesh (one intersector per mesh) and hit-to-area mapping."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import trimesh
from scipy.spatial import cKDTree

from planners.dmg.graph import DexterousManipulationGraph

#: Ray origins are moved this far along the ray so that the start surface is not hit again.
RAY_EPS_M = 1e-5


def make_intersector(mesh: trimesh.Trimesh) -> Any:
    """Build a ray intersector for ``mesh``: Embree (embreex) when installed, else trimesh's.

    Construction is the expensive step (a BVH over every triangle); callers build it once
    per mesh and reuse it for every ray (see :class:`SurfaceRays`).
    """
    try:
        from trimesh.ray.ray_pyembree import RayMeshIntersector

        return RayMeshIntersector(mesh)
    except (ImportError, ValueError):  # embreex missing or unusable
        from trimesh.ray.ray_triangle import RayMeshIntersector as TriangleIntersector

        return TriangleIntersector(mesh)


@dataclass(frozen=True)
class RayHits:
    """All surface crossings of a batch of rays.

    Attributes:
        ray: (H,) int64, the ray of each hit.
        point: (H, 3) float64, hit points in the object frame, metres.
        distance: (H,) float64, distance from the ray's (un-offset) origin, metres.
        face_normal: (H, 3) float64, outward unit normal of the hit triangle.
        exits: (H,) bool, True where the ray leaves the object (face normal along the ray).
    """

    ray: npt.NDArray[np.int64]
    point: npt.NDArray[np.float64]
    distance: npt.NDArray[np.float64]
    face_normal: npt.NDArray[np.float64]
    exits: npt.NDArray[np.bool_]


class SurfaceRays:
    """Batched ray queries on one mesh, with hit points mapped to the areas of one DMG.

    The intersector and the KD-tree over area contacts are built once, in the constructor.

    Args:
        mesh: The object mesh (metres), the one the graph was built from.
        graph: The DMG whose areas hits are mapped to.
    """

    def __init__(self, mesh: trimesh.Trimesh, graph: DexterousManipulationGraph) -> None:
        self.mesh = mesh
        self.graph = graph
        self.intersector = make_intersector(mesh)
        self._tree = cKDTree(graph.area_contacts_in_object)
        self._face_normals = np.asarray(mesh.face_normals, dtype=np.float64)
        self._tri_v0 = np.asarray(mesh.triangles[:, 0], dtype=np.float64)
        self._max_area_dist = np.maximum(graph.area_diameters_m, graph.params.area_res_m)

    def cast(
        self, origins: npt.ArrayLike, directions: npt.ArrayLike, max_distance_m: float = np.inf
    ) -> RayHits:
        """Every crossing of rays with the surface, sorted by ray then distance.

        Args:
            origins: (R, 3) ray origins (metres); each is offset by ``RAY_EPS_M`` along its ray.
            directions: (R, 3) unit ray directions.
            max_distance_m: Hits farther than this are dropped.
        """
        o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        if o.shape[0] == 0:
            z3 = np.zeros((0, 3))
            return RayHits(np.zeros(0, np.int64), z3, np.zeros(0), z3, np.zeros(0, bool))
        loc, idx_ray, idx_tri = self.intersector.intersects_location(
            o + RAY_EPS_M * d, d, multiple_hits=True
        )
        idx_ray = np.asarray(idx_ray, dtype=np.int64)
        loc = np.asarray(loc, dtype=np.float64).reshape(-1, 3)
        fn = self._face_normals[np.asarray(idx_tri, dtype=np.int64)]
        dist = np.einsum("ij,ij->i", loc - o[idx_ray], d[idx_ray])
        keep = (dist > 0.5 * RAY_EPS_M) & (dist <= max_distance_m)
        order = np.lexsort((dist[keep], idx_ray[keep]))
        sel = np.flatnonzero(keep)[order]
        exits = np.einsum("ij,ij->i", fn[sel], d[idx_ray[sel]]) > 0.0
        return RayHits(idx_ray[sel], loc[sel], dist[sel], fn[sel], exits)

    def any_hit(self, origins: npt.ArrayLike, directions: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """(R,) bool: True where the ray (origin offset by ``RAY_EPS_M``) hits the surface.

        Used as the outward test of direct regrasps: a ray from a contact along ``+n`` that
        hits anything means the gripper cannot close (or open) there directly.
        """
        hits = self.cast(origins, directions)
        out = np.zeros(np.asarray(origins).reshape(-1, 3).shape[0], dtype=bool)
        out[hits.ray] = True
        return out

    def areas_of_points(
        self, points: npt.ArrayLike, face_normals: npt.ArrayLike, min_cos: float = 0.3
    ) -> npt.NDArray[np.int64]:
        """Area of each surface point: the nearest area contact whose normal agrees.

        Args:
            points: (H, 3) surface points, metres.
            face_normals: (H, 3) outward unit normals of the surface at the points.
            min_cos: Minimum cosine between the area normal and the point's normal.

        Returns:
            (H,) int64 area indices, -1 where no area with a matching normal lies within
            ``max(area diameter, r_area)`` (e.g. a tiny face that lost its area).
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        fn = np.asarray(face_normals, dtype=np.float64).reshape(-1, 3)
        out = np.full(p.shape[0], -1, dtype=np.int64)
        if p.shape[0] == 0:
            return out
        k = min(12, self.graph.n_areas)
        dist, idx = self._tree.query(p, k=k)
        dist, idx = dist.reshape(p.shape[0], k), idx.reshape(p.shape[0], k)
        cos = np.einsum("hkj,hj->hk", self.graph.area_normals_in_object[idx], fn)
        ok = (cos >= min_cos) & (dist <= self._max_area_dist[idx])
        first = np.argmax(ok, axis=1)
        has = ok[np.arange(p.shape[0]), first]
        out[has] = idx[np.arange(p.shape[0]), first][has]
        return out

    def drop_onto_surface(
        self, points: npt.ArrayLike, normal: npt.ArrayLike, tol_m: float
    ) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Whether points lie on an outward-facing surface along ``normal``, within ``tol_m``.

        One ray per point from ``p + 2 tol n`` along ``-n``: a point is on the surface when
        the first crossing enters the object (face normal against the ray) within ``tol_m``
        of the point along ``n``. Cheaper than a closest-point query (one batched ray cast)
        and stricter next to holes: a point over a gap is off the surface even if a face
        edge lies within ``tol_m`` sideways.

        Args:
            points: (S, 3) points, metres.
            normal: (3,) unit outward normal of the plane the points should lie on.
            tol_m: Tolerance along the normal, metres.

        Returns:
            ``ok`` (S,) bool, the hit points (S, 3) and their face normals (S, 3) (the
            points themselves and ``normal`` where not ``ok``).
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        n = np.asarray(normal, dtype=np.float64).reshape(3)
        lift = 2.0 * tol_m
        origins = p + lift * n
        dirs = np.broadcast_to(-n, p.shape)
        tri = np.asarray(self.intersector.intersects_first(origins, dirs), dtype=np.int64)
        ok = tri >= 0
        fn = np.broadcast_to(n, p.shape).copy()
        hit = p.copy()
        if ok.any():
            f = self._face_normals[tri[ok]]
            v0 = self._tri_v0[tri[ok]]
            denom = f @ -n  # f . d with d = -n: negative when the ray enters
            enters = denom < -1e-9
            t = np.einsum("ij,ij->i", f, v0 - origins[ok]) / np.where(enters, denom, -1.0)
            good = enters & (np.abs(t - lift) <= tol_m)
            idx = np.flatnonzero(ok)
            ok[idx[~good]] = False
            sel = idx[good]
            fn[sel] = f[good]
            hit[sel] = origins[sel] - t[good, None] * n
        return ok, hit, fn

    def closest_surface_point(
        self, points: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Closest mesh points, their distances (metres) and outward face normals."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        closest, dist, tri = trimesh.proximity.closest_point(self.mesh, p)
        return (
            np.asarray(closest, dtype=np.float64),
            np.asarray(dist, dtype=np.float64),
            self._face_normals[np.asarray(tri, dtype=np.int64)],
        )
