"""YumiInHand-v0 as Gymnasium users drive it: seeded random rollouts, vector envs, long runs."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from envs_helpers import digest, flat, rollout, rollout_digest_in_subprocess

ENV_ID = "dmg_gym/YumiInHand-v0"
ROOT = Path(__file__).resolve().parents[2]
#: Random actions run fastest on the stairs (most are refused without simulating).
KW = {"object": "stairs"}


def test_same_seed_same_50_step_rollout_in_process() -> None:
    a = rollout(ENV_ID, seed=3, steps=50, **KW)
    b = rollout(ENV_ID, seed=3, steps=50, **KW)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, rollout(ENV_ID, seed=4, steps=50, **KW))


def test_same_seed_same_50_step_rollout_across_processes() -> None:
    other = rollout_digest_in_subprocess(ENV_ID, seed=5, steps=50, **KW)
    assert other == digest(rollout(ENV_ID, seed=5, steps=50, **KW))


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec(mode: str) -> None:
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode, **KW)
    venv.action_space.seed(0)
    obs, _ = venv.reset(seed=1)
    assert obs["observation"].shape == (2, 17) and obs["desired_goal"].shape == (2, 8)
    assert not np.array_equal(obs["desired_goal"][0], obs["desired_goal"][1])
    for _ in range(2):
        obs, rew, _term, _trunc, info = venv.step(venv.action_space.sample())
    assert rew.shape == (2,) and np.isfinite(flat(obs)).all()
    assert info["is_success"].shape == (2,)
    venv.close()


@pytest.mark.slow  # ~12 min on one core; bench/bench_random_actions.py runs the same loop
def test_random_actions_10000_steps_no_exception_no_nan() -> None:
    env = gym.make(ENV_ID, **KW)
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    for _ in range(10_000):
        obs, reward, term, trunc, _ = env.step(env.action_space.sample())
        assert np.isfinite(reward) and np.isfinite(flat(obs)).all()
        if term or trunc:
            obs, _ = env.reset()
    env.close()
