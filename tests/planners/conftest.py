"""Hand-made DMGs with known answers (no dependence on the DMG builder)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
import trimesh
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from planners.dmg.angles import circular_runs
from planners.dmg.graph import DexterousManipulationGraph
from planners.dmg.params import DmgParams

BlockFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def box_graph(
    size_m: tuple[float, float, float] = (0.06, 0.04, 0.03),
    res_m: float = 0.01,
    block: BlockFn | None = None,
    angle_res_deg: float = 5.0,
) -> tuple[DexterousManipulationGraph, trimesh.Trimesh]:
    """A DMG of a box with one area per grid cell of each face, by construction.

    Every finger angle is free unless ``block(contact, normal) -> (K,) bool`` marks bins
    blocked; an area whose free bins form several circular runs gets one node per run. Nodes
    of 4-adjacent cells of one face are connected if their angle sets intersect; faces are
    not connected to each other (so a plain box has one component per face).
    Frames: x = face normal, y = a fixed axis in the face, z = x cross y.
    """
    params = DmgParams(area_res_m=res_m, angle_res_rad=np.radians(angle_res_deg))
    k = params.n_angles
    size = np.asarray(size_m)
    contacts, normals, face_of, cell = [], [], [], []
    faces = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            faces.append((axis, sign))
    for f, (axis, sign) in enumerate(faces):
        u, v = [a for a in range(3) if a != axis]
        nu, nv = round(size[u] / res_m), round(size[v] / res_m)
        for i in range(nu):
            for j in range(nv):
                p = np.zeros(3)
                p[axis] = size[axis] if sign > 0 else 0.0
                p[u], p[v] = (i + 0.5) * size[u] / nu, (j + 0.5) * size[v] / nv
                n = np.zeros(3)
                n[axis] = sign
                contacts.append(p)
                normals.append(n)
                face_of.append(f)
                cell.append((i, j))
    contacts_a = np.asarray(contacts)
    normals_a = np.asarray(normals)
    angles = np.ones((len(contacts), k), dtype=bool)
    if block is not None:
        for a in range(len(contacts)):
            angles[a] &= ~block(contacts_a[a], normals_a[a])
    frames = []
    for axis, sign in faces:
        x = np.zeros(3)
        x[axis] = sign
        y = np.zeros(3)
        y[(axis + 1) % 3] = 1.0
        frames.append(np.stack([x, y, np.cross(x, y)]))
    # nodes: one per circular run of free bins of each area (split angular components)
    node_area_l, node_masks = [], []
    for a in range(len(contacts)):
        for run in circular_runs(angles[a]):
            m = np.zeros(k, dtype=bool)
            m[run] = True
            node_area_l.append(a)
            node_masks.append(m)
    node_area = np.asarray(node_area_l, dtype=np.int64)
    node_angles = np.asarray(node_masks, dtype=bool).reshape(-1, k)
    nn = len(node_area)
    rows: list[list[int]] = [[] for _ in range(nn)]
    for n in range(nn):
        for m in range(nn):
            a, b = node_area[n], node_area[m]
            adjacent = abs(cell[a][0] - cell[b][0]) + abs(cell[a][1] - cell[b][1]) == 1
            if face_of[a] == face_of[b] and adjacent and (node_angles[n] & node_angles[m]).any():
                rows[n].append(m)
    indptr = np.cumsum([0] + [len(r) for r in rows]).astype(np.int64)
    indices = np.asarray([m for r in rows for m in sorted(r)], dtype=np.int64)
    adj = csr_matrix((np.ones(indices.shape[0]), indices, indptr), shape=(nn, nn))
    _, labels = connected_components(adj, directed=False)
    order: dict[int, int] = {}
    for n in range(nn):
        order.setdefault(int(labels[n]), len(order))
    node_component = np.asarray([order[int(c)] for c in labels], dtype=np.int64)
    comp_frames = np.zeros((len(order), 3, 3))
    for n in range(nn):
        comp_frames[node_component[n]] = frames[face_of[node_area[n]]]
    graph = DexterousManipulationGraph(
        params=params,
        object_name="handmade-box",
        object_digest="0" * 64,
        area_contacts_in_object=contacts_a,
        area_normals_in_object=normals_a,
        area_diameters_m=np.full(len(contacts), res_m * np.sqrt(2)),
        node_area=node_area,
        node_angles=node_angles,
        node_component=node_component,
        indptr=indptr,
        indices=indices,
        component_frames=comp_frames,
    )
    mesh = trimesh.creation.box(bounds=np.stack([np.zeros(3), size]))
    return graph, mesh


@pytest.fixture(scope="session")
def handmade_box() -> tuple[DexterousManipulationGraph, trimesh.Trimesh]:
    """The plain hand-made box DMG (60 x 40 x 30 mm, 10 mm cells, 5 degree bins)."""
    return box_graph()


@pytest.fixture(scope="session")
def make_box_graph() -> Callable[..., tuple[DexterousManipulationGraph, trimesh.Trimesh]]:
    """The :func:`box_graph` factory."""
    return box_graph


@pytest.fixture(scope="session")
def builtin_context() -> Callable[[str], object]:
    """Factory of (cached) PlannerContexts of built-in objects, DMGs at default parameters."""
    from planners.dmg.build import build_dmg
    from planners.mesh.objects import load_builtin
    from planners.planning.context import PlannerContext

    cache: dict[str, PlannerContext] = {}

    def get(name: str) -> PlannerContext:
        if name not in cache:
            mesh = load_builtin(name)
            cache[name] = PlannerContext(build_dmg(mesh, DmgParams(), name), mesh).warm_up()
        return cache[name]

    return get
