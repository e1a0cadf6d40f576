"""ECTS map (paper section VII-A) and coordinated motion of the two YuMi arms."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dmg_gym.robot.ects import ects_combine, ects_matrix, ects_split, shift_twist
from dmg_gym.robot.motions import DualArmController
from dmg_gym.sim.scene import build_scene
from planners.errors import InvalidParameterError


@pytest.mark.parametrize("alpha", [0.0, 0.25, 0.5, 1.0])
def test_split_inverts_the_paper_matrix(alpha: float) -> None:
    rng = np.random.default_rng(0)
    xa, xr = rng.normal(size=6), rng.normal(size=6)
    x1, x2 = ects_split(xa, xr, alpha)
    np.testing.assert_allclose(ects_matrix(alpha) @ np.concatenate([x1, x2]), np.r_[xa, xr])
    np.testing.assert_allclose(np.linalg.inv(ects_matrix(alpha)) @ np.r_[xa, xr], np.r_[x1, x2])
    back = ects_combine(x1, x2, alpha)
    np.testing.assert_allclose(np.concatenate(back), np.r_[xa, xr])


def test_alpha_extremes_move_one_arm() -> None:
    xr = np.array([0.05, 0, 0, 0, 0, 0.1])
    x1, x2 = ects_split(np.zeros(6), xr, 1.0)
    np.testing.assert_array_equal(x1, 0.0)
    np.testing.assert_array_equal(x2, xr)
    x1, x2 = ects_split(np.zeros(6), xr, 0.0)
    np.testing.assert_array_equal(x1, -xr)
    np.testing.assert_array_equal(x2, 0.0)


def test_bad_alpha_and_shapes_raise() -> None:
    with pytest.raises(InvalidParameterError):
        ects_split(np.zeros(6), np.zeros(6), 1.5)
    with pytest.raises(InvalidParameterError):
        ects_split(np.zeros(5), np.zeros(6), 0.5)


def test_shift_twist_rigid_body() -> None:
    tw = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 2.0])  # spin about z through the origin
    out = shift_twist(tw, [0, 0, 0], [0.1, 0, 0])
    np.testing.assert_allclose(out, [0, 0.2, 0, 0, 0, 2.0])


@pytest.fixture(scope="module")
def yumi() -> tuple[mujoco.MjModel, int]:
    model = build_scene("box")
    return model, model.key("home").id


@pytest.mark.parametrize("alpha", [1.0, 0.0, 0.5])
@pytest.mark.sim
def test_relative_motion_shared_by_alpha(yumi: tuple[mujoco.MjModel, int], alpha: float) -> None:
    model, key = yumi
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, key)
    data.qpos[model.joint("object").qposadr[0] + 2] = -0.5  # object out of the way (floor)
    ctl = DualArmController(model, data)
    tr = ctl.tracker
    p1, p2 = tr.tcp_pose("right")[0], tr.tcp_pose("left")[0]
    rel = np.array([0.0, 0.05, 0.0])  # left TCP 5 cm further from the right one, 5 cm/s
    res = ctl.move_to("left", tr.pos_des["left"] + rel, speed=0.05, alpha=alpha, other="right")
    d1 = tr.tcp_pose("right")[0] - p1
    d2 = tr.tcp_pose("left")[0] - p2
    np.testing.assert_allclose(d2 - d1, rel, atol=1e-3)
    np.testing.assert_allclose(d1, -(1 - alpha) * rel, atol=1e-3)
    np.testing.assert_allclose(d2, alpha * rel, atol=1e-3)
    assert res.max_tracking_error < 2e-3
