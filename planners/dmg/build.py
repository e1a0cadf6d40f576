"""DMG generation (Algorithm 1): areas, translation/rotation refinement, node splitting."""

from __future__ import annotations

import functools
import hashlib
import time

import numpy as np
import numpy.typing as npt
import trimesh

from planners.dmg.finger import free_angle_masks
from planners.dmg.graph import DexterousManipulationGraph
from planners.dmg.kernels.graph import components, split_runs
from planners.dmg.params import DmgParams
from planners.dmg.sampling import check_mesh, default_spacing_m, sample_surface
from planners.dmg.segmentation import group_sums, segment_surface


def mesh_digest(mesh: trimesh.Trimesh) -> str:
    """SHA-256 (hex) of the mesh's float64 vertices (metres) and int64 faces bytes."""
    vertices, faces = check_mesh(mesh)
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    return h.hexdigest()


def component_frames(normals: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Reference frames from mean normals (paper section IV-B), deterministic.

    ``x`` is the normalised mean normal; ``y`` the world axis least aligned with ``x``
    (first of x, y, z on ties), made orthogonal to ``x`` (Gram-Schmidt); ``z = x cross y``.

    Args:
        normals: (C, 3) mean normals (need not be unit, must be non-zero).

    Returns:
        (C, 3, 3) float64, rows x, y, z.
    """
    x = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    axis = np.abs(x).argmin(axis=1)
    e = np.zeros_like(x)
    e[np.arange(len(x)), axis] = 1.0
    y = e - (e * x).sum(1, keepdims=True) * x
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=1)


def build_dmg(
    mesh: trimesh.Trimesh, params: DmgParams | None = None, name: str = "object"
) -> DexterousManipulationGraph:
    """Build the Dexterous Manipulation Graph of a mesh (Algorithm 1 of the paper).

    Steps: dense sampling (:mod:`planners.dmg.sampling`), areas and their adjacency
    (:mod:`planners.dmg.segmentation`), translation refinement (eq. 1: an edge is removed when
    ``||n_i - n_j|| > delta_n``), one reference frame per translation component, angular
    components per area (:mod:`planners.dmg.finger`; areas without a free angle lose their node),
    node splitting into circular runs of free bins (edges copied to every split node, none
    between them), rotation refinement (an edge is removed when the two nodes share no free
    bin; both are in the same frame) and the final connected components. A final component
    carries the frame of the translation component it came from.

    Pure and deterministic: the same mesh and parameters give a bitwise-identical graph.

    Args:
        mesh: The object, metres.
        params: Generation parameters (defaults: :class:`DmgParams`).
        name: Object name stored in the graph.

    Returns:
        The graph, with ``timings_s`` of "sampling", "segmentation", "refinement" and
        "total" (the build itself), plus "kernel_load" on the first call in a process.

    Raises:
        MeshError: the mesh cannot be used (empty, NaN, too large, too many samples).
    """
    t_load = time.perf_counter()
    first_use = load_kernels.cache_info().currsize == 0
    load_kernels()
    kernel_load_s = time.perf_counter() - t_load if first_use else None
    return _build(mesh, DmgParams() if params is None else params, name, kernel_load_s)


@functools.cache
def load_kernels() -> None:
    """Load (on the very first use ever: compile) the numba kernels of the build, once.

    numba compiles a kernel at its first call and caches it on disk; the first call in a
    process still loads it from there (~0.2 s). Building a 20 mm cube's DMG once per process
    does that up front, so that ``timings_s`` measure the build itself; :func:`build_dmg`
    reports the loading separately as ``timings_s["kernel_load"]`` on the call that paid it.
    """
    _build(trimesh.creation.box(extents=(0.02, 0.02, 0.02)), DmgParams(), "kernel-warm-up", None)


def _build(
    mesh: trimesh.Trimesh, params: DmgParams, name: str, kernel_load_s: float | None
) -> DexterousManipulationGraph:
    """:func:`build_dmg` without the one-time kernel loading (reported if given)."""
    t0 = time.perf_counter()
    digest = mesh_digest(mesh)
    spacing = params.sample_spacing_m or default_spacing_m(params.area_res_m)
    samples = sample_surface(mesh, spacing)
    t1 = time.perf_counter()
    seg = segment_surface(samples, params.area_res_m)
    t2 = time.perf_counter()
    n_areas = seg.n_areas
    normals = seg.normals
    # -- translation refinement (eq. 1) and translation components
    ei, ej = seg.edges[:, 0], seg.edges[:, 1]
    keep = np.linalg.norm(normals[ei] - normals[ej], axis=1) <= params.normal_threshold
    ei, ej = ei[keep], ej[keep]
    n_tc, tcomp = _components(n_areas, ei, ej)
    sums = group_sums(tcomp, normals, n_tc)
    # a component whose normals cancel (e.g. a closed ring) takes its first area's normal
    first_area = np.full(n_tc, n_areas, dtype=np.int64)
    np.minimum.at(first_area, tcomp, np.arange(n_areas))
    degenerate = np.linalg.norm(sums, axis=1) < 1e-9 * np.bincount(tcomp, minlength=n_tc)
    sums[degenerate] = normals[first_area[degenerate]]
    tframes = component_frames(sums)
    # -- angular components
    masks = free_angle_masks(
        seg.contacts, normals, tframes[tcomp], samples, (seg.order, seg.ptr), params
    )
    # -- split nodes into circular runs
    node_area, node_angles = split_nodes(masks)
    n_nodes = len(node_area)
    nodes_per_area = np.bincount(node_area, minlength=n_areas)
    node_start = np.concatenate([[0], np.cumsum(nodes_per_area)])
    # -- copy edges to split nodes, then rotation refinement
    ci, cj = nodes_per_area[ei], nodes_per_area[ej]
    pairs = ci * cj
    eidx = np.repeat(np.arange(len(ei)), pairs)
    local = np.arange(int(pairs.sum())) - np.repeat(np.cumsum(pairs) - pairs, pairs)
    cje = cj[eidx]
    u = node_start[ei[eidx]] + local // np.maximum(cje, 1)
    v = node_start[ej[eidx]] + local % np.maximum(cje, 1)
    share = (node_angles[u] & node_angles[v]).any(axis=1)
    u, v = u[share], v[share]
    # -- final components, renumbered by their smallest node id
    n_comp, comp = _components(n_nodes, u, v)
    first_node = np.full(n_comp, n_nodes, dtype=np.int64)
    np.minimum.at(first_node, comp, np.arange(n_nodes))
    rank = np.empty(n_comp, dtype=np.int64)
    rank[np.argsort(first_node, kind="stable")] = np.arange(n_comp)
    comp = rank[comp]
    comp_area = np.empty(n_comp, dtype=np.int64)
    comp_area[comp] = node_area
    frames = tframes[tcomp[comp_area]] if n_comp else np.zeros((0, 3, 3))
    indptr, indices = _csr(n_nodes, u, v)
    t3 = time.perf_counter()
    return DexterousManipulationGraph(
        params=params,
        object_name=name,
        object_digest=digest,
        area_contacts_in_object=np.ascontiguousarray(seg.contacts, dtype=np.float64),
        area_normals_in_object=np.ascontiguousarray(normals, dtype=np.float64),
        area_diameters_m=np.ascontiguousarray(seg.diameters, dtype=np.float64),
        node_area=node_area,
        node_angles=node_angles,
        node_component=comp.astype(np.int64),
        indptr=indptr,
        indices=indices,
        component_frames=np.ascontiguousarray(frames, dtype=np.float64),
        timings_s={
            "sampling": t1 - t0,
            "segmentation": t2 - t1,
            "refinement": t3 - t2,
            "total": t3 - t0,
            **({} if kernel_load_s is None else {"kernel_load": kernel_load_s}),
        },
    )


def split_nodes(
    masks: npt.NDArray[np.bool_],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
    """Split every area's free-angle mask into circular runs (Algorithm 5), compiled.

    Bin ``K-1`` and bin ``0`` are neighbours, so a run crossing 0 is one node. Nodes are
    ordered by area, then by the run's first bin (as :func:`planners.dmg.angles.circular_runs`);
    areas without a free bin get no node.

    Args:
        masks: (A, K) bool free bins.

    Returns:
        ``node_area`` (N,) int64 and ``node_angles`` (N, K) bool.
    """
    return split_runs(np.ascontiguousarray(masks, dtype=bool))


def _components(
    n: int, u: npt.NDArray[np.int64], v: npt.NDArray[np.int64]
) -> tuple[int, npt.NDArray[np.int64]]:
    """Connected components of the undirected graph with edges (u, v), numbered by smallest node."""
    n_comp, labels = components(n, np.asarray(u, dtype=np.int64), np.asarray(v, dtype=np.int64))
    return int(n_comp), labels


def _csr(
    n: int, u: npt.NDArray[np.int64], v: npt.NDArray[np.int64]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Symmetric CSR (indptr, indices) with rows sorted, from undirected edges."""
    rows = np.concatenate([u, v]).astype(np.int64)
    cols = np.concatenate([v, u]).astype(np.int64)
    key = np.unique(rows * max(n, 1) + cols)
    rows, cols = key // max(n, 1), key % max(n, 1)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))]).astype(np.int64)
    return indptr, cols.astype(np.int64)
