"""Secondary-finger table: ray hits opposite each principal node and joint angle masks (eq. 7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.dmg.graph import DexterousManipulationGraph
from planners.dmg.raycast import SurfaceRays
from planners.planning.grasp import tangent_axes


@dataclass(frozen=True, eq=False)
class SecondaryTable:
    """Every (principal node, secondary node) pair a parallel grasp can form, as CSR arrays.

    For each principal node ``n1`` a ray from its contact along ``-n`` is cast; each point
    where it leaves the object is a possible secondary contact, mapped to its area and to
    every node of that area. The joint mask of a pair is ``A_1 ∩ A_2'`` of eq. (7): the bins
    (in ``n1``'s component frame) free for the principal finger whose finger direction, read
    as an angle in ``n2``'s component frame, is free for the secondary finger. Pairs with an
    empty joint mask are left out.

    Attributes:
        indptr: (N + 1,) int64, pairs of principal node ``n`` are ``indptr[n]:indptr[n+1]``.
        principal: (P,) int64, principal node of each pair.
        secondary: (P,) int64, secondary node of each pair.
        hit_in_object: (P, 3) float64, secondary contact (the ray's exit point), metres.
        opening_m: (P,) float64, distance from the principal contact to the hit, metres.
        outermost: (P,) bool, True if the hit is the last exit of its ray (the point a
            closing gripper meets first: the "most external intersection").
        joint: (P, K) bool, joint free mask in the principal node's component frame.
        outward_clear: (A,) bool per area, True if a ray from the area contact along ``+n``
            hits nothing (the gripper can close/open there directly).
    """

    indptr: npt.NDArray[np.int64]
    principal: npt.NDArray[np.int64]
    secondary: npt.NDArray[np.int64]
    hit_in_object: npt.NDArray[np.float64]
    opening_m: npt.NDArray[np.float64]
    outermost: npt.NDArray[np.bool_]
    joint: npt.NDArray[np.bool_]
    outward_clear: npt.NDArray[np.bool_]

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            getattr(self, name).setflags(write=False)

    @property
    def n_pairs(self) -> int:
        """Number of pairs ``P``."""
        return int(self.principal.shape[0])

    def pairs_of(self, node: int) -> npt.NDArray[np.int64]:
        """Pair indices whose principal node is ``node``."""
        return np.arange(self.indptr[node], self.indptr[node + 1], dtype=np.int64)


def map_angle_bins(
    graph: DexterousManipulationGraph,
    principal: npt.NDArray[np.int64],
    secondary: npt.NDArray[np.int64],
) -> npt.NDArray[np.int64]:
    """Bins of the secondary node's frame matching each bin of the principal node's frame.

    Args:
        graph: The DMG.
        principal: (P,) principal nodes.
        secondary: (P,) secondary nodes.

    Returns:
        (P, K) int64: entry ``[p, b]`` is the bin, in the component frame of
        ``secondary[p]``, of the finger direction of bin ``b`` at ``principal[p]``
        (both fingers share the direction). Directions and angles are converted with each
        node's tangent axes (:func:`planners.planning.grasp.tangent_axes`).
    """
    k = graph.params.n_angles
    res = graph.params.angle_res_rad
    phi = np.arange(k) * res
    u1, v1 = tangent_axes(graph, principal)  # (P, 3): bins at the principal node
    u2, v2 = tangent_axes(graph, secondary)  # bins at the secondary node
    d = np.cos(phi)[None, :, None] * u1[:, None, :] + np.sin(phi)[None, :, None] * v1[:, None, :]
    y2 = np.einsum("pkj,pj->pk", d, u2)
    z2 = np.einsum("pkj,pj->pk", d, v2)
    ang = np.mod(np.arctan2(z2, y2), 2.0 * np.pi)
    return np.asarray(np.rint(ang / res), dtype=np.int64) % k


def build_secondary_table(rays: SurfaceRays) -> SecondaryTable:
    """Cast one batch of inward rays (one per area with nodes) and build the pair table."""
    g = rays.graph
    k = g.params.n_angles
    areas = np.unique(g.node_area)
    origins = g.area_contacts_in_object[areas]
    normals = g.area_normals_in_object[areas]
    hits = rays.cast(origins, -normals)
    ex = np.flatnonzero(hits.exits)
    hit_area = rays.areas_of_points(hits.point[ex], hits.face_normal[ex])
    ray_of = hits.ray[ex]
    last_exit = np.zeros(ex.shape[0], dtype=bool)
    if ex.shape[0]:
        last_exit[np.r_[ray_of[1:] != ray_of[:-1], True]] = True
    clear = np.ones(g.n_areas, dtype=bool)
    clear[areas] = ~rays.any_hit(origins, normals)

    # hits per area, then pairs per principal node in node order
    area_pos = np.full(g.n_areas, -1, dtype=np.int64)
    area_pos[areas] = np.arange(areas.shape[0])
    p1: list[int] = []
    p2: list[int] = []
    hit_idx: list[int] = []
    starts = np.searchsorted(ray_of, np.arange(areas.shape[0] + 1))
    for n1 in range(g.n_nodes):
        r = int(area_pos[g.node_area[n1]])
        for h in range(int(starts[r]), int(starts[r + 1])):
            a2 = int(hit_area[h])
            if a2 < 0:
                continue
            for n2 in g.nodes_of_area(a2):
                p1.append(n1)
                p2.append(int(n2))
                hit_idx.append(h)
    principal = np.asarray(p1, dtype=np.int64)
    secondary = np.asarray(p2, dtype=np.int64)
    hidx = np.asarray(hit_idx, dtype=np.int64)
    if principal.shape[0]:
        mapped = map_angle_bins(g, principal, secondary)
        joint = g.node_angles[principal] & np.take_along_axis(g.node_angles[secondary], mapped, 1)
    else:
        joint = np.zeros((0, k), dtype=bool)
    keep = joint.any(axis=1)
    principal, secondary, hidx, joint = principal[keep], secondary[keep], hidx[keep], joint[keep]
    points = hits.point[ex][hidx] if hidx.shape[0] else np.zeros((0, 3))
    indptr = np.searchsorted(principal, np.arange(g.n_nodes + 1)).astype(np.int64)
    return SecondaryTable(
        indptr=indptr,
        principal=principal,
        secondary=secondary,
        hit_in_object=np.asarray(points, dtype=np.float64).reshape(-1, 3),
        opening_m=np.asarray(hits.distance[ex][hidx], dtype=np.float64),
        outermost=np.asarray(last_exit[hidx], dtype=bool),
        joint=np.ascontiguousarray(joint),
        outward_clear=clear,
    )
