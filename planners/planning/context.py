"""Per-graph planning caches: ray intersector, secondary-finger table, search structure."""

from __future__ import annotations

import time
from functools import cached_property

import numpy as np
import numpy.typing as npt
import trimesh

from planners.dmg.graph import DexterousManipulationGraph
from planners.dmg.raycast import SurfaceRays
from planners.planning.inhand_search import InHandSearch
from planners.planning.secondary import SecondaryTable, build_secondary_table


class PlannerContext:
    """Everything that planning queries on one (graph, mesh) share, built once, lazily.

    Holds the ray intersector (one per mesh), the secondary-finger table with its joint
    masks (one batch of rays for all areas) and the in-hand search structure. Nothing in
    the graph is modified; repeated queries only read these caches.

    Args:
        graph: The DMG.
        mesh: The object mesh in metres, the one ``graph`` was built from.
    """

    def __init__(self, graph: DexterousManipulationGraph, mesh: trimesh.Trimesh) -> None:
        self.graph = graph
        self.mesh = mesh
        self.timings_s: dict[str, float] = {}

    @cached_property
    def rays(self) -> SurfaceRays:
        """Ray queries on the mesh (intersector built once)."""
        t0 = time.perf_counter()
        rays = SurfaceRays(self.mesh, self.graph)
        self.timings_s["intersector"] = time.perf_counter() - t0
        return rays

    @cached_property
    def table(self) -> SecondaryTable:
        """The secondary-finger table (eq. 7 joint masks) of every principal node."""
        rays = self.rays
        t0 = time.perf_counter()
        table = build_secondary_table(rays)
        self.timings_s["secondary_table"] = time.perf_counter() - t0
        return table

    @cached_property
    def search(self) -> InHandSearch:
        """The in-hand search structure (successor lists, bit masks)."""
        table = self.table
        t0 = time.perf_counter()
        s = InHandSearch(self.graph, table, np.asarray(self.mesh.convex_hull.vertices))
        s.successors("adjacent")
        _ = self.slide_bins, self.tangent_uv
        self.timings_s["search_index"] = time.perf_counter() - t0
        return s

    @cached_property
    def node_contacts(self) -> npt.NDArray[np.float64]:
        """(N, 3) node contacts, metres (the graph's property, materialised once)."""
        a = np.ascontiguousarray(self.graph.node_contacts_in_object, dtype=np.float64)
        a.setflags(write=False)
        return a

    @cached_property
    def node_normals(self) -> npt.NDArray[np.float64]:
        """(N, 3) unit outward node normals (materialised once)."""
        a = np.ascontiguousarray(self.graph.node_normals_in_object, dtype=np.float64)
        a.setflags(write=False)
        return a

    @cached_property
    def tangent_uv(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(N, 3) tangent axes ``u``, ``v`` of all nodes.

        See :func:`planners.planning.grasp.tangent_axes`.
        """
        from planners.planning.grasp import tangent_axes

        u, v = tangent_axes(self.graph, np.arange(self.graph.n_nodes))
        u.setflags(write=False)
        v.setflags(write=False)
        return u, v

    @cached_property
    def slide_bins(self) -> dict[tuple[int, int, int], int]:
        """Free bins for sliding through an area, per (area, principal comp, secondary comp).

        Entry ``(a, c1, c2)`` is a bit set (bit ``b`` = angle bin ``b``): the union of the
        joint masks of every pair whose principal node lies in area ``a`` and component
        ``c1`` and whose secondary node lies in component ``c2``. Missing keys mean no bin.
        """
        g, t = self.graph, self.table
        if t.n_pairs == 0:
            return {}
        c = g.n_components
        key = (g.node_area[t.principal] * c + g.node_component[t.principal]) * c
        key = key + g.node_component[t.secondary]
        uniq, inv = np.unique(key, return_inverse=True)
        union = np.zeros((uniq.shape[0], t.joint.shape[1]), dtype=bool)
        np.logical_or.at(union, inv, t.joint)
        packed = np.packbits(union, axis=1, bitorder="little")
        out: dict[tuple[int, int, int], int] = {}
        for u, row in zip(uniq.tolist(), packed, strict=True):
            area, rest = divmod(u, c * c)
            c1, c2 = divmod(rest, c)
            out[(area, c1, c2)] = int.from_bytes(row.tobytes(), "little")
        return out

    def warm_up(self) -> PlannerContext:
        """Build every cache now (for benchmarks and servers); returns ``self``."""
        _ = self.search
        return self
