"""build_dmg: known component counts, node splitting with wrap-around, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from planners.dmg.angles import circular_runs
from planners.dmg.build import build_dmg, component_frames, split_nodes
from planners.dmg.graph import DexterousManipulationGraph
from planners.dmg.params import DmgParams
from planners.mesh.objects import load_builtin


@pytest.fixture(scope="module")
def box_graph() -> DexterousManipulationGraph:
    return build_dmg(load_builtin("box"), DmgParams(), "box")


def test_box_has_six_components(box_graph: DexterousManipulationGraph) -> None:
    g = box_graph
    assert g.n_components == 6
    # every node of a face: a face's normal is its component frame's x
    for c in range(6):
        nodes = g.component_nodes(c)
        np.testing.assert_allclose(
            g.node_normals_in_object[nodes],
            g.component_frames[c, 0][None].repeat(len(nodes), 0),
            atol=1e-9,
        )


def test_box_faces_keep_the_angles_clearing_the_object(
    box_graph: DexterousManipulationGraph,
) -> None:
    # on a convex box nothing rises above a face: every angle is free everywhere
    assert box_graph.node_angles.all()
    assert box_graph.n_nodes == box_graph.n_areas


def test_graph_structure(box_graph: DexterousManipulationGraph) -> None:
    _check_structure(box_graph)


def _check_structure(g: DexterousManipulationGraph) -> None:
    n = g.n_nodes
    assert g.indptr[0] == 0 and g.indptr[-1] == len(g.indices)
    rows = np.repeat(np.arange(n), np.diff(g.indptr))
    for i in range(n):  # rows sorted, no self loops
        nb = g.neighbors(i)
        assert (np.diff(nb) > 0).all() and i not in nb
    pairs = set(zip(rows.tolist(), g.indices.tolist(), strict=True))
    assert all((j, i) in pairs for i, j in pairs)  # symmetric
    # edges only inside components, components numbered by smallest node id
    assert (g.node_component[rows] == g.node_component[g.indices]).all()
    firsts = [int(g.component_nodes(c)[0]) for c in range(g.n_components)]
    assert firsts == sorted(firsts)
    # node order: by area then by first bin of the run; angle sets are one run each
    assert (np.diff(g.node_area) >= 0).all()
    for i in range(n):
        assert len(circular_runs(g.node_angles[i])) == 1
    # rotation refinement: neighbours share an angle; translation: eq. (1)
    assert (g.node_angles[rows] & g.node_angles[g.indices]).any(axis=1).all()
    dn = np.linalg.norm(
        g.node_normals_in_object[rows] - g.node_normals_in_object[g.indices], axis=1
    )
    assert (dn <= g.params.normal_threshold).all()
    # frames orthonormal, right-handed
    f = g.component_frames
    np.testing.assert_allclose(
        f @ f.transpose(0, 2, 1), np.eye(3)[None].repeat(len(f), 0), atol=1e-12
    )
    np.testing.assert_allclose(np.cross(f[:, 0], f[:, 1]), f[:, 2], atol=1e-12)


def test_deterministic_bitwise() -> None:
    mesh = load_builtin("two-posts")
    p = DmgParams.from_edge_units(area_res_mm=15)
    a, b = build_dmg(mesh, p, "two-posts"), build_dmg(mesh.copy(), p, "two-posts")
    assert a.equals(b)
    assert set(a.timings_s) == {"sampling", "segmentation", "refinement", "total"}
    _check_structure(a)


def test_two_posts_gap_area_splits_into_two_nodes_along_y() -> None:
    g = build_dmg(load_builtin("two-posts"), DmgParams(), "two-posts")
    _check_structure(g)
    target = np.array([0.035, 0.040, 0.020])
    up = g.area_normals_in_object[:, 2] > 0.99
    d = np.linalg.norm(g.area_contacts_in_object - target, axis=1) + np.where(up, 0, 1)
    area = int(d.argmin())
    assert d[area] < 0.006
    nodes = g.nodes_of_area(area)
    assert len(nodes) == 2
    frame = g.component_frames[g.node_component[nodes[0]]]
    from planners.dmg.finger import finger_directions

    dirs = finger_directions(g.area_normals_in_object[area], frame, g.params.n_angles)
    for node in nodes:
        along_y = np.abs(dirs[g.node_angles[node]][:, 1])
        # the area contact is a few mm off the midpoint: allow up to 60 deg off y
        assert along_y.min() >= np.cos(np.radians(60)) - 1e-9
    # one node points to +y, the other to -y
    signs = {int(np.sign(dirs[g.node_angles[nd]][:, 1].mean())) for nd in nodes}
    assert signs == {1, -1}
    # the split nodes are not adjacent
    assert nodes[1] not in g.neighbors(int(nodes[0]))


def test_split_nodes_matches_circular_runs() -> None:
    rng = np.random.default_rng(1)
    masks = rng.random((300, 72)) < 0.7
    masks[0] = True
    masks[1] = False
    masks[2, :] = False
    masks[2, [70, 71, 0, 1]] = True  # one run across 0
    node_area, node_angles = split_nodes(masks)
    expected = []
    for a in range(len(masks)):
        for run in circular_runs(masks[a]):
            m = np.zeros(72, dtype=bool)
            m[run] = True
            expected.append((a, m))
    assert len(expected) == len(node_area)
    for (a, m), na, ang in zip(expected, node_area, node_angles, strict=True):
        assert a == na and np.array_equal(m, ang)
    assert (node_area == 2).sum() == 1


def test_component_frames_are_deterministic_and_orthonormal() -> None:
    x = np.array([[0.0, 0, 2], [1, 1, 0], [0.3, -0.2, 0.9]])
    f = component_frames(x)
    np.testing.assert_allclose(f[:, 0], x / np.linalg.norm(x, axis=1, keepdims=True))
    np.testing.assert_allclose(f[0, 1], [1, 0, 0])
    assert np.array_equal(f, component_frames(x))


@pytest.mark.parametrize("name", ["stairs", "mug", "cylinder"])
def test_builtins_build(name: str) -> None:
    g = build_dmg(load_builtin(name), DmgParams.from_edge_units(area_res_mm=20), name)
    _check_structure(g)
    assert g.n_nodes > 0 and g.n_components > 1


def test_scanned_like_meshes_build() -> None:
    import trimesh

    # not watertight (faces removed), duplicate vertices (unmerged), a degenerate face
    mug = load_builtin("mug")
    keep = np.ones(len(mug.faces), dtype=bool)
    keep[::37] = False
    v = mug.vertices[mug.faces[keep]].reshape(-1, 3)
    f = np.arange(len(v)).reshape(-1, 3)
    f = np.vstack([f, [[0, 0, 1]]])
    open_mesh = trimesh.Trimesh(v, f, process=False)
    g = build_dmg(open_mesh, DmgParams.from_edge_units(area_res_mm=20), "open-mug")
    _check_structure(g)
    assert g.n_nodes > 100


def test_mesh_in_millimetres_is_refused() -> None:
    import trimesh

    from planners.errors import MeshError

    with pytest.raises(MeshError, match="millimetres"):
        build_dmg(trimesh.creation.box(extents=[60, 40, 30]))


_DIGEST_CODE = """
import hashlib, sys
from planners.dmg.build import build_dmg
from planners.mesh.objects import load_builtin
from planners.dmg.params import DmgParams
g = build_dmg(load_builtin("mug"), DmgParams.from_edge_units(area_res_mm=20), "mug")
h = hashlib.sha256()
for name in ("area_contacts_in_object", "area_normals_in_object", "area_diameters_m",
             "node_area", "node_angles", "node_component", "indptr", "indices",
             "component_frames"):
    h.update(getattr(g, name).tobytes())
print(h.hexdigest())
"""


def test_bitwise_same_graph_in_another_process() -> None:
    # the compiled kernels and the 2-thread finger test (312 areas) give the same bits in a
    # fresh interpreter as here
    import subprocess
    import sys

    namespace: dict[str, object] = {}
    out = subprocess.run(
        [sys.executable, "-c", _DIGEST_CODE], capture_output=True, text=True, check=True
    ).stdout.strip()
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(_DIGEST_CODE, namespace)
    assert len(out) == 64 and out == buf.getvalue().strip()


def test_components_match_scipy_numbered_by_smallest_node() -> None:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from planners.dmg.kernels.graph import components

    rng = np.random.default_rng(3)
    for n, m in [(1, 0), (10, 3), (200, 150), (500, 900)]:
        u, v = rng.integers(0, n, m), rng.integers(0, n, m)
        k, labels = components(n, u.astype(np.int64), v.astype(np.int64))
        k_ref, ref = connected_components(coo_matrix((np.ones(m), (u, v)), shape=(n, n)))
        assert k == k_ref
        np.testing.assert_array_equal(labels, ref)  # scipy numbers them by smallest node too
