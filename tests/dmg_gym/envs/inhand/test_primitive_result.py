"""The executor's primitives return a PrimitiveResult: ran or not, why not, the measured motion."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from dmg_gym.envs.inhand.result import NO_MOTION, PrimitiveResult, grasp_motion

pytestmark = pytest.mark.sim  # builds envs or steps MuJoCo physics

ENV_ID = "dmg_gym/YumiInHand-v0"


def test_grasp_motion_is_the_tcp_slide_and_the_turn_between_two_grasps() -> None:
    before = np.eye(4)
    after = np.eye(4)
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    after[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    after[:3, 3] = [0.003, 0.004, 0.0]
    slide, turn = grasp_motion(before, after)
    assert slide == pytest.approx(0.005) and turn == pytest.approx(math.radians(30.0))
    assert grasp_motion(after, after) == pytest.approx(NO_MOTION, abs=1e-7)


@pytest.fixture(scope="module")
def box() -> Any:
    env = gym.make(ENV_ID, object="box", task="in-hand")
    yield env
    env.close()


def test_refused_and_empty_translations_move_nothing(box: Any) -> None:
    box.reset(seed=0)
    u = box.unwrapped
    qpos = u.data.qpos.copy()
    # a push from the holder's side (t_z < 0) is never reachable
    assert u.executor.translate(np.array([0.0, 0.0, -0.01])) == PrimitiveResult(
        False, "unreachable"
    )
    assert u.executor.translate(np.zeros(3)) == PrimitiveResult(True)
    assert u.executor.rotate(1e-4) == PrimitiveResult(True)
    assert np.array_equal(u.data.qpos, qpos)
    # the env reports the executor's reason
    _, _, _, _, info = box.step(
        {
            "type": 0,
            "translation_m": np.array([0.0, 0.0, -0.01]),
            "rotation_rad": np.zeros(1),
            "regrasp": np.zeros(16),
        }
    )
    assert not info["primitive_ok"] and info["failure"] == "unreachable"


def test_a_slide_measures_the_grasp_moving_as_the_contact_does(box: Any) -> None:
    """The result's slide is the holder's TCP on the object; the contact moves with it."""
    obs, _ = box.reset(seed=0)
    u = box.unwrapped
    t = next(
        np.array([0.0, y, z])
        for y, z in ((0.01, 0.0), (-0.01, 0.0), (0.0, 0.01), (0.007, 0.007), (-0.007, 0.007))
        if u.translation_feasible(np.array([0.0, y, z]))
    )
    res = u.executor.translate(t)
    assert res.ok and res.failure == "" and res.s2_motion == NO_MOTION
    now = u.observation_now()["achieved_goal"]
    moved = float(np.linalg.norm(now[:3] - obs["achieved_goal"][:3]))
    assert moved > 0.005  # it slid
    assert res.motion.slide_m == pytest.approx(moved, abs=1.5e-3)
    assert res.motion.turn_rad < math.radians(5.0)  # a slide, not a turn
