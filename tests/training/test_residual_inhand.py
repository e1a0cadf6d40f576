"""Residual RL on the scripted push, YumiPush's side layout and learned pushes in YumiInHand-v0."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from rl_helpers import ENV_ID, cli, error_lines, evaluate_json, tiny_config

import dmg_gym  # noqa: F401  (registers the ids)
from dmg_gym.envs.push.scripted import ScriptedPushPolicy
from dmg_gym.sim.held_scene import hold_tcp_pose
from planners.errors import InvalidParameterError
from training.config import CONFIG_DIR, RunConfig, resolve
from training.learned_push import LearnedPushPrimitive
from training.residual import BASE_KEY, ResidualPush, combine
from training.rollouts import RolloutConfig
from training.train import train

INHAND = "dmg_gym/YumiInHand-v0"
DOWN = np.array([0.0, 0.0, -1.0])


def residual_config(folder: Path, **changes: object) -> Path:
    """``sac_residual.yml`` with a small buffer and the given changes, written in ``folder``."""
    table = yaml.safe_load((CONFIG_DIR / "sac_residual.yml").read_text())
    table[ENV_ID].update({"buffer_size": 5000, "batch_size": 32, "checkpoint_freq": 200})
    table[ENV_ID].update(changes)
    path = folder / "residual_tiny.yml"
    path.write_text(yaml.safe_dump(table))
    return path


@pytest.fixture(scope="module")
def untrained_residual(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A residual model that took no gradient step (timesteps < learning_starts)."""
    base = tmp_path_factory.mktemp("res0")
    cfg = resolve("sac", ENV_ID, 120, 0, path=residual_config(base, learning_starts=500))
    return train(cfg, base / "run", progress_bar=False)


