"""The Dexterous Manipulation Graph as immutable numpy arrays (nodes, CSR edges, frames)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.dmg.angles import mask_to_intervals
from planners.dmg.params import DmgParams


@dataclass(frozen=True, eq=False)
class DexterousManipulationGraph:
    """A DMG: nodes are (contact area, angular component), edges are possible translations.

    Node numbering is stable: nodes are sorted by area index, then by the first free angle
    bin of their angular component, so the same object and parameters always give the same
    numbering.

    Attributes:
        params: The generation parameters.
        object_name: Name of the object (built-in name or mesh file stem).
        object_digest: SHA-256 (hex) of the object's mesh in metres (vertices and faces),
            so that a graph can be matched to the object it was built from.
        area_contacts_in_object: (A, 3) float64, metres. Contact point of each surface area:
            the surface point nearest to the area's centroid.
        area_normals_in_object: (A, 3) float64, unit outward normal of each area.
        area_diameters_m: (A,) float64, diameter of each area (2 x RMS distance of its
            samples to its centroid, x sqrt(2)); used to report the achieved resolution.
        node_area: (N,) int64, the area of each node.
        node_angles: (N, K) bool, the free finger angle bins of each node's angular
            component; bin k is angle ``k * params.angle_res_rad`` in the frame of the
            node's component.
        node_component: (N,) int64, connected component of each node, 0..C-1, numbered in
            order of their smallest node id.
        indptr: (N + 1,) int64, CSR row pointers of the symmetric adjacency.
        indices: (2E,) int64, CSR column indices, sorted within each row.
        component_frames: (C, 3, 3) float64, rows are the x (mean outward normal), y and z
            axes of each component's reference frame, in the object frame.
        timings_s: Wall time of the build stages, seconds (not part of equality).
    """

    params: DmgParams
    object_name: str
    object_digest: str
    area_contacts_in_object: npt.NDArray[np.float64]
    area_normals_in_object: npt.NDArray[np.float64]
    area_diameters_m: npt.NDArray[np.float64]
    node_area: npt.NDArray[np.int64]
    node_angles: npt.NDArray[np.bool_]
    node_component: npt.NDArray[np.int64]
    indptr: npt.NDArray[np.int64]
    indices: npt.NDArray[np.int64]
    component_frames: npt.NDArray[np.float64]
    timings_s: dict[str, float] = field(default_factory=dict)

    # ----------------------------------------------------------------- sizes
    @property
    def n_nodes(self) -> int:
        """Number of nodes ``|N|``."""
        return int(self.node_area.shape[0])

    @property
    def n_edges(self) -> int:
        """Number of undirected edges ``|E|``."""
        return int(self.indices.shape[0] // 2)

    @property
    def n_areas(self) -> int:
        """Number of surface areas (supervoxels), including areas that lost all nodes."""
        return int(self.area_contacts_in_object.shape[0])

    @property
    def n_components(self) -> int:
        """Number of connected components."""
        return int(self.component_frames.shape[0])

    # ------------------------------------------------------------- node views
    @property
    def node_contacts_in_object(self) -> npt.NDArray[np.float64]:
        """(N, 3) contact point of each node, metres."""
        return self.area_contacts_in_object[self.node_area]

    @property
    def node_normals_in_object(self) -> npt.NDArray[np.float64]:
        """(N, 3) unit outward normal of each node."""
        return self.area_normals_in_object[self.node_area]

    def neighbors(self, node: int) -> npt.NDArray[np.int64]:
        """Nodes adjacent to ``node`` (sorted)."""
        return self.indices[self.indptr[node] : self.indptr[node + 1]]

    def edges(self) -> npt.NDArray[np.int64]:
        """(E, 2) undirected edges with ``i < j``, sorted."""
        rows = np.repeat(np.arange(self.n_nodes, dtype=np.int64), np.diff(self.indptr))
        keep = rows < self.indices
        return np.stack([rows[keep], self.indices[keep]], axis=1)

    def angle_intervals_rad(self, node: int) -> list[tuple[float, float]]:
        """Free angles of ``node`` as closed intervals ``[lo, hi]`` in radians.

        An interval that wraps around 0 is returned with ``lo > hi`` (e.g. (350 deg, 10 deg)
        in radians); a node free at every angle gives ``[(0, 2*pi - r_angle)]``.
        """
        res = self.params.angle_res_rad
        return [(lo * res, hi * res) for lo, hi in mask_to_intervals(self.node_angles[node])]

    def nodes_of_area(self, area: int) -> npt.NDArray[np.int64]:
        """Nodes (angular components) of one area; empty if the area lost all angles."""
        lo, hi = np.searchsorted(self.node_area, [area, area + 1])
        return np.arange(lo, hi, dtype=np.int64)

    def component_nodes(self, component: int) -> npt.NDArray[np.int64]:
        """Nodes of one connected component."""
        return np.flatnonzero(self.node_component == component)

    def summary(self) -> dict[str, Any]:
        """Counts and parameters, for reports."""
        return {
            "object": self.object_name,
            "nodes": self.n_nodes,
            "edges": self.n_edges,
            "components": self.n_components,
            "areas": self.n_areas,
            "params": self.params.to_report(),
        }

    def equals(self, other: DexterousManipulationGraph) -> bool:
        """Bitwise equality of every array and parameter (timings excluded)."""
        names = (
            "area_contacts_in_object",
            "area_normals_in_object",
            "area_diameters_m",
            "node_area",
            "node_angles",
            "node_component",
            "indptr",
            "indices",
            "component_frames",
        )
        return (
            self.params == other.params
            and self.object_name == other.object_name
            and self.object_digest == other.object_digest
            and all(
                getattr(self, n).dtype == getattr(other, n).dtype
                and np.array_equal(getattr(self, n), getattr(other, n))
                for n in names
            )
        )
