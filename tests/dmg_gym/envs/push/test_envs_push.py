"""YumiPush-v0: Gymnasium API, determinism, vector envs, action validation, divergence, goals."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from envs_helpers import checked, digest, flat, has_display, rollout, rollout_digest_in_subprocess

from dmg_gym.envs.push.scripted import ScriptedPushPolicy
from planners.errors import InvalidParameterError

ENV_ID = "dmg_gym/YumiPush-v0"
ROOT = Path(__file__).resolve().parents[4]


@pytest.fixture(scope="module")
def env() -> gym.Env:
    e = gym.make(ENV_ID)
    yield e
    e.close()


def test_registered_with_time_limit_and_lazy_mujoco() -> None:
    code = f"import sys, dmg_gym, gymnasium as gym; s = gym.spec('{ENV_ID}'); "
    code += "print(s.max_episode_steps, 'mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.split() == ["100", "False"], out.stderr


@pytest.mark.parametrize("task", ["translation", "rotation"])
@pytest.mark.sim
def test_check_env_passes_without_other_warnings(task: str) -> None:
    e = gym.make(ENV_ID, task=task)
    assert checked(e.unwrapped) == []
    e.close()


@pytest.mark.sim
def test_spaces_and_metadata(env: gym.Env) -> None:
    u = env.unwrapped
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (7,), np.float32)
    assert set(env.observation_space.spaces) == {"observation", "achieved_goal", "desired_goal"}
    assert env.observation_space["observation"].shape == (30,)
    assert env.observation_space["desired_goal"].shape == (4,)
    assert u.metadata["render_modes"] == ["human", "rgb_array", "depth_array"]
    assert u.metadata["render_fps"] == round(1.0 / u.dt)
    assert u.frame_skip == 10 and u.model is not None and u.data is not None
    # flat layout: 4 ms x 10 = the 40 ms step of YumiInHand-v0's 2 ms x 20
    assert u.model.opt.timestep == pytest.approx(0.004) and u.dt == pytest.approx(0.04)


@pytest.mark.sim
def test_side_layout_keeps_the_inhand_physics_and_timestep_kwarg_overrides() -> None:
    side = gym.make(ENV_ID, layout="side").unwrapped
    assert (side.model.opt.timestep, side.frame_skip) == (pytest.approx(0.002), 20)
    assert side.settle_steps == 100 and side.metadata["render_fps"] == 25
    e = gym.make(ENV_ID, timestep_s=0.002)
    assert e.unwrapped.frame_skip == 20 and e.unwrapped.dt == pytest.approx(0.04)
    e.close()
    for bad in (0.0, -0.001, 0.02, 1e9, float("nan")):
        with pytest.raises(InvalidParameterError, match="timestep_s"):
            gym.make(ENV_ID, timestep_s=bad)
    with pytest.raises(InvalidParameterError, match="frame_skip"):
        gym.make(ENV_ID, frame_skip=0)


@pytest.mark.parametrize("mode", ["rgb_array", "depth_array"])
@pytest.mark.sim
def test_offscreen_render_from_grasp_camera(mode: str) -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    e = gym.make(ENV_ID, render_mode=mode, width=96, height=64)
    e.reset(seed=0)
    frame = e.render()
    assert frame.shape[:2] == (64, 96) and np.isfinite(frame).all() and frame.std() > 0
    assert e.unwrapped.camera_name == "grasp"
    e.close()


@pytest.mark.parametrize("env_id", [ENV_ID, "dmg_gym/YumiInHand-v0"])
def test_human_render_without_display_raises_a_clear_error(
    env_id: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dmg_gym.envs.common.base import NoDisplayError
    from planners.errors import DmgError

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(NoDisplayError, match=r"DISPLAY.*rgb_array.*MUJOCO_GL=egl") as err:
        gym.make(env_id, render_mode="human")
    assert isinstance(err.value, DmgError)
    assert isinstance(err.value, gym.error.DependencyNotInstalled)


@pytest.mark.skipif(not has_display(), reason="human rendering needs a display")
def test_human_render() -> None:
    e = gym.make(ENV_ID, render_mode="human")
    e.reset(seed=0)
    e.step(np.zeros(7))
    e.close()


@pytest.mark.sim
def test_same_seed_same_rollout_in_process() -> None:
    a = rollout(ENV_ID, seed=3, steps=50)
    b = rollout(ENV_ID, seed=3, steps=50)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, rollout(ENV_ID, seed=4, steps=50))


@pytest.mark.sim
def test_same_seed_same_rollout_across_processes() -> None:
    other = rollout_digest_in_subprocess(ENV_ID, seed=5, steps=50)
    assert other == digest(rollout(ENV_ID, seed=5, steps=50))


@pytest.mark.parametrize("mode", ["sync", "async"])
@pytest.mark.sim
def test_make_vec(mode: str) -> None:
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode)
    obs, _ = venv.reset(seed=1)
    assert obs["observation"].shape == (2, 30)
    assert not np.array_equal(obs["desired_goal"][0], obs["desired_goal"][1])
    for _ in range(3):
        obs, rew, _term, _trunc, info = venv.step(venv.action_space.sample())
    assert rew.shape == (2,) and np.isfinite(obs["observation"]).all()
    assert info["is_success"].shape == (2,)
    venv.close()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.sim
def test_non_finite_action_raises_before_touching_sim(env: gym.Env, bad: float) -> None:
    env.reset(seed=0)
    data = env.unwrapped.data
    t0, q0 = data.time, data.qpos.copy()
    action = np.zeros(7)
    action[2] = bad
    with pytest.raises(ValueError, match="NaN or infinite"):
        env.step(action)
    assert data.time == t0 and np.array_equal(data.qpos, q0)


@pytest.mark.sim
def test_out_of_range_action_is_clipped() -> None:
    steps = []
    for scale in (1.0, 7.5):
        e = gym.make(ENV_ID)
        e.reset(seed=2)
        a = np.array([0.3, -1.0, 1.0, 0.2, -1.0, 1.0, 1.0]) * np.array(
            [1, scale, scale, 1, scale, scale, scale]
        )
        obs, *_ = e.step(a)
        steps.append(flat(obs))
        assert np.array_equal(obs["observation"][23:30], np.clip(a, -1, 1))
        e.close()
    assert np.array_equal(steps[0], steps[1])


@pytest.mark.sim
def test_forced_divergence_truncates_with_finite_obs(env: gym.Env) -> None:
    env.reset(seed=0)
    env.unwrapped.data.qvel[:] = 1e9
    obs, reward, term, trunc, info = env.step(np.zeros(7))
    assert trunc and not term and info["sim_unstable"]
    assert np.isfinite(flat(obs)).all() and np.isfinite(reward)
    obs, _ = env.reset(seed=0)
    _, _, _, trunc, info = env.step(np.zeros(7))
    assert not trunc and not info["sim_unstable"]


@pytest.mark.sim
def test_returned_observations_are_the_callers_own(env: gym.Env) -> None:
    """Writing into a returned observation changes neither the env nor what it returns later.

    On divergence the env returns the last stable step's observation: it must be the values
    that step returned, whatever the caller did to those arrays since.
    """
    env.reset(seed=0)
    obs, *_ = env.step(np.zeros(7))
    kept = {k: v.copy() for k, v in obs.items()}
    for v in obs.values():
        v[:] = 123.0
    env.unwrapped.data.qvel[:] = 1e9
    stale, _, _, trunc, info = env.step(np.zeros(7))
    assert trunc and info["sim_unstable"]
    for key, value in kept.items():
        assert np.array_equal(stale[key], value), key
    stale["observation"][:] = -1.0
    again, *_ = env.step(np.zeros(7))
    assert np.array_equal(again["observation"], kept["observation"])


@pytest.mark.sim
def test_compute_reward_vectorized_matches_per_sample(env: gym.Env) -> None:
    rng = np.random.default_rng(0)
    ach = rng.normal(0, 0.01, (64, 4))
    des = rng.normal(0, 0.01, (64, 4))
    ach[:8] = des[:8] + 1e-4  # some successes
    for reward_type in ("dense", "sparse"):
        u = gym.make(ENV_ID, reward_type=reward_type).unwrapped
        batch = u.compute_reward(ach, des, {})
        single = [u.compute_reward(a, d, {}) for a, d in zip(ach, des, strict=True)]
        assert batch.shape == (64,) and np.allclose(batch, single)
        if reward_type == "sparse":
            assert set(np.unique(batch)) == {-1.0, 0.0} and (batch[:8] == 0).all()
        else:
            expected = -(
                np.linalg.norm(ach[:, :3] - des[:, :3], axis=1)
                + 0.05 * np.abs(ach[:, 3] - des[:, 3])
            )
            assert np.allclose(batch, expected)


@pytest.mark.sim
def test_reward_and_success_match_info(env: gym.Env) -> None:
    obs, _ = env.reset(seed=6)
    obs, reward, _, _, info = env.step(env.action_space.sample())
    assert reward == pytest.approx(
        env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
    )
    assert reward == pytest.approx(info["reward_distance"])
    for key in ("contact_slip_m", "grasp_contact_in_object", "sim_unstable", "is_success"):
        assert key in info


@pytest.mark.sim
def test_domain_randomization_is_seeded_and_off_by_default() -> None:
    plain = gym.make(ENV_ID).unwrapped
    plain.reset(seed=0)
    kw = {
        "friction_scale_range": (0.7, 1.3),
        "mass_range_kg": (0.05, 0.2),
        "camera_pos_noise_m": 0.002,
    }
    masses = []
    for seed in (0, 0, 1):
        e = gym.make(ENV_ID, **kw).unwrapped
        e.reset(seed=seed)
        masses.append(float(e.model.body_mass[e.object_body]))
    assert masses[0] == masses[1] != masses[2]
    assert 0.05 <= masses[0] <= 0.2
    assert float(plain.model.body_mass[plain.object_body]) == pytest.approx(0.1)


@pytest.mark.sim
def test_sampled_mass_updates_the_derived_constants() -> None:
    """A sampled mass reaches mj_setConst's constants (stale ones made 11 of 30 randomized
    scripted pushes diverge: dof_invweight0 scales the contacts' impedance)."""
    plain = gym.make(ENV_ID).unwrapped
    dof = int(plain.model.body_dofadr[plain.object_body])
    nominal = float(plain.model.dof_invweight0[dof]) * 0.1  # invweight x mass, 0.1 kg
    e = gym.make(ENV_ID, mass_range_kg=(0.15, 0.2)).unwrapped
    m, b = e.model, e.object_body
    for seed in (0, 1):
        e.reset(seed=seed)
        mass = float(m.body_mass[b])
        assert 0.15 <= mass <= 0.2
        # a free body's translational inverse weight scales as 1 / mass
        assert float(m.dof_invweight0[dof]) * mass == pytest.approx(nominal, rel=1e-6)
        assert float(m.body_subtreemass[0]) == pytest.approx(float(m.body_mass.sum()))
    e.randomization = plain.randomization  # back to nominal: constants restored too
    e.reset(seed=2)
    assert float(m.dof_invweight0[dof]) * 0.1 == pytest.approx(nominal, rel=1e-6)


