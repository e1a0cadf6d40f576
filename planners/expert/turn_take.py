"""A turn in hand that makes a handover possible: the other gripper can take the object after it."""

from __future__ import annotations

import math

import numpy as np

from planners.expert.env_protocol import InHandEnvLike
from planners.expert.feasible import executable_regrasps
from planners.expert.goal_grasps import goal_stand_ins
from planners.expert.steps import Step, swept_free, turn_steps
from planners.planning.context import PlannerContext
from planners.planning.goal_grasp import direction_at, vector_grasp
from planners.planning.grasp_map import MappedGrasp

#: Turns tried (rad), least first, each way: a handover needs the object where the taker
#: can come in from above or its own side (a mug hanging mouth down offers no rim take).
TAKE_TURNS_RAD = tuple(math.radians(a) for a in (30.0, 60.0, 90.0, 120.0, 150.0, 180.0))


def turn_for_handover(
    env: InHandEnvLike,
    ctx: PlannerContext,
    start: MappedGrasp,
    desired: np.ndarray,
    failed: list[np.ndarray],
) -> list[Step]:
    """The turn at the current grasp after which a regrasp to the goal is executable.

    Tried when no step, alternative or regrasp is executable from the current grasp:
    the turns of :data:`TAKE_TURNS_RAD` (either way, least first) whose swept angles are
    free in the DMG, whose first step (at most :data:`~planners.expert.steps.
    MAX_ROTATION_RAD`) the env accepts now, and after which, as if the object were held
    there (``env.grasp_assumed``), a regrasp to the goal grasp of the (8,) ``desired``
    vector, or to one of its stand-ins, is executable (second grasps in ``failed``
    skipped). No simulation: the expert turns, and its next action is that regrasp (an
    object the plan's turns leave with no take a gripper can reach, such as a cup hanging
    mouth down, may offer one turned further; see docs/tuning.md#turn-take).

    Args:
        env: The unwrapped YumiInHand-v0 env.
        ctx: Planner context of the object's DMG.
        start: The current grasp on the DMG.
        desired: (8,) goal vector of the episode.
        failed: (6,) second grasps that failed in this episode.

    Returns:
        The turn as steps of at most ``MAX_ROTATION_RAD``, or ``[]``.
    """
    if not hasattr(env, "grasp_assumed"):
        return []
    g = vector_grasp(ctx, desired)
    goal6 = np.concatenate([g.contact_in_object, g.finger_direction_in_object])
    firsts = [goal6, *goal_stand_ins(env, ctx, goal6)]
    c = np.asarray(start.grasp.contact_in_object, dtype=np.float64)
    node = start.state.node
    for total in (s * a for a in TAKE_TURNS_RAD for s in (1.0, -1.0)):
        if not swept_free(ctx, start, total):
            continue
        steps = turn_steps(ctx, start, total)
        if not env.rotation_feasible(steps[0].rotation_rad):
            continue
        turned = np.concatenate([c, direction_at(ctx, node, start.angle_rad + total, c)])
        with env.grasp_assumed(turned) as ok:
            found = ok and next(iter(executable_regrasps(env, firsts, failed)), None) is not None
        if found:
            return steps
    return []
