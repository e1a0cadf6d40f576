"""YumiInHand-v0's grasp_assumed: queries at a predicted grasp, the simulation left untouched."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from planners.expert_grasp import vector_errors, vector_grasp

ENV_ID = "dmg_gym/YumiInHand-v0"


def grasp6(env: Any, vector: np.ndarray) -> np.ndarray:
    """(6,) contact + finger direction of an (8,) goal vector of the env."""
    g = vector_grasp(env.env_object.ctx, vector)
    return np.concatenate([g.contact_in_object, g.finger_direction_in_object])


@pytest.fixture(scope="module")
def box() -> Any:
    env = gym.make(ENV_ID, object="box", task="in-hand")
    yield env
    env.close()


def test_the_assumed_grasp_is_what_the_env_then_observes(box: Any) -> None:
    obs, _ = box.reset(seed=0)
    u = box.unwrapped
    pos, ang = vector_errors(obs["achieved_goal"], obs["desired_goal"])
    assert pos > 0.005 or ang > math.radians(10.0)  # the goal is elsewhere
    with u.grasp_assumed(grasp6(u, obs["desired_goal"])) as mapped:
        assert mapped
        seen = u._get_obs()["achieved_goal"]  # measured from the fingertip geoms
    pos, ang = vector_errors(seen, obs["desired_goal"])
    assert pos < 5e-4 and ang < math.radians(0.5)
    # the observed grasp assumed: the object hardly moves (it is held there already)
    x0 = np.array(u.data.xpos[u.object_body])
    with u.grasp_assumed(grasp6(u, obs["achieved_goal"])):
        assert np.linalg.norm(u.data.xpos[u.object_body] - x0) < 1e-3


def test_the_simulation_goes_on_as_if_nothing_was_asked() -> None:
    asked, twin = (gym.make(ENV_ID, object="box", task="in-hand") for _ in range(2))
    obs, _ = asked.reset(seed=2)
    twin.reset(seed=2)
    u = asked.unwrapped
    before = {k: np.array(getattr(u.data, k)) for k in ("qpos", "qvel", "xpos", "qacc_warmstart")}
    with u.grasp_assumed(grasp6(u, obs["desired_goal"])):
        assert not np.array_equal(u.data.qpos, before["qpos"])
        u.rotation_feasible(0.5)
    for k, v in before.items():
        assert np.array_equal(getattr(u.data, k), v), k
    action = {
        "type": 1,
        "translation_m": np.zeros(3),
        "rotation_rad": np.array([0.5]),
        "regrasp": np.zeros(16),
    }
    a, b = asked.step(action), twin.step(action)
    for key in ("observation", "achieved_goal"):
        assert np.array_equal(a[0][key], b[0][key])
    asked.close()
    twin.close()


@pytest.mark.parametrize(
    "bad",
    [np.full(6, np.nan), np.zeros(5), np.r_[1.0, 1.0, 1.0, 0.0, 0.0, 1.0]],
    ids=["nan", "short", "far-off-the-object"],
)
def test_a_grasp_off_the_dmg_is_not_assumed(box: Any, bad: np.ndarray) -> None:
    box.reset(seed=0)
    u = box.unwrapped
    q = np.array(u.data.qpos)
    with u.grasp_assumed(bad) as mapped:
        assert not mapped
        assert np.array_equal(u.data.qpos, q)
