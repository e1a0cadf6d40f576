"""Per-graph planning caches: ray intersector, secondary-finger table, search structure."""

from __future__ import annotations

import time
from functools import cached_property

import trimesh

from planners.graph import DexterousManipulationGraph
from planners.inhand import InHandSearch
from planners.raycast import SurfaceRays
from planners.secondary import SecondaryTable, build_secondary_table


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
        s = InHandSearch(self.graph, table)
        s.successors("adjacent")
        self.timings_s["search_index"] = time.perf_counter() - t0
        return s

    def warm_up(self) -> PlannerContext:
        """Build every cache now (for benchmarks and servers); returns ``self``."""
        _ = self.search
        return self
