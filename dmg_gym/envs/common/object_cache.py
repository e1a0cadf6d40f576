"""Objects of the envs: mesh, DMG (cached in-process and on disk) and planner context."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
import trimesh

from dmg_gym.sim.convex import cache_dir
from planners.dmg.build import build_dmg, mesh_digest
from planners.dmg.graph import DexterousManipulationGraph
from planners.dmg.graph_io import load_graph, save_graph
from planners.dmg.params import DmgParams
from planners.errors import GraphFileError, UnknownObjectError
from planners.mesh.holdable import require_holdable
from planners.mesh.io import ObjectSpec, load_object, mesh_content_digest
from planners.mesh.objects import is_builtin
from planners.planning.antipodal import RegraspParams, antipodal_pairs
from planners.planning.context import PlannerContext

#: Spacing of :attr:`EnvObject.surface_points`, m.
SURFACE_SPACING_M = 0.002


@dataclass(frozen=True, eq=False)
class EnvObject:
    """An object ready for an env.

    Attributes:
        name: Built-in name or mesh file stem.
        sim_source: What the scene builder gets: the built-in name (exact box geoms) or the
            mesh (convex decomposition).
        mesh: Watertight mesh in metres, object frame (an open scan closed by
            :func:`planners.mesh.io.load_object`).
        graph: Its DMG.
        ctx: Planner context (ray caster, secondary-finger table).
        hull_vertices: (V, 3) vertices of the convex hull, object frame, metres.
        antipodal: (P,) bool, secondary-table pairs a gripper can close on directly.
    """

    name: str
    sim_source: str | trimesh.Trimesh
    mesh: trimesh.Trimesh
    graph: DexterousManipulationGraph
    ctx: PlannerContext
    hull_vertices: npt.NDArray[np.float64]
    antipodal: npt.NDArray[np.bool_]

    @functools.cached_property
    def surface_points(self) -> npt.NDArray[np.float64]:
        """(P, 3) mesh vertices subdivided until no edge exceeds :data:`SURFACE_SPACING_M`, m."""
        v, _ = trimesh.remesh.subdivide_to_size(
            self.mesh.vertices, self.mesh.faces, SURFACE_SPACING_M, 20
        )
        return np.asarray(v, dtype=np.float64)


def _graph_cache_path(mesh: trimesh.Trimesh, params: DmgParams) -> Path:
    h = hashlib.sha256(mesh_digest(mesh).encode())
    h.update(json.dumps(params.to_dict(), sort_keys=True).encode())
    return cache_dir().parent / "dmg" / f"{h.hexdigest()}.npz"


def cached_graph(
    mesh: trimesh.Trimesh, params: DmgParams, name: str, *, use_disk: bool = True
) -> DexterousManipulationGraph:
    """The DMG of ``mesh``: read from the on-disk cache or built and written there atomically.

    Args:
        mesh: Object mesh, metres.
        params: DMG parameters (part of the cache key with the mesh bytes).
        name: Object name stored in a freshly built graph.
        use_disk: Read/write ``<cache>/dmg/<sha256>.npz`` (``$DMG_GYM_CACHE_DIR`` or the
            user cache folder).
    """
    path = _graph_cache_path(mesh, params)
    if use_disk and path.is_file():
        with contextlib.suppress(GraphFileError):  # a stale/corrupt entry is rebuilt
            return load_graph(path)
    graph = build_dmg(mesh, params, name)
    if use_disk:
        with contextlib.suppress(OSError):  # a read-only cache only costs a rebuild
            save_graph(graph, path)
    return graph


@dataclass(frozen=True)
class _MeshKey:
    """A mesh passed as an object, keyed by its content (``trimesh.Trimesh`` is unhashable)."""

    digest: str
    mesh: trimesh.Trimesh = field(compare=False, repr=False)


def env_object(obj: ObjectSpec, params: DmgParams | None = None, units: str = "m") -> EnvObject:
    """Load an object for an env (cached per process by ``(obj, params, units)``).

    The mesh comes from :func:`planners.mesh.io.load_object` (an open scan is closed there,
    with a warning), then :func:`planners.mesh.holdable.require_holdable` refuses an
    object the gripper cannot hold before its DMG is built.

    Args:
        obj: Built-in object name, path of a mesh file, or a :class:`trimesh.Trimesh`
            (cached by a hash of its vertices and faces, so an equal mesh is loaded once).
        params: DMG parameters.
        units: Length unit of a mesh file's or mesh's coordinates: m, cm or mm.

    Returns:
        The :class:`EnvObject`; treat it as read-only (it is shared).

    Raises:
        UnholdableObjectError: the YuMi gripper cannot hold the object (one line: why and
            what size or shape would work).
        MeshError, UnknownObjectError, InvalidParameterError: from ``load_object``.
    """
    key: str | _MeshKey
    if isinstance(obj, trimesh.Trimesh):
        key = _MeshKey(mesh_content_digest(obj), obj)
    elif isinstance(obj, str | os.PathLike):
        key = os.fspath(obj)
    else:
        raise UnknownObjectError(
            f"object must be a built-in name, a mesh file path or a trimesh.Trimesh, not a "
            f"{type(obj).__name__}; pass one of those"
        )
    return _env_object(key, params, units)


@functools.lru_cache(maxsize=8)
def _env_object(key: str | _MeshKey, params: DmgParams | None, units: str) -> EnvObject:
    params = DmgParams() if params is None else params
    spec = key.mesh if isinstance(key, _MeshKey) else key
    mesh, name = load_object(spec, units)
    require_holdable(mesh, name)
    graph = cached_graph(mesh, params, name)
    ctx = PlannerContext(graph, mesh)
    anti = antipodal_pairs(ctx, RegraspParams())
    hull = np.asarray(mesh.convex_hull.vertices, dtype=np.float64)
    source: str | trimesh.Trimesh = spec if isinstance(spec, str) and is_builtin(spec) else mesh
    return EnvObject(name, source, mesh, graph, ctx, hull, anti)
