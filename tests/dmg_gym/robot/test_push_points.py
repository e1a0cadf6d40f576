"""Push points of Fig. 10 on the box (known faces) and the pusher's tip-first pose."""

from __future__ import annotations

import numpy as np
import pytest

from dmg_gym.robot.push_points import (
    FINGER_END_OFFSET,
    fingertip_push_pose,
    rotation_push_point,
    translation_push_point,
)
from planners.errors import InvalidParameterError
from planners.mesh.objects import load_builtin

BOX = load_builtin("box")  # 60 x 40 x 30 mm, corner at the origin


def test_translation_push_point_is_where_the_line_leaves_the_box() -> None:
    pp = translation_push_point(BOX, (0.015, 0.02, 0.01), (1.0, 0.0, 0.0))
    np.testing.assert_allclose(pp.point, (0.06, 0.02, 0.01), atol=1e-9)
    np.testing.assert_allclose(pp.normal, (1.0, 0.0, 0.0), atol=1e-9)
    pp = translation_push_point(BOX, (0.015, 0.02, 0.01), (0.0, 0.0, 2.0))
    np.testing.assert_allclose(pp.point, (0.015, 0.02, 0.03), atol=1e-9)


def test_rotation_push_point_side_follows_the_sign_of_the_angle() -> None:
    # grasp axis +y, finger along +z: the line along x at z = 0.01 + d_p
    args = ((0.015, 0.02, 0.01), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    a = rotation_push_point(BOX, *args, angle=-0.5, d_p=0.015)
    b = rotation_push_point(BOX, *args, angle=0.5, d_p=0.015)
    np.testing.assert_allclose(a.point, (0.06, 0.02, 0.025), atol=1e-9)  # the x = 60 mm face
    np.testing.assert_allclose(b.point, (0.0, 0.02, 0.025), atol=1e-9)
    # pushing along -normal at a gives torque about +y of the sign of the angle
    lever = a.point - np.array(args[0])
    assert np.cross(lever, -a.normal)[1] < 0.0
    with pytest.raises(InvalidParameterError):
        rotation_push_point(BOX, *args, angle=0.0, d_p=0.015)


def test_fingertip_pose_puts_the_finger_ends_on_the_point() -> None:
    pos, mat = fingertip_push_pose((0.4, 0.0, 0.2), (0.0, 0.0, -2.0), (1.0, 0.0, 0.3))
    np.testing.assert_allclose(mat[:, 2], (0, 0, -1.0))
    np.testing.assert_allclose(mat[:, 0], (1.0, 0, 0))
    np.testing.assert_allclose(mat.T @ mat, np.eye(3), atol=1e-12)
    assert np.linalg.det(mat) > 0.0
    np.testing.assert_allclose(pos + mat[:, 2] * FINGER_END_OFFSET, (0.4, 0.0, 0.2))
