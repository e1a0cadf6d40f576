"""Grasps of YumiInHand-v0 goal vectors (contacts, angle sin/cos) as planner grasps."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from planners.dmg.finger import tangent_basis
from planners.errors import PlanningError
from planners.planning.context import PlannerContext
from planners.planning.grasp import Grasp, tangent_axes
from planners.planning.grasp_map import InfeasibleGrasp, MappedGrasp, map_grasp, outward_hint

FloatArray = npt.NDArray[np.float64]


def angle_node(
    ctx: PlannerContext,
    contact_in_object: npt.ArrayLike,
    secondary_in_object: npt.ArrayLike | None = None,
) -> int:
    """The node whose component frame a goal vector's finger angle is read in.

    The first node of the area of the contact: the nearest area contact whose normal
    agrees with the grasp's outward normal at the principal contact (from the secondary
    contact to it; without a secondary, the normal of the surface point nearest to the
    contact), else the nearest node. The env writes goal vectors with the same rule
    (``dmg_gym.envs.inhand.goals.grasp_vector``). A contact at an edge of its face (just
    past the inner edge of the mug handle's bar) lies as near to the neighbouring face,
    whose component frame differs: read there, the angle would be off by the angle between
    the two frames, so the face the grasp presses decides.
    """
    g = ctx.graph
    c = np.asarray(contact_in_object, dtype=np.float64).reshape(1, 3)
    q, _, fn = ctx.rays.closest_surface_point(c)
    area = int(ctx.rays.areas_of_points(q, outward_hint(c[0], secondary_in_object, fn))[0])
    nodes = g.nodes_of_area(area) if area >= 0 else np.zeros(0, np.int64)
    if len(nodes):
        return int(nodes[0])
    return int(np.argmin(np.linalg.norm(ctx.node_contacts - c[0], axis=1)))


def surface_normal(ctx: PlannerContext, point_in_object: FloatArray) -> FloatArray:
    """(3,) outward normal at the point: its DMG area's normal, else the face normal."""
    q, _, fn = ctx.rays.closest_surface_point(np.asarray(point_in_object)[None])
    area = int(ctx.rays.areas_of_points(q, fn)[0])
    if area >= 0:
        return np.asarray(ctx.graph.area_normals_in_object[area], dtype=np.float64)
    return np.asarray(fn[0], dtype=np.float64)


def direction_at(
    ctx: PlannerContext, node: int, angle_rad: float, point_in_object: FloatArray
) -> FloatArray:
    """Unit finger direction of ``angle_rad`` (angles of ``node``'s component) at a point.

    ``cos(a) u + sin(a) v`` in the planner's tangent axes (:func:`planners.dmg.finger.
    tangent_basis`: the component frame's y projected onto the tangent plane, ``v = n x u``)
    with the normal of the surface at the point nearest to ``point_in_object``.
    """
    frame = ctx.graph.component_frames[ctx.graph.node_component[node]]
    n = surface_normal(ctx, point_in_object)
    u, v = tangent_basis(n[None], frame[None])
    d = math.cos(angle_rad) * u[0] + math.sin(angle_rad) * v[0]
    return np.asarray(d / max(float(np.linalg.norm(d)), 1e-12), dtype=np.float64)


def vector_grasp(ctx: PlannerContext, goal_vector: npt.ArrayLike) -> Grasp:
    """The grasp of an (8,) goal vector: contacts (m, object frame), finger direction.

    Raises:
        PlanningError: The vector is not finite or its contacts coincide.
    """
    v = np.asarray(goal_vector, dtype=np.float64).reshape(-1)
    if v.shape != (8,) or not np.all(np.isfinite(v)):
        raise PlanningError(f"a grasp goal vector has 8 finite numbers, got {v!r}")
    node = angle_node(ctx, v[:3], v[3:6])
    u, w = tangent_axes(ctx.graph, [node])
    phi = math.atan2(v[6], v[7])
    return Grasp(v[:3], v[3:6], math.cos(phi) * u[0] + math.sin(phi) * w[0])


def map_vector(
    ctx: PlannerContext, goal_vector: npt.ArrayLike, spread_bins: int = 3
) -> MappedGrasp:
    """Map a goal vector onto the DMG, trying nearby angles if its own bin is blocked.

    A slightly drifted observed grasp may sit in a blocked bin next to a free one; the
    angles ``+-1 .. +-spread_bins`` bins away are tried in that order.

    Raises:
        InfeasibleGrasp: No angle within ``spread_bins`` bins is graspable.
        PlanningError: Malformed vector, or the contact is off the surface.
    """
    grasp = vector_grasp(ctx, goal_vector)
    g = ctx.graph
    node = angle_node(ctx, grasp.contact_in_object, grasp.secondary_contact_in_object)
    v = np.asarray(goal_vector, dtype=np.float64)
    base = math.atan2(v[6], v[7])
    res = g.params.angle_res_rad
    last: InfeasibleGrasp | None = None
    u, w = tangent_axes(g, [node])
    for k in [0, *[s * i for i in range(1, spread_bins + 1) for s in (1, -1)]]:
        a = base + k * res
        d = math.cos(a) * u[0] + math.sin(a) * w[0]
        try:
            return map_grasp(
                ctx,
                grasp.contact_in_object,
                direction_in_object=d,
                secondary_contact_in_object=grasp.secondary_contact_in_object,
            )
        except InfeasibleGrasp as exc:
            last = exc
    assert last is not None
    raise last


def vector_errors(achieved: npt.ArrayLike, desired: npt.ArrayLike) -> tuple[float, float]:
    """Principal-contact error (m) and wrapped finger-angle error (rad) of two goal vectors."""
    a, g = np.asarray(achieved, dtype=np.float64), np.asarray(desired, dtype=np.float64)
    pos = float(np.linalg.norm(a[:3] - g[:3]))
    ang = abs(math.remainder(math.atan2(a[6], a[7]) - math.atan2(g[6], g[7]), 2 * math.pi))
    return pos, ang


def grasp_drift(
    ctx: PlannerContext, achieved: npt.ArrayLike, contact: FloatArray, direction: FloatArray
) -> tuple[float, float]:
    """Contact distance (m) and finger-direction angle (rad) of an observed grasp to a grasp.

    Directions are compared in 3-D (unit vectors), so the component frames need not agree.
    """
    obs = vector_grasp(ctx, achieved)
    pos = float(np.linalg.norm(obs.contact_in_object - contact))
    cos = float(np.clip(obs.finger_direction_in_object @ direction, -1.0, 1.0))
    return pos, math.acos(cos)
