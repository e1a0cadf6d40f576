"""From an in-hand search result to waypoints and (simplified) primitives (V-C .. V-E)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from planners.planning.angle_sequence import choose_angles
from planners.planning.context import PlannerContext
from planners.planning.grasp_map import MappedGrasp
from planners.planning.inhand_search import CostModel, InHandPath
from planners.planning.plan_types import InHandSequence, Waypoint
from planners.planning.primitives import Rotation, Translation, build_primitives, simplify
from planners.planning.shortcut import straighten


def _directions(
    ctx: PlannerContext, nodes: npt.NDArray[np.int64], angles_rad: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """(W, 3) unit finger directions at ``angles_rad`` (component frames) of ``nodes``."""
    u_all, v_all = ctx.tangent_uv
    u, v = u_all[nodes], v_all[nodes]
    d = np.cos(angles_rad)[:, None] * u + np.sin(angles_rad)[:, None] * v
    return np.asarray(d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12))


def _direction(ctx: PlannerContext, node: int, angle_rad: float) -> npt.NDArray[np.float64]:
    return _directions(ctx, np.array([node]), np.array([angle_rad]))[0]


def waypoint(
    ctx: PlannerContext,
    contact: npt.ArrayLike,
    secondary: npt.ArrayLike,
    angle_rad: float,
    node: int,
    secondary_node: int,
) -> Waypoint:
    """A waypoint (angle reported in [0, 360) degrees of the node's component frame)."""
    a = float(np.mod(angle_rad, 2 * math.pi))
    return Waypoint(
        contact_m=tuple(np.asarray(contact, dtype=np.float64)),
        secondary_contact_m=tuple(np.asarray(secondary, dtype=np.float64)),
        angle_deg=math.degrees(a) % 360.0,
        node=int(node),
        secondary_node=int(secondary_node),
        finger_direction=tuple(_direction(ctx, node, a)),
    )


def mapped_waypoint(ctx: PlannerContext, m: MappedGrasp) -> Waypoint:
    """The waypoint of an exact (mapped) grasp."""
    return waypoint(
        ctx,
        m.grasp.contact_in_object,
        m.grasp.secondary_contact_in_object,
        m.angle_rad,
        m.state.node,
        m.state.secondary_node,
    )


def sequence_from_path(
    ctx: PlannerContext,
    path: InHandPath,
    start: MappedGrasp,
    goal: MappedGrasp,
    strategy: str = "fewest-rotations",
    cost: CostModel | None = None,
    straight: bool = True,
) -> InHandSequence:
    """Turn a search path into waypoints and simplified primitives.

    The node path (stations = runs of equal (principal, secondary) pairs) is kept; the
    angles along it are re-chosen by ``strategy`` (:func:`choose_angles`) within each
    station's joint free mask, never adding pull or hook costs the search avoided. With
    ``straight``, chains of translations at one angle become one straight translation where
    the straight slide is valid for both fingers
    (:func:`planners.planning.shortcut.straighten`); the path keeps the DMG route. The
    first translation starts at the true start contact and
    the last ends at the true goal contact, so the translations sum to goal - start.
    """
    g, t = ctx.graph, ctx.table
    pairs: list[int] = []
    for s in path.states:
        if not pairs or pairs[-1] != s.pair:
            pairs.append(s.pair)
    penalty = ctx.search.translation_penalties(pairs, cost or CostModel())
    masks = t.joint[pairs]
    if cost is not None and (cost.rear_clearance_m is not None or cost.blocked_states):
        # the angles stay where the object clears the palm and off the blocked states,
        # as the search did
        if cost.rear_clearance_m is not None:
            masks = masks & ctx.search.palm_mask(cost.rear_clearance_m)[pairs]
        pair_of_station = np.asarray(pairs)
        for p_b, b_b in cost.blocked_states:  # masks is a copy (fancy indexing)
            masks[pair_of_station == p_b, b_b] = False
        masks[0, start.state.bin] = t.joint[pairs[0], start.state.bin]
        masks[-1, goal.state.bin] = t.joint[pairs[-1], goal.state.bin]
    seq = choose_angles(masks, start.state.bin, goal.state.bin, strategy, penalty)
    rot_bins = seq.rotation_bins
    bins = [int(b) for b in seq.translation_bins]
    if len(pairs) == 1:  # same pair: rotate, then slide inside the area
        pairs = pairs * 2
        rot_bins = np.array([rot_bins[0], 0], dtype=np.int64)
        bins = [(start.state.bin + int(rot_bins[0])) % g.params.n_angles]
    contacts = g.node_contacts_in_object[t.principal[pairs]].copy()
    seconds = t.hit_in_object[pairs].copy()
    contacts[0], contacts[-1] = start.grasp.contact_in_object, goal.grasp.contact_in_object
    seconds[0], seconds[-1] = (
        start.grasp.secondary_contact_in_object,
        goal.grasp.secondary_contact_in_object,
    )
    res = g.params.angle_res_rad
    raw = build_primitives(
        contacts, rot_bins, start.angle_rad, goal.angle_rad, res, start.state.bin, goal.state.bin
    )
    # waypoints after each non-zero primitive: (station, angle), directions in one batch
    stops: list[tuple[int, float]] = []
    angle, station = start.angle_rad, 0
    for prim in raw:
        if isinstance(prim, Rotation):
            if abs(prim.angle_rad) <= 1e-12:
                continue
            angle += prim.angle_rad
        elif isinstance(prim, Translation):
            station += 1
            if float(np.linalg.norm(prim.vector_in_object)) <= 1e-12:
                continue
        stops.append((station, angle))
    wps = [mapped_waypoint(ctx, start)]
    if stops:
        st_pairs = [pairs[i] for i, _ in stops]
        nodes = t.principal[st_pairs]
        angles = np.mod(np.array([a for _, a in stops]), 2 * math.pi)
        dirs = _directions(ctx, nodes, angles).tolist()
        sec_nodes = t.secondary[st_pairs].tolist()
        for j, (i, _) in enumerate(stops):
            a = float(angles[j])
            wps.append(
                Waypoint(
                    contact_m=tuple(contacts[i]),
                    secondary_contact_m=tuple(seconds[i]),
                    angle_deg=math.degrees(a) % 360.0,
                    node=int(nodes[j]),
                    secondary_node=int(sec_nodes[j]),
                    finger_direction=tuple(dirs[j]),
                )
            )
    wps[-1] = mapped_waypoint(ctx, goal)
    prims = raw
    if straight:
        comp = g.node_component
        prims = straighten(
            ctx,
            raw,
            contacts,
            bins,
            int(comp[start.state.node]),
            int(comp[start.state.secondary_node]),
            [int(n) for n in t.principal[pairs]],
        )
    return InHandSequence(tuple(wps), tuple(simplify(prims)))


def plan_in_hand(
    ctx: PlannerContext,
    start: MappedGrasp,
    goal: MappedGrasp,
    strategy: str = "fewest-rotations",
    cost: CostModel | None = None,
) -> tuple[InHandSequence | None, str]:
    """Search and convert: an in-hand sequence from ``start`` to ``goal``, or None and why."""
    result = ctx.search.search(start.state, goal.state, cost)
    if result.path is None:
        return None, result.reason
    return sequence_from_path(ctx, result.path, start, goal, strategy, cost), "ok"
