"""Geometry behind YumiInHand-v0's feasibility: detours, flat patches, sweeps, volumes."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from dmg_gym.envs.common.object_cache import env_object
from dmg_gym.envs.common.push_geometry import contact_stays_on_face, fingers_clear, flat_patch
from dmg_gym.envs.common.pusher_volumes import (
    ARC_PUSHER_FINGER_POINTS,
    PUSHER_FINGER_POINTS,
    axis_rotation,
    base_clear_over_turn,
    fingers_meet_base,
    gripper_bases_meet,
    pusher_hits_holder,
)
from dmg_gym.robot.motions import detour


def _segment_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    d = b - a
    s = float(np.clip((c - a) @ d / (d @ d), 0.0, 1.0))
    return float(np.linalg.norm(a + s * d - c))


@pytest.mark.parametrize(
    "start, goal",
    [
        ((-0.3, 0.0, 0.0), (0.3, 0.0, 0.0)),  # straight through the centre
        ((-0.3, 0.05, 0.0), (0.3, 0.05, 0.0)),  # through, off centre
        ((-0.3, 0.2, 0.3), (0.3, -0.1, 0.25)),  # oblique
    ],
)
def test_detour_legs_keep_out_of_the_sphere(start: tuple, goal: tuple) -> None:
    centre, radius = np.zeros(3), 0.1
    a, b = np.array(start), np.array(goal)
    points = [a, *detour(a, b, centre, radius)]
    assert np.allclose(points[-1], b)
    for p, q in itertools.pairwise(points):
        assert _segment_distance(p, q, centre) >= radius - 1e-9


def test_detour_keeps_clear_when_the_ends_touch_the_sphere() -> None:
    """Ends on or just outside the sphere (the pusher's far point is on it): no leg cuts it."""
    rng = np.random.default_rng(0)
    centre, radius = np.zeros(3), 0.1
    for _ in range(500):
        u, v = rng.normal(size=(2, 3))
        a = u / np.linalg.norm(u) * radius * rng.uniform(1.0, 1.2)
        b = v / np.linalg.norm(v) * radius * rng.uniform(1.0, 1.2)
        points = [a, *detour(a, b, centre, radius)]
        for p, q in itertools.pairwise(points):
            assert _segment_distance(p, q, centre) >= radius - 1e-6
    # straight up through the centre: round the side
    up = detour(np.array([0, 0, -0.2]), np.array([0, 0, 0.2]), centre, radius)
    assert len(up) >= 2 and np.linalg.norm(up[0]) >= radius


def test_detour_is_direct_when_the_segment_misses() -> None:
    a, b = np.array([-0.3, 0.5, 0.0]), np.array([0.3, 0.5, 0.0])
    (only,) = detour(a, b, np.zeros(3), 0.1)
    assert np.allclose(only, b)


def test_flat_patch_on_a_face_not_at_an_edge_nor_on_a_curved_face() -> None:
    box = env_object("box")  # 60 x 40 x 30 mm, corner at the origin
    lo, hi = np.asarray(box.mesh.bounds)
    centre = 0.5 * (lo + hi)
    top = np.array([centre[0], centre[1], hi[2]])
    assert flat_patch(box, top, np.array([0.0, 0.0, 1.0]))
    edge = np.array([hi[0] - 0.002, centre[1], hi[2]])  # 2 mm from the edge: half off
    assert not flat_patch(box, edge, np.array([0.0, 0.0, 1.0]))
    far = top + np.array([0.0, 0.0, 0.5])  # nowhere near the surface
    assert not flat_patch(box, far, np.array([0.0, 0.0, 1.0]))
    cyl = env_object("cylinder")  # radius 20 mm: +-5 mm around the side turns the normal 14 deg
    side = np.array([0.02, 0.0, 0.03])
    assert not flat_patch(cyl, side, np.array([1.0, 0.0, 0.0]))


def _pose(x: np.ndarray, z: np.ndarray, p: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, 0], out[:3, 2] = x, z
    out[:3, 1] = np.cross(z, x)
    out[:3, 3] = p
    return out


def test_fingers_clear_from_outside_but_not_when_a_finger_meets_the_object() -> None:
    box = env_object("box")
    lo, hi = np.asarray(box.mesh.bounds)
    centre = 0.5 * (lo + hi)
    # across the 30 mm height from the front face, fingertips 10 mm deep: nothing in the way
    from_front = _pose(
        np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), centre + np.array([-0.02, 0.0, 0.0])
    )
    assert fingers_clear(box, from_front)
    # across the 60 mm length (wider than the 50 mm opening): the open fingers hit the box
    too_wide = _pose(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0]), centre)
    assert not fingers_clear(box, too_wide)


