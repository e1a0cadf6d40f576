"""The expert's lookahead: would its own next decisions, after a step, reach the goal."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from planners.expert_state import REACHED, RUNNING, EpisodeState
from planners.expert_steps import REGRASP, Step

#: Decisions the lookahead follows after the step in question (a longer way is not judged).
LOOKAHEAD_STEPS = 16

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
    )


def flip_after(env: Any, action: dict[str, Any]) -> bool:
    """The holder's wrist flip state after ``action`` (a translation or rotation), from here."""
    kind = int(action["type"])
    value = action["translation_m"] if kind == 0 else action["rotation_rad"]
    return bool(env.executor.flip_after(kind, value))


def step_leads_to_goal(
    env: Any,
    decide: Decide,
    ep: EpisodeState,
    step: Step,
    achieved: Any,
    observation: Any,
    max_steps: int = LOOKAHEAD_STEPS,
) -> bool:
    """Whether the expert, after ``step`` has gone as planned, would reach the goal.

    A dry run, no simulation: the object is assumed where ``step`` expects it
    (``env.grasp_assumed`` of its expected contact and finger direction, the holder's wrist
    in the flip state the step leaves it in: :func:`flip_after`), the expert decides
    its next step there (``decide`` on a copy of the episode), that step is assumed done in
    turn, and so on. The run succeeds when the expert reports the goal reached, or its next
    step is a regrasp (regrasps are checked executable before they are sent, and the
    expert replans from wherever they land), or after ``max_steps`` decisions (not judged);
    it fails when the expert stops (a refused step with no alternative, no plan, no
    progress) or a grasp it expects does not map to the DMG. The holding tips' forces of
    ``observation`` are kept (the assumed state has no contact dynamics).

    Args:
        env: The unwrapped YumiInHand-v0 env (``grasp_assumed``, ``observation_now``).
        decide: The expert's decision rule (see :data:`Decide`).
        ep: The episode, before ``step`` (not changed).
        step: The step the expert is about to send (a slide or a turn).
        achieved: (8,) the observed grasp before ``step``.
        observation: (17,) the env observation before ``step``.
        max_steps: Decisions to follow.
    """
    if step.kind == REGRASP:
        return True
    sim = episode_copy(ep)
    sim.last, sim.executed = step, sim.executed + 1
    sim.before = np.array(achieved, dtype=np.float64)
    held = np.asarray(observation, dtype=np.float64)[13:17]
    nxt: Step = step
    flipped = flip_after(env, step.action(observation))
    for _ in range(max_steps):
        grasp6 = np.concatenate([nxt.expected_contact, nxt.expected_direction])
        with env.grasp_assumed(grasp6, flipped) as mapped:
            if not mapped:
                return False
            now = env.observation_now()
            o = now["observation"]
            o[13:17] = held
            action = decide(sim, o, now["achieved_goal"])
            flipped = flip_after(env, action)
        if sim.status == REACHED:
            return True
        if sim.status != RUNNING or sim.last is None:
            return False
        if sim.last.kind == REGRASP:
            return True
        nxt = sim.last
    return True
