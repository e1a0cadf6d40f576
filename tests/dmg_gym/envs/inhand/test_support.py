"""YumiInHand-v0 with pusher="support": the fixed support pushes, the holding arm moves."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from envs_helpers import checked

import dmg_gym  # noqa: F401
from dmg_gym.envs.inhand.support import (
    DEFAULT_SUPPORT_TIP_M,
    SUPPORT_BODY,
    SupportParams,
    check_pusher,
)
from dmg_gym.robot.ects import ects_split, shift_twist
from dmg_gym.robot.support_push import holder_twist
from planners.errors import InvalidParameterError

ENV_ID = "dmg_gym/YumiInHand-v0"


def _action(kind: int, t: Any = (0.0, 0.0, 0.0), gamma: float = 0.0) -> dict[str, Any]:
    return {
        "type": kind,
        "translation_m": np.asarray(t, dtype=np.float64),
        "rotation_rad": np.array([gamma]),
        "regrasp": np.zeros(16),
    }


# --- pure -------------------------------------------------------------------------------
def test_check_pusher_defaults_and_mirrors_the_support() -> None:
    assert check_pusher("arm", None, "any", "right", True) is None
    right = check_pusher("support", None, "in-hand", "right", True)
    left = check_pusher("support", None, "in-hand", "left", True)
    assert right is not None and left is not None
    assert right.tip_m == DEFAULT_SUPPORT_TIP_M
    assert left.tip_m == (
        DEFAULT_SUPPORT_TIP_M[0],
        -DEFAULT_SUPPORT_TIP_M[1],
        DEFAULT_SUPPORT_TIP_M[2],
    )
    placed = check_pusher("support", (0.5, 0.0, 0.08), "in-hand", "right", True)
    assert placed is not None and placed.tip_m == (0.5, 0.0, 0.08)


@pytest.mark.parametrize(
    ("pusher", "pos", "task", "needle"),
    [
        ("hand", None, "in-hand", "pusher must be one of"),
        ("arm", (0.5, 0.0, 0.1), "any", 'pass pusher="support"'),
        ("support", None, "regrasp", 'use task="in-hand"'),
        ("support", None, "any", 'use task="in-hand"'),
        ("support", (0.5, 0.0), "in-hand", "3 numbers"),
        ("support", (0.5, 0.0, -0.1), "in-hand", "pad height"),
        ("support", (np.nan, 0.0, 0.1), "in-hand", "finite"),
    ],
)
def test_bad_pusher_arguments_name_the_fix(pusher: str, pos: Any, task: str, needle: str) -> None:
    with pytest.raises(InvalidParameterError, match=None) as exc:
        check_pusher(pusher, pos, task, "right", True)
    assert needle in str(exc.value)


def test_support_params_refuse_a_bad_radius() -> None:
    with pytest.raises(InvalidParameterError, match="radius"):
        SupportParams(radius_m=0.05)


def test_holder_twist_is_the_negated_relative_twist_at_the_tcp() -> None:
    """ECTS alpha = 0: x1 = -x_r; a fixed support's relative motion, shifted to the TCP."""
    rng = np.random.default_rng(0)
    x_rel, s, c = rng.normal(size=6), rng.normal(size=3), rng.normal(size=3)
    x1, x2 = ects_split(np.zeros(6), x_rel, 0.0)
    assert np.allclose(x2, 0.0) and np.allclose(x1, -x_rel)
    h = holder_twist(x_rel, s, c)
    assert np.allclose(h, shift_twist(-x_rel, s, c))
    # a turn of the support about an axis through the TCP is a pure turn of the holder
    w = np.array([0.3, 0.0, 0.0])
    rot = np.concatenate([np.cross(w, s - c), w])
    assert np.allclose(holder_twist(rot, s, c), np.concatenate([np.zeros(3), -w]))


# --- simulation -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def env() -> Iterator[gym.Env[Any, Any]]:
    e = gym.make(ENV_ID, object="box", pusher="support")
    yield e
    e.close()


@pytest.mark.sim
def test_support_mode_refuses_regrasp_tasks_at_construction() -> None:
    with pytest.raises(InvalidParameterError, match='use task="in-hand"'):
        gym.make(ENV_ID, object="box", pusher="support", task="regrasp")


@pytest.mark.sim
def test_support_is_static_in_the_scene_and_the_arm_mode_has_none(
    env: gym.Env[Any, Any],
) -> None:
    u: Any = env.unwrapped
    m = u.model
    body = m.body(SUPPORT_BODY)
    assert int(m.body_jntnum[body.id]) == 0 and int(m.body_weldid[body.id]) == 0
    pad = m.geom(f"{SUPPORT_BODY}/pad").id
    top = u.data.geom_xpos[pad] + [0.0, 0.0, m.geom_size[pad][2]]
    assert np.allclose(top, u.support.tip)
    assert u.task == "in-hand" and u.pusher == "support"


@pytest.mark.sim
def test_primitives_move_only_the_holder_and_regrasps_are_unavailable(
    env: gym.Env[Any, Any],
) -> None:
    """The second arm's joints move < 0.001 rad over an episode; the support stays put."""
    u: Any = env.unwrapped
    other = "left" if u.first == "right" else "right"
    obs, _ = env.reset(seed=1)
    q0 = u.data.qpos[u.arm_qpos_adr[other]].copy()
    support_xpos = u.data.xpos[u.model.body(SUPPORT_BODY).id].copy()
    t = np.array([0.0, 0.02, 0.0])
    assert u.translation_feasible(t)
    before = obs["achieved_goal"][:3].copy()
    obs, _, term, _, info = env.step(_action(0, t))
    assert info["primitive_ok"] and info["held"] and not term
    moved = float(np.linalg.norm(obs["achieved_goal"][:3] - before))
    assert abs(moved - 0.02) <= 0.002
    assert u.rotation_feasible(np.radians(30.0))
    a0 = np.arctan2(obs["achieved_goal"][6], obs["achieved_goal"][7])
    obs, _, term, _, info = env.step(_action(1, gamma=np.radians(30.0)))
    a1 = np.arctan2(obs["achieved_goal"][6], obs["achieved_goal"][7])
    assert info["primitive_ok"] and info["held"] and not term
    assert abs(np.degrees(np.angle(np.exp(1j * (a1 - a0)))) - 30.0) <= 3.0
    assert not u.regrasp_feasible(np.zeros(16))
    assert not u.takeable_candidates().any()
    obs, _, _, _, info = env.step({**_action(2), "regrasp": np.ones(16) * 0.01})
    assert not info["primitive_ok"] and info["failure"] == "unavailable"
    assert np.abs(u.data.qpos[u.arm_qpos_adr[other]] - q0).max() < 1e-3
    assert np.array_equal(u.data.xpos[u.model.body(SUPPORT_BODY).id], support_xpos)


@pytest.mark.sim
def test_check_env_passes_with_the_support(env: gym.Env[Any, Any]) -> None:
    assert checked(env.unwrapped) == []