@pytest.mark.sim
def test_scripted_push_policy_solves_most_nominal_goals() -> None:
    for task in ("translation", "rotation"):
        e = gym.make(ENV_ID, task=task)
        policy = ScriptedPushPolicy(e)
        wins = 0
        for seed in range(6):
            obs, _ = e.reset(seed=seed)
            done = False
            while not done:
                action, _ = policy.predict(obs)
                obs, _, term, trunc, info = e.step(action)
                done = term or trunc
            wins += bool(info["is_success"])
        assert wins >= 4, (task, wins)
        e.close()


@pytest.mark.sim
def test_random_actions_many_steps_no_nan() -> None:
    e = gym.make(ENV_ID)
    e.action_space.seed(0)
    obs, _ = e.reset(seed=0)
    for _ in range(10_000):
        obs, reward, term, trunc, _info = e.step(e.action_space.sample())
        assert np.isfinite(reward)
        if term or trunc:
            assert np.isfinite(flat(obs)).all()
            obs, _ = e.reset()
    assert np.isfinite(flat(obs)).all()


@pytest.mark.sim
def test_reset_without_a_feasible_task_is_a_clear_error(monkeypatch) -> None:
    from dmg_gym.envs.push import env as push_env
    from planners.errors import TaskSamplingError

    e = gym.make(ENV_ID)
    monkeypatch.setattr(push_env, "sample_task", lambda *args, **kwargs: None)
    with pytest.raises(TaskSamplingError, match="widen the task ranges"):
        e.reset(seed=0)
    e.close()
