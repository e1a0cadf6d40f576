"""Where a regrasp may land: grasps from which the expert's in-hand plan can start."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np

from planners.errors import DmgError
from planners.expert.env_protocol import InHandEnvLike
from planners.expert.feasible import alternatives, step_feasible
from planners.expert.steps import plan_steps
from planners.planning.context import PlannerContext
from planners.planning.grasp_map import InfeasibleGrasp, MappedGrasp, map_grasp
from planners.planning.inhand_search import CostModel
from planners.planning.plan import plan


def inhand_start_check(
    env: InHandEnvLike, ctx: PlannerContext, goal: MappedGrasp, angles: str, cost: CostModel
) -> Callable[[np.ndarray], bool]:
    """A check of a (6,) grasp: can the in-hand plan from it to ``goal`` start there.

    A regrasp that cannot go straight to the goal lands the object at a grasp near it,
    and the next plan slides and turns in hand from there. Near the stairs' steps many
    such grasps have no executable first primitive (no arc push point turns the slab
    that way, or the slide's push point is out of reach), and the episode ends there far
    off the goal (see docs/tuning.md#near-goal-landings). The check plans in hand from the
    grasp to the goal (the expert's planner
    and cost) and asks the env, as if the holding gripper held the object there
    (``env.grasp_assumed``), whether that plan's first step, or one of its
    :func:`~planners.expert.feasible.alternatives`, is executable. No simulation.

    Args:
        env: The unwrapped YumiInHand-v0 env (``grasp_assumed``, the feasibility queries).
        ctx: Planner context of the object's DMG.
        goal: The goal grasp on the DMG.
        angles: The planner's angle strategy.
        cost: The planner's in-hand cost model.

    Returns:
        ``check(grasp6) -> bool`` (grasp6: principal contact, m, and finger direction,
        object frame). A grasp off the DMG, or without an in-hand plan to the goal, fails.
    """

    def check(grasp6: np.ndarray) -> bool:
        g = np.asarray(grasp6, dtype=np.float64)
        try:
            start = map_grasp(ctx, g[:3], direction_in_object=g[3:6])
        except (InfeasibleGrasp, DmgError, ValueError):
            return False
        result = plan(
            ctx.graph, None, cast(Any, start), cast(Any, goal), angles, cost=cost, context=ctx
        )
        if result.kind != "in-hand":
            return False
        steps = plan_steps(
            ctx, result, start.grasp.contact_in_object, start.state.node, start.angle_rad
        )
        if not steps:
            return True  # the grasp is the goal's state already
        with env.grasp_assumed(g) as mapped:
            if not mapped:
                return False
            o = env.observation_vector()
            first = steps[0]
            if step_feasible(env, first, first.action(o)):
                return True
            return any(
                step_feasible(env, alt[0], alt[0].action(o)) for alt in alternatives(first, o)
            )

    return check