def test_pusher_volume_meets_the_holder_only_when_they_overlap() -> None:
    eye = np.eye(3)
    holder = (np.zeros(3), eye)
    assert pusher_hits_holder((np.zeros(3), eye), holder, 0.03)
    assert not pusher_hits_holder((np.array([0.0, 0.0, 0.3]), eye), holder, 0.03)
    # pusher facing the holder's fingertips from 20 mm ahead: its fingers end 14 mm ahead
    facing = (np.array([0.0, 0.0, 0.02]), axis_rotation(np.array([1.0, 0.0, 0.0]), np.pi))
    assert not pusher_hits_holder(facing, holder, 0.03)


def test_gripper_bases_meet_only_when_the_base_boxes_come_close() -> None:
    eye = np.eye(3)
    holder = (np.zeros(3), eye)
    # base boxes 80 x 50 x 76 mm, 23.5 mm behind each TCP
    assert gripper_bases_meet((np.array([0.07, 0.0, 0.0]), eye), holder)
    assert not gripper_bases_meet((np.array([0.09, 0.0, 0.0]), eye), holder)
    # face to face 60 mm apart: the fingers overlap, the bases (23.5 mm back each) do not
    facing = (np.array([0.0, 0.0, 0.03]), axis_rotation(np.array([1.0, 0.0, 0.0]), np.pi))
    assert not gripper_bases_meet(facing, holder)
    # the same, but one gripper turned a quarter about its approach axis beside the other
    beside = (np.array([0.0, 0.06, -0.06]), axis_rotation(np.array([0.0, 0.0, 1.0]), np.pi / 2))
    assert gripper_bases_meet(beside, holder)


def test_base_clear_over_turn_edge_inputs() -> None:
    """No points: nothing can meet the base; a zero turn checks the grasp pose itself."""
    pose = _pose(np.array([0.0, 0.0, 1.0]), np.array([-1.0, 0.0, 0.0]), np.zeros(3))
    assert base_clear_over_turn(np.zeros((0, 3)), pose, np.radians(90.0))
    inside = pose[:3, :3] @ np.array([0.0, 0.0, -0.06])[:, None]  # 60 mm behind the TCP
    assert not base_clear_over_turn(inside.T, pose, 0.0)
    assert base_clear_over_turn(inside.T + 1.0, pose, 0.0)  # 1 m away


def test_turn_refused_where_it_brings_the_object_into_the_holders_base() -> None:
    """A grasp 10 mm from the box's end turns 15 deg clear, not 45 (the corner meets the base).

    A slab grasped near its corner and turned far runs its corner into the 50 mm wide base
    23.5 mm behind the TCP (the DMG's finger model is 40 mm long, 20 mm wide), which pushes
    the slab out of the grasp (docs/tuning.md#gripper-margin).
    """
    box = env_object("box")  # 60 x 40 x 30 mm
    pts = box.surface_points
    # across the 30 mm height, fingertips 10 mm in from the x = 60 mm end, base outside
    pose = _pose(
        np.array([0.0, 0.0, 1.0]), np.array([-1.0, 0.0, 0.0]), np.array([0.05, 0.02, 0.015])
    )
    assert base_clear_over_turn(pts, pose, 0.0)
    for sign in (1.0, -1.0):
        assert base_clear_over_turn(pts, pose, sign * np.radians(15.0))
        assert not base_clear_over_turn(pts, pose, sign * np.radians(45.0))
        # the turn is checked along the way, not only at its end (a half turn ends clear)
        assert not base_clear_over_turn(pts, pose, sign * np.pi)
    # 30 mm in from the end the base (23.5 mm behind the TCP) is inside the box already
    deep_base = _pose(
        np.array([0.0, 0.0, 1.0]), np.array([-1.0, 0.0, 0.0]), np.array([0.03, 0.02, 0.015])
    )
    assert not base_clear_over_turn(pts, deep_base, 0.0)


