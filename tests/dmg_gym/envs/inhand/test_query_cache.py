"""The executor's query cache: the same answers as the uncached queries, in every state."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from planners.planning.goal_grasp import vector_grasp

pytestmark = pytest.mark.sim

ANGLES = (-0.5, -0.2, 0.2, 0.5)
SLIDES = [np.array([0.0, np.cos(a), np.sin(a)]) * 0.01 for a in np.linspace(0, 2 * np.pi, 6)]


def _answers(ex: Any, cached: bool) -> list[Any]:
    opening = ex.ctl.tracker.grippers[ex.holder].width(ex.ctl.data)
    lever = ex.rotation_lever if cached else ex.find_rotation_lever
    legs = ex.translation_legs if cached else ex.find_translation_legs
    out: list[Any] = [lever(a) for a in ANGLES]
    for t in SLIDES:
        found = legs(t, opening)
        out.append(None if found is None else np.round(np.concatenate(found), 12).tolist())
    return out


def test_cached_queries_answer_as_the_queries_do_in_the_real_and_assumed_states() -> None:
    env = gym.make("dmg_gym/YumiInHand-v0", object="box", task="in-hand")
    u = env.unwrapped
    ex = u.executor
    seen = 0
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        assert not ex._answers  # cleared at reset
        key = ex.state_key()
        assert _answers(ex, cached=True) == _answers(ex, cached=False)
        assert _answers(ex, cached=True) == _answers(ex, cached=False)  # now from the cache
        seen += len(ex._answers)
        goal = vector_grasp(u.env_object.ctx, obs["desired_goal"])
        g6 = np.concatenate([goal.contact_in_object, goal.finger_direction_in_object])
        with env.unwrapped.grasp_assumed(g6) as mapped:
            if mapped:
                assert ex.state_key() != key  # another state: its own answers
                assert _answers(ex, cached=True) == _answers(ex, cached=False)
        assert ex.state_key() == key
    assert seen > 0
    env.close()
