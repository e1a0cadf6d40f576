"""The expert as a vector policy: stacked actions a ``gymnasium.make_vec`` env steps."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401  (registers the envs)
from planners.expert.policy import RUNNING, DmgExpertPolicy, stack_actions
from planners.expert.steps import noop_action

ENV_ID = "dmg_gym/YumiInHand-v0"


def test_stack_actions_shapes_and_values() -> None:
    a, b = noop_action(), noop_action()
    b["type"] = 2
    b["regrasp"] = np.arange(16.0)
    out = stack_actions([a, b])
    assert out["type"].dtype == np.int64 and out["type"].tolist() == [0, 2]
    assert out["translation_m"].shape == (2, 3) and out["rotation_rad"].shape == (2, 1)
    assert np.array_equal(out["regrasp"], np.stack([np.zeros(16), np.arange(16.0)]))
    # row access, as stable-baselines3's DummyVecEnv hands a batch to its envs
    assert out[1]["type"] == 2 and np.array_equal(out[np.int64(1)]["regrasp"], np.arange(16.0))
    assert set(out[0]) == set(a) and np.array_equal(out[0]["translation_m"], np.zeros(3))


@pytest.mark.sim
def test_batched_expert_drives_a_sync_vector_env() -> None:
    venv = gym.make_vec(
        ENV_ID, num_envs=2, vectorization_mode="sync", object="stairs", task="in-hand"
    )
    try:
        expert = DmgExpertPolicy(venv)
        obs, _ = venv.reset(seed=3)
        # the batch's rows are what one expert per env decides on its own observation
        firsts = []
        for i, sub in enumerate(venv.envs):
            action, status = DmgExpertPolicy(sub).predict({k: v[i] for k, v in obs.items()})
            assert np.shape(status) == () and int(status) == RUNNING
            firsts.append(action)
        for step in range(2):
            actions, status = expert.predict(obs)
            assert status.shape == (2,) and status.dtype == np.int64
            assert actions["type"].shape == (2,) and actions["regrasp"].shape == (2, 16)
            if step == 0:
                for key, want in stack_actions(firsts).items():
                    assert np.allclose(actions[key], want), key
            obs, reward, _term, _trunc, info = venv.step(actions)
            assert reward.shape == (2,) and obs["achieved_goal"].shape == (2, 8)
            assert info["primitive_ok"].shape == (2,)
    finally:
        venv.close()


@pytest.mark.sim
def test_a_batch_larger_than_the_envs_given_is_refused() -> None:
    from planners.errors import PlanningError

    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", object="stairs")
    try:
        obs, _ = venv.reset(seed=0)
        expert = DmgExpertPolicy(venv.envs[:1])
        with pytest.raises(PlanningError, match="a batch of 2 observations"):
            expert.predict(obs)
    finally:
        venv.close()
