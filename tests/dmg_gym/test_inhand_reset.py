"""YumiInHand-v0 reset: the object starts held; wall grasps (a cup held across its rim)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from dmg_gym.envs.object_cache import env_object
from dmg_gym.envs.push_geometry import fingers_clear, grasp_candidates


@pytest.fixture(scope="module")
def mug_env():
    env = gym.make("dmg_gym/YumiInHand-v0", object="mug")
    yield env
    env.close()


def test_every_reset_starts_with_the_object_held(mug_env) -> None:
    # the mug's handle grasps: seeds 3, 5, 7 used to start with the mug on the table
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
    assert not np.any(default.openings_m < 0.006)  # outermost pairs only: handle, 8.8 mm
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


def test_wall_pairs_change_nothing_on_convex_objects() -> None:
    box = env_object("box", None)
    a, b = grasp_candidates(box), grasp_candidates(box, wall_pairs=True)
    np.testing.assert_array_equal(a.states, b.states)


def test_no_20mm_slide_exists_on_the_mug() -> None:
    """Why the mug has no 20 mm translation (its xfail): checked on every candidate.

    Handle grasps: no 20 mm slide in any grasp-plane direction keeps both fingers on the
    8.8 mm handle with the opening and normals the env's slides need. Rim grasps (4 mm
    wall, approach down into the cup): a slide 20 mm deeper puts the rim more than the
    gripper's 20.5 mm rear clearance behind the TCP; one 20 mm up leaves the rim; one
    20 mm along the rim turns the wall normal by more than the slides' 20 deg.
    """
    from dmg_gym.envs.inhand_feasibility import SLIDE_MAX_NORMAL_ANGLE_RAD, SLIDE_WIDTH_TOL_M
    from dmg_gym.envs.push_geometry import contact_stays_on_face, rear_clear_after

    mug = env_object("mug", None)
    c = grasp_candidates(mug, min_opening_m=0.003, rear_clearance_m=0.0205, wall_pairs=True)
    dirs = [np.array([0.0, np.sin(a), np.cos(a)]) for a in np.radians(np.arange(0, 360, 15))]
    rim_top = float(mug.mesh.vertices[:, 2].max())
    for pose, opening in zip(c.poses_in_object, c.openings_m, strict=True):
        if opening > 0.006:  # handle
            assert not any(
                contact_stays_on_face(
                    mug,
                    pose,
                    0.02 * d,
                    opening,
                    width_tol_m=SLIDE_WIDTH_TOL_M,
                    max_normal_angle_rad=SLIDE_MAX_NORMAL_ANGLE_RAD,
                )
                for d in dirs
            )
            continue
        assert not rear_clear_after(mug, pose, np.array([0.0, 0.0, 0.02]), 0.0, 0.0205)
        assert pose[2, 3] + 0.02 > rim_top - 0.001  # 20 mm up: at or past the rim
        radius = float(np.linalg.norm(pose[:2, 3]))
        assert 0.02 / radius > SLIDE_MAX_NORMAL_ANGLE_RAD  # along the rim
