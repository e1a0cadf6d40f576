"""Drags of YumiInHand-v0: the other gripper moves the object through the holder's grip."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401  (registers the ids)
from dmg_gym.envs.common.pusher_volumes import axis_rotation, gripper_volumes_meet
from dmg_gym.envs.inhand.drag import drag_grasps_in_object, moved_grasp, object_pose_for

ENV_ID = "dmg_gym/YumiInHand-v0"


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = q, rng.normal(scale=0.03, size=3)
    return out


def test_moved_grasp_slides_the_contacts_by_t_in_the_tcp_frame() -> None:
    rng = np.random.default_rng(0)
    pose, t = _random_pose(rng), np.array([0.0, 0.01, -0.02])
    after = moved_grasp(pose, t, 0.0)
    np.testing.assert_allclose(after[:3, :3], pose[:3, :3])
    np.testing.assert_allclose(after[:3, 3] - pose[:3, 3], pose[:3, :3] @ t, atol=1e-12)


@pytest.mark.parametrize("angle", [np.radians(30.0), -np.radians(45.0)])
def test_a_drag_turn_turns_the_object_about_the_holders_grasp_axis(angle: float) -> None:
    """The object pose that puts the holder at the turned grasp is the old one turned by
    ``angle`` about the holder's TCP x axis through the TCP (the contacts stay put)."""
    rng = np.random.default_rng(1)
    grasp = _random_pose(rng)
    holder = (rng.normal(scale=0.1, size=3), _random_pose(rng)[:3, :3])
    o_pos, o_mat = object_pose_for(holder, grasp)
    t_pos, t_mat = object_pose_for(holder, moved_grasp(grasp, None, angle))
    turn = axis_rotation(holder[1][:, 0], angle)
    np.testing.assert_allclose(t_mat, turn @ o_mat, atol=1e-12)
    np.testing.assert_allclose(t_pos, holder[0] + turn @ (o_pos - holder[0]), atol=1e-12)
    steps = drag_grasps_in_object(grasp, None, angle)
    assert len(steps) == int(np.ceil(abs(np.degrees(angle)) / 10.0))
    np.testing.assert_allclose(steps[-1], moved_grasp(grasp, None, angle), atol=1e-12)


def test_two_grippers_side_by_side_meet_only_when_their_boxes_overlap() -> None:
    mat = np.eye(3)
    here = (np.zeros(3), mat)
    # the finger boxes reach 0.5 * 0.04 + 0.007 + 0.003 = 30 mm along x from each TCP
    assert gripper_volumes_meet(here, 0.04, (np.array([0.05, 0.0, 0.0]), mat), 0.04)
    assert not gripper_volumes_meet(here, 0.04, (np.array([0.0, 0.0, 0.15]), mat), 0.04)
    assert not gripper_volumes_meet(here, 0.04, (np.array([0.0, 0.12, 0.0]), mat), 0.04)


def _first(u: gym.Env, seeds: range, make: object) -> tuple[int, object]:
    for s in seeds:
        u.reset(seed=s)
        action = make(u.unwrapped)  # type: ignore[operator]
        if action is not None:
            return s, action
    pytest.fail("no state in the seeds where only a drag makes the primitive")


def _pull(u: object) -> np.ndarray | None:
    """A 10 mm pull (contacts toward the palm side) that no push makes, if a drag does."""
    t = np.array([0.0, 0.0, -0.01])
    opening = float(u.observation_vector()[12])  # type: ignore[attr-defined]
    if u.executor.translation_legs(t, opening) is None and u.translation_feasible(t):  # type: ignore[attr-defined]
        return t
    return None


@pytest.mark.sim
def test_a_pull_no_push_makes_is_dragged_by_the_planned_vector() -> None:
    env = gym.make(ENV_ID, object="box")
    seed, t = _first(env, range(100, 140), _pull)
    u = env.unwrapped
    obs = u.observation_now()
    r_tcp_obj = u.executor.grasp_pose(u.first)[:3, :3]
    _, _, _, _, info = env.step(
        {"type": 0, "translation_m": t, "rotation_rad": np.zeros(1), "regrasp": np.zeros(16)}
    )
    assert info["primitive_method"] == "drag" and info["primitive_ok"] and info["held"]
    moved = info["grasp_contact_in_object"] - obs["achieved_goal"][:3]
    assert np.linalg.norm(moved - r_tcp_obj @ t) < 0.002, seed
    # the same env without drags refuses it
    off = gym.make(ENV_ID, object="box", drags=False)
    off.reset(seed=seed)
    assert not off.unwrapped.translation_feasible(t)
    env.close()
    off.close()


@pytest.mark.sim
def test_a_turn_without_an_arc_push_point_is_dragged_within_3_degrees() -> None:
    g = np.radians(30.0)

    def make(u: object) -> float | None:
        if u.executor.rotation_lever(g) is None and u.rotation_feasible(g):  # type: ignore[attr-defined]
            return g
        return None

    env = gym.make(ENV_ID, object="cylinder")
    seed, gamma = _first(env, range(100, 140), make)
    before = env.unwrapped.observation_now()["achieved_goal"]
    _, _, _, _, info = env.step(
        {
            "type": 1,
            "translation_m": np.zeros(3),
            "rotation_rad": np.array([gamma]),
            "regrasp": np.zeros(16),
        }
    )
    after = env.unwrapped.observation_now()["achieved_goal"]
    turned = np.angle(np.exp(1j * (np.arctan2(*after[6:8]) - np.arctan2(*before[6:8]))))
    assert info["primitive_method"] == "drag" and info["held"]
    assert abs(np.degrees(turned) - 30.0) <= 3.0, seed
    assert np.linalg.norm(after[:3] - before[:3]) < 0.002  # the contact stays
    env.close()


@pytest.mark.sim
def test_a_pinch_whose_drag_failed_is_not_planned_again_in_the_episode() -> None:
    """A take that missed misses again from about the same state: the next plan takes the
    object elsewhere (or no drag is offered), and a reset forgets it."""
    env = gym.make(ENV_ID, object="box")
    seed, t = _first(env, range(100, 140), _pull)
    ex = env.unwrapped.executor
    opening = float(env.unwrapped.observation_vector()[12])
    first = ex.drag_plan(t, 0.0, opening)
    assert first is not None
    ex.missed_pinches.append(first.pinch_in_object.copy())  # what a failed drag records
    ex.clear_cache()
    again = ex.drag_plan(t, 0.0, opening)
    if again is not None:
        p, q = again.pinch_in_object, first.pinch_in_object
        far = np.linalg.norm(p[:3, 3] - q[:3, 3]) >= 0.005
        assert far or p[:3, 2] @ q[:3, 2] <= np.cos(np.radians(20.0))
    env.reset(seed=seed)
    assert ex.missed_pinches == []
    assert ex.drag_plan(t, 0.0, opening) is not None
    env.close()


def test_an_env_without_drags_makes_no_pulls_and_the_expert_plans_round_them() -> None:
    from planners.expert.feasible import NO_PULL_PENALTY, PULL_PENALTY
    from planners.expert.policy import DmgExpertPolicy

    for kwargs, pulls in (({}, True), ({"drags": False}, False), ({"pusher": "support"}, False)):
        env = gym.make(ENV_ID, object="box", task="in-hand", **kwargs)
        assert env.unwrapped.makes_pulls is pulls, kwargs
        penalty = DmgExpertPolicy(env).cost.pull_penalty
        assert penalty == (PULL_PENALTY if pulls else NO_PULL_PENALTY), kwargs
        env.close()