@pytest.fixture(scope="module")
def translation_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny SAC + HER model of the flat translation task (the shipped model's setup)."""
    base = tmp_path_factory.mktemp("flat")
    cfg = resolve("sac", ENV_ID, 120, 0, path=tiny_config("sac", base))
    return train(cfg, base / "run", progress_bar=False)


# ---------------------------------------------------------------- YumiPush side layout
@pytest.mark.sim
def test_side_layout_holds_the_object_as_yumi_inhand() -> None:
    env = gym.make(ENV_ID, layout="side", task="mixed")
    u = env.unwrapped
    flips = set()
    for seed in range(6):
        env.reset(seed=seed)
        d = u.data
        pos = d.site_xpos[u.tcp_site[u.holding_side]]
        mat = d.site_xmat[u.tcp_site[u.holding_side]].reshape(3, 3)
        want_pos, want_mat = hold_tcp_pose(u.holding_side, u.flipped)
        assert np.linalg.norm(pos - want_pos) < 0.005
        assert np.abs(mat - want_mat).max() < 0.05
        # gravity lies in the grasp plane (holder y-z), unlike the flat layout
        assert abs(float((mat.T @ DOWN)[0])) < 0.05
        # the pusher comes from above or from its own side, never from below
        push_z = d.site_xmat[u.tcp_site[u.pushing_side]].reshape(3, 3)[:, 2]
        assert push_z[2] < 0.25
        task = u.task_sample
        if task.kind == 0:  # a translation moves the object down or level (-t . down >= 0)
            assert float(-task.desired_goal[:3] @ (mat.T @ DOWN)) >= -1e-6
        flips.add(u.flipped)
    assert flips == {False, True}
    env.close()


@pytest.mark.sim
def test_flat_layout_is_the_default_and_unknown_layouts_are_refused() -> None:
    a, b = gym.make(ENV_ID), gym.make(ENV_ID, layout="flat")
    oa, _ = a.reset(seed=2)
    ob, _ = b.reset(seed=2)
    assert all(np.array_equal(oa[k], ob[k]) for k in oa)
    mat = a.unwrapped.data.site_xmat[a.unwrapped.tcp_site["right"]].reshape(3, 3)
    assert mat[:, 0] @ DOWN > 0.99  # closing axis down: gravity along the grasp axis
    with pytest.raises(InvalidParameterError, match="layout must be one of"):
        gym.make(ENV_ID, layout="upside-down")


# ---------------------------------------------------------------- residual wrapper
def test_combine_adds_the_scaled_clipped_residual_and_clips() -> None:
    base = np.array([0.9, -0.5, 0.0, 0.0, 0.0, 0.0, -1.0])
    res = np.array([1.0, 3.0, -1.0, 0.0, 0.0, 0.0, 2.0])
    out = combine(base, res, 0.25)
    assert out.dtype == np.float32
    assert np.allclose(out, [1.0, -0.25, -0.25, 0, 0, 0, -0.75])


@pytest.mark.sim
def test_zero_residual_is_exactly_the_scripted_push() -> None:
    wrapped = ResidualPush(gym.make(ENV_ID, layout="side", task="mixed"), 0.25)
    plain = gym.make(ENV_ID, layout="side", task="mixed")
    scripted = ScriptedPushPolicy(plain)
    ow, _ = wrapped.reset(seed=7)
    op, _ = plain.reset(seed=7)
    for _ in range(30):
        a = scripted.action(op)
        assert np.array_equal(ow[BASE_KEY], a)
        ow, rw, *_, iw = wrapped.step(np.zeros(7))
        op, rp, *_ = plain.step(a)
        assert np.array_equal(iw["applied_action"], a) and rw == rp
        assert all(np.array_equal(ow[k], op[k]) for k in op)
    # a residual changes what is applied, by scale x residual
    ow, *_, iw = wrapped.step(np.full(7, 0.4))
    assert np.allclose(iw["applied_action"], np.clip(scripted.action(op) + 0.1, -1, 1), atol=1e-6)


def test_residual_run_config_validation() -> None:
    base = RunConfig(ENV_ID, "sac", 0, 10).to_dict()
    with pytest.raises(InvalidParameterError, match="residual_scale must be in"):
        RunConfig.from_dict({**base, "residual_scale": 3.0})
    with pytest.raises(InvalidParameterError, match="HerReplayBuffer do not mix"):
        RunConfig.from_dict(
            {
                **base,
                "residual_scale": 0.3,
                "hyperparams": {"replay_buffer_class": "HerReplayBuffer"},
            }
        )
    with pytest.raises(InvalidParameterError, match="actor_burn_in needs a residual"):
        RunConfig.from_dict({**base, "actor_burn_in": 100})
    cfg = resolve("sac", ENV_ID, 1000, 0, path=CONFIG_DIR / "sac_residual.yml")
    assert cfg.residual_scale > 0 and cfg.env_kwargs["layout"] == "side"
    assert "residual_scale" not in cfg.hyperparams and "actor_burn_in" not in cfg.hyperparams


# ---------------------------------------------------------------- dmg-gym train / evaluate-push
@pytest.mark.sim
def test_untrained_residual_evaluates_as_the_scripted_push(
    untrained_residual: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rep = evaluate_json(capsys, untrained_residual, "--episodes", "3", "--seed", "40")
    assert rep["residual_scale"] == 0.25 and rep["env_kwargs"]["layout"] == "side"
    assert rep["learned"] == rep["scripted"]


@pytest.mark.sim
def test_residual_smoke_train_burn_in_and_evaluate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """CI smoke: residual SAC trains (gradient steps run) and evaluates, end to end."""
    reports = {}
    for burn_in in (0, 1000):
        yml = residual_config(tmp_path, learning_starts=150, actor_burn_in=burn_in)
        out = tmp_path / f"run{burn_in}"
        argv = ["train", "--algo", "sac", "--timesteps", "300", "--seed", "1"]
        code, _, err = cli(capsys, *argv, "--out", str(out), "--config", str(yml), "--no-progress")
        assert code == 0, err
        cfg = yaml.safe_load((out / "config.yml").read_text())
        assert cfg["residual_scale"] == 0.25 and cfg["actor_burn_in"] == burn_in
        args = ("--episodes", "2", "--seed", "11")
        reports[burn_in] = evaluate_json(capsys, out / "model.zip", *args)
    # held at zero through training: still the scripted push; released: it moved away
    assert reports[1000]["learned"] == reports[1000]["scripted"]
    learned, scripted = reports[0]["learned"], reports[0]["scripted"]
    assert learned["mean_final_error_mm"] != scripted["mean_final_error_mm"]


# ---------------------------------------------------------------- YumiInHand-v0 push_policy
def _translation_step(t: np.ndarray) -> dict[str, np.ndarray | int]:
    return {"type": 0, "translation_m": t, "rotation_rad": np.zeros(1), "regrasp": np.zeros(12)}


@pytest.mark.sim
def test_inhand_push_policy_runs_a_translation_end_to_end(untrained_residual: Path) -> None:
    env = gym.make(INHAND, object="box", push_policy=str(untrained_residual))
    u = env.unwrapped
    assert isinstance(u.executor.push, LearnedPushPrimitive)
    obs, _ = env.reset(seed=0)
    cands = [np.array([0.0, s * 0.01, 0.0]) for s in (-1.0, 1.0)]
    cands += [np.array([0.0, s * 0.008, 0.008]) for s in (-1.0, 1.0)]
    feasible = [t for t in cands if u.translation_feasible(t)]
    assert feasible, "no candidate translation is executable from seed 0"
    t = feasible[0]
    before = obs["achieved_goal"][:3].copy()
    obs, _, term, trunc, info = env.step(_translation_step(t))
    assert info["held"] and info["primitive_ok"] and not (term or trunc)
    moved = obs["achieved_goal"][:3] - before  # object frame
    x, y = obs["observation"][3:6], obs["observation"][6:9]  # object axes in the TCP frame
    t_in_object = np.column_stack([x, y, np.cross(x, y)]).T @ t
    # the push stops at its first step within its tolerance; the grip then tightens and
    # the object settles (1 mm allowed for that)
    tol = u.executor.push.settings.pos_tol_m
    assert np.linalg.norm(moved - t_in_object) < tol + 0.001
    env.close()


@pytest.mark.sim
def test_without_push_policy_the_scripted_push_runs(translation_model: Path) -> None:
    env = gym.make(INHAND, object="box")
    assert env.unwrapped.executor.push is None
    env.close()
    prim = LearnedPushPrimitive(translation_model)
    assert prim.settings.learned("translation") and not prim.settings.learned("rotation")
    env = gym.make(INHAND, object="box")
    env.reset(seed=0)
    u = env.unwrapped
    # a rotation with a translation-only model runs the YumiPush scripted push, and says so
    out = prim.rotate(u, u.ctl, u.first, -0.3, retreat=True)
    assert out.policy == "scripted" and out.steps >= 1
    env.close()


@pytest.mark.sim
def test_bad_push_policy_paths_are_clear_domain_errors(tmp_path: Path) -> None:
    with pytest.raises(InvalidParameterError, match="does not exist"):
        gym.make(INHAND, object="box", push_policy=str(tmp_path / "nope.zip"))
    junk = tmp_path / "junk.zip"
    junk.write_text("not a zip")
    with pytest.raises(InvalidParameterError, match="not a stable-baselines3 model"):
        gym.make(INHAND, object="box", push_policy=str(junk))


@pytest.mark.sim
def test_rollouts_push_policy_option(
    untrained_residual: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = RolloutConfig(object="box", task="in-hand", push_policy=str(untrained_residual))
    assert cfg.env_kwargs()["push_policy"] == str(untrained_residual)
    assert "push_policy" not in RolloutConfig().to_dict()
    argv = ["rollouts", "--object", "stairs", "--task", "in-hand", "--episodes", "1"]
    code, out, err = cli(capsys, *argv, "--push-policy", str(tmp_path / "none.zip"))
    lines = error_lines(err)
    assert code == 2 and out == "" and len(lines) == 1 and "--push-policy" in lines[0]
    assert lines[0].startswith("error:") and "does not exist" in lines[0]
    assert json.dumps(cfg.to_dict())  # JSON-safe (stored with the scratch episodes)
