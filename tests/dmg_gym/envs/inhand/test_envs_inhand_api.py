"""YumiInHand-v0 as Gymnasium users drive it: seeded random rollouts, vector envs, long runs."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from envs_helpers import digest, flat, rollout, rollout_digest_in_subprocess

pytestmark = pytest.mark.sim

ENV_ID = "dmg_gym/YumiInHand-v0"
ROOT = Path(__file__).resolve().parents[4]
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


def _rotation_in_tcp(observation: np.ndarray) -> np.ndarray:
    """(3, 3) object rotation in the holding TCP frame from the observation's columns x, y."""
    x, y = observation[3:6], observation[6:9]
    return np.column_stack([x, y, np.cross(x, y)])


def test_info_has_reward_terms_slip_and_the_true_grasp() -> None:
    env = gym.make(ENV_ID, object="box", drags=False)  # pushes only: a pull is refused
    u = env.unwrapped
    dirs = [np.array([0.0, np.sin(a), np.cos(a)]) for a in np.radians(np.arange(-90, 91, 30))]
    for seed in range(40):
        obs, _ = env.reset(seed=seed)
        feasible = [0.02 * d for d in dirs if u.translation_feasible(0.02 * d)]
        if feasible:
            t = feasible[0]
            break
    else:
        pytest.fail("no feasible 20 mm translation in 40 seeded states")
    action = {"type": 0, "translation_m": t, "rotation_rad": np.zeros(1), "regrasp": np.zeros(16)}
    after, reward, _, _, info = env.step(action)
    assert reward == info["reward_success"] == float(info["is_success"]) - 1.0
    np.testing.assert_array_equal(info["grasp_contact_in_object"], after["achieved_goal"][:3])
    np.testing.assert_array_equal(
        info["grasp_secondary_contact_in_object"], after["achieved_goal"][3:6]
    )
    assert np.linalg.norm(info["grasp_finger_direction_in_object"]) == pytest.approx(1.0)
    moved = np.linalg.norm(after["achieved_goal"][:3] - obs["achieved_goal"][:3])
    assert moved == pytest.approx(0.02, abs=0.002)
    # slip: how far the contact ended from where the slide should have left it, the start
    # contact moved by t (holder TCP frame) turned into the object frame
    r_tcp_obj = _rotation_in_tcp(obs["observation"])
    planned = obs["achieved_goal"][:3] + r_tcp_obj.T @ t
    slip = np.linalg.norm(after["achieved_goal"][:3] - planned)
    assert info["contact_slip_m"] == pytest.approx(slip, abs=1e-6)
    # a refused push leaves the grasp: no slip
    assert not u.translation_feasible([0.0, 0.0, -0.02])  # a pull, no drags
    _, _, _, _, info = env.step({**action, "translation_m": np.array([0.0, 0.0, -0.02])})
    assert not info["primitive_ok"] and info["contact_slip_m"] < 1e-4
    env.close()
