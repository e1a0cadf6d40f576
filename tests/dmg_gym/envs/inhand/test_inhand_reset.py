"""YumiInHand-v0 reset: the object starts held; wall grasps (a cup held across its rim)."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from dmg_gym.envs.common.candidates import grasp_candidates
from dmg_gym.envs.common.object_cache import env_object
from dmg_gym.envs.common.push_geometry import fingers_clear


@pytest.fixture(scope="module")
def mug_env():
    env = gym.make("dmg_gym/YumiInHand-v0", object="mug")
    yield env
    env.close()


@pytest.mark.sim
def test_every_reset_starts_with_the_object_held(mug_env: gym.Env) -> None:
    # the mug's handle grasps: some (seeds 3, 5, 7) do not survive the settling and are
    # drawn again (docs/tuning.md#reset-tries)
    for seed in range(12):
        obs, _ = mug_env.reset(seed=seed)
        assert obs["observation"][13] > 0.0 and obs["observation"][14] > 0.0, seed
        _, _, terminated, _, info = mug_env.step(
            {
                "type": 0,
                "translation_m": np.zeros(3),
                "rotation_rad": np.zeros(1),
                "regrasp": np.zeros(12),
            }
        )
        assert info["held"] and not terminated, seed


def test_wall_pairs_add_rim_grasps_the_open_gripper_can_reach() -> None:
    mug = env_object("mug", None)
    default = grasp_candidates(mug, min_opening_m=0.003, rear_clearance_m=0.0205)
    walls = grasp_candidates(mug, min_opening_m=0.003, rear_clearance_m=0.0205, wall_pairs=True)
    assert not np.any(default.openings_m < 0.006)  # outermost pairs only: the 14 mm handle
    rim = np.flatnonzero(walls.openings_m < 0.006)
    assert rim.size > 50
    # the mug's wall is 4 mm thick, its rim at z = 104.8 mm; the grasps straddle it
    np.testing.assert_allclose(walls.openings_m[rim], 0.004, atol=5e-4)
    poses = walls.poses_in_object[rim]
    assert np.all(poses[:, 2, 3] > 0.104 - 0.0205)
    assert np.all(poses[:, 2, 2] < -0.8)  # approach down into the cup
    assert all(fingers_clear(mug, p) for p in poses[::10])
    # every default candidate is kept
    assert len(walls.openings_m) == len(default.openings_m) + rim.size


@pytest.mark.sim
def test_wall_grasps_env_offers_the_mug_rim_next_to_its_handle() -> None:
    # the 14 mm handle alone passes the default 10 mm minimum; the 4 mm rim needs 3 mm
    plain = gym.make("dmg_gym/YumiInHand-v0", object="mug")
    walls = gym.make("dmg_gym/YumiInHand-v0", object="mug", wall_grasps=True)
    u: Any = plain.unwrapped
    w: Any = walls.unwrapped
    a, b = u.candidates.tasks().openings_m, w.candidates.tasks().openings_m
    assert a.min() > 0.013 and np.any(b < 0.006) and np.any(b > 0.013)
    # by default the rim is there for a handover's second gripper only
    rim = u.candidates.openings_m[u.candidates.handover_only]
    assert rim.size > 50 and rim.max() < 0.006
    assert not w.candidates.handover_only.any()
    plain.close()
    walls.close()


def test_wall_pairs_change_nothing_on_convex_objects() -> None:
    box = env_object("box", None)
    a, b = grasp_candidates(box), grasp_candidates(box, wall_pairs=True)
    np.testing.assert_array_equal(a.states, b.states)


#: The mug's handle as designed (mm): a D-shaped loop with planar side faces at
#: y = +-7, its outer bar x 52.3..63.3 (the mug's +x extreme), solid z 20..90 there
#: (outer corners rounded by 6 mm, the hole z 30..80 behind the bar).
HANDLE_SIDE_Y_MM = 7.0
BAR_X_MM = (52.3, 63.3)


def test_a_20mm_slide_exists_on_the_mug_handle() -> None:
    """A grasp across the handle's side faces slides 20 mm along the outer bar.

    Geometry first, by plain ray casts on the mesh against the design numbers: at the
    bar's middle (x = 57.8 mm) closing rays along y, 4 mm around the contact (the slide
    check's margin) at the start (z = 45 mm) and the end (z = 65 mm), cross exactly the
    two side faces, 14 mm apart, with normals along y; the fingertips (5.5 mm past the
    contact, 1.5 mm margin) stay 6 mm clear of the cup wall (r = 43.9 mm). Then the env's
    own slide checks accept such a slide for some default candidate.
    """
    from dmg_gym.envs.common.push_geometry import contact_stays_on_face, rear_clear_after
    from dmg_gym.envs.inhand.feasibility import (
        REAR_CLEARANCE_M,
        SLIDE_MAX_NORMAL_ANGLE_RAD,
        SLIDE_WIDTH_TOL_M,
    )

    mug = env_object("mug", None)
    x_mid = 0.5 * sum(BAR_X_MM)
    pts = [
        (x_mid + dx, -30.0, z + dz)
        for z in (45.0, 65.0)
        for dx, dz in ((0, 0), (4, 0), (-4, 0), (0, 4), (0, -4))
    ]
    origins = np.asarray(pts) * 1e-3
    dirs = np.tile([0.0, 1.0, 0.0], (len(origins), 1))
    locs, rays, tris = mug.mesh.ray.intersects_location(origins, dirs, multiple_hits=True)
    for i in range(len(origins)):
        y = np.sort(locs[rays == i, 1]) * 1e3
        np.testing.assert_allclose(y, [-HANDLE_SIDE_Y_MM, HANDLE_SIDE_Y_MM], atol=1e-3)
        normals = mug.mesh.face_normals[tris[rays == i]]
        np.testing.assert_allclose(np.abs(normals[:, 1]), 1.0, atol=1e-9)
    assert x_mid - 5.5 - 1.5 - 43.9 > 6.0

    c = grasp_candidates(mug, rear_clearance_m=REAR_CLEARANCE_M)
    np.testing.assert_allclose(c.openings_m, 2 * HANDLE_SIDE_Y_MM * 1e-3, atol=1e-4)
    slide = [np.array([0.0, np.sin(a), np.cos(a)]) for a in np.radians(np.arange(0, 360, 15))]
    n = sum(
        any(
            contact_stays_on_face(
                mug,
                pose,
                0.02 * d,
                opening,
                width_tol_m=SLIDE_WIDTH_TOL_M,
                max_normal_angle_rad=SLIDE_MAX_NORMAL_ANGLE_RAD,
            )
            and rear_clear_after(mug, pose, 0.02 * d, 0.0, REAR_CLEARANCE_M)
            for d in slide
        )
        for pose, opening in zip(c.poses_in_object, c.openings_m, strict=True)
    )
    assert n >= 50


@pytest.mark.parametrize("family", ["in-hand", "regrasp"])
def test_starts_and_goals_touch_with_the_fingertips_only(family: str) -> None:
    """Stairs: grasps whose finger boxes lie in a step stay listed but are never drawn.

    A seed that draws none of them keeps its start and goal (the sampler only redraws).
    """
    from dmg_gym.envs.inhand.goals import sample_start_goal

    obj = env_object("stairs", None)
    cands = grasp_candidates(obj)
    touching = ~cands.fingertips_only
    assert 100 < int(touching.sum()) < len(touching) // 4  # 195 of 1567
    everyone = dataclasses.replace(cands, fingertips_only=np.ones(len(touching), dtype=bool))
    kept = 0
    for seed in range(200):
        s, g = sample_start_goal(np.random.default_rng(seed), obj, cands, family)
        assert cands.fingertips_only[s] and cands.fingertips_only[g], seed
        s0, g0 = sample_start_goal(np.random.default_rng(seed), obj, everyone, family)
        if cands.fingertips_only[s0] and cands.fingertips_only[g0]:
            assert (s, g) == (s0, g0), seed
            kept += 1
    assert 100 < kept < 200  # most seeds keep their draw, some are drawn again


def test_an_object_without_fingertip_only_grasps_is_refused_at_construction(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """If every grasp would press the finger sides, the env says so instead of failing at
    reset after 256 draws."""
    import dmg_gym.envs.common.candidates as candidates
    from planners.errors import InvalidParameterError

    monkeypatch.setattr(
        candidates, "closed_fingers_clear", lambda obj, poses, w: np.zeros(len(w), bool)
    )
    with pytest.raises(InvalidParameterError, match="fingertips only"):
        gym.make("dmg_gym/YumiInHand-v0", object="box")


def test_a_contact_at_the_edge_of_the_handle_face_reads_on_that_face() -> None:
    """Mug regrasp seed 3: a grasp 6 deg off its goal, read on the wrong face, measures 101 deg.

    Its principal contact lies 0.4 mm past the bar's inner edge (x = 51.9 mm, on the
    side face y = +7 mm), as near to the bar's inner face (normal -x) as to the side
    face (normal +y). The grasp's closing line (secondary at y = -7 mm) says which: the
    goal vector's angle, the DMG state and the decoded finger direction are all read on
    the side face, where every node shares one component frame.
    """
    from dmg_gym.envs.inhand.goals import grasp_vector
    from planners.planning.goal_grasp import angle_node, vector_grasp
    from planners.planning.grasp_map import map_grasp

    mug = env_object("mug", None)
    ctx, g = mug.ctx, mug.graph
    y = HANDLE_SIDE_Y_MM * 1e-3
    contact = np.array([BAR_X_MM[0] - 0.4, HANDLE_SIDE_Y_MM, 35.9]) * 1e-3
    secondary = contact * np.array([1.0, -1.0, 1.0])
    # the nearest surface point alone lands on the bar's inner face
    q, _, fn = ctx.rays.closest_surface_point(contact[None])
    inner = int(ctx.rays.areas_of_points(q, fn)[0])
    assert g.area_normals_in_object[inner] @ np.array([-1.0, 0.0, 0.0]) > 0.9
    node = angle_node(ctx, contact, secondary)
    np.testing.assert_allclose(g.node_normals_in_object[node], [0.0, 1.0, 0.0], atol=0.05)
    # the goal vector of a finger 16 deg off the bar's axis round-trips exactly
    direction = np.array([np.cos(np.radians(16.0)), 0.0, -np.sin(np.radians(16.0))])
    v = grasp_vector(mug, contact, secondary, direction)
    np.testing.assert_allclose(
        vector_grasp(ctx, v).finger_direction_in_object, direction, atol=1e-9
    )
    # the same frame as a grasp well inside the face (x = 57.8 mm)
    inside = np.array([57.8e-3, y, 35.9e-3])
    w = grasp_vector(mug, inside, inside * np.array([1.0, -1.0, 1.0]), direction)
    np.testing.assert_allclose(v[6:], w[6:], atol=1e-9)
    mapped = map_grasp(
        ctx, contact, direction_in_object=direction, secondary_contact_in_object=secondary
    )
    assert mapped.state.node == node or g.node_normals_in_object[mapped.state.node][1] > 0.95


@pytest.mark.parametrize("secondary", [None, [np.nan, 0.0, 0.0], [0.0, 0.0], [1e9, 1e9, 1e9]])
def test_a_malformed_secondary_reads_the_angle_on_the_nearest_face(secondary: Any) -> None:
    """NaN, short or coincident secondaries fall back to the nearest surface point's face;
    a huge one still points the hint somewhere: the node is a node of the mug either way."""
    from planners.planning.goal_grasp import angle_node

    mug = env_object("mug", None)
    inside = np.array([57.8, HANDLE_SIDE_Y_MM, 35.9]) * 1e-3
    plain = angle_node(mug.ctx, inside)
    node = angle_node(mug.ctx, inside, secondary)
    assert 0 <= node < mug.graph.n_nodes
    if secondary is None or len(secondary) != 3 or not np.all(np.isfinite(secondary)):
        assert node == plain
    assert angle_node(mug.ctx, inside, inside) == plain  # coincident: no direction


@pytest.mark.sim
@pytest.mark.parametrize("name", ["cylinder", "mug"])
def test_in_hand_tasks_are_planned_in_hand_from_what_the_env_observes(name: str) -> None:
    """An in-hand task's goal is one the DMG reaches in hand: the expert's own mapping of
    the observed start and the goal vector, planned by ``plan()``, gives an in-hand plan.

    On the cylinder and the mug most start/goal pairs on one principal component are not
    (the secondary finger's component differs, or the palm blocks every route), so a
    sampler that checks the principal component alone draws regrasp tasks as in-hand ones.
    """
    from planners.expert.feasible import expert_cost
    from planners.planning.goal_grasp import map_vector
    from planners.planning.plan import plan

    env = gym.make("dmg_gym/YumiInHand-v0", object=name, task="in-hand")
    ctx = env.unwrapped.env_object.ctx
    kinds = []
    for seed in range(12):
        obs, _ = env.reset(seed=seed)
        start = map_vector(ctx, obs["achieved_goal"])
        goal = map_vector(ctx, obs["desired_goal"], spread_bins=0)
        result = plan(ctx.graph, None, start, goal, cost=expert_cost(), context=ctx)
        kinds.append(result.kind)
    env.close()
    assert kinds == ["in-hand"] * 12
