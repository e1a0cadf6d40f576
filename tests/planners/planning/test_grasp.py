"""Grasp mapping: points + angle, gripper poses, node + bin and back; malformed queries."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from planners.errors import InvalidParameterError, PlanningError
from planners.planning.context import PlannerContext
from planners.planning.grasp import (
    Grasp,
    direction_to_angle,
    finger_directions,
    gripper_pose,
    pose_from_position_quaternion,
    rotation_from_columns,
)
from planners.planning.grasp_map import (
    InfeasibleGrasp,
    map_grasp,
    map_pose,
    node_state,
    state_grasp,
)
from planners.planning.plan import PointAngle, plan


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


def test_rotation_from_its_first_two_columns() -> None:
    # a quarter turn about z: x -> y, y -> -x, and the third column is z
    r = rotation_from_columns([0.0, 1.0, 0.0], [-1.0, 0.0, 0.0])
    assert np.array_equal(r, [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    # any rotation is rebuilt from its x and y columns
    q = pose_from_position_quaternion([0, 0, 0], [0.9, 0.1, -0.3, 0.2])[:3, :3]
    assert np.allclose(rotation_from_columns(q[:, 0], q[:, 1]), q, atol=1e-12)


@pytest.mark.parametrize(
    ("x_axis", "y_axis"),
    [([1.0, 0.0], [0.0, 1.0, 0.0]), ([1.0, 0.0, 0.0], [0.0, np.nan, 0.0]), ([[1.0]], [0.0] * 3)],
)
def test_rotation_from_columns_refuses_bad_columns(x_axis: Any, y_axis: Any) -> None:
    with pytest.raises(InvalidParameterError, match="3 finite values"):
        rotation_from_columns(x_axis, y_axis)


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


@pytest.mark.parametrize(
    "query",
    [((0.03, 0.02, 0.03), 0.0), "grasp", None, np.full((4, 4), np.nan), np.eye(3)],
)
def test_unreadable_queries_are_planning_errors(ctx, query) -> None:
    good = PointAngle((0.03, 0.02, 0.03), 0.0)
    with pytest.raises(PlanningError, match="cannot read a grasp"):
        plan(ctx.graph, None, query, good, context=ctx)


def test_grasp_validation() -> None:
    with pytest.raises(PlanningError):
        Grasp([0, 0, np.nan], [0, 0, 0], [1, 0, 0])
    with pytest.raises(PlanningError):
        Grasp([0, 0, 0], [0, 0, 1], [0, 0, 0])
    g = Grasp([0, 0, 0], [0, 0, 0.02], [0, 2.0, 0])
    assert g.opening_m == pytest.approx(0.02)
    assert np.allclose(g.finger_direction_in_object, [0, 1, 0])
    assert np.allclose(gripper_pose([0, 0, 0], [0, 0, 0.02], [0, 1, 0])[:3, 3], [0, 0, 0.01])


def _tilted_graph(tilt_deg: float):
    """Two nodes (one area each) whose normals are tilted from their component frames' x.

    Node 0: normal rotated by ``tilt`` about z from +x, frame rows x=+x, y=+y, z=+z.
    Node 1: opposite side, normal rotated by ``-tilt`` from -x, its own component with frame
    x=-x, y=+y, z=-z.
    """
    from planners.dmg.graph import DexterousManipulationGraph
    from planners.dmg.params import DmgParams

    t = math.radians(tilt_deg)
    params = DmgParams(area_res_m=0.01, angle_res_rad=math.radians(5.0))
    k = params.n_angles
    return DexterousManipulationGraph(
        params=params,
        object_name="tilted",
        object_digest="0" * 64,
        area_contacts_in_object=np.array([[0.02, 0.0, 0.0], [-0.02, 0.0, 0.0]]),
        area_normals_in_object=np.array(
            [[math.cos(t), math.sin(t), 0.0], [-math.cos(t), math.sin(t), 0.0]]
        ),
        area_diameters_m=np.full(2, 0.01),
        node_area=np.array([0, 1]),
        node_angles=np.ones((2, k), dtype=bool),
        node_component=np.array([0, 1]),
        indptr=np.array([0, 0, 0]),
        indices=np.zeros(0, dtype=np.int64),
        component_frames=np.array([np.eye(3), np.diag([-1.0, 1.0, -1.0])]),
    )


def test_bin_directions_follow_the_builders_tangent_axes() -> None:
    # The DMG builder checks bin phi along cos(phi) u + sin(phi) v with u = the frame's y
    # projected on the tangent plane, v = n x u. For a 30 deg tilt about z:
    # u = (-sin 30, cos 30, 0), v = z, so bin 45 deg is exactly 45 deg from u (projecting
    # cos(phi) y + sin(phi) z instead would give atan2(sin 45, cos 45 cos 30) = 49.1 deg).
    from planners.dmg.finger import finger_directions as builder_directions
    from planners.planning.grasp import finger_directions
    from planners.planning.secondary import map_angle_bins

    g = _tilted_graph(30.0)
    u = np.array([-0.5, math.sqrt(3) / 2, 0.0])
    d45 = finger_directions(g, 0, [9])[0]
    assert math.degrees(math.acos(float(d45 @ u))) == pytest.approx(45.0, abs=1e-9)
    assert np.allclose(d45 @ np.array([0.0, 0.0, 1.0]), math.sin(math.radians(45)))
    for node in (0, 1):
        ref = builder_directions(g.node_normals_in_object[node], g.component_frames[node], 72)
        assert np.allclose(finger_directions(g, node), ref, atol=1e-12)
        for b in (0, 9, 17, 40, 71):
            a = direction_to_angle(g, node, ref[b])
            assert a == pytest.approx(b * math.radians(5.0), abs=1e-9)
    # eq. 7: the secondary bin of each principal bin has the same finger direction there
    mapped = map_angle_bins(g, np.zeros(72, np.int64), np.ones(72, np.int64))[0]
    d1 = finger_directions(g, 0)
    d2 = finger_directions(g, 1, mapped)
    cos = np.einsum("ij,ij->i", d1, d2)
    # the two tangent planes differ (normals 120 deg apart here), so compare in-plane angles
    # only where the direction lies in both planes (bins 90 and 270 deg: along +-z)
    assert cos[18] == pytest.approx(1.0) and cos[54] == pytest.approx(1.0)
    assert (cos > 0).all()
