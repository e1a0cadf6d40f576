"""YumiInHand-v0's grasp_assumed: queries at a predicted grasp, the simulation left untouched."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from planners.planning.goal_grasp import vector_errors, vector_grasp

pytestmark = pytest.mark.sim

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


def test_assumed_grasps_nest_and_each_level_is_restored(box: Any) -> None:
    obs, _ = box.reset(seed=0)
    u = box.unwrapped
    q0, x0 = np.array(u.data.qpos), np.array(u.data.xpos[u.object_body])
    with u.grasp_assumed(grasp6(u, obs["desired_goal"])) as outer:
        assert outer
        x1 = np.array(u.data.xpos[u.object_body])
        assert np.linalg.norm(x1 - x0) > 1e-3
        with u.grasp_assumed(grasp6(u, obs["achieved_goal"])) as inner:
            assert inner and np.linalg.norm(u.data.xpos[u.object_body] - x0) < 1e-3
        assert np.array_equal(u.data.xpos[u.object_body], x1)  # the outer level again
    assert np.array_equal(u.data.qpos, q0)


def test_an_assumed_flip_turns_the_holders_wrist_half_a_turn(box: Any) -> None:
    obs, _ = box.reset(seed=0)
    u = box.unwrapped
    flipped = u.executor.flipped
    p0, r0 = (np.array(x) for x in u.executor.ctl.tracker.tcp_pose(u.first))
    q0 = np.array(u.data.qpos)
    with u.grasp_assumed(grasp6(u, obs["achieved_goal"]), not flipped) as mapped:
        assert mapped and u.executor.flipped is (not flipped)
        p1, r1 = u.executor.ctl.tracker.tcp_pose(u.first)
        assert np.linalg.norm(p1 - p0) < 1e-3
        turn = r0.T @ r1  # half a turn about the approach axis z
        assert turn[2, 2] > 0.999 and turn[0, 0] < -0.999
        seen = u._get_obs()["achieved_goal"]  # still held at the grasp assumed
        pos, ang = vector_errors(seen, obs["achieved_goal"])
        assert pos < 1e-3 and ang < math.radians(1.0)
    assert u.executor.flipped is flipped
    assert np.array_equal(u.data.qpos, q0)


def test_the_flip_state_a_turn_leaves_is_predicted() -> None:
    env = gym.make(ENV_ID, object="box", task="in-hand")
    u = env.unwrapped
    flips = set()
    for gamma in (0.4, -0.4):
        env.reset(seed=0)
        if not u.rotation_feasible(gamma):
            continue
        predicted = u.executor.flip_after(1, np.array([gamma]))
        flips.add(predicted)
        action = {
            "type": 1,
            "translation_m": np.zeros(3),
            "rotation_rad": np.array([gamma]),
            "regrasp": np.zeros(16),
        }
        info = env.step(action)[-1]
        assert info["primitive_ok"]
        assert u.executor.flipped is predicted, gamma
    assert flips == {False, True}  # one way round turns the wrist, the other does not
    env.close()


@pytest.mark.parametrize(
    ("kind", "value"),
    [
        (1, np.array([np.nan])),
        (1, np.zeros(0)),
        (1, np.array([1e-5])),  # below the turn the env executes
        (0, np.array([np.nan, 0.0, 0.01])),
        (0, np.zeros(2)),
        (0, np.zeros(3)),  # no slide
        (2, np.zeros(16)),  # a regrasp: no push
    ],
    ids=["nan-turn", "empty", "tiny-turn", "nan-slide", "short-slide", "zero-slide", "regrasp"],
)
def test_the_flip_after_an_action_with_no_push_is_the_current_one(
    box: Any, kind: int, value: np.ndarray
) -> None:
    box.reset(seed=0)
    x = box.unwrapped.executor
    for flipped in (False, True):
        x.flipped = flipped
        assert x.flip_after(kind, value) is flipped
    x.flipped = False
