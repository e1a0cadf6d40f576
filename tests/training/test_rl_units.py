"""Run config, YAML entries, input scaling, monitor curves, and the learned-push adapter."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from rl_helpers import ENV_ID, tiny_config

from dmg_gym.policies.learned_push import LearnedPushPrimitive, _Reference
from planners.errors import InvalidParameterError
from training.config import RunConfig, env_kwargs, eval_env_kwargs, load_hyperparams, resolve
from training.features import ScaledDictExtractor
from training.plot_curve import plot_learning_curve, read_monitors, rolling_mean
from training.train import train


@pytest.mark.parametrize("algo", ["sac", "ppo"])
def test_shipped_yaml_has_the_push_env(algo: str) -> None:
    hp = load_hyperparams(algo, ENV_ID)
    assert hp["policy"] == "MultiInputPolicy" and hp["gamma"] == 0.95
    if algo == "sac":
        assert hp["replay_buffer_kwargs"] == {
            "n_sampled_goal": 4,
            "goal_selection_strategy": "future",
        }
        assert hp["tau"] == 0.05 and hp["learning_rate"] == 1e-3
    cfg = resolve(algo, ENV_ID, 1000, 1, "cmd")
    assert "env_kwargs" not in cfg.hyperparams and cfg.env_kwargs["task"] == "translation"
    assert RunConfig.from_dict(cfg.to_dict()) == cfg
    dr = eval_env_kwargs(cfg, randomize=True)
    assert dr["friction_scale_range"] == (0.7, 1.3) and dr["mass_range_kg"] == (0.05, 0.2)
    nominal = eval_env_kwargs(cfg)
    assert "friction_scale_range" not in nominal and nominal["task"] == "translation"
    assert set(env_kwargs(cfg)) >= set(nominal)


def test_run_config_validation() -> None:
    with pytest.raises(InvalidParameterError, match="algo"):
        RunConfig(ENV_ID, "a2c", 0, 10)
    with pytest.raises(InvalidParameterError, match="timesteps"):
        RunConfig(ENV_ID, "sac", 0, 0)
    with pytest.raises(InvalidParameterError, match="unknown run config keys"):
        RunConfig.from_dict({**RunConfig(ENV_ID, "sac", 0, 10).to_dict(), "oops": 1})


def test_scaled_extractor_multiplies_each_key() -> None:
    space = gym.spaces.Dict(
        {
            "observation": gym.spaces.Box(-1, 1, (30,)),
            "achieved_goal": gym.spaces.Box(-1, 1, (4,)),
            "desired_goal": gym.spaces.Box(-1, 1, (4,)),
        }
    )
    ext = ScaledDictExtractor(space, scales={"desired_goal": 2.0})
    obs = {k: th.ones(1, s.shape[0]) for k, s in space.spaces.items()}
    out = ext(obs)[0].numpy()
    # sorted keys: achieved_goal (4), desired_goal (4), observation (30)
    assert ext.features_dim == 38 and out.shape == (38,)
    assert np.allclose(out[:4], [200, 200, 200, 10]) and np.allclose(out[4:8], 2.0)
    assert out[8 + 0] == 100 and out[8 + 3] == 1 and out[8 + 20] == pytest.approx(0.1)


def test_rolling_mean_and_monitor_merge(tmp_path: Path) -> None:
    assert np.allclose(rolling_mean(np.array([1.0, 3.0, 5.0, 7.0]), 2), [1, 2, 4, 6])
    header = '#{"t_start": 0, "env_id": "x"}\nr,l,t,is_success\n'
    (tmp_path / "0.monitor.csv").write_text(header + "-5,100,1.0,False\n-1,100,3.0,True\n")
    (tmp_path / "1.monitor.csv").write_text(header + "-3,100,2.0,True\n")
    ep = read_monitors(tmp_path)
    assert np.array_equal(ep[:, 0], [100, 200, 300]) and np.array_equal(ep[:, 3], [0, 1, 1])
    assert np.array_equal(ep[:, 1], [-5, -3, -1])
    png = plot_learning_curve(tmp_path, tmp_path / "c.png", baseline=0.5)
    assert png.read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(InvalidParameterError, match=r"no \*\.monitor\.csv"):
        read_monitors(tmp_path / "empty")


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("tiny")
    cfg = resolve("sac", ENV_ID, 250, 0, path=tiny_config("sac", base))
    return train(cfg, base / "run", progress_bar=False)


@pytest.mark.sim
def test_adapter_reproduces_the_push_env_rollout(tiny_model: Path) -> None:
    """The adapter's observation and action mapping are exactly YumiPushEnv's."""
    prim = LearnedPushPrimitive(tiny_model, max_steps=15, stop_on_success=False)
    env = gym.make(ENV_ID, task="translation", reward_type="sparse")
    obs, _ = env.reset(seed=4)
    u = env.unwrapped
    mirror = _Reference(u, u.holding_side).observation(u.sensor, np.zeros(7), obs["desired_goal"])
    for k in obs:
        assert np.allclose(mirror[k], obs[k], atol=1e-12), k
    for _ in range(15):
        action, _ = prim.policy.predict(obs, deterministic=True)
        obs, *_, info = env.step(action)
    q_env = u.data.qpos.copy()
    env.reset(seed=4)
    out = prim.push(u, u.holding_side, u._desired)
    assert out.steps == 15 and not out.dropped
    assert np.allclose(u.data.qpos, q_env, atol=1e-9)
    assert out.pos_error_m == pytest.approx(info["pos_error_m"], abs=1e-9)
    env.close()


def test_training_keeps_the_learned_push_import_paths() -> None:
    """The run-time side moved to dmg_gym.policies; the training modules re-export it."""
    import dmg_gym.policies.learned_push as new
    import dmg_gym.policies.residual as new_residual
    import training.learned_push as old
    import training.residual as old_residual
    from dmg_gym.policies.load import load_run
    from training.evaluate import load_run as old_load_run

    assert old.__all__ and all(getattr(old, n) is getattr(new, n) for n in old.__all__)
    assert old_residual.ResidualPolicy is new_residual.ResidualPolicy
    assert old_load_run is load_run


def test_push_settings_keep_the_training_step_duration_in_other_scenes() -> None:
    """A policy trained at 4 ms x 10 (or 1 ms x 40) acts every 40 ms in the 2 ms in-hand scene."""
    from dmg_gym.policies.learned_push import PushSettings

    s = PushSettings.from_env_kwargs({"task": "translation"})
    assert (s.frame_skip, s.timestep_s) == (10, 0.004)
    assert s.physics_steps(0.002) == 20 and s.physics_steps(0.004) == 10
    side = PushSettings.from_env_kwargs({"layout": "side"})
    assert (side.frame_skip, side.timestep_s) == (20, 0.002)
    fine = PushSettings.from_env_kwargs({"timestep_s": 0.001})
    assert fine.frame_skip == 40 and fine.physics_steps(0.002) == 20


@pytest.mark.sim
def test_adapter_runs_a_translation_primitive_in_the_inhand_env(tiny_model: Path) -> None:
    prim = LearnedPushPrimitive(tiny_model, max_steps=5)
    env = gym.make("dmg_gym/YumiInHand-v0")
    env.reset(seed=0)
    u = env.unwrapped
    out = prim.translate(u, u.ctl, u.first, np.array([0.0, 0.0, 0.01]))
    assert 1 <= out.steps <= 5 and np.isfinite(out.pos_error_m)
    # the scripted tracker took over again: the env's next primitive still runs
    _, _, _, trunc, info = env.step(
        {
            "type": 0,
            "translation_m": np.array([0.0, 0.0, 0.005]),
            "rotation_rad": np.zeros(1),
            "regrasp": np.zeros(12),
        }
    )
    assert not trunc and not info["sim_unstable"]
    env.close()


@pytest.mark.sim
def test_adapter_refuses_models_of_other_envs(tiny_model: Path, tmp_path: Path) -> None:
    from training.evaluate import load_run

    model, cfg = load_run(tiny_model)
    data = cfg.to_dict()
    data["env_id"] = "dmg_gym/YumiInHand-v0"
    setattr(model, "dmg_gym_run_config", data)  # noqa: B010
    model.save(tmp_path / "other.zip")
    with pytest.raises(InvalidParameterError, match="not dmg_gym/YumiPush-v0"):
        LearnedPushPrimitive(tmp_path / "other.zip")


class _DropAtThree(gym.Env):
    """Reward -1 per step; the object "drops" at step 3."""

    observation_space = gym.spaces.Box(-1, 1, (1,))
    action_space = gym.spaces.Box(-1, 1, (1,))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        drop = self.t == 3
        return np.zeros(1, np.float32), -1.0, drop, False, {"dropped": drop}


def test_drop_penalty_charges_the_cut_off_steps() -> None:
    from gymnasium.envs.registration import EnvSpec

    from training.wrappers import DropPenalty

    inner = _DropAtThree()
    inner.spec = EnvSpec("Fake-v0", max_episode_steps=10)
    env = DropPenalty(inner, gamma=1.0)
    env.reset(seed=0)
    rewards = [env.step(np.zeros(1))[1] for _ in range(3)]
    # dropping at step 3 of 10 earns what 10 failed steps earn
    assert rewards == [-1.0, -1.0, -8.0] and sum(rewards) == -10.0
    env.reset()
    assert env.step(np.zeros(1))[1] == -1.0
    # discounted: the drop step is worth the discounted sum of its 8 cut-off -1 rewards
    env = DropPenalty(inner, gamma=0.5)
    env.reset(seed=0)
    rewards = [env.step(np.zeros(1))[1] for _ in range(3)]
    assert rewards[2] == pytest.approx(-sum(0.5**k for k in range(8)))
    with pytest.raises(InvalidParameterError, match="gamma"):
        DropPenalty(inner, gamma=0.0)
