"""Grasp goals of YumiInHand-v0: (principal contact, secondary contact, finger angle sin/cos)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.candidates import GraspCandidates
from dmg_gym.envs.common.object_cache import EnvObject
from planners.errors import PlanningError
from planners.planning.goal_grasp import angle_node
from planners.planning.grasp import direction_to_angle
from planners.planning.gripper_model import REAR_CLEARANCE_M
from planners.planning.inhand_search import CostModel, GraspState

FloatArray = npt.NDArray[np.float64]

#: Length of the grasp goal vector.
GRASP_GOAL_DIM = 8
FAMILIES = ("in-hand", "regrasp", "any")
#: Smallest goal turn of an in-hand task on a single-node component, rad.
MIN_INHAND_TURN_RAD = np.radians(20.0)


def grasp_vector(
    obj: EnvObject, contact: FloatArray, secondary: FloatArray, direction: FloatArray
) -> FloatArray:
    """(8,) goal vector of a grasp given in the object frame (metres, unit direction).

    The finger angle is read in the frame of the DMG component of the contact's node
    (:func:`planners.planning.goal_grasp.angle_node`: the first node of the area whose normal
    agrees with the grasp's, from the secondary contact to the principal one), as
    ``(sin phi, cos phi)``.
    """
    g = obj.graph
    out = np.zeros(GRASP_GOAL_DIM)
    out[:3], out[3:6] = contact, secondary
    node = angle_node(obj.ctx, contact, secondary)
    try:
        phi = direction_to_angle(g, node, direction)
    except PlanningError:
        phi = 0.0
    out[6], out[7] = np.sin(phi), np.cos(phi)
    return out


def goal_errors(
    achieved_goal: npt.ArrayLike, desired_goal: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Principal-contact distance (m) and wrapped angle error (rad) of goal vectors (..., 8)."""
    a = np.asarray(achieved_goal, dtype=np.float64)
    g = np.asarray(desired_goal, dtype=np.float64)
    pos = np.linalg.norm(a[..., :3] - g[..., :3], axis=-1)
    d = np.arctan2(a[..., 6], a[..., 7]) - np.arctan2(g[..., 6], g[..., 7])
    return pos, np.abs(np.angle(np.exp(1j * d)))


def candidate_vector(obj: EnvObject, cands: GraspCandidates, i: int) -> FloatArray:
    """Goal vector of grasp candidate ``i``."""
    pose = cands.poses_in_object[i]
    half = 0.5 * cands.openings_m[i] * pose[:3, 0]
    return grasp_vector(obj, pose[:3, 3] - half, pose[:3, 3] + half, -pose[:3, 2])


def sample_start_goal(
    rng: np.random.Generator, obj: EnvObject, cands: GraspCandidates, family: str
) -> tuple[int, int]:
    """Indices of a start and a goal candidate of the task family.

    ``in-hand``: the goal's principal node is in the start's DMG component (another node;
    on objects where no component has candidates at two nodes, e.g. a thin round handle,
    the same node at an angle bin at least :data:`MIN_INHAND_TURN_RAD` away: a pure rotation),
    and the DMG's in-hand search reaches it from the start (:func:`inhand_reachable`: both
    fingers stay on their components, every angle on the way is free, the object stays
    clear of the palm). A goal the DMG itself cannot reach in hand is a regrasp task,
    whatever executes the pushes. ``regrasp``: in another component; ``any``: unconstrained
    (distinct candidates).
    A draw of a start or goal whose finger sides touch the object (not
    ``cands.fingertips_only``) is drawn again. Only the task grasps are drawn
    (``cands.tasks()``: a handover's extra grasps are never a start or a goal).
    """
    cands = cands.tasks()
    st = cands.states
    comp = obj.graph.node_component[st[:, 1]]
    k = obj.graph.params.n_angles
    min_bins = int(np.ceil(MIN_INHAND_TURN_RAD / (2 * np.pi / k)))
    multi = any(len(set(st[comp == c, 1].tolist())) > 1 for c in set(comp.tolist()))
    for _ in range(256):
        s = int(rng.integers(len(comp)))
        if family == "in-hand" and not multi:
            d = np.abs(st[:, 3] - st[s, 3]) % k
            turn = np.minimum(d, k - d) >= min_bins
            pool = np.flatnonzero((st[:, 1] == st[s, 1]) & (st[:, 0] == st[s, 0]) & turn)
        elif family == "in-hand":
            pool = np.flatnonzero((comp == comp[s]) & (st[:, 1] != st[s, 1]))
        elif family == "regrasp":
            pool = np.flatnonzero(comp != comp[s])
        else:
            pool = np.flatnonzero(np.arange(len(comp)) != s)
        if len(pool):
            g = int(pool[rng.integers(len(pool))])
            if not (cands.fingertips_only[s] and cands.fingertips_only[g]):
                continue
            if family == "in-hand" and not inhand_reachable(obj, st[s], st[g]):
                continue
            return s, g
    raise RuntimeError(f"no start/goal grasp pair of family {family!r} for this object")


def inhand_reachable(obj: EnvObject, start_state: npt.ArrayLike, goal_state: npt.ArrayLike) -> bool:
    """Whether the DMG's in-hand search finds a path between two DMG states.

    The search of the planner and the expert (:meth:`~planners.planning.inhand_search.
    InHandSearch.search`) with the palm rule of the env's grasps
    (:data:`~planners.planning.gripper_model.REAR_CLEARANCE_M`); edge costs do not change
    whether a path exists.

    Args:
        obj: The env's object.
        start_state: (4,) int ``(pair, node, secondary node, bin)``.
        goal_state: (4,) int, the same.
    """
    start = GraspState(*(int(x) for x in np.asarray(start_state)))
    goal = GraspState(*(int(x) for x in np.asarray(goal_state)))
    result = obj.ctx.search.search(start, goal, CostModel(rear_clearance_m=REAR_CLEARANCE_M))
    return result.path is not None
