"""In-hand search on hand-made DMGs with known answers (box faces, blocked angles, splits)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import planners.dmg.raycast as raycast
from planners.dmg.angles import angle_to_bin
from planners.planning.context import PlannerContext
from planners.planning.grasp_map import map_grasp
from planners.planning.inhand_path import plan_in_hand
from planners.planning.inhand_search import CostModel
from planners.planning.primitives import Rotation, Translation, total_rotation, total_translation

K = 72
TOP = 0.03  # z of the box's top face (60 x 40 x 30 mm)


def top(x_mm: float, y_mm: float) -> np.ndarray:
    return np.array([x_mm, y_mm, TOP * 1e3]) * 1e-3


@pytest.fixture(scope="module")
def box_ctx(handmade_box):
    graph, mesh = handmade_box
    return PlannerContext(graph, mesh)


def check_sequence(ctx, seq, start, goal) -> None:
    """Invariants every in-hand plan must satisfy."""
    g, t = ctx.graph, ctx.table
    assert np.allclose(
        total_translation(seq.primitives),
        goal.grasp.contact_in_object - start.grasp.contact_in_object,
        atol=1e-9,
    )
    diff = math.remainder(
        total_rotation(seq.primitives) - (goal.angle_rad - start.angle_rad), 2 * math.pi
    )
    assert abs(diff) < 1e-9
    path = seq.path
    assert np.allclose(path[0].contact_m, start.grasp.contact_in_object)
    assert np.allclose(path[-1].contact_m, goal.grasp.contact_in_object)
    for w in path:
        b = int(angle_to_bin(math.radians(w.angle_deg), K))
        assert g.node_angles[w.node, b], "waypoint angle outside its node's angular set"
        pairs = [p for p in t.pairs_of(w.node) if t.secondary[p] == w.secondary_node]
        assert any(t.joint[p, b] for p in pairs), "secondary finger invalid at a waypoint"
    for a, b in itertools.pairwise(path):
        assert a.node == b.node or b.node in g.neighbors(a.node)


def test_box_straight_slide_is_one_translation(box_ctx) -> None:
    s = map_grasp(box_ctx, top(5, 5), angle_rad=math.radians(90))
    g = map_grasp(box_ctx, top(55, 5), angle_rad=math.radians(90))
    seq, why = plan_in_hand(box_ctx, s, g)
    assert seq is not None, why
    assert len(seq.primitives) == 1 and isinstance(seq.primitives[0], Translation)
    assert np.allclose(seq.primitives[0].vector_in_object, [0.05, 0, 0], atol=1e-9)
    check_sequence(box_ctx, seq, s, g)
    # the secondary finger slides on the bottom face, opposite the principal one
    for w in seq.path:
        assert w.secondary_contact_m[2] == pytest.approx(0.0, abs=1e-9)
        assert np.allclose(w.secondary_contact_m[:2], w.contact_m[:2], atol=1e-9)


def test_exact_off_centre_contacts_are_reached(box_ctx) -> None:
    s = map_grasp(box_ctx, top(3.2, 7.1), angle_rad=math.radians(92.5))
    g = map_grasp(box_ctx, top(51.7, 33.3), angle_rad=math.radians(181.0))
    seq, why = plan_in_hand(box_ctx, s, g)
    assert seq is not None, why
    check_sequence(box_ctx, seq, s, g)


def test_different_components_never_in_hand(box_ctx) -> None:
    s = map_grasp(box_ctx, top(5, 5), angle_rad=0.0)
    side = map_grasp(box_ctx, [0.06, 0.02, 0.015], angle_rad=0.0)  # the +x face
    seq, why = plan_in_hand(box_ctx, s, side)
    assert seq is None and "component" in why


def test_blocked_angle_forces_a_rotation(make_box_graph) -> None:
    # In the middle column of the top face (x in 20..40 mm) the angles 60..120 deg are blocked.
    def block(p, n):
        m = np.zeros(K, dtype=bool)
        if n[2] > 0 and 0.02 < p[0] < 0.04:
            m[12:25] = True
        return m

    graph, mesh = make_box_graph(block=block)
    ctx = PlannerContext(graph, mesh)
    s = map_grasp(ctx, top(5, 15), angle_rad=math.radians(90))
    g = map_grasp(ctx, top(55, 15), angle_rad=math.radians(90))
    for strategy in ("fewest-rotations", "closest-to-goal"):
        seq, why = plan_in_hand(ctx, s, g, strategy)
        assert seq is not None, why
        check_sequence(ctx, seq, s, g)
        rots = [p for p in seq.primitives if isinstance(p, Rotation)]
        assert len(rots) == 2  # away from the blocked range, then back
        assert abs(rots[0].angle_rad) < math.pi


def test_secondary_finger_blocks_a_straight_slide(make_box_graph) -> None:
    # On the bottom face, cells with 20 < x < 40 and y < 20 block every angle but 0 deg:
    # the secondary finger cannot follow a straight slide at y = 5 with the fingers at 90 deg.
    def block(p, n):
        m = np.zeros(K, dtype=bool)
        if n[2] < 0 and 0.02 < p[0] < 0.04 and p[1] < 0.02:
            m[1:] = True
        return m

    graph, mesh = make_box_graph(block=block)
    ctx = PlannerContext(graph, mesh)
    s = map_grasp(ctx, top(5, 5), angle_rad=math.radians(90))
    g = map_grasp(ctx, top(55, 5), angle_rad=math.radians(90))
    seq, why = plan_in_hand(ctx, s, g)
    assert seq is not None, why
    check_sequence(ctx, seq, s, g)
    ys = [w.contact_m[1] for w in seq.path]
    assert max(ys) > 0.02 or len([p for p in seq.primitives if isinstance(p, Rotation)]) >= 2


def test_pull_penalty_prefers_pushing(box_ctx) -> None:
    # Fingers at 0 deg point along +x; sliding toward +x is a pull.
    s = map_grasp(box_ctx, top(5, 15), angle_rad=0.0)
    g = map_grasp(box_ctx, top(55, 15), angle_rad=0.0)
    plain, _ = plan_in_hand(box_ctx, s, g)
    assert plain is not None and len(plain.primitives) == 1
    cost = CostModel(pull_penalty=10.0)
    seq, why = plan_in_hand(box_ctx, s, g, cost=cost)
    assert seq is not None, why
    check_sequence(box_ctx, seq, s, g)
    for a, b in zip(seq.path[:-1], seq.path[1:], strict=True):
        t = np.subtract(b.contact_m, a.contact_m)
        if np.linalg.norm(t) > 0:
            assert np.dot(a.finger_direction, t) <= 1e-12


def test_search_is_deterministic_and_read_only(make_box_graph) -> None:
    graph, mesh = make_box_graph()
    before = {
        n: getattr(graph, n).copy()
        for n in ("node_angles", "node_area", "indices", "indptr", "node_component")
    }
    for n in before:
        getattr(graph, n).setflags(write=False)  # any write attempt would raise
    results = []
    for _ in range(2):
        ctx = PlannerContext(graph, mesh)
        s = map_grasp(ctx, top(5, 5), angle_rad=math.radians(30))
        g = map_grasp(ctx, top(45, 35), angle_rad=math.radians(200))
        r1 = ctx.search.search(s.state, g.state)
        r2 = ctx.search.search(s.state, g.state)
        assert r1 == r2
        results.append(r1)
    assert results[0] == results[1]
    for n, arr in before.items():
        assert np.array_equal(getattr(graph, n), arr)


def test_split_nodes_align_with_ray_hits(make_box_graph) -> None:
    # Bottom-face areas get two angular components: 0..50 deg and 180..230 deg.
    def block(p, n):
        m = np.ones(K, dtype=bool)
        if n[2] < 0:
            m[0:11] = False
            m[36:47] = False
        return m

    graph, mesh = make_box_graph(block=block)
    ctx = PlannerContext(graph, mesh)
    t = ctx.table
    assert any(len(graph.nodes_of_area(a)) == 2 for a in range(graph.n_areas))
    top_nodes = [n for n in range(graph.n_nodes) if graph.node_normals_in_object[n][2] > 0]
    for n in top_nodes:
        pairs = t.pairs_of(n)
        assert len(pairs) == 2  # one per angular component of the opposite area
        for p in pairs:
            m = t.secondary[p]
            # the hit lies in the cell of the secondary node's area (no misalignment)
            c = graph.node_contacts_in_object[m]
            assert np.all(np.abs(t.hit_in_object[p][:2] - c[:2]) <= 0.005 + 1e-9)
            # eq. (7) on a box: bin b on top is bin -b on the bottom
            expect = graph.node_angles[n] & graph.node_angles[m][(-np.arange(K)) % K]
            assert np.array_equal(t.joint[p], expect)


def test_intersector_built_once_for_many_queries(make_box_graph, monkeypatch) -> None:
    calls = []
    real = raycast.make_intersector

    def counting(mesh):
        calls.append(1)
        return real(mesh)

    monkeypatch.setattr(raycast, "make_intersector", counting)
    graph, mesh = make_box_graph()
    ctx = PlannerContext(graph, mesh)
    rng = np.random.default_rng(7)
    for _ in range(20):
        a, b = rng.uniform(2, 38, size=2), rng.uniform(2, 38, size=2)
        s = map_grasp(ctx, top(a[0], a[1]), angle_rad=float(rng.uniform(0, 6.28)))
        g = map_grasp(ctx, top(b[0], b[1]), angle_rad=float(rng.uniform(0, 6.28)))
        plan_in_hand(ctx, s, g)
    assert len(calls) == 1


@pytest.mark.parametrize("name", ["stairs", "two-posts", "mug", "box", "cylinder"])
def test_random_queries_on_builtin_objects(builtin_context, name) -> None:
    from planners.planning.plan import NodeAngle, plan

    ctx = builtin_context(name)
    g, t = ctx.graph, ctx.table
    rng = np.random.default_rng(2024)
    res = g.params.angle_res_rad
    in_hand = 0
    for _ in range(15):
        a = int(rng.integers(g.n_nodes))
        pa = t.pairs_of(a)
        if len(pa) == 0:
            continue
        same = g.component_nodes(g.node_component[a])
        b = int(rng.choice(same))
        pb = t.pairs_of(b)
        if len(pb) == 0:
            continue
        ba = int(rng.choice(np.flatnonzero(t.joint[pa].any(0))))
        bb = int(rng.choice(np.flatnonzero(t.joint[pb].any(0))))
        for strategy in ("fewest-rotations", "closest-to-goal"):
            p = plan(
                g, ctx.mesh, NodeAngle(a, ba * res), NodeAngle(b, bb * res), strategy, context=ctx
            )
            p2 = plan(
                g, ctx.mesh, NodeAngle(a, ba * res), NodeAngle(b, bb * res), strategy, context=ctx
            )
            assert p.to_dict() | {"planning_time_s": 0} == p2.to_dict() | {"planning_time_s": 0}
            if p.kind != "in-hand":
                continue
            in_hand += 1
            from planners.planning.grasp_map import node_state

            s, gl = node_state(ctx, a, ba * res), node_state(ctx, b, bb * res)
            check_sequence(ctx, p.in_hand, s, gl)
            comp = {g.node_component[w.node] for w in p.path}
            assert comp == {g.node_component[a]}
    assert in_hand > 0


def test_drop_onto_surface_on_the_box(box_ctx) -> None:
    up = np.array([0.0, 0.0, 1.0])
    pts = np.array(
        [
            top(30, 20),  # on the top face
            top(30, 20) + np.array([0, 0, 1e-4]),  # 0.1 mm above: within tolerance
            top(30, 20) + np.array([0, 0, -5e-4]),  # 0.5 mm inside: not on the surface
            top(61, 20),  # 1 mm beyond the edge: nothing below within tolerance
            top(60.1, 20),  # 0.1 mm beyond the edge (a closest-point test would accept it)
        ]
    )
    ok, hit, fn = box_ctx.rays.drop_onto_surface(pts, up, 2e-4)
    assert ok.tolist() == [True, True, False, False, False]
    assert np.allclose(hit[:2], top(30, 20), atol=1e-7)
    assert np.allclose(fn[:2], up)


@pytest.mark.parametrize("bad", [0.0, -0.01, math.nan, math.inf])
def test_rear_clearance_must_be_a_positive_distance(bad: float) -> None:
    with pytest.raises(ValueError, match="rear_clearance_m"):
        CostModel(rear_clearance_m=bad)


def test_palm_mask_keeps_the_states_whose_hull_stays_in_front_of_the_base(box_ctx) -> None:
    """Brute force over the box's 8 hull corners: a state is clear exactly when no corner
    lies deeper behind the TCP (contacts' midpoint) along the finger direction than the
    clearance; a larger clearance keeps a superset, one beyond the box's size keeps all."""
    ctx = box_ctx
    s, t, g = ctx.search, ctx.table, ctx.graph
    tight, loose = s.palm_mask(0.0205), s.palm_mask(0.03)
    assert tight.shape == (t.n_pairs, g.params.n_angles) and tight.dtype == bool
    assert tight.any() and not tight.all()  # the box reaches the palm in some states
    assert not (tight & ~loose).any()
    assert s.palm_mask(1.0).all()
    assert s.palm_bits(0.0205)[0] == int("".join("1" if b else "0" for b in tight[0][::-1]), 2)
    corners = np.asarray(ctx.mesh.convex_hull.vertices)
    from planners.planning.grasp import tangent_axes

    rng = np.random.default_rng(0)
    for p in rng.choice(t.n_pairs, size=min(20, t.n_pairs), replace=False):
        n1 = int(t.principal[p])
        c1, c2 = g.node_contacts_in_object[n1], t.hit_in_object[p]
        x = (c2 - c1) / np.linalg.norm(c2 - c1)
        u, v = (a[0] for a in tangent_axes(g, np.array([n1])))
        for b in range(0, g.params.n_angles, 7):
            phi = b * g.params.angle_res_rad
            f = math.cos(phi) * u + math.sin(phi) * v
            f = f - (f @ x) * x
            f /= np.linalg.norm(f)
            depth = float(((corners - 0.5 * (c1 + c2)) @ f).max())
            if abs(depth - 0.0205) > 1e-9:
                assert tight[p, b] == (depth <= 0.0205), (p, b, depth)


def test_a_palm_clearance_needs_the_hull(box_ctx) -> None:
    from planners.planning.inhand_search import InHandSearch

    bare = InHandSearch(box_ctx.graph, box_ctx.table)
    with pytest.raises(ValueError, match="hull"):
        bare.palm_mask(0.0205)
