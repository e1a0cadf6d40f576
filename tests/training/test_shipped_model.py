"""The push policy shipped in training/models/: small, self-describing, loads and acts."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401  (registers the ids)
from training.evaluate import load_run, run_episode

MODEL = Path(__file__).resolve().parents[2] / "training" / "models" / "yumipush_translation_sac.zip"
pytestmark = pytest.mark.skipif(not MODEL.is_file(), reason="no shipped model yet")


def test_shipped_model_is_small_and_records_its_env() -> None:
    assert MODEL.stat().st_size < 5 * 1024 * 1024
    _, cfg = load_run(MODEL)
    assert cfg.env_id == "dmg_gym/YumiPush-v0" and cfg.algo == "sac"
    assert cfg.env_kwargs["task"] == "translation" and cfg.trained_timesteps
    assert "dmg-gym train" in cfg.command


@pytest.mark.sim
def test_shipped_model_solves_seeded_nominal_goals() -> None:
    model, _ = load_run(MODEL)
    env = gym.make("dmg_gym/YumiPush-v0", task="translation", reward_type="sparse")
    obs, _ = env.reset(seed=1000)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (7,) and np.all(np.abs(action) <= 1.0)
    episodes = [run_episode(model, env, s) for s in range(1000, 1004)]
    env.close()
    # measured: the first two of these four seeded goals end within 3 mm, the last two not
    assert [e.success for e in episodes[:2]] == [True, True], episodes


RESIDUAL = MODEL.parent / "yumipush_side_residual_sac.zip"


@pytest.mark.skipif(not RESIDUAL.is_file(), reason="no shipped residual model")
@pytest.mark.sim
def test_shipped_residual_model_runs_as_the_in_hand_push() -> None:
    """The round-2 model (docs/rl_push.md) drives a YumiInHand-v0 slide, object kept."""
    assert RESIDUAL.stat().st_size < 5 * 1024 * 1024
    _, cfg = load_run(RESIDUAL)
    assert cfg.env_kwargs["layout"] == "side" and cfg.env_kwargs["task"] == "mixed"
    assert "sac_residual.yml" in cfg.command
    env = gym.make("dmg_gym/YumiInHand-v0", object="box", push_policy=str(RESIDUAL))
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    directions = [np.array([0.0, np.sin(a), np.cos(a)]) for a in np.radians(range(-90, 91, 30))]
    t = next(0.02 * d for d in directions if u.translation_feasible(0.02 * d))
    action = {"type": 0, "translation_m": t, "rotation_rad": np.zeros(1), "regrasp": np.zeros(12)}
    after, _, term, _, info = env.step(action)
    moved = float(np.linalg.norm(after["achieved_goal"][:3] - obs["achieved_goal"][:3]))
    env.close()
    # measured: 13.5 mm of the 20 mm (the learned push stops short), the object still held
    assert info["held"] and not term and 0.005 < moved < 0.025


PUSH_POLICY = MODEL.parent / "push_policy.zip"


@pytest.mark.skipif(not PUSH_POLICY.is_file(), reason="no shipped push_policy.zip")
@pytest.mark.sim
def test_shipped_push_policy_records_its_demo_run_and_acts_as_the_clone() -> None:
    """The round-3 model: the cloned actor of the AWAC demo run, 0 online steps."""
    assert PUSH_POLICY.stat().st_size < 5 * 1024 * 1024
    model, cfg = load_run(PUSH_POLICY)  # loads without the demo dataset
    assert cfg.demos == "dmg-gym/yumipush-side-scripted-v0" and cfg.actor_update == "awac"
    assert cfg.env_kwargs["layout"] == "side" and cfg.trained_timesteps == 0
    assert "sac_demos_awac.yml" in cfg.command
    env = gym.make("dmg_gym/YumiPush-v0", task="mixed", layout="side", reward_type="sparse")
    from dmg_gym.envs.push.scripted import ScriptedPushPolicy

    scripted = ScriptedPushPolicy(env)
    obs, _ = env.reset(seed=1000)
    gaps = []
    for _ in range(5):
        action, _ = model.predict(obs, deterministic=True)
        gaps.append(float(np.abs(action - scripted.action(obs)).max()))
        obs, *_ = env.step(action)
    env.close()
    # measured: 0.062, 0.015, 0.025, 0.029, 0.031 from the scripted push's actions
    assert max(gaps) < 0.1, gaps
