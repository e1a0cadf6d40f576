"""Where the expert's regrasp lands when the goal itself cannot be regrasped (stairs)."""

from __future__ import annotations

import math
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401  (registers the envs)
from planners.expert.feasible import candidate_grasp6
from planners.expert.landing import inhand_start_check
from planners.expert.policy import DmgExpertPolicy
from planners.expert.steps import REGRASP
from planners.planning.goal_grasp import map_vector

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def env() -> gym.Env:
    e = gym.make("dmg_gym/YumiInHand-v0", object="stairs", task="regrasp", drags=False)
    yield e
    e.close()


@pytest.fixture(scope="module")
def expert(env: gym.Env) -> DmgExpertPolicy:
    return DmgExpertPolicy(env)


def _turn_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.acos(float(np.clip(np.dot(a[3:6], b[3:6]), -1.0, 1.0))))


def _check(
    env: gym.Env, expert: DmgExpertPolicy, desired: np.ndarray
) -> Callable[[np.ndarray], bool]:
    goal = map_vector(expert.ctx, desired, spread_bins=0)
    return inhand_start_check(env.unwrapped, expert.ctx, goal, expert.angles, expert.cost)


@pytest.mark.parametrize(
    ("seed", "old_landing"),
    [
        # where the nearest contact alone would land: the next turn there is refused
        (24, [0.0046, 0.05, 0.0163, 0.0, 0.0, -1.0]),  # 129 deg off the goal
        (47, [0.03, 0.0236, 0.0361, 0.0, 0.6428, 0.766]),  # 10 mm and 55 deg off
    ],
)
def test_a_landing_whose_next_primitive_is_refused_fails_the_check(
    env: gym.Env, expert: DmgExpertPolicy, seed: int, old_landing: list[float]
) -> None:
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    before = u.data.qpos.copy()
    check = _check(env, expert, obs["desired_goal"])
    assert not check(np.array(old_landing))
    # the goal's own state needs no step; a grasp off the surface fails
    assert check(candidate_grasp6(u, u.goal_index))
    assert not check(np.array([1.0, 1.0, 1.0, 0.0, 0.0, 1.0]))
    # bad input is no landing, not an exception
    assert not check(np.full(6, np.nan))
    assert not check(np.zeros(3))
    assert not check(np.full(6, 1e9))
    np.testing.assert_array_equal(u.data.qpos, before)  # queries only, no simulation


def test_the_expert_lands_where_it_can_turn_on_to_the_goal(
    env: gym.Env, expert: DmgExpertPolicy
) -> None:
    """Stairs regrasp 24: no gripper comes in to the goal; the regrasp lands near it.

    The nearest contact at another node lies 129 deg off the goal, where no turn is
    executable (landing there, the episode gives up); the landing is a grasp on the goal's
    node whose in-hand plan (one turn) the env accepts.
    """
    obs, _ = env.reset(seed=24)
    expert.reset()
    u = env.unwrapped
    goal6 = candidate_grasp6(u, u.goal_index)
    assert not u.grasp_approachable(goal6)
    action, _ = expert.predict(obs)
    step = expert.episodes[0].last
    assert step is not None and step.kind == REGRASP
    first = np.asarray(action["regrasp"][6:12])
    assert np.linalg.norm(first[:3] - goal6[:3]) < 2e-3
    assert _turn_deg(first, goal6) < 35.0
    assert _check(env, expert, obs["desired_goal"])(first)