def test_fingers_meet_base_beside_it_or_where_it_backs_off_to() -> None:
    eye = np.eye(3)
    holder = (np.zeros(3), eye)  # base box: x +-40, y +-25 mm, z -23.5 .. -99.5 mm
    # closed fingers (10 mm opening) 20 mm wide, 40 mm long: y from 26 mm, 3 mm margin
    assert fingers_meet_base((np.array([0.0, 0.036, -0.05]), eye), 0.01, holder)
    assert not fingers_meet_base((np.array([0.0, 0.045, -0.05]), eye), 0.01, holder)
    # fingers 100 mm behind the holder's base: met only if the holder backs off that far
    behind = (np.array([0.0, 0.0, -0.17]), eye)
    assert not fingers_meet_base(behind, 0.01, holder)
    assert fingers_meet_base(behind, 0.01, holder, retreat_m=0.1)


def test_push_approach_refused_where_the_fingers_land_on_a_higher_step() -> None:
    """Stairs: a push point on the low step 6 mm from the tall block's wall (x = 30 mm)."""
    from types import SimpleNamespace

    from dmg_gym.envs.inhand.feasibility import PushFeasibility
    from dmg_gym.robot.push_points import fingertip_push_pose

    stairs = env_object("stairs")
    fake = SimpleNamespace(obj=stairs)
    here = (np.zeros(3), np.eye(3))  # object frame = world
    down, across = np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])

    def clear(x: float, points: np.ndarray = PUSHER_FINGER_POINTS) -> bool:
        contact = fingertip_push_pose(np.array([x, 0.035, 0.01]), down, across)
        standoff = (contact[0] - 0.05 * contact[1][:, 2], contact[1])
        return PushFeasibility.approach_clear(fake, standoff, contact, here, points)  # type: ignore[arg-type]

    near = np.array([0.036, 0.035, 0.01])
    assert flat_patch(stairs, near, np.array([0.0, 0.0, 1.0]))  # the patch test passes
    assert not clear(0.036)  # the 19 mm wide fingers reach over the wall
    assert clear(0.045)
    # for an arc push a finger side 1 mm from the wall (x = 30 + 9.5 + 1 mm) is refused
    # too: wedged fingers drag the object as the pusher leaves
    # (docs/tuning.md#arc-pusher-side-margin)
    assert clear(0.0405) and not clear(0.0405, ARC_PUSHER_FINGER_POINTS)
    assert clear(0.0425, ARC_PUSHER_FINGER_POINTS)


