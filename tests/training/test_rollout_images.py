"""``dmg-gym rollouts --obs-mode``: camera images in the Minari dataset, lossless, gzip."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from dmg_gym.cli import main
from planners.errors import InvalidParameterError
from training.rollout_episode import INFO_KEYS, EpisodeRecord
from training.rollout_store import IMAGE_GZIP_LEVEL, dataset_dir, write_dataset
from training.rollouts import RolloutConfig

ENV_ID = "dmg_gym/YumiInHand-v0"
#: The cheapest rollout: one in-hand episode on the box (solved in three primitives).
ARGS = ["rollouts", "--object", "box", "--task", "in-hand", "--episodes", "1", "--seed", "0"]
ARGS += ["--no-progress", "--json"]


@pytest.fixture
def datasets(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    return tmp_path


def _hdf5(dataset_id: str):  # type: ignore[no-untyped-def]
    import h5py

    return h5py.File(dataset_dir(dataset_id) / "data" / "main_data.hdf5", "r")


def test_obs_mode_is_validated_and_kept_in_the_config() -> None:
    with pytest.raises(InvalidParameterError, match=r"--obs-mode must be one of state, rgb"):
        RolloutConfig(obs_mode="depth")
    state = RolloutConfig()
    assert "obs_mode" not in state.to_dict() and "obs_mode" not in state.env_kwargs()
    rgb = RolloutConfig(obs_mode="rgb")
    assert rgb.to_dict()["obs_mode"] == rgb.env_kwargs()["obs_mode"] == "rgb"


def _synthetic(obs_mode: str, steps: int, seed: int) -> EpisodeRecord:
    """An episode of random values in the env's spaces (noise: JPEG would not keep it)."""
    env = gym.make(ENV_ID, object="box", task="in-hand", obs_mode=obs_mode)
    env.observation_space.seed(seed)
    env.action_space.seed(seed)
    obs = [env.observation_space.sample() for _ in range(steps + 1)]
    acts = [env.action_space.sample() for _ in range(steps)]
    env.close()
    return EpisodeRecord(
        index=0,
        seed=seed,
        observations={k: np.stack([o[k] for o in obs]) for k in obs[0]},
        actions={k: np.stack([np.asarray(a[k]) for a in acts]) for k in acts[0]},
        rewards=np.full(steps, -1.0),
        terminations=np.zeros(steps, bool),
        truncations=np.array([False] * (steps - 1) + [True]),
        infos={k: np.zeros(steps + 1) for k in INFO_KEYS},
    )


@pytest.mark.sim
def test_store_round_trip_of_rgbd_images_is_exact_and_gzip(datasets: Path) -> None:
    import minari

    recs = [_synthetic("rgbd", 2, 0), _synthetic("rgbd", 3, 1)]
    kwargs = {"object": "box", "task": "in-hand", "obs_mode": "rgbd"}
    write_dataset("rt/synthetic-v0", ENV_ID, recs, False, env_kwargs=kwargs)
    ds = minari.load_dataset("rt/synthetic-v0")
    assert ds.spec.env_spec.kwargs == kwargs
    eps = list(ds.iterate_episodes())
    for rec, ep in zip(recs, eps, strict=True):
        assert set(ep.observations) == set(rec.observations)
        for key, value in rec.observations.items():
            got = ep.observations[key]
            assert got.dtype == value.dtype and np.array_equal(got, value), key
        for key, value in rec.actions.items():
            assert np.array_equal(ep.actions[key], value), key
    with _hdf5("rt/synthetic-v0") as fh:
        for key in ("scene_rgb", "wrist_rgb", "scene_depth", "wrist_depth"):
            stored = fh[f"episode_1/observations/{key}"]
            assert stored.compression == "gzip" and stored.compression_opts == IMAGE_GZIP_LEVEL
        assert fh["episode_1/observations/observation"].compression is None  # as before


@pytest.mark.sim
def test_cli_rgb_rollout_stores_the_images_the_env_renders(datasets: Path) -> None:
    import minari

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main([*ARGS, "--obs-mode", "rgb", "--dataset-id", "rt/box-rgb-v0"])
    assert code == 0
    assert json.loads(buf.getvalue())["config"]["obs_mode"] == "rgb"
    ds = minari.load_dataset("rt/box-rgb-v0")
    kwargs = ds.spec.env_spec.kwargs
    assert kwargs == {"object": "box", "task": "in-hand", "obs_mode": "rgb"}
    (ep,) = list(ds.iterate_episodes())
    t = len(ep.rewards)
    assert set(ep.observations) == {
        "observation",
        "achieved_goal",
        "desired_goal",
        "scene_rgb",
        "wrist_rgb",
    }
    for key in ("scene_rgb", "wrist_rgb"):
        assert ep.observations[key].shape == (t + 1, 128, 128, 3)
        assert ep.observations[key].dtype == np.uint8
    # replaying the recorded actions renders the very images the dataset holds
    env = gym.make(ENV_ID, **kwargs)
    obs, _ = env.reset(seed=0)
    for step in range(t + 1):
        for key in ("scene_rgb", "wrist_rgb"):
            assert np.array_equal(obs[key], ep.observations[key][step]), (step, key)
        np.testing.assert_allclose(obs["observation"], ep.observations["observation"][step])
        if step < t:
            obs, *_ = env.step({k: ep.actions[k][step] for k in ep.actions})
    env.close()
    with _hdf5("rt/box-rgb-v0") as fh:
        assert fh["episode_0/observations/scene_rgb"].compression == "gzip"
