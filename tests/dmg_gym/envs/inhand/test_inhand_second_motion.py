"""Regrasps with the second gripper's in-hand motion (S2): the env executes, the expert sends."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from dmg_gym.envs.inhand.second_motion import moved_grasp, split_regrasp
from planners.expert.feasible import candidate_grasp6
from planners.expert.policy import DmgExpertPolicy
from planners.expert.steps import REGRASP, plan_steps
from planners.planning.goal_grasp import map_vector
from planners.planning.plan import plan
from planners.planning.plan_types import InHandSequence
from planners.planning.primitives import Rotation, Translation

ENV_ID = "dmg_gym/YumiInHand-v0"
SLIDES = [np.array([0.0, 0.0, 0.01]), np.array([0.0, 0.01, 0.0]), np.array([0.0, -0.01, 0.0])]


def _regrasp_action(a: np.ndarray) -> dict:
    return {"type": 2, "translation_m": np.zeros(3), "rotation_rad": np.zeros(1), "regrasp": a}


def _first_with_s2(env, motions) -> tuple[np.ndarray, tuple[np.ndarray, float]]:
    """First seeded state with a feasible handover (far second grasp) and S2 motion."""
    u = env.unwrapped
    for seed in range(40):
        env.reset(seed=seed)
        poses = u.candidates.poses_in_object
        cur = u.executor.grasp_pose(u.first)[:3, 3]
        for s in np.argsort(-np.linalg.norm(poses[:, :3, 3] - cur, axis=1))[:200:5]:
            base = np.concatenate([candidate_grasp6(u, int(s)), candidate_grasp6(u, u.goal_index)])
            if not u.regrasp_feasible(base):
                continue
            for t, gamma in motions:
                a = np.concatenate([base, t, [gamma]])
                if u.regrasp_feasible(a):
                    return a, (t, gamma)
            break
    pytest.fail("no feasible regrasp with S2 in 40 seeded states")


@pytest.mark.parametrize(
    ("motions", "slide_m", "turn_deg"),
    [
        # the first box state's regrasp ends far off the planned grasp unless the taker
        # re-aims its take on the way in (docs/tuning.md#min-wall-depth)
        ([(t, 0.0) for t in SLIDES], 0.010, None),
        ([(np.zeros(3), g) for g in np.radians([20.0, -20.0])], None, 20.0),
    ],
    ids=["slide-10mm", "turn-20deg"],
)
@pytest.mark.sim
def test_regrasp_with_s2_moves_the_second_grasp_and_ends_at_the_first(
    motions, slide_m, turn_deg
) -> None:
    env = gym.make(ENV_ID, object="box")
    a, _ = _first_with_s2(env, motions)
    _, _, term, _, info = env.step(_regrasp_action(a))
    assert info["primitive_ok"] and info["held"] and not term, info["failure"]
    if slide_m is not None:
        assert info["s2_slide_m"] == pytest.approx(slide_m, abs=0.002)
    if turn_deg is not None:
        assert np.degrees(info["s2_turn_rad"]) == pytest.approx(turn_deg, abs=3.0)
    assert info["contact_error_m"] < 0.005  # the first gripper at the planned grasp (the goal)
    env.close()


@pytest.mark.sim
def test_regrasp_action_lengths() -> None:
    env = gym.make(ENV_ID, object="box")
    env.reset(seed=0)
    u = env.unwrapped
    assert env.action_space["regrasp"].shape == (16,)
    a12 = np.concatenate([candidate_grasp6(u, 0), candidate_grasp6(u, u.goal_index)])
    assert u.regrasp_feasible(a12) == u.regrasp_feasible(np.concatenate([a12, np.zeros(4)]))
    assert not u.regrasp_feasible(np.zeros(13))
    with pytest.raises(ValueError, match=r"\(16,\) or the legacy \(12,\)"):
        env.step(_regrasp_action(np.zeros(13)))
    second, first, t2, g2 = split_regrasp(np.arange(16.0))
    assert np.array_equal(second, np.arange(6.0)) and np.array_equal(first, np.arange(6.0, 12))
    assert np.array_equal(t2, [0.0, 13.0, 14.0]) and g2 == 15.0  # x of the slide ignored
    env.close()


def test_moved_grasp_slides_in_the_tcp_frame_and_turns_about_the_closing_axis() -> None:
    g = np.eye(4)
    g[:3, :3] = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]  # x_G = y_O, z_G = x_O
    out = moved_grasp(g, [np.array([0.0, 0.0, 0.01])], np.radians(90.0))
    np.testing.assert_allclose(out[:3, 3], [0.01, 0.0, 0.0], atol=1e-12)  # along z_G = x_O
    np.testing.assert_allclose(out[:3, 0], g[:3, 0], atol=1e-12)  # closing axis kept
    assert abs(out[:3, 2] @ g[:3, 2]) < 1e-12  # approach turned by 90 deg


@pytest.mark.sim
def test_expert_sends_a_plans_s2_in_the_second_tcp_frame() -> None:
    env = gym.make(ENV_ID, object="box", task="regrasp")
    obs, _ = env.reset(seed=2)
    ex = DmgExpertPolicy(env)
    start, goal = map_vector(ex.ctx, obs["achieved_goal"]), map_vector(ex.ctx, obs["desired_goal"])
    p = plan(ex.ctx.graph, None, start, goal, "fewest-rotations", cost=ex.cost, context=ex.ctx)
    assert p.kind == "regrasp"
    v = np.array([0.004, -0.007, 0.002])
    s2 = InHandSequence(primitives=(Translation(v), Rotation(0.2), Translation(v), Rotation(-0.5)))
    p = dataclasses.replace(p, sequences={**p.sequences, "S2": s2})
    step = next(
        s
        for s in plan_steps(
            ex.ctx, p, start.grasp.contact_in_object, start.state.node, start.angle_rad
        )
        if s.kind == REGRASP
    )
    g2 = p.grasps["grasp_second"]
    x = np.subtract(g2.secondary_contact_m, g2.contact_m)
    x /= np.linalg.norm(x)
    z = -np.asarray(g2.finger_direction)
    r_og = np.stack([x, np.cross(z, x), z], axis=1)  # the second TCP's axes, object frame
    np.testing.assert_allclose(r_og @ step.regrasp[12:15], 2 * v, atol=1e-6)
    assert step.regrasp[15] == pytest.approx(-0.3)
    env.close()


@pytest.mark.sim
def test_non_finite_s2_is_refused_before_touching_the_simulation() -> None:
    env = gym.make(ENV_ID, object="box")
    env.reset(seed=0)
    u = env.unwrapped
    a = np.concatenate([candidate_grasp6(u, 0), candidate_grasp6(u, u.goal_index), np.zeros(4)])
    for i, bad in ((13, np.nan), (15, np.inf)):
        b = a.copy()
        b[i] = bad
        assert not u.regrasp_feasible(b)
        t0 = u.data.time
        with pytest.raises(ValueError, match="finite"):
            env.step(_regrasp_action(b))
        assert u.data.time == t0
    env.close()


def test_approach_width_refuses_grasps_too_wide_to_narrow() -> None:
    from dmg_gym.envs.common.candidates import grasp_candidates
    from dmg_gym.envs.common.object_cache import env_object
    from dmg_gym.envs.common.push_geometry import fingers_clear
    from dmg_gym.envs.inhand.regrasp import OPEN_WIDTH_M, approach_width

    stairs = env_object("stairs", None)
    c = grasp_candidates(stairs, rear_clearance_m=0.0205)
    blocked = next(p for p in c.poses_in_object if not fingers_clear(stairs, p, OPEN_WIDTH_M))
    # an opening that cannot be narrowed below the full 50 mm (or a huge one): no approach
    assert approach_width(stairs, blocked, 0.045) is None
    assert approach_width(stairs, blocked, 1e3) is None
