"""What the DMG expert sends instead of a refused step: the step otherwise, a regrasp, a turn."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.expert.env_protocol import InHandEnvLike
from planners.expert.feasible import alternatives, regrasp_alternative, turns_before_slide
from planners.expert.landing import inhand_start_check
from planners.expert.state import EpisodeState
from planners.expert.steps import REGRASP, TRANSLATE, Step
from planners.expert.turn_take import turn_for_handover
from planners.planning.context import PlannerContext
from planners.planning.inhand_search import CostModel


def step_alternatives(
    env: InHandEnvLike | None,
    ctx: PlannerContext,
    ep: EpisodeState,
    step: Step,
    observation: Any,
    angles: str,
    cost: CostModel,
) -> Iterator[list[Step]]:
    """Replacements of a refused step, lazily, best first.

    The same step made otherwise (:func:`~planners.expert.feasible.alternatives`), an
    executable regrasp (:func:`~planners.expert.feasible.regrasp_alternative`; first
    grasps the episode's regrasps reached before, and the current grasp, are avoided,
    and a grasp near the goal is only landed at if the in-hand plan from there can
    start: :func:`~planners.expert.landing.inhand_start_check`),
    for a translation the plan's next turns made first
    (:func:`~planners.expert.feasible.turns_before_slide`; arc pushes risk more), and
    last a turn after which a regrasp to the goal is executable
    (:func:`~planners.expert.turn_take.turn_for_handover`, kept in
    ``ep.turn_for_handover``; the regrasp is the next action).

    Args:
        env: The unwrapped YumiInHand-v0 env, or ``None`` (no env checks).
        ctx: Planner context of the object's DMG.
        ep: The episode (its plan, goal, regrasps so far).
        step: The refused step.
        observation: The env's (17,) ``observation`` vector.
        angles: The planner's angle strategy.
        cost: The planner's in-hand cost model.
    """
    yield from alternatives(step, observation)
    if env is not None:
        landing = None
        if ep.goal is not None and hasattr(env, "grasp_assumed"):
            landing = inhand_start_check(env, ctx, ep.goal, angles, cost)
        yield from regrasp_alternative(
            env, ctx, ep.desired, step, avoided_landings(ep), ep.failed_regrasps, landing
        )
    if step.kind == TRANSLATE and ep.start is not None:
        turns = turns_before_slide(ctx, ep.start, ep.steps)
        if turns:
            yield turns
    if env is not None and ep.start is not None:
        ep.turn_for_handover = turn_for_handover(env, ctx, ep.start, ep.desired, ep.failed_regrasps)
        if ep.turn_for_handover:
            yield ep.turn_for_handover


def handover_now(env: InHandEnvLike | None, ctx: PlannerContext, ep: EpisodeState) -> list[Step]:
    """An executable regrasp to the goal from here (after a turn for it), or ``[]``."""
    if env is None or not ep.steps:
        return []
    found = regrasp_alternative(
        env, ctx, ep.desired, ep.steps[0], avoided_landings(ep), ep.failed_regrasps
    )
    return next(iter(found), [])


def avoided_landings(ep: EpisodeState) -> list[npt.NDArray[np.float64]]:
    """(6,) first grasps an alternative regrasp must not land at: reached before, current."""
    avoid = list(ep.visited)
    if ep.start is not None:
        g0 = ep.start.grasp
        avoid.append(np.concatenate([g0.contact_in_object, g0.finger_direction_in_object]))
    return avoid


def step_allowed(ep: EpisodeState, step: Step) -> bool:
    """A regrasp whose second grasp failed earlier in the episode is not sent again."""
    if step.kind != REGRASP:
        return True
    return not any(np.allclose(step.regrasp[:6], f, atol=1e-6) for f in ep.failed_regrasps)