@pytest.mark.sim
def test_the_turn_whose_pusher_fingers_sit_in_a_notch_is_refused(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Stairs seed 48, -30 deg: the only arc push point has the finger sides on a step.

    Without the side shell (the slides' finger points) the turn is accepted, and makes
    -29.95 deg before the pusher, leaving, drags the slab out of the grasp.
    """
    import math

    import gymnasium as gym

    import dmg_gym  # noqa: F401
    import dmg_gym.envs.inhand.feasibility as feasibility

    e = gym.make("dmg_gym/YumiInHand-v0", object="stairs", drags=False)  # arc pushes only
    e.reset(seed=48)
    u = e.unwrapped
    assert not u.rotation_feasible(math.radians(-30.0))
    monkeypatch.setattr(feasibility, "ARC_PUSHER_FINGER_POINTS", PUSHER_FINGER_POINTS)
    u.executor.clear_cache()  # the cached answers are the old constant's
    assert u.rotation_feasible(math.radians(-30.0))
    e.close()


def test_curved_slide_accepted_only_with_the_curved_face_tolerances() -> None:
    cyl = env_object("cylinder")  # diameter 40 mm, axis z from 0 to 60 mm
    # closing across the diameter (x), approach radial (+y): G's y axis is -z (the axis)
    grasp = _pose(np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0, 0, 0.03]))
    curved = {"width_tol_m": 0.003, "max_normal_angle_rad": np.radians(20.0)}
    along_axis, off_axis, far_off = (np.array([0.0, 0.01, 0.0]), [0, 0, 0.002], [0, 0, 0.01])
    assert contact_stays_on_face(cyl, grasp, along_axis, 0.04)  # straight lines of the side
    # 2 mm off the axis line: chords 1.8 mm shorter at the 4 mm margin points
    assert not contact_stays_on_face(cyl, grasp, np.array(off_axis), 0.04)
    assert contact_stays_on_face(cyl, grasp, np.array(off_axis), 0.04, **curved)
    # 10 mm off: an 11 mm shorter chord and normals 44 deg off the closing axis
    assert not contact_stays_on_face(cyl, grasp, np.array(far_off), 0.04, **curved)


def test_grippers_come_in_narrowed_where_the_open_fingers_would_touch() -> None:
    """A grasp next to the stairs' step: the fingers opened to 50 mm land on the step."""
    from dmg_gym.envs.common.candidates import grasp_candidates
    from dmg_gym.envs.common.object_cache import env_object
    from dmg_gym.envs.common.push_geometry import fingers_clear
    from dmg_gym.envs.inhand.regrasp import NARROW_CLEARANCE_M, OPEN_WIDTH_M, approach_width

    stairs = env_object("stairs", None)
    c = grasp_candidates(stairs, rear_clearance_m=0.0205)
    widths = [
        approach_width(stairs, p, w) for p, w in zip(c.poses_in_object, c.openings_m, strict=True)
    ]
    narrowed = [i for i, w in enumerate(widths) if w is not None and w < OPEN_WIDTH_M]
    assert narrowed and sum(w == OPEN_WIDTH_M for w in widths) > len(narrowed)
    for i in narrowed[:: max(1, len(narrowed) // 10)]:
        p, w = c.poses_in_object[i], float(c.openings_m[i])
        assert not fingers_clear(stairs, p, OPEN_WIDTH_M) and fingers_clear(stairs, p, widths[i])
        assert widths[i] == pytest.approx(w + 2 * NARROW_CLEARANCE_M)
    box = env_object("box", None)
    b = grasp_candidates(box)
    assert all(
        approach_width(box, p, w) == OPEN_WIDTH_M
        for p, w in zip(b.poses_in_object[::20], b.openings_m[::20], strict=True)
    )


def test_slide_along_the_mug_handle_from_a_grasp_at_its_outer_edge() -> None:
    """A grasp 1.3 mm inside the handle's outer edge slides along the straight bar.

    The mug's outer bar (``planners/mesh/objects.py``) spans x = 52.3 .. 63.3 mm, its outer face
    straight from z = 26 to 84 mm, both side faces planar at y = +-7 mm. Held across them at
    x = 62 mm, fingers pointing into the cup (-x), the slide check's margin point 4 mm
    toward the palm (x = 66 mm) is off the bar before any slide, as it is for most of the
    env's mug candidates. A 10 mm slide along the bar keeps every other closing ray on the
    side faces and must pass; a slide that takes the contact off the outer edge (2 mm
    outward, x = 64 mm) or one that loses a margin point that closes now (8 mm inward: the
    point 4 mm ahead, x = 50 mm, lies in the handle's hole) must not.
    """
    from dmg_gym.envs.common.candidates import grasp_candidates
    from dmg_gym.envs.inhand.feasibility import SLIDE_WIDTH_TOL_M, slide_keeps_grasp

    mug = env_object("mug", None)
    grasp = _pose(
        np.array([0.0, 1.0, 0.0]), np.array([-1.0, 0.0, 0.0]), np.array([0.062, 0, 0.055])
    )
    along_bar = np.array([0.0, 0.01, 0.0])  # G's y axis is -z: down the bar to z = 45 mm
    assert np.allclose(grasp[:3, 1], [0.0, 0.0, -1.0])
    assert not contact_stays_on_face(mug, grasp, along_bar, 0.014, width_tol_m=SLIDE_WIDTH_TOL_M)
    assert slide_keeps_grasp(mug, grasp, along_bar, 0.014)
    assert slide_keeps_grasp(mug, grasp, -along_bar, 0.014)  # up to z = 65 mm
    assert not slide_keeps_grasp(mug, grasp, np.array([0.0, 0.0, -0.002]), 0.014)
    assert not slide_keeps_grasp(mug, grasp, np.array([0.0, 0.0, 0.008]), 0.014)
    # not moving cannot move a grasp off its faces: every candidate accepts a zero slide
    c = grasp_candidates(mug, rear_clearance_m=0.0205)
    assert all(
        slide_keeps_grasp(mug, p, np.zeros(3), float(o))
        for p, o in zip(c.poses_in_object, c.openings_m, strict=True)
    )


def test_translation_push_points_need_a_flat_patch_the_pusher_can_hold() -> None:
    """The mug's 4 mm rim is no face to push on; the handle's 14 mm wide top arm is.

    Design numbers (``planners/mesh/objects.py``): the cup's outer radius is 43.9 mm, its wall
    4 mm, its rim at z = 104.8 mm; the handle's top face at z = 90 mm is 14 mm across
    (y = +-7 mm) over its arm, x = 43.9 .. 57 mm before the outer corner. On the rim a
    patch 3 mm around the point reaches into the cavity (and off the outer wall), so
    ``translation_feasible`` refuses a slide pushed there (a pusher there slips off the
    rim, docs/tuning.md#push-patch).
    """
    from dmg_gym.envs.inhand.feasibility import PUSH_PATCH_HALF_M

    mug = env_object("mug", None)
    up = np.array([0.0, 0.0, 1.0])
    rim = np.array([-0.0419, 0.0, 0.1048])  # mid-wall at the -x side, 2 mm from either edge
    handle_top = np.array([0.050, 0.0, 0.090])
    assert not flat_patch(mug, rim, up, half_size_m=PUSH_PATCH_HALF_M)
    assert flat_patch(mug, handle_top, up, half_size_m=PUSH_PATCH_HALF_M)
    assert not flat_patch(mug, handle_top, up, half_size_m=0.008)  # wider than the arm


def test_closed_fingers_clear_only_where_the_finger_sides_miss_the_object() -> None:
    """Tips across a 40 mm box: the fingers' boxes (4-10 mm outside the tips) are clear.

    Widen the box to 52 mm from 15 mm behind the TCP (a handle widening towards the cup):
    the finger boxes, reaching 34 mm back, lie inside it there; 20 mm farther forward they
    end 1 mm in front of the widening. Empty input gives an empty answer.
    """
    from types import SimpleNamespace

    import trimesh

    from dmg_gym.envs.common.candidates import closed_fingers_clear

    slab = trimesh.creation.box((0.040, 0.030, 0.060))
    wide = trimesh.creation.box((0.052, 0.030, 0.030))
    wide.apply_translation((0.0, 0.0, -0.030))  # z from -45 to -15 mm
    poses = np.eye(4)[None]  # closing along x, approach along +z, TCP at the box centre
    width = np.array([0.040])
    assert closed_fingers_clear(SimpleNamespace(mesh=slab), poses, width).tolist() == [True]
    stepped = trimesh.boolean.union([slab, wide])
    assert closed_fingers_clear(SimpleNamespace(mesh=stepped), poses, width).tolist() == [False]
    # the same grasp 20 mm forward: the finger boxes end 34 mm behind it, at z = -14 mm
    ahead = poses.copy()
    ahead[0, 2, 3] = 0.020
    assert closed_fingers_clear(SimpleNamespace(mesh=stepped), ahead, width).tolist() == [True]
    empty = closed_fingers_clear(SimpleNamespace(mesh=slab), np.zeros((0, 4, 4)), np.zeros(0))
    assert empty.shape == (0,)


def test_segment_clearance_is_the_distance_to_the_nearest_point() -> None:
    from dmg_gym.robot.push_approach import segment_clearance

    a, b = np.zeros(3), np.array([1.0, 0.0, 0.0])
    points = np.array([[0.5, 0.3, 0.0], [-0.4, 0.0, 0.0], [1.2, 0.0, 0.1]])
    # beside the middle: 0.3; before the start: 0.4; beyond the end: |(0.2, 0, 0.1)|
    assert segment_clearance(a, b, points) == pytest.approx(np.hypot(0.2, 0.1))
    assert segment_clearance(a, b, points[:2]) == pytest.approx(0.3)
    assert segment_clearance(a, b, np.zeros((0, 3))) == float("inf")
    assert segment_clearance(a, a, points[1:2]) == pytest.approx(0.4)  # a point segment


@pytest.mark.sim
def test_pusher_links_meet_an_object_put_on_its_forearm() -> None:
    """The object where the pusher's forearm is: not clear; a metre above: clear."""
    import gymnasium as gym
    import mujoco

    import dmg_gym  # noqa: F401

    env = gym.make("dmg_gym/YumiInHand-v0", object="box", task="in-hand")
    try:
        env.reset(seed=0)
        ex = env.unwrapped.executor
        m, d = ex.ctl.model, ex.ctl.data
        q = d.qpos[ex.ctl.tracker.ik[ex.pusher].qpos_adr].copy()
        forearm = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{ex.pusher}/link_4")
        on_forearm = (d.xpos[forearm].copy(), np.eye(3))
        assert not ex.links_clear(q, d, on_forearm)
        assert ex.links_clear(q, d, (d.xpos[forearm] + np.array([0.0, 0.0, 1.0]), np.eye(3)))
        fingers = set(ex.arm_geoms(ex.pusher)) - set(ex.link_geoms(ex.pusher))
        bodies = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g]) for g in fingers}
        side = ex.pusher
        assert bodies == {f"{side}/finger_l", f"{side}/finger_r", f"{side}/gripper_base"}
    finally:
        env.close()


@pytest.mark.sim
def test_pusher_goes_home_round_an_object_it_is_below() -> None:
    """A pusher below the held object goes home without its TCP passing through it."""
    import gymnasium as gym

    import dmg_gym  # noqa: F401
    from dmg_gym.envs.inhand.primitives import HOME_PATH_CLEARANCE_M
    from dmg_gym.robot.push_approach import segment_clearance

    env = gym.make("dmg_gym/YumiInHand-v0", object="box", task="in-hand")
    try:
        env.reset(seed=0)
        ex = env.unwrapped.executor
        o_pos, o_mat = ex.ctl.object_pose()
        surface = o_pos + ex.obj.surface_points @ o_mat.T
        below = o_pos + np.array([0.0, 0.0, -0.09])
        assert (
            segment_clearance(below, below + np.array([0.0, 0.0, 0.3]), surface)
            < HOME_PATH_CLEARANCE_M
        )
        ex.ctl.move_to(ex.pusher, below)
        path: list[np.ndarray] = []
        inner = ex.ctl.tracker.step

        def step(*a, **k):
            out = inner(*a, **k)
            path.append(ex.ctl.tracker.tcp_pose(ex.pusher)[0].copy())
            return out

        ex.ctl.tracker.step = step
        ex._pusher_home()
        o_pos, o_mat = ex.ctl.object_pose()
        surface = o_pos + ex.obj.surface_points @ o_mat.T
        gaps = [segment_clearance(p, p, surface) for p in path[:: max(1, len(path) // 200)]]
        assert min(gaps) > 0.015  # the fingers' half-width: they never sweep the object
        home = ex.homes[ex.pusher][0]
        assert np.linalg.norm(path[-1] - home) < 0.01 or ex.parked(home) is not None
        assert env.unwrapped._get_obs()["observation"][13] > 0.0  # still held
    finally:
        env.close()
