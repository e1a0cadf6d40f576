"""Handover-only wall grasps of YumiInHand-v0: the second gripper may take the mug's rim."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from dmg_gym.envs.common.candidates import (
    GraspCandidates,
    grasp_candidates,
    wall_grasp_candidates,
    with_handover_grasps,
)
from dmg_gym.envs.common.object_cache import env_object
from dmg_gym.envs.common.push_geometry import MAX_GRASP_OPENING_M
from planners.errors import InvalidParameterError
from planners.planning.grasp_map import map_grasp

#: The mug as designed (planners/mesh/objects.py), mm: outer radius, wall, height.
MUG_OUTER_R_MM, MUG_WALL_MM, MUG_HEIGHT_MM = 43.9, 4.0, 104.8


@pytest.fixture(scope="module")
def mug() -> Any:
    return env_object("mug", None)


@pytest.fixture(scope="module")
def rim(mug: Any) -> GraspCandidates:
    return wall_grasp_candidates(mug, min_opening_m=0.003, rear_clearance_m=0.0205)


def test_wall_grasps_alone_are_the_mugs_rim_and_nothing_on_a_box(
    mug: Any, rim: GraspCandidates
) -> None:
    assert len(rim.openings_m) > 50
    np.testing.assert_allclose(rim.openings_m, MUG_WALL_MM * 1e-3, atol=5e-4)
    tcp = rim.poses_in_object[:, :3, 3]
    radius_mm = 1e3 * np.linalg.norm(tcp[:, :2], axis=1)
    np.testing.assert_allclose(radius_mm, MUG_OUTER_R_MM - 0.5 * MUG_WALL_MM, atol=1.0)
    assert np.all(tcp[:, 2] < MUG_HEIGHT_MM * 1e-3)
    # none of them is a pair the default candidates have
    default = grasp_candidates(mug, rear_clearance_m=0.0205)
    assert not set(map(tuple, rim.states.tolist())) & set(map(tuple, default.states.tolist()))
    box = wall_grasp_candidates(env_object("box", None))
    assert len(box.openings_m) == 0


def test_handover_grasps_come_after_the_task_grasps(mug: Any, rim: GraspCandidates) -> None:
    task = grasp_candidates(mug, rear_clearance_m=0.0205)
    both = with_handover_grasps(task, rim)
    n = len(task.openings_m)
    assert both.n_task == n and len(both.openings_m) == n + len(rim.openings_m)
    assert not both.handover_only[:n].any() and both.handover_only[n:].all()
    tasks = both.tasks()
    for name in ("poses_in_object", "openings_m", "states", "fingertips_only"):
        np.testing.assert_array_equal(getattr(tasks, name), getattr(task, name))
    assert task.n_task == n and not task.handover_only.any()  # the default: all task grasps


def test_grasp_candidates_refuse_a_bad_task_count(rim: GraspCandidates) -> None:
    c = len(rim.openings_m)
    arrays = (rim.poses_in_object, rim.openings_m, rim.states, rim.fingertips_only)
    with pytest.raises(InvalidParameterError, match="n_task"):
        GraspCandidates(*arrays, n_task=c + 1)
    with pytest.raises(InvalidParameterError, match="disagree"):
        GraspCandidates(rim.poses_in_object[:-1], *arrays[1:])


def test_a_rim_grasp_maps_to_the_wall_within_the_gripper_opening(
    mug: Any, rim: GraspCandidates
) -> None:
    """The (6,) form of a rim grasp: its secondary is the wall's inner face, 4 mm away."""
    g6 = rim.grasps6()[0]
    far = map_grasp(mug.ctx, g6[:3], direction_in_object=g6[3:6]).grasp
    assert far.opening_m > 0.08  # the outermost exit: the far side of the cup
    near = map_grasp(
        mug.ctx, g6[:3], direction_in_object=g6[3:6], max_opening_m=MAX_GRASP_OPENING_M
    ).grasp
    assert near.opening_m == pytest.approx(MUG_WALL_MM * 1e-3, abs=5e-4)
    inner_r_mm = 1e3 * np.linalg.norm(near.secondary_contact_in_object[:2])
    assert inner_r_mm == pytest.approx(MUG_OUTER_R_MM - MUG_WALL_MM, abs=0.5)
    # a handle grasp (14 mm) is what it was: its outermost exit is within the opening
    h6 = grasp_candidates(mug, rear_clearance_m=0.0205).grasps6()[0]
    a = map_grasp(mug.ctx, h6[:3], direction_in_object=h6[3:6]).grasp
    b = map_grasp(mug.ctx, h6[:3], direction_in_object=h6[3:6], max_opening_m=0.045).grasp
    np.testing.assert_array_equal(a.secondary_contact_in_object, b.secondary_contact_in_object)


