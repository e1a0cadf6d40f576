"""Push demonstrations: dataset round trip, demo/online sampling ratio, cloning, resume."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml
from rl_helpers import ENV_ID, cli, error_lines

import dmg_gym  # noqa: F401
from dmg_gym.envs.push.scripted import ScriptedPushPolicy
from dmg_gym.policies.run_config import RunConfig
from planners.errors import InvalidParameterError
from training.config import CONFIG_DIR
from training.demos import load_transitions
from training.evaluate import load_run
from training.plot_curve import read_monitors
from training.wrappers import drop_reward

DEMOS = "test/push-demos-v0"
#: Short episodes keep the tests fast; the dataset's env spec records the limit.
STEPS = 12
ENV_KWARGS = {"task": "mixed", "layout": "side", "reward_type": "sparse"}
SEED, EPISODES = 7, 2


@pytest.fixture(scope="module")
def minari_root(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    root = tmp_path_factory.mktemp("minari")
    mp = pytest.MonkeyPatch()
    mp.setenv("MINARI_DATASETS_PATH", str(root))
    yield root
    mp.undo()


@pytest.fixture(scope="module")
def demos(minari_root: Path) -> dict[str, Any]:
    """A two-episode scripted-push dataset made through the CLI; its JSON summary."""
    import contextlib
    import io

    from dmg_gym.cli import main

    buf = io.StringIO()
    extra = json.dumps({**ENV_KWARGS, "max_episode_steps": STEPS})
    with contextlib.redirect_stdout(buf):
        code = main(
            [
                *("collect-push-demos", "--dataset-id", DEMOS, "--episodes", str(EPISODES)),
                *("--seed", str(SEED), "--env-kwargs", extra, "--json"),
            ]
        )
    assert code == 0
    return json.loads(buf.getvalue())


def _recorded(
    env_kwargs: dict[str, Any],
) -> list[tuple[dict[str, Any], np.ndarray, float, dict[str, Any], bool]]:
    """The scripted push's transitions on the dataset's seeds and env kwargs, run again here."""
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in env_kwargs.items()}
    env = gym.make(ENV_ID, **kwargs)
    policy = ScriptedPushPolicy(env)
    out = []
    for i in range(EPISODES):
        obs, _ = env.reset(seed=SEED + i)
        while True:
            a = policy.action(obs)
            nxt, r, term, trunc, _ = env.step(a)
            out.append((obs, a, float(r), nxt, bool(term)))
            obs = nxt
            if term or trunc:
                break
    env.close()
    return out


def _buffer(obs_space: Any, act_space: Any, fraction: float = 0.5, size: int = 64) -> Any:
    from training.demo_buffer import DemoReplayBuffer

    return DemoReplayBuffer(
        size,
        obs_space,
        act_space,
        device="cpu",
        demos=DEMOS,
        demo_fraction=fraction,
        gamma=0.95,
        drop_penalty=True,
        max_episode_steps=STEPS,
    )


@pytest.mark.sim
def test_demo_dataset_round_trip_into_the_buffer(demos: dict[str, Any]) -> None:
    assert demos["episodes"] == EPISODES and demos["steps"] == EPISODES * STEPS
    # the config's kwargs (domain randomization) with the --env-kwargs on top
    assert demos["env_kwargs"]["max_episode_steps"] == STEPS
    assert demos["env_kwargs"]["friction_scale_range"] == [0.7, 1.3]
    rec = _recorded(demos["env_kwargs"])
    env = gym.make(ENV_ID, max_episode_steps=STEPS, **ENV_KWARGS)
    buf = _buffer(env.observation_space, env.action_space).demo
    env.close()
    assert buf.size() == len(rec)
    for j, (obs, a, r, nxt, done) in enumerate(rec):
        for k in obs:
            np.testing.assert_allclose(buf.observations[k][j, 0], obs[k], rtol=0, atol=1e-12)
            np.testing.assert_allclose(buf.next_observations[k][j, 0], nxt[k], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(buf.actions[j, 0], a)
        assert buf.rewards[j, 0] == r and bool(buf.dones[j, 0]) == done
    assert not buf.timeouts.any()


@pytest.mark.sim
def test_load_transitions_charges_drops_as_the_training_wrapper(demos: dict[str, Any]) -> None:
    import minari

    tr = load_transitions(DEMOS, 0.95, True, STEPS)
    plain = load_transitions(DEMOS, 0.95, False, STEPS)
    ep = next(minari.load_dataset(DEMOS).iterate_episodes())
    np.testing.assert_array_equal(plain.rewards[:STEPS], ep.rewards)
    dropped = np.concatenate(
        [np.asarray(e.infos["dropped"][1:]) for e in minari.load_dataset(DEMOS).iterate_episodes()]
    )
    assert np.array_equal(tr.rewards[~dropped], plain.rewards[~dropped])
    assert drop_reward(-1.0, 0, 0.95) == -1.0
    assert drop_reward(-1.0, 2, 0.95) == pytest.approx(-(1 + 0.95 + 0.95**2))


@pytest.mark.sim
@pytest.mark.parametrize("fraction", [0.5, 0.25])
def test_batches_take_the_demo_fraction(demos: dict[str, Any], fraction: float) -> None:
    import torch

    env = gym.make(ENV_ID, max_episode_steps=STEPS, **ENV_KWARGS)
    buf = _buffer(env.observation_space, env.action_space, fraction)
    all_demo = buf.sample(40)  # empty online buffer: every row is a demonstration
    assert len(all_demo.rewards) == 40 and (all_demo.rewards <= 0).all()
    obs, _ = env.reset(seed=0)
    batch = {k: v[None] for k, v in obs.items()}
    for _ in range(10):  # online rows are marked by reward +5
        buf.add(batch, batch, np.zeros((1, 7), np.float32), np.array([5.0]), np.array([0.0]), [{}])
    env.close()
    sample = buf.sample(256)
    online = int((sample.rewards == 5.0).sum())
    assert len(sample.rewards) == 256 and 256 - online == round(256 * fraction)
    assert torch.equal(sample.rewards[: 256 - online], sample.rewards[: 256 - online].clamp(max=0))


def _sac_on_demos() -> tuple[gym.Env, Any]:
    """A small seeded SAC whose replay buffer holds the demonstrations."""
    import torch
    from stable_baselines3 import SAC

    from training.demo_buffer import DemoReplayBuffer

    env = gym.make(ENV_ID, max_episode_steps=STEPS, **ENV_KWARGS)
    kw = {"demos": DEMOS, "gamma": 0.95, "drop_penalty": True, "max_episode_steps": STEPS}
    torch.manual_seed(0)
    model = SAC(
        "MultiInputPolicy",
        env,
        buffer_size=32,
        replay_buffer_class=DemoReplayBuffer,
        replay_buffer_kwargs=kw,
        policy_kwargs={"net_arch": [32, 32]},
        learning_rate=3e-3,
        seed=0,
        device="cpu",
    )
    return env, model


@pytest.mark.sim
def test_cloning_fits_the_actor_to_the_demonstrations(demos: dict[str, Any]) -> None:
    from training.demo_buffer import behaviour_clone

    env, model = _sac_on_demos()
    first = behaviour_clone(model, model.replay_buffer, 1, 24, -2.0)
    last = behaviour_clone(model, model.replay_buffer, 300, 24, -2.0)
    env.close()
    assert last < 0.25 * first


@pytest.mark.sim
def test_awac_actor_regresses_on_the_buffer_actions(demos: dict[str, Any]) -> None:
    import torch
    from stable_baselines3.common.logger import configure

    from training.demo_buffer import use_awac_actor

    env, model = _sac_on_demos()

    model.set_logger(configure(None, []))
    demo = model.replay_buffer.demo

    def demo_error() -> float:
        mean, _, _ = model.actor.get_action_dist_params(
            {k: torch.as_tensor(v[:, 0]) for k, v in demo.observations.items()}
        )
        return float(((torch.tanh(mean) - torch.as_tensor(demo.actions[:, 0])) ** 2).mean())

    use_awac_actor(model, 1.0, 24)
    use_awac_actor(model, 1.0, 24)  # installed once
    before = demo_error()
    model.train(gradient_steps=150, batch_size=24)  # online buffer empty: all demonstrations
    env.close()
    assert demo_error() < 0.5 * before
    with pytest.raises(InvalidParameterError):
        use_awac_actor(model, 0.0, 24)


def _tiny_demo_config(folder: Path) -> Path:
    table = yaml.safe_load((CONFIG_DIR / "sac_demos.yml").read_text())
    entry = table[ENV_ID]
    entry.update(
        demos=DEMOS,
        bc_steps=5,
        critic_warmup=5,
        eval_freq=0,
        learning_starts=30,
        batch_size=16,
        buffer_size=1000,
        checkpoint_freq=60,
        actor_freeze=120,
    )
    entry["env_kwargs"] = {**ENV_KWARGS, "max_episode_steps": STEPS}
    entry["policy_kwargs"]["net_arch"] = [32, 32]
    path = folder / "sac_demos_tiny.yml"
    path.write_text(yaml.safe_dump(table))
    return path


@pytest.mark.sim
def test_resume_continues_the_step_count_with_the_buffer(
    demos: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from stable_baselines3 import SAC

    out = tmp_path / "run"
    cfg = _tiny_demo_config(tmp_path)
    argv = ["train", "--config", str(cfg), "--timesteps", "120", "--out", str(out)]
    code, _, err = cli(capsys, *argv, "--no-progress")
    assert code == 0, err
    ckpt = out / "checkpoints" / "sac_120_steps.zip"
    saved = out / "checkpoints" / "sac_replay_buffer_120_steps.pkl"
    assert ckpt.is_file() and saved.is_file()
    assert not (out / "checkpoints" / "sac_replay_buffer_60_steps.pkl").exists()  # newest only
    import torch

    frozen = [
        SAC.load(out / "checkpoints" / f"sac_{n}_steps.zip", device="cpu").actor.state_dict()
        for n in (60, 120)
    ]
    assert all(torch.equal(frozen[0][k], frozen[1][k]) for k in frozen[0])  # actor_freeze
    assert load_run(ckpt)[1].trained_timesteps == 120  # the checkpoint's own steps
    probe = SAC.load(ckpt, device="cpu")
    probe.load_replay_buffer(saved)
    assert probe.num_timesteps == 120 and probe.replay_buffer.size() == 120
    assert probe.replay_buffer.demo.size() == EPISODES * STEPS
    code, _, err = cli(
        capsys,
        "train",
        "--resume",
        str(ckpt),
        "--timesteps",
        "180",
        "--out",
        str(out),
        "--no-progress",
    )
    assert code == 0, err
    model = SAC.load(out / "model.zip", device="cpu")
    model.load_replay_buffer(out / "replay_buffer.pkl")
    moved = model.actor.state_dict()
    assert not all(torch.equal(moved[k], frozen[1][k]) for k in moved)  # past the freeze
    assert model.num_timesteps == 180 and model.replay_buffer.size() == 180
    record = yaml.safe_load((out / "config.yml").read_text())
    assert record["trained_timesteps"] == 180 and record["demos"] == DEMOS
    log = json.loads((out / "train_log.json").read_text())
    assert [(s["start_steps"], s["end_steps"]) for s in log["segments"]] == [(0, 120), (120, 180)]
    first = (out / "monitor" / "0.monitor.csv").read_text().splitlines()
    resumed = (out / "monitor" / "resumed_120" / "0.monitor.csv").read_text().splitlines()
    assert (len(first) - 2, len(resumed) - 2) == (120 // STEPS, 60 // STEPS)
    episodes = read_monitors(out / "monitor")
    assert episodes[-1, 0] == 180  # both segments, in order


@pytest.mark.sim
def test_demo_cli_errors_exit_2_with_one_error_line(
    demos: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cases = [
        ["collect-push-demos", "--dataset-id", "bad id", "--episodes", "1"],
        ["collect-push-demos", "--dataset-id", "t/x-v0", "--env-kwargs", "[1]"],
        ["collect-push-demos", "--dataset-id", "t/x-v0", "--episodes", "0"],
        ["collect-push-demos", "--dataset-id", DEMOS, "--episodes", "1"],  # exists
        ["train", "--demos", "t/missing-v0", "--timesteps", "10", "--out", str(tmp_path / "a")],
        ["train", "--resume", str(tmp_path / "no.zip"), "--timesteps", "10", "--out", "x"],
    ]
    for argv in cases:
        code, _, err = cli(capsys, *argv)
        lines = error_lines(err)
        assert code == 2 and len(lines) == 1 and lines[0].startswith("error:"), (argv, err)
    assert not (tmp_path / "a").exists()


def test_run_config_refuses_demos_where_they_do_not_fit() -> None:
    base: dict[str, Any] = {"env_id": ENV_ID, "algo": "sac", "seed": 0, "timesteps": 10}
    bad = [
        {"bc_steps": 10},  # cloning without demos
        {"demos": "d/x-v0", "algo": "ppo"},
        {"demos": "d/x-v0", "residual_scale": 0.25},
        {"demos": "d/x-v0", "hyperparams": {"replay_buffer_class": "HerReplayBuffer"}},
        {"demos": "d/x-v0", "demo_fraction": 1.0},
        {"eval_episodes": 0},
        {"actor_update": "awac"},  # needs demos
        {"demos": "d/x-v0", "actor_update": "td3"},
        {"demos": "d/x-v0", "actor_update": "awac", "awac_temperature": 0.0},
    ]
    for extra in bad:
        with pytest.raises(InvalidParameterError):
            RunConfig(**{**base, **extra})
    RunConfig(**{**base, "demos": "d/x-v0", "bc_steps": 10, "critic_warmup": 10})
    RunConfig(**{**base, "demos": "d/x-v0", "actor_update": "awac", "actor_freeze": 5})
