"""Grasps near the goal, or standing in for it: where an alternative regrasp may land."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from planners.expert.env_protocol import InHandEnvLike
from planners.planning.context import PlannerContext
from planners.planning.goal_grasp import surface_normal

#: Candidate grasps near the goal tried as the first gripper's new grasp of a regrasp.
NEAR_GOAL_TRIES = 4
#: Candidates near the goal examined at most when an ``executable`` check is given.
NEAR_GOAL_SCAN = 40


def near_goal_grasps(
    env: InHandEnvLike,
    goal6: np.ndarray,
    executable: Callable[[np.ndarray], bool] | None = None,
) -> list[np.ndarray]:
    """(6,) grasps of the env's candidates on the goal's DMG component, nearest first.

    Nearest by contact distance plus finger turn (1 mm weighs as 1 deg, as the expert's
    progress score), the goal's own grasp (:func:`same_grasp`) and grasps whose finger
    sides touch the object left out. The component is that of the candidate whose
    principal contact is nearest to the goal contact. With ``executable`` (a check of a
    (6,) grasp: can the in-hand plan from it to the goal start there), only grasps it
    accepts are returned, of the :data:`NEAR_GOAL_SCAN` nearest; up to
    :data:`NEAR_GOAL_TRIES` grasps in all.

    Args:
        env: The unwrapped YumiInHand-v0 env (``candidates``, ``env_object``).
        goal6: (6,) goal grasp: principal contact (m) and finger direction, object frame.
        executable: Optional filter of the returned grasps.
    """
    c = env.candidates
    goal6 = np.asarray(goal6, dtype=np.float64)
    grasps = c.grasps6()
    dist = np.linalg.norm(grasps[:, :3] - goal6[:3], axis=1)
    turn = np.arccos(np.clip(grasps[:, 3:6] @ goal6[3:6], -1.0, 1.0))
    comp = env.env_object.graph.node_component[c.states[:, 1]]
    task = ~np.asarray(getattr(c, "handover_only", np.zeros(len(dist), bool)))
    goal_comp = comp[int(np.flatnonzero(task)[np.argmin(dist[task])])]
    score = 1e3 * dist + np.degrees(turn)
    ok = (comp == goal_comp) & c.fingertips_only & task
    order = np.flatnonzero(ok)[np.argsort(score[ok], kind="stable")]
    out: list[np.ndarray] = []
    for i in order[: NEAR_GOAL_SCAN if executable is not None else None].tolist():
        g = grasps[i]
        if same_grasp(g, goal6) or (executable is not None and not executable(g)):
            continue
        out.append(g.copy())
        if len(out) >= NEAR_GOAL_TRIES:
            break
    return out


def nearest_node_grasps(env: InHandEnvLike, goal6: np.ndarray) -> list[np.ndarray]:
    """(6,) grasps of the env's candidates on the goal's component, one per node.

    Nearest principal contact first, whatever the finger direction, the candidate
    nearest to the goal contact (the goal's own) left out; up to :data:`NEAR_GOAL_TRIES`.
    The fallback landings of :func:`regrasp_alternative`: from one of them the next plan
    may regrasp on to the goal where no gripper reaches it from the start (see
    docs/tuning.md#nearest-node-grasps).
    """
    c = env.candidates
    grasps = c.grasps6()
    dist = np.linalg.norm(grasps[:, :3] - np.asarray(goal6, dtype=np.float64)[:3], axis=1)
    comp = env.env_object.graph.node_component[c.states[:, 1]]
    task = ~np.asarray(getattr(c, "handover_only", np.zeros(len(dist), bool)))
    order = np.flatnonzero(task)[np.argsort(dist[task], kind="stable")]
    out: list[np.ndarray] = []
    nodes: set[int] = set()
    for i in order[1:].tolist():
        node = int(c.states[i, 1])
        if comp[i] != comp[order[0]] or node in nodes or not c.fingertips_only[i]:
            continue
        nodes.add(node)
        out.append(grasps[i].copy())
        if len(out) >= NEAR_GOAL_TRIES:
            break
    return out


def same_grasp(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two (6,) grasps (contact m, direction) agree within 2 mm and 5 deg."""
    cos = float(np.clip(np.dot(a[3:6], b[3:6]), -1.0, 1.0))
    return float(np.linalg.norm(a[:3] - b[:3])) < 2e-3 and math.acos(cos) < math.radians(5.0)


#: Stand-ins for a goal grasp the grippers cannot come in to: contact shifts (m) along
#: and across the finger direction and finger turns (rad) about the contact normal, well
#: inside the goal tolerances (3 mm, 5 deg) to leave room for the handover's own slip
#: (about 1 mm); at most :data:`GOAL_STAND_INS` of them, least shifted first.
STAND_IN_SHIFTS_M = (0.0, -0.001, 0.001, -0.002, 0.002)
STAND_IN_TURNS_RAD = tuple(math.radians(a) for a in (0.0, -1.5, 1.5, -3.0, 3.0))
MAX_STAND_IN_SHIFT_M = 0.002
GOAL_STAND_INS = 3


def goal_stand_ins(env: InHandEnvLike, ctx: PlannerContext, goal6: np.ndarray) -> list[np.ndarray]:
    """(6,) grasps within the goal tolerances that a gripper can come in to, if the goal not.

    Some DMG grasps next to the stairs' step put a finger box into the step (the DMG's
    finger model is the fingertip), so no gripper can come in to them
    (``env.grasp_approachable``) and a regrasp straight to the goal is always refused;
    a grasp shifted by at most :data:`MAX_STAND_IN_SHIFT_M` and turned by at most 3 deg
    (:data:`STAND_IN_SHIFTS_M`, :data:`STAND_IN_TURNS_RAD`, least off first: mm + deg)
    still meets the goal. Empty if the goal itself is approachable or the env has no
    such query.
    """
    if not hasattr(env, "grasp_approachable") or env.grasp_approachable(goal6):
        return []
    c, d = np.asarray(goal6[:3], dtype=np.float64), np.asarray(goal6[3:6], dtype=np.float64)
    n = surface_normal(ctx, c)
    offsets = [
        (a, du, dv)
        for a in STAND_IN_TURNS_RAD
        for du in STAND_IN_SHIFTS_M
        for dv in STAND_IN_SHIFTS_M
        if math.hypot(du, dv) <= MAX_STAND_IN_SHIFT_M + 1e-9
    ]
    offsets.sort(key=lambda o: 1e3 * math.hypot(o[1], o[2]) + math.degrees(abs(o[0])))
    out: list[np.ndarray] = []
    for a, du, dv in offsets[1:]:
        turned = math.cos(a) * d + math.sin(a) * np.cross(n, d)
        across = np.cross(n, turned)
        g = np.concatenate([c + du * turned + dv * across, turned])
        if env.grasp_approachable(g):
            out.append(g.copy())
            if len(out) >= GOAL_STAND_INS:
                break
    return out
