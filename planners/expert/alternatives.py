"""What the DMG expert sends instead of a refused step: the step otherwise, a regrasp, a turn."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.expert.env_protocol import InHandEnvLike
from planners.expert.feasible import (
    alternatives,
    regrasp_alternative,
    step_feasible,
    turns_before_slide,
)
from planners.expert.landing import inhand_start_check
from planners.expert.refusals import Refusal, avoiding, refusal, same_refusal
from planners.expert.state import EpisodeState
from planners.expert.steps import REGRASP, TRANSLATE, Step, plan_steps
from planners.expert.turn_take import turn_for_handover
from planners.planning.context import PlannerContext
from planners.planning.inhand_path import plan_in_hand
from planners.planning.inhand_search import CostModel
from planners.planning.plan_types import Plan

#: In-hand routes round refused steps tried for one refused step (each new route's first
#: step is avoided by the next, whether the env refused it or the lookahead judged it).
MAX_REROUTES = 4


def step_alternatives(
    env: InHandEnvLike | None,
    ctx: PlannerContext,
    ep: EpisodeState,
    step: Step,
    observation: Any,
    angles: str,
    cost: CostModel,
    max_reroutes: int = MAX_REROUTES,
) -> Iterator[list[Step]]:
    """Replacements of a refused step, lazily, best first: in-hand ones before regrasps.

    The same step made otherwise (:func:`~planners.expert.feasible.alternatives`), other
    in-hand routes to the goal round it (:func:`reroutes`, at most ``max_reroutes`` searches), for a
    translation the plan's next turns made first
    (:func:`~planners.expert.feasible.turns_before_slide`); then an executable regrasp
    (:func:`~planners.expert.feasible.regrasp_alternative`; first grasps the episode's
    regrasps reached before, and the current grasp, are avoided, and a grasp near the
    goal is only landed at if the in-hand plan from there can start:
    :func:`~planners.expert.landing.inhand_start_check`), and last a turn after which a
    regrasp to the goal is executable (:func:`~planners.expert.turn_take.turn_for_handover`,
    kept in ``ep.turn_for_handover``; the regrasp is the next action).

    Args:
        env: The unwrapped YumiInHand-v0 env, or ``None`` (no env checks).
        ctx: Planner context of the object's DMG.
        ep: The episode (its plan, goal, regrasps so far).
        step: The refused step.
        observation: The env's (17,) ``observation`` vector.
        angles: The planner's angle strategy.
        cost: The planner's in-hand cost model.
        max_reroutes: Searches for routes round the step (:data:`MAX_REROUTES`; the
            lookahead's dry runs make fewer or none: their next plans avoid the refused
            step already, ``ep.refusals``).
    """
    yield from alternatives(step, observation)
    if step.kind != REGRASP:
        if max_reroutes > 0:
            yield from reroutes(env, ctx, ep, step, observation, angles, cost, max_reroutes)
        if step.kind == TRANSLATE and ep.start is not None:
            turns = turns_before_slide(ctx, ep.start, ep.steps)
            if turns:
                yield turns
    if env is not None:
        landing = None
        if ep.goal is not None and hasattr(env, "grasp_assumed"):
            landing = inhand_start_check(env, ctx, ep.goal, angles, cost)
        yield from regrasp_alternative(
            env, ctx, ep.desired, step, avoided_landings(ep), ep.failed_regrasps, landing
        )
    if env is not None and ep.start is not None:
        ep.turn_for_handover = turn_for_handover(env, ctx, ep.start, ep.desired, ep.failed_regrasps)
        if ep.turn_for_handover:
            yield ep.turn_for_handover


def reroutes(
    env: InHandEnvLike | None,
    ctx: PlannerContext,
    ep: EpisodeState,
    step: Step,
    observation: Any,
    angles: str,
    cost: CostModel,
    max_searches: int = MAX_REROUTES,
) -> Iterator[list[Step]]:
    """In-hand routes to the goal round a refused step, lazily, cheapest first.

    The DMG's in-hand search again from the current grasp, with ``step`` and the episode's
    refusals (``ep.refusals``) avoided (:func:`~planners.expert.refusals.avoiding`). A new
    route whose first step the env refuses too is added to ``ep.refusals`` and the search
    runs again; one whose first step is yielded and then passed over (the lookahead judged
    it) is avoided by the next search of this call only. At most ``max_searches``
    searches; none without the episode's grasp and goal on the DMG.
    """
    if ep.start is None or ep.goal is None:
        return
    first = refusal(ep.start, step)
    if first is None:
        return
    passed: list[Refusal] = [first]  # avoided by this call only (ep.refusals: the episode)
    for _ in range(max_searches):
        avoid = ep.refusals + passed
        seq, _why = plan_in_hand(ctx, ep.start, ep.goal, angles, avoiding(ctx, cost, avoid))
        if seq is None:
            return
        steps = plan_steps(
            ctx,
            Plan(kind="in-hand", in_hand=seq),
            ep.start.grasp.contact_in_object,
            ep.start.state.node,
            ep.start.angle_rad,
        )
        if not steps or steps[0].kind == REGRASP:
            return
        r = refusal(ep.start, steps[0])
        if r is None or any(same_refusal(a, r) for a in avoid):
            return  # the search cannot avoid it any more
        if not step_feasible(env, steps[0], steps[0].action(observation)):
            ep.refusals.append(r)
            continue
        passed.append(r)
        yield steps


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