@pytest.mark.sim
def test_handover_grasps_change_no_task_and_are_never_drawn() -> None:
    on = gym.make("dmg_gym/YumiInHand-v0", object="mug", task="regrasp")
    off = gym.make(
        "dmg_gym/YumiInHand-v0", object="mug", task="regrasp", handover_wall_grasps=False
    )
    u_on: Any = on.unwrapped
    u_off: Any = off.unwrapped
    n = u_on.candidates.n_task
    assert n == len(u_off.candidates.openings_m) < len(u_on.candidates.openings_m)
    for seed in range(8):
        a, _ = on.reset(seed=seed)
        b, _ = off.reset(seed=seed)
        assert (u_on.start_index, u_on.goal_index) == (u_off.start_index, u_off.goal_index)
        assert u_on.start_index < n and u_on.goal_index < n
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    on.close()
    off.close()


@pytest.mark.sim
def test_the_rim_is_takeable_only_with_the_cup_mouth_up_and_the_filter_keeps_all_takes() -> None:
    """The taker comes in from above or its own side, never from below.

    A rim grasp approaches along the cup's axis into its mouth (``-z`` of the object): with
    the mouth down (object ``z`` pointing down in the world) the taker would come up from
    below, so no rim grasp is takeable; with the mouth up some are. Every second grasp
    that ``regrasp_feasible`` accepts is among ``takeable_candidates`` (the filter only
    skips what the full check refuses).
    """
    from planners.expert.feasible import candidate_grasp6

    env = gym.make("dmg_gym/YumiInHand-v0", object="mug", task="regrasp")
    u: Any = env.unwrapped
    rim = u.candidates.handover_only & u.candidates.fingertips_only
    seen = {"down": 0, "up": 0}
    for seed in range(30):
        env.reset(seed=seed)
        axis_z = float(u.executor.ctl.object_pose()[1][2, 2])
        take = u.takeable_candidates()
        if axis_z < -0.9:
            seen["down"] += 1
            assert not (take & rim).any(), seed
        elif axis_z > 0.9:
            seen["up"] += 1
            assert (take & rim).any(), seed
        if seed < 6:  # the invariant, on a spread of candidates
            goal = candidate_grasp6(u, u.goal_index)
            for s in np.flatnonzero(u.candidates.fingertips_only)[::37]:
                if u.regrasp_feasible(np.concatenate([candidate_grasp6(u, int(s)), goal])):
                    assert take[s], (seed, s)
    assert seen["down"] and seen["up"], seen
    env.close()


def test_rim_grasps_hold_the_wall_at_least_10mm_below_the_rim(
    mug: Any, rim: GraspCandidates
) -> None:
    """The rim is at z = 104.8 mm: a take 2.8 mm below it let the cup slip out and fall."""
    from dmg_gym.envs.common.candidates import MIN_WALL_DEPTH_M, wall_depth

    tcp_z_mm = 1e3 * rim.poses_in_object[:, 2, 3]
    up = -rim.poses_in_object[:, 2, 2]  # vertical part of -z_G, toward the gripper base
    depth_to_rim_mm = (MUG_HEIGHT_MM - tcp_z_mm) / up  # along -z_G to the plane z = 104.8
    assert np.all(depth_to_rim_mm >= 1e3 * MIN_WALL_DEPTH_M - 1e-6)
    depths_mm = [1e3 * wall_depth(mug, p) for p in rim.poses_in_object[::7]]
    np.testing.assert_allclose(depths_mm, depth_to_rim_mm[::7], atol=0.5)


@pytest.mark.sim
def test_a_handover_by_the_rim_lands_the_handle_at_its_goal() -> None:
    """Mug seed 3: the second gripper takes the rim, the first comes back at its goal.

    The rim grasps keep 10 mm below the rim: the farthest one, 2.8 mm below, closes on
    one tip and the regrasp ends 34 mm off (docs/tuning.md#min-wall-depth).
    """
    from planners.expert.feasible import candidate_grasp6

    env = gym.make("dmg_gym/YumiInHand-v0", object="mug")
    u: Any = env.unwrapped
    env.reset(seed=3)
    c = u.candidates
    cur = u.executor.grasp_pose(u.first)[:3, 3]
    order = np.argsort(-np.linalg.norm(c.poses_in_object[:, :3, 3] - cur, axis=1))
    goal = candidate_grasp6(u, u.goal_index)
    action = next(
        np.concatenate([candidate_grasp6(u, int(s)), goal])
        for s in order
        if c.handover_only[s]
        and c.fingertips_only[s]
        and u.regrasp_feasible(np.concatenate([candidate_grasp6(u, int(s)), goal]))
    )
    _, _, terminated, _, info = env.step(
        {"type": 2, "translation_m": np.zeros(3), "rotation_rad": np.zeros(1), "regrasp": action}
    )
    assert info["primitive_ok"] and info["held"] and not terminated
    assert info["contact_error_m"] < 0.005
    env.close()
