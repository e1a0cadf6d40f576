"""One rule for where the fingertips touch: the envs' grasp and the slide's feedback agree."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from dmg_gym.robot.gripper import fingertip_contacts_in_object


def test_contacts_of_tips_either_side_of_a_turned_object() -> None:
    """Tips 30 mm apart across an object turned 90 deg about z: contacts 10 mm each side."""
    r = 0.005
    obj_pos = np.array([0.4, 0.1, 0.2])
    obj_mat = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # Rz(90 deg)
    closing = np.array([0.0, 1.0, 0.0])  # world +y = object +x
    tips = obj_pos + np.array([[0.0, -0.015, 0.0], [0.0, 0.015, 0.0]])
    principal, secondary = fingertip_contacts_in_object(tips, r, closing, obj_pos, obj_mat)
    np.testing.assert_allclose(principal, [-0.010, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(secondary, [0.010, 0.0, 0.0], atol=1e-12)


@pytest.mark.sim
def test_inhand_env_grasp_is_the_contact_the_slide_controls() -> None:
    """achieved_goal's contacts are the controller's principal contact and the same rule."""
    env = gym.make("dmg_gym/YumiInHand-v0", object="box", task="in-hand")
    u: Any = env.unwrapped
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        np.testing.assert_allclose(
            obs["achieved_goal"][:3], u.ctl.principal_contact_in_object(u.first), atol=1e-12
        )
        d, tips = u.data, list(u.fingertip_geoms[u.first])
        closing = d.site_xmat[u.tcp_site[u.first]].reshape(3, 3)[:, 0]
        body = u.object_body
        principal, secondary = fingertip_contacts_in_object(
            d.geom_xpos[tips], u.fingertip_radius, closing, d.xpos[body], d.xmat[body]
        )
        np.testing.assert_allclose(obs["achieved_goal"][3:6], secondary, atol=1e-12)
        # the contacts lie on the box's faces, a gap apart across the grasp
        assert 0.0 < float(np.linalg.norm(principal - secondary)) < 0.06
    env.close()


@pytest.mark.sim
def test_push_env_fast_tip_rows_follow_the_same_rule() -> None:
    """YumiPush-v0's per-step float arithmetic gives the contacts of the shared rule."""
    env = gym.make("dmg_gym/YumiPush-v0")
    u: Any = env.unwrapped
    env.reset(seed=3)
    for _ in range(5):
        env.step(env.action_space.sample())
        rows = u._tip_rows()
        d, h = u.data, u.holding_side
        closing = d.site_xmat[u.tcp_site[h]].reshape(3, 3)[:, 0]
        body = u.object_body
        principal, secondary = fingertip_contacts_in_object(
            d.geom_xpos[list(u.fingertip_geoms[h])],
            u.fingertip_radius,
            closing,
            d.xpos[body],
            d.xmat[body],
        )
        np.testing.assert_allclose(rows[0], principal, atol=1e-12)
        np.testing.assert_allclose(rows[1], secondary, atol=1e-12)
    env.close()


def test_candidate_grasps6_put_the_principal_contact_on_the_surface() -> None:
    """Box: every candidate's (6,) grasp has its contact on the surface, fingers unit."""
    import trimesh

    from dmg_gym.envs.common.candidates import grasp_candidates
    from dmg_gym.envs.common.object_cache import env_object

    obj = env_object("box")
    c = grasp_candidates(obj)
    g = c.grasps6()
    assert g.shape == (len(c.openings_m), 6)
    _, dist, _ = trimesh.proximity.closest_point(obj.mesh, g[:, :3])
    assert float(np.max(dist)) < 1e-6
    np.testing.assert_allclose(np.linalg.norm(g[:, 3:6], axis=1), 1.0, atol=1e-9)
    # the secondary contact, one opening along x_G, is on the surface too
    far = g[:, :3] + c.openings_m[:, None] * c.poses_in_object[:, :3, 0]
    assert float(np.max(trimesh.proximity.closest_point(obj.mesh, far)[1])) < 1e-6
