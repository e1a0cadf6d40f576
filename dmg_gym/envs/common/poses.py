"""Arm poses of the push setups: the holding TCP pose, pusher poses, and IK to reach them."""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.ik import ArmIK
from dmg_gym.robot.kinematics import Side, arm_joints
from dmg_gym.robot.model import arm_names

FloatArray = npt.NDArray[np.float64]

#: Pusher finger ends lie this far beyond the pusher's TCP along its approach axis, m
#: (finger box end 0.0295 m vs fingertip centre 0.0235 m up the finger).
PUSHER_FACE_AHEAD_M = 0.006


def other_side(side: Side) -> Side:
    """The other arm."""
    return "left" if side == "right" else "right"


def holding_tcp_pose(side: Side, pos: npt.ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
    """TCP pose of the holding gripper, world frame.

    The closing axis ``x`` points down (the object's weight acts along it, so gravity does
    not make it slide or pivot in the grasp plane), the approach axis ``z`` points toward
    the other arm, so the grasp plane is horizontal and the pusher works from its own side.

    Args:
        side: Holding side.
        pos: (3,) TCP position, m; default (0.40, -0.05, 0.22) mirrored for the left arm.

    Returns:
        ``(pos (3,), mat (3, 3))``.
    """
    sign = -1.0 if side == "right" else 1.0
    p = np.array([0.40, 0.05 * sign, 0.22]) if pos is None else np.asarray(pos, dtype=np.float64)
    x = np.array([0.0, 0.0, -1.0])
    z = np.array([0.0, -sign, 0.0])
    return p, np.stack([x, np.cross(z, x), z], axis=1)


def pusher_tcp_pose(
    point: FloatArray, normal: FloatArray, x_hint: FloatArray, gap_m: float
) -> tuple[FloatArray, FloatArray]:
    """Pusher TCP pose putting its (closed) finger ends flat on a surface point.

    Args:
        point: (3,) push point, world, m.
        normal: (3,) outward unit surface normal there, world.
        x_hint: (3,) preferred pusher closing axis (made orthogonal to the approach axis).
        gap_m: Distance left between finger ends and surface, m.

    Returns:
        ``(pos (3,), mat (3, 3))``: approach axis ``z = -normal``.
    """
    z = -normal / np.linalg.norm(normal)
    x = x_hint - (x_hint @ z) * z
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return point + normal * (PUSHER_FACE_AHEAD_M + gap_m), np.stack([x, np.cross(z, x), z], axis=1)


def arm_ik(model: mujoco.MjModel, side: Side) -> ArmIK:
    """Position IK of one arm's TCP (joint speed limits of the YuMi)."""
    names = arm_names(side)
    return ArmIK(model, names.tcp_site, names.joints, [j.max_speed for j in arm_joints(side)])


def solve_tcp(
    ik: ArmIK, data: mujoco.MjData, pos: FloatArray, mat: FloatArray, tol_m: float = 0.001
) -> tuple[FloatArray, bool]:
    """Joint angles (7,) reaching a TCP pose from the state in ``data`` (not modified).

    Returns:
        ``(q, ok)``; ``ok`` if within ``tol_m`` and 0.02 rad.
    """
    res = ik.solve(data, pos, mat, pos_tol=1e-4, rot_tol=1e-3, max_iter=200)
    return res.q, bool(res.pos_error < tol_m and res.rot_error < 0.02)
