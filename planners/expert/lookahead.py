"""The expert's lookahead: would its own next decisions, after a step, reach the goal."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from planners.expert.env_protocol import InHandEnvLike
from planners.expert.state import REACHED, RUNNING, EpisodeState
from planners.expert.steps import REGRASP, ROTATE, Step

#: Decisions the lookahead follows after the step in question (a longer way is not judged).
LOOKAHEAD_STEPS = 16
#: Fraction of a turn by which the lookahead also assumes it ends short or over: arc pushes
#: end a few degrees off, and a next step accepted only at the planned grasp may be refused
#: where the turn really ends (see docs/tuning.md#turn-error-fraction).
TURN_ERROR_FRACTION = 0.1

#: ``act(episode, observation (17,), achieved_goal (8,)) -> action``: the expert's own
#: decision, without lookahead (it may stop the episode: ``episode.status``).
Decide = Callable[[EpisodeState, Any, Any], dict[str, Any]]


def episode_copy(ep: EpisodeState) -> EpisodeState:
    """A copy of ``ep`` that a dry run may change (its lists are copied, arrays shared)."""
    return replace(
        ep,
        steps=list(ep.steps),
        failed_regrasps=list(ep.failed_regrasps),
        visited=list(ep.visited),
        regrasp_reasons=list(ep.regrasp_reasons),
        refusals=list(ep.refusals),
    )


def flip_after(env: InHandEnvLike, action: dict[str, Any]) -> bool:
    """The holder's wrist flip state after ``action`` (a translation or rotation), from here."""
    kind = int(action["type"])
    value = action["translation_m"] if kind == 0 else action["rotation_rad"]
    return bool(env.executor.flip_after(kind, value))


def turned_by(step: Step, before_direction: Any, scale: float) -> Step:
    """``step`` (a turn) as if it turned ``scale`` times as far (0.9: 10 % short).

    The expected finger direction is turned from ``before_direction`` (3,) toward the
    step's own (and on, for ``scale`` > 1) by ``scale`` times the angle between them, about
    their common normal.
    """
    d0 = np.asarray(before_direction, dtype=np.float64)
    d0 = d0 / np.linalg.norm(d0)
    d1 = np.asarray(step.expected_direction, dtype=np.float64)
    axis = np.cross(d0, d1)
    sin = float(np.linalg.norm(axis))
    if sin < 1e-9:
        return step
    k = axis / sin
    a = scale * math.atan2(sin, float(d0 @ d1))
    d = d0 * math.cos(a) + np.cross(k, d0) * math.sin(a) + k * float(k @ d0) * (1 - math.cos(a))
    return replace(step, expected_direction=d)


#: Outcomes of a dry run: the goal reached in hand (or not judged), a regrasp on the way,
#: or a stop short of the goal.
GOAL, VIA_REGRASP, FAILS = "goal", "regrasp", "fails"


def step_outcome(
    env: InHandEnvLike,
    decide: Decide,
    ep: EpisodeState,
    step: Step,
    achieved: Any,
    observation: Any,
    max_steps: int = LOOKAHEAD_STEPS,
    turn_error: float = TURN_ERROR_FRACTION,
) -> str:
    """Where the expert's own next decisions lead after ``step`` has gone as planned.

    A dry run, no simulation: the object is assumed where ``step`` expects it
    (``env.grasp_assumed`` of its expected contact and finger direction, the holder's wrist
    in the flip state the step leaves it in: :func:`flip_after`), the expert decides
    its next step there (``decide`` on a copy of the episode), that step is assumed done in
    turn, and so on. :data:`GOAL` when the expert reports the goal reached, or after
    ``max_steps`` decisions (not judged); :data:`VIA_REGRASP` when a next step is a regrasp
    (regrasps are checked executable before they are sent, and the expert replans from
    wherever they land); :data:`FAILS` when the expert stops (a refused step with no
    alternative, no plan, no progress) or a grasp it expects does not map to the DMG. The
    holding tips' forces of ``observation`` are kept (the assumed state has no contact
    dynamics). A turn must lead to the goal also when it ends ``turn_error`` of its
    angle short or over (:func:`turned_by`, from the holder's current finger direction):
    such an outcome fails the step if it fails, and counts as the goal if it leads there
    by a regrasp (the real decision there may still find an in-hand way: the dry runs
    do not search routes round refused steps). A regrasp ``step`` itself is
    :data:`VIA_REGRASP`.

    Args:
        env: The unwrapped YumiInHand-v0 env (``grasp_assumed``, ``observation_now``).
        decide: The expert's decision rule (see :data:`Decide`).
        ep: The episode, before ``step`` (not changed).
        step: The step the expert is about to send.
        achieved: (8,) the observed grasp before ``step``.
        observation: (17,) the env observation before ``step``.
        max_steps: Decisions to follow.
        turn_error: Fraction of a turn it is also assumed to end short or over (0: none).
    """
    if step.kind == REGRASP:
        return VIA_REGRASP
    flipped = flip_after(env, step.action(observation))
    outcomes = [step]  # as planned first, then ended over and short
    if step.kind == ROTATE and turn_error > 0.0:
        before = -np.asarray(env.executor.grasp_pose(env.first))[:3, 2]  # finger direction now
        outcomes += [turned_by(step, before, 1.0 + k * turn_error) for k in (1.0, -1.0)]
    worst = GOAL
    for i, s in enumerate(outcomes):
        out = _dry_run(env, decide, ep, s, achieved, observation, flipped, max_steps, i > 0)
        if out == FAILS:
            return FAILS
        if out == VIA_REGRASP and i == 0:  # off plan, a regrasp is as good as the goal:
            worst = VIA_REGRASP  # the real decision there may still find a way in hand
    return worst


def _dry_run(
    env: InHandEnvLike,
    decide: Decide,
    ep: EpisodeState,
    step: Step,
    achieved: Any,
    observation: Any,
    flipped: bool,
    max_steps: int,
    off_plan: bool = False,
) -> str:
    """One dry run of :func:`step_outcome` from ``step``'s expected grasp.

    ``off_plan``: ``step`` is a turn ended short or over. Where its grasp leaves the DMG
    (no DMG node there: the fingers would collide with the object at that angle), the turn
    cannot end there, and that outcome is not judged.
    """
    sim = episode_copy(ep)
    sim.last, sim.executed = step, sim.executed + 1
    sim.before = np.array(achieved, dtype=np.float64)
    held = np.asarray(observation, dtype=np.float64)[13:17]
    nxt: Step = step
    for _ in range(max_steps):
        grasp6 = np.concatenate([nxt.expected_contact, nxt.expected_direction])
        with env.grasp_assumed(grasp6, flipped) as mapped:
            if not mapped:
                # an off-plan grasp off the DMG: not judged
                return GOAL if off_plan and nxt is step else FAILS
            now = env.observation_now()
            o = now["observation"]
            o[13:17] = held
            action = decide(sim, o, now["achieved_goal"])
            flipped = flip_after(env, action)
        if off_plan and nxt is step and sim.unmapped:
            return GOAL  # the off-plan grasp is not on the DMG: not judged
        if sim.status == REACHED:
            return GOAL
        if sim.status != RUNNING or sim.last is None:
            return FAILS
        if sim.last.kind == REGRASP:
            return VIA_REGRASP
        nxt = sim.last
    return GOAL
