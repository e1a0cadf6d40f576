"""Grasp mapping: points + angle, gripper poses, node + bin and back; malformed queries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.context import PlannerContext
from planners.errors import PlanningError
from planners.grasp import (
    Grasp,
    direction_to_angle,
    finger_directions,
    gripper_pose,
    pose_from_position_quaternion,
)
from planners.grasp_map import InfeasibleGrasp, map_grasp, map_pose, node_state, state_grasp
from planners.plan import PointAngle, plan


@pytest.fixture(scope="module")
def ctx(handmade_box):
    return PlannerContext(*handmade_box)


def test_point_angle_maps_to_the_touched_side(ctx) -> None:
    m = map_grasp(ctx, [0.025, 0.015, 0.0302], angle_rad=math.radians(45))  # 0.2 mm above the top
    g = ctx.graph
    assert g.node_normals_in_object[m.state.node][2] == pytest.approx(1.0)
    assert m.state.bin == 9
    assert np.allclose(m.grasp.contact_in_object, [0.025, 0.015, 0.03])
    assert np.allclose(m.grasp.secondary_contact_in_object, [0.025, 0.015, 0.0], atol=1e-9)
    # top face frame: y = +x, z = +y, so 45 deg points along (1, 1, 0)/sqrt 2
    assert np.allclose(m.grasp.finger_direction_in_object, np.array([1, 1, 0]) / math.sqrt(2))
    # near an edge, the side is decided by the surface normal, not the nearest area contact
    side = map_grasp(ctx, [0.0601, 0.035, 0.027], angle_rad=0.0)
    assert g.node_normals_in_object[side.state.node][0] == pytest.approx(1.0)


def test_pose_round_trip(ctx) -> None:
    m = map_grasp(ctx, [0.035, 0.025, 0.03], angle_rad=math.radians(120))
    pose = m.grasp.pose_in_object()
    r = pose[:3, :3]
    assert np.allclose(r.T @ r, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)
    assert np.allclose(r[:, 0], [0, 0, -1])  # closing axis from the top toward the bottom finger
    assert np.allclose(-r[:, 2], m.grasp.finger_direction_in_object)
    back = map_pose(ctx, pose)
    assert back.state == m.state
    assert np.allclose(back.grasp.contact_in_object, m.grasp.contact_in_object, atol=1e-9)
    assert back.angle_rad == pytest.approx(m.angle_rad)


def test_quaternion_pose_matches_matrix() -> None:
    t = pose_from_position_quaternion(
        [0.1, 0.2, 0.3], [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]
    )
    assert np.allclose(t[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    with pytest.raises(PlanningError):
        pose_from_position_quaternion([0, 0, 0], [0, 0, 0, 0])


def test_node_bin_and_back(ctx) -> None:
    g = ctx.graph
    for node in range(0, g.n_nodes, 7):
        for b in (0, 17, 40, 71):
            m = node_state(ctx, node, b * g.params.angle_res_rad)
            grasp = state_grasp(ctx, m.state)
            d = finger_directions(g, node, [b])[0]
            assert np.allclose(grasp.finger_direction_in_object, d)
            assert direction_to_angle(g, node, d) == pytest.approx(
                b * g.params.angle_res_rad % (2 * math.pi)
            )
            assert abs(d @ g.node_normals_in_object[node]) < 1e-12


def test_malformed_and_infeasible_queries(ctx, make_box_graph) -> None:
    with pytest.raises(PlanningError, match="from the"):
        map_grasp(ctx, [0.03, 0.02, 0.05], angle_rad=0.0)  # 20 mm above the box
    with pytest.raises(PlanningError, match="out of range"):
        map_grasp(ctx, [0.03, 0.02, 0.03], angle_rad=math.radians(400))
    with pytest.raises(PlanningError):
        node_state(ctx, 10_000, 0.0)

    def block(p, n):
        m = np.zeros(72, dtype=bool)
        m[30:40] = True
        return m

    blocked = PlannerContext(*make_box_graph(block=block))
    with pytest.raises(InfeasibleGrasp, match="not free"):
        map_grasp(blocked, [0.03, 0.02, 0.03], angle_rad=math.radians(170))
    p = plan(
        blocked.graph,
        None,
        PointAngle((0.03, 0.02, 0.03), math.radians(170)),
        PointAngle((0.01, 0.01, 0.03), 0.0),
        context=blocked,
    )
    assert p.kind == "infeasible" and "not free" in p.reason


def test_grasp_validation() -> None:
    with pytest.raises(PlanningError):
        Grasp([0, 0, np.nan], [0, 0, 0], [1, 0, 0])
    with pytest.raises(PlanningError):
        Grasp([0, 0, 0], [0, 0, 1], [0, 0, 0])
    g = Grasp([0, 0, 0], [0, 0, 0.02], [0, 2.0, 0])
    assert g.opening_m == pytest.approx(0.02)
    assert np.allclose(g.finger_direction_in_object, [0, 1, 0])
    assert np.allclose(gripper_pose([0, 0, 0], [0, 0, 0.02], [0, 1, 0])[:3, 3], [0, 0, 0.01])
