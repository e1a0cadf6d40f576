"""Regrasp planning: known answers on two-posts and the box, gripper clearance, d_n, OBBs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.planning.antipodal import RegraspParams, antipodal_pairs, dn_score, segment_distance
from planners.planning.grasp import Grasp
from planners.planning.gripper_model import GripperGeometry, Obb, grippers_collide, obb_overlap
from planners.planning.plan import PointAngle, plan


def test_obb_overlap_known_cases() -> None:
    eye = np.eye(3)
    a = Obb(np.zeros(3), eye, np.array([1.0, 1.0, 1.0]))
    assert obb_overlap(a, Obb(np.array([1.9, 0, 0]), eye, np.ones(3)))
    assert not obb_overlap(a, Obb(np.array([2.1, 0, 0]), eye, np.ones(3)))
    assert obb_overlap(a, Obb(np.array([2.1, 0, 0]), eye, np.ones(3)), margin_m=0.2)
    # rotated 45 deg about z: its corner reaches 1 + sqrt(2) along x
    c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    assert obb_overlap(a, Obb(np.array([2.3, 0, 0]), rz, np.ones(3)))
    assert not obb_overlap(a, Obb(np.array([2.5, 0, 0]), rz, np.ones(3)))
    # separated only along a cross-product axis (edge-edge case)
    rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    b = Obb(np.array([1.8, 1.8, 0.0]), rz @ rx, np.ones(3) * 0.5)
    assert not obb_overlap(a, b)


def test_grippers_collide_same_and_far() -> None:
    g = Grasp([0.0, 0, 0.03], [0.0, 0, 0.0], [0.0, 1, 0])
    assert grippers_collide(g, g)
    far = Grasp([0.3, 0, 0.03], [0.3, 0, 0.0], [0.0, 1, 0])
    assert not grippers_collide(g, far)
    opposite = Grasp([0.0, 0, 0.03], [0.0, 0, 0.0], [0.0, -1, 0])  # same contacts: fingers meet
    assert grippers_collide(g, opposite, GripperGeometry())


def test_segment_distance_and_dn() -> None:
    d = segment_distance([[0, 1, 0], [2, 0, 0], [-1, 0, 0]], [0, 0, 0], [1, 0, 0])
    assert np.allclose(d, [1, 1, 1])
    params = RegraspParams(zeta=1.2, min_line_distance_m=0.02)
    lines = [
        (np.zeros(3), np.array([0, 0, 0.03])),
        (np.array([0.1, 0, 0]), np.array([0.1, 0, 0.03])),
    ]
    p = np.array([[0.05, 0.0, 0.0], [0.01, 0.0, 0.0], [0.05, 0.05, 0.0]])
    score = dn_score(p, p, lines, params)
    assert score[0] == pytest.approx(0.1)  # equidistant: d_sum, no d_diff
    assert score[1] == 0.0  # within 20 mm of the first grasp line
    assert score[2] > 0 and score[2] == pytest.approx(2 * math.hypot(0.05, 0.05))


def test_antipodal_pairs_on_box(builtin_context) -> None:
    ctx = builtin_context("box")
    ok = antipodal_pairs(ctx, RegraspParams())
    t, g = ctx.table, ctx.graph
    assert ok.any()
    # the 60 mm axis exceeds d_max = 50 mm: no antipodal pair across the x faces
    n = g.node_normals_in_object[t.principal]
    assert not ok[np.abs(n[:, 0]) > 0.9].any()
    assert ok[np.abs(n[:, 2]) > 0.9].any() and ok[np.abs(n[:, 1]) > 0.9].any()
    assert np.all(t.opening_m[ok] <= 0.05)


def test_two_posts_gap_goal_needs_regrasp_on_goal_component(builtin_context) -> None:
    ctx = builtin_context("two-posts")
    g = ctx.graph
    start = PointAngle((0.085, 0.01, 0.0), math.radians(90))  # outside of the slab (bottom)
    goal = PointAngle((0.035, 0.04, 0.02), math.radians(300))  # deep in the gap between posts
    p = plan(g, ctx.mesh, start, goal, context=ctx)
    assert p.kind == "regrasp", p.reason
    goal_node = (
        p.sequences["S1"].path[-1].node if p.sequences["S1"].path else p.grasps["grasp_first"].node
    )
    assert g.node_component[p.grasps["grasp_first"].node] == g.node_component[goal_node]
    assert np.allclose(p.grasps["grasp_first"].contact_m, [0.035, 0.04, 0.02], atol=0.011)
    check_regrasp(ctx, p)


def check_regrasp(ctx, p) -> None:
    def grasp(cfg):
        return Grasp(cfg.contact_m, cfg.secondary_contact_m, cfg.finger_direction)

    gr = p.grasps
    assert not grippers_collide(grasp(gr["release_first"]), grasp(gr["grasp_second"]))
    assert not grippers_collide(grasp(gr["release_second"]), grasp(gr["grasp_first"]))
    assert np.dot(gr["grasp_second"].finger_direction, RegraspParams().second_side) >= -1e-6
    for cfg in (gr["grasp_second"], gr["grasp_first"]):
        assert np.linalg.norm(np.subtract(cfg.secondary_contact_m, cfg.contact_m)) <= 0.05 + 1e-9


def test_random_regrasps_are_clear_of_each_other(builtin_context) -> None:
    rng = np.random.default_rng(11)
    for name in ("two-posts", "box", "mug"):
        ctx = builtin_context(name)
        g, t = ctx.graph, ctx.table
        found = 0
        # random node pairs in different components until a few regrasps were checked (many
        # goals, e.g. the mug's inside, have no antipodal regrasp: those are infeasible)
        for _ in range(400):
            if found >= 3:
                break
            a, b = rng.integers(0, g.n_nodes, size=2)
            if g.node_component[a] == g.node_component[b]:
                continue
            pa, pb = t.pairs_of(int(a)), t.pairs_of(int(b))
            if len(pa) == 0 or len(pb) == 0:
                continue
            ba = int(rng.choice(np.flatnonzero(t.joint[pa].any(0))))
            bb = int(rng.choice(np.flatnonzero(t.joint[pb].any(0))))
            from planners.planning.plan import NodeAngle

            res = g.params.angle_res_rad
            p = plan(
                g, ctx.mesh, NodeAngle(int(a), ba * res), NodeAngle(int(b), bb * res), context=ctx
            )
            assert p.kind != "in-hand"  # different components: never in-hand
            if p.kind == "regrasp":
                found += 1
                check_regrasp(ctx, p)
        assert found > 0, name


def test_batched_gripper_clearance_matches_pairwise_boxes() -> None:
    from planners.planning.gripper_model import boxes_collide, grasp_boxes, gripper_boxes_batch

    rng = np.random.default_rng(5)
    grasps = []
    for _ in range(60):
        p1 = rng.normal(size=3) * 0.03
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        d = rng.normal(size=3)
        grasps.append(Grasp(p1, p1 - n * rng.uniform(0.005, 0.05), d - (d @ n) * n))
    geom = GripperGeometry()
    batch = gripper_boxes_batch(
        [g.contact_in_object for g in grasps],
        [g.secondary_contact_in_object for g in grasps],
        [g.finger_direction_in_object for g in grasps],
        geom,
    )
    for other in grasps[:5]:
        got = boxes_collide(batch, grasp_boxes(other, geom), 0.002)
        ref = [
            any(
                obb_overlap(p, q, 0.002)
                for p in gripper_boxes_list(g, geom)
                for q in gripper_boxes_list(other, geom)
            )
            for g in grasps
        ]
        assert got.tolist() == ref
        assert 0 < int(got.sum()) < len(grasps)  # both outcomes occur


def gripper_boxes_list(g: Grasp, geom: GripperGeometry) -> list:
    from planners.planning.gripper_model import gripper_boxes

    return gripper_boxes(g, geom)
