"""The give of a regrasp: the first gripper grasps the object where planned, though it sags."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import dmg_gym  # noqa: F401
from planners.expert import DmgExpertPolicy
from planners.expert_steps import REGRASP


def test_mug_rim_handover_gives_back_at_the_planned_grasp() -> None:
    # mug regrasp seed 28: a take by the rim, the give straight to the goal on the handle.
    # The cup sags in the rim grip while the first gripper comes round; a give aimed at the
    # carry's first placing landed 5.4 mm from the goal (observed at 4033f37).
    env = gym.make("dmg_gym/YumiInHand-v0", object="mug", task="regrasp")
    try:
        expert = DmgExpertPolicy(env)
        obs, _ = env.reset(seed=28)
        expert.reset()
        action, _ = expert.predict(obs)
        step = expert.episodes[0].last
        assert step is not None and step.kind == REGRASP
        obs, _, terminated, _, info = env.step(action)
        assert info["primitive_ok"] and not terminated
        landed = obs["achieved_goal"][:3]
        assert np.linalg.norm(landed - step.expected_contact) < 2e-3
        assert info["is_success"]  # the planned grasp is the goal
    finally:
        env.close()
