"""Mapping grasps (points + angle, or gripper poses) onto DMG states, and back."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.dmg.angles import angle_to_bin
from planners.errors import PlanningError
from planners.planning.context import PlannerContext
from planners.planning.grasp import Grasp, direction_to_angle
from planners.planning.inhand_search import GraspState

#: Query points farther than this from the surface are refused, metres.
MAX_OFF_SURFACE_M = 0.005


class InfeasibleGrasp(Exception):  # noqa: N818 - an outcome, not a programming error
    """A well-formed grasp that the DMG cannot represent (angle blocked, no opposite side)."""


@dataclass(frozen=True)
class MappedGrasp:
    """A grasp and its DMG state.

    Attributes:
        grasp: The exact grasp (true contacts, finger direction) in the object frame.
        state: The DMG state (pair, principal node, secondary node, angle bin).
        angle_rad: The exact finger angle in the principal node's component frame.
    """

    grasp: Grasp
    state: GraspState
    angle_rad: float


def _check_angle(angle_rad: float) -> float:
    if not math.isfinite(angle_rad) or not -2 * math.pi < angle_rad <= 2 * math.pi:
        raise PlanningError(
            f"finger angle {math.degrees(angle_rad):g} deg is out of range; give an angle in "
            "(-360, 360] degrees"
        )
    return float(np.mod(angle_rad, 2 * math.pi))


def map_grasp(
    ctx: PlannerContext,
    contact_in_object: npt.ArrayLike,
    *,
    angle_rad: float | None = None,
    direction_in_object: npt.ArrayLike | None = None,
    secondary_contact_in_object: npt.ArrayLike | None = None,
    max_opening_m: float | None = None,
) -> MappedGrasp:
    """Map a principal contact and a finger angle (or direction) to a DMG state.

    The contact is projected onto the surface; its area is the nearest area contact whose
    normal agrees with the surface normal there (the side the finger touches). The angle is
    in the frame of the node's component; the node is the angular component of that area
    containing the angle's nearest bin ``phi^r`` (with a secondary contact, the area's
    normal must agree with the grasp's outward direction, from the secondary to the
    principal contact: at a face's edge the nearest surface point may lie on the next
    face). The secondary finger is the exit point of
    the ray along ``-n`` nearest to ``secondary_contact_in_object`` if given, else the
    outermost one (where a closing gripper meets the object) whose node admits the angle.
    With ``max_opening_m`` (the gripper's widest opening, m) and no secondary given, the
    secondary is the farthest exit within that opening if the outermost one lies beyond it
    (a gripper holding a cup's 4 mm wall has one finger inside the cup: the wall's inner
    face, not the far side of the cup 88 mm away).

    Raises:
        PlanningError: Malformed query (point off the surface, angle out of range).
        InfeasibleGrasp: Well-formed but not graspable in the DMG.
    """
    g = ctx.graph
    p = np.asarray(contact_in_object, dtype=np.float64).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise PlanningError(
            f"a contact point needs 3 finite coordinates, got {contact_in_object!r}"
        )
    if (angle_rad is None) == (direction_in_object is None):
        raise PlanningError("give exactly one of a finger angle and a finger direction")
    q, dist, fn = ctx.rays.closest_surface_point(p[None])
    if dist[0] > MAX_OFF_SURFACE_M:
        raise PlanningError(
            f"point ({', '.join(f'{x * 1e3:.1f}' for x in p)}) mm is {dist[0] * 1e3:.1f} mm from "
            "the "
            f"object's surface (limit {MAX_OFF_SURFACE_M * 1e3:g} mm); give a point on the object, "
            "in the object frame and in the given --units"
        )
    area = int(ctx.rays.areas_of_points(q, outward_hint(p, secondary_contact_in_object, fn))[0])
    if area < 0 or g.nodes_of_area(area).shape[0] == 0:
        raise InfeasibleGrasp(
            "no DMG node at that contact (the finger collides at every angle there)"
        )
    nodes = g.nodes_of_area(area)
    k = g.params.n_angles
    chosen: tuple[int, int, float] | None = None
    for n in nodes.tolist():
        if angle_rad is not None:
            a = _check_angle(float(angle_rad))
        else:
            a = direction_to_angle(g, n, np.asarray(direction_in_object, dtype=np.float64))
        b = int(angle_to_bin(a, k))
        if g.node_angles[n, b]:
            chosen = (n, b, a)
            break
    if chosen is None:
        free = ", ".join(
            f"{math.degrees(lo):g}..{math.degrees(hi):g}"
            for n in nodes
            for lo, hi in g.angle_intervals_rad(n)
        )
        raise InfeasibleGrasp(
            f"the finger angle is not free at that contact (free angles, deg: {free})"
        )
    node, b, a = chosen
    t = ctx.table
    pairs = [int(i) for i in t.pairs_of(node) if t.joint[i, b]]
    if not pairs:
        raise InfeasibleGrasp(
            "the secondary finger cannot take that angle: no opposite surface point where both "
            "fingers are collision-free"
        )
    if secondary_contact_in_object is not None:
        s = np.asarray(secondary_contact_in_object, dtype=np.float64).reshape(3)
        pair = min(pairs, key=lambda i: (float(np.linalg.norm(t.hit_in_object[i] - s)), i))
    else:
        pair = min(pairs, key=lambda i: (not bool(t.outermost[i]), i))
        if max_opening_m is not None and t.opening_m[pair] > max_opening_m:
            within = [i for i in pairs if t.opening_m[i] <= max_opening_m]
            if within:
                pair = max(within, key=lambda i: (float(t.opening_m[i]), -i))
    n_area = g.area_normals_in_object[area]
    sec = _secondary_contact(ctx, q[0], n_area, t.hit_in_object[pair])
    u, v = ctx.tangent_uv
    direction = math.cos(a) * u[node] + math.sin(a) * v[node]
    state = GraspState(pair, node, int(t.secondary[pair]), b)
    return MappedGrasp(Grasp(q[0], sec, np.asarray(direction, dtype=np.float64)), state, a)


def outward_hint(
    contact: npt.NDArray[np.float64],
    secondary: npt.ArrayLike | None,
    face_normals: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """(1, 3) normal the contact's area must agree with: from the secondary to the contact.

    The normal of the surface point nearest to the contact (``face_normals``) if no
    finite, distinct secondary is given. A contact at the edge of its face is as near
    to the neighbouring face (the mug handle's side face and the bar's inner face 0.4 mm
    away): the grasp's own closing line tells which face the finger presses.
    """
    if secondary is None:
        return face_normals
    sec = np.asarray(secondary, dtype=np.float64).reshape(-1)
    if sec.shape != (3,):
        return face_normals
    out = contact - sec
    norm = float(np.linalg.norm(out))
    if not math.isfinite(norm) or norm < 1e-9:
        return face_normals
    return (out / norm)[None]


def _secondary_contact(
    ctx: PlannerContext,
    contact: npt.NDArray[np.float64],
    normal: npt.NDArray[np.float64],
    near: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """Exit point of the ray from the true contact along ``-normal`` nearest to ``near``."""
    hits = ctx.rays.cast(contact[None], -normal[None])
    pts = hits.point[hits.exits]
    if pts.shape[0] == 0:
        return np.asarray(near, dtype=np.float64)
    return np.asarray(pts[int(np.argmin(np.linalg.norm(pts - near, axis=1)))], dtype=np.float64)


def map_pose(ctx: PlannerContext, pose_in_object: npt.ArrayLike) -> MappedGrasp:
    """Map a gripper pose ``T_object_gripper`` (4x4) to a DMG state.

    Gripper frame convention (see :func:`planners.planning.grasp.gripper_pose`): ``x`` = closing
    axis from the principal toward the secondary finger, ``z`` = approach (base to fingertips),
    finger direction ``-z``, origin between the fingertips. The contacts are where the two
    fingers, closing along ``x`` from outside the object, first touch it.
    """
    t = np.asarray(pose_in_object, dtype=np.float64)
    if t.shape != (4, 4) or not np.all(np.isfinite(t)):
        raise PlanningError("a gripper pose must be a finite 4x4 matrix")
    r = t[:3, :3]
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
        raise PlanningError("the gripper pose's rotation is not a proper rotation matrix")
    x, z, o = r[:, 0], r[:, 2], t[:3, 3]
    reach = 2.0 * float(np.linalg.norm(ctx.mesh.bounds[1] - ctx.mesh.bounds[0])) + 1.0
    hits = ctx.rays.cast(np.stack([o - reach * x, o + reach * x]), np.stack([x, -x]))
    firsts = [np.flatnonzero(hits.ray == i) for i in (0, 1)]
    if any(f.shape[0] == 0 for f in firsts):
        raise PlanningError(
            "the gripper's closing line misses the object; put the object between the fingers"
        )
    p1, p2 = hits.point[firsts[0][0]], hits.point[firsts[1][0]]
    return map_grasp(ctx, p1, direction_in_object=-z, secondary_contact_in_object=p2)


def state_grasp(ctx: PlannerContext, state: GraspState) -> Grasp:
    """The grasp of a DMG state: area contact, the pair's ray hit, the bin's finger direction."""
    g, t = ctx.graph, ctx.table
    phi = state.bin * g.params.angle_res_rad
    u, v = ctx.tangent_uv
    d = math.cos(phi) * u[state.node] + math.sin(phi) * v[state.node]  # finger_directions
    return Grasp(g.node_contacts_in_object[state.node], t.hit_in_object[state.pair], d)


def state_mapped(ctx: PlannerContext, state: GraspState) -> MappedGrasp:
    """A :class:`MappedGrasp` at a state's exact bin angle."""
    return MappedGrasp(state_grasp(ctx, state), state, state.bin * ctx.graph.params.angle_res_rad)


def node_state(ctx: PlannerContext, node: int, angle_rad: float) -> MappedGrasp:
    """Map ``(node, angle)`` (angle in the node's component frame) to a state at the node."""
    g, t = ctx.graph, ctx.table
    if not 0 <= node < g.n_nodes:
        raise PlanningError(f"node {node} does not exist; the graph has nodes 0..{g.n_nodes - 1}")
    a = _check_angle(angle_rad)
    b = int(angle_to_bin(a, g.params.n_angles))
    if not g.node_angles[node, b]:
        raise InfeasibleGrasp(f"angle {math.degrees(a):g} deg is not free at node {node}")
    pairs = [int(i) for i in t.pairs_of(node) if t.joint[i, b]]
    if not pairs:
        raise InfeasibleGrasp(
            f"no secondary finger position admits angle {math.degrees(a):g} deg at node {node}"
        )
    pair = min(pairs, key=lambda i: (not bool(t.outermost[i]), i))
    u, v = ctx.tangent_uv
    d = math.cos(a) * u[node] + math.sin(a) * v[node]
    grasp = Grasp(g.node_contacts_in_object[node], t.hit_in_object[pair], d)
    return MappedGrasp(grasp, GraspState(pair, node, int(t.secondary[pair]), b), a)
