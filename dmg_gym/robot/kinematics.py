"""Forward kinematics of one YuMi arm, straight from the yumi_description joint table.

This module is deliberately independent of the MJCF in ``assets/yumi/``: it rebuilds every
joint frame from the ``xyz`` + ``rpy`` numbers of ``shared/reference/yumi.md`` with plain
numpy homogeneous transforms, so the tests can check the MuJoCo model against it.

Conventions: lengths in metres, angles in radians, ``rpy`` is fixed-axis roll-pitch-yaw,
``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, and every joint rotates about its own local z axis.
Poses are 4x4 homogeneous transforms (float64) in the YuMi base frame (``yumi_base``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from planners.errors import InvalidParameterError

Side = Literal["left", "right"]

#: Sides of the robot, in the order used everywhere (qpos, ctrl).
SIDES: tuple[Side, Side] = ("left", "right")


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint of an arm as in the yumi_description table.

    Attributes:
        name: ABB joint name without side (``joint_1`` ... ``joint_7``).
        xyz: Joint-frame origin in the parent frame, metres, shape (3,).
        rpy: Fixed-axis roll, pitch, yaw of the joint frame in the parent frame, radians.
        lower: Lower joint limit, radians.
        upper: Upper joint limit, radians.
        max_speed: Maximum joint speed, rad/s.
    """

    name: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    lower: float
    upper: float
    max_speed: float

    def __post_init__(self) -> None:
        if not self.lower < self.upper:
            raise InvalidParameterError(
                f"joint {self.name}: lower limit {self.lower} must be below upper {self.upper}"
            )
        if self.max_speed <= 0.0:
            raise InvalidParameterError(f"joint {self.name}: max_speed must be positive")


_J1_RANGE = 2.94088
_J1_SPEED = 3.1416
_WRIST_SPEED = 6.9813

#: Joint 1 origin per side in the YuMi base frame (the only side-dependent row).
JOINT_1_ORIGIN: dict[Side, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "right": ((0.05355, -0.0725, 0.41492), (-0.9795, -0.5682, -2.3155)),
    "left": ((0.05355, 0.0725, 0.41492), (0.9781, -0.5716, 2.3180)),
}

#: Joints 2..6 of the chain (after joint 1), identical for both arms, in chain order
#: 2, 7, 3, 4, 5, 6 (ABB numbers the redundant third axis "7").
_DISTAL_JOINTS: tuple[JointSpec, ...] = (
    JointSpec("joint_2", (0.03, 0.0, 0.1), (1.5708, 0.0, 0.0), -2.50455, 0.75922, _J1_SPEED),
    JointSpec("joint_7", (-0.03, 0.17283, 0.0), (-1.5708, 0.0, 0.0), -_J1_RANGE, _J1_RANGE, 3.1416),
    JointSpec(
        "joint_3", (-0.04188, 0.0, 0.07873), (1.5708, -1.5708, 0.0), -2.15548, 1.39626, 3.1416
    ),
    JointSpec("joint_4", (0.0405, 0.16461, 0.0), (-1.5708, 0.0, 0.0), -5.06145, 5.06145, 6.9813),
    JointSpec("joint_5", (-0.027, 0.0, 0.10039), (1.5708, 0.0, 0.0), -1.53589, 2.40855, 6.9813),
    JointSpec("joint_6", (0.027, 0.029, 0.0), (-1.5708, 0.0, 0.0), -3.99680, 3.99680, _WRIST_SPEED),
)

#: Flange (link_7) to gripper base: xyz, rpy.
FLANGE_TO_GRIPPER_BASE: tuple[tuple[float, float, float], tuple[float, float, float]] = (
    (0.0, 0.0, 0.007),
    (0.0, 0.0, float(np.pi)),
)

#: Finger joint frames in the gripper base frame (xyz, rpy): finger_r, finger_l.
FINGER_R_ORIGIN: tuple[tuple[float, float, float], tuple[float, float, float]] = (
    (0.0, -0.0065, 0.0837),
    (0.0, 0.0, 0.0),
)
FINGER_L_ORIGIN: tuple[tuple[float, float, float], tuple[float, float, float]] = (
    (0.0, 0.0065, 0.0837),
    (0.0, 0.0, float(np.pi)),
)

#: Finger stroke per finger, metres (opening = sum of both = 0 .. 0.050 m).
FINGER_STROKE = 0.025

#: Maximum grip force of the Smart gripper, newtons.
MAX_GRIP_FORCE = 20.0

#: Height of the fingertip centre (our TCP) above the gripper base, metres: the finger joint
#: frame (0.0837) plus the fingertip centre 0.0235 up the finger, which puts the TCP at
#: 0.1142 m from the flange, the ABB standard-tool TCP.
TCP_IN_GRIPPER_BASE_Z = 0.0837 + 0.0235


def arm_joints(side: Side) -> tuple[JointSpec, ...]:
    """The seven joints of one arm in chain order (1, 2, 7, 3, 4, 5, 6).

    Args:
        side: ``"left"`` or ``"right"``.

    Returns:
        Seven :class:`JointSpec`, the first carrying the side's joint-1 origin.
    """
    if side not in JOINT_1_ORIGIN:
        raise InvalidParameterError(f"side must be 'left' or 'right', got {side!r}")
    xyz, rpy = JOINT_1_ORIGIN[side]
    first = JointSpec("joint_1", xyz, rpy, -_J1_RANGE, _J1_RANGE, _J1_SPEED)
    return (first, *_DISTAL_JOINTS)


def rpy_to_matrix(rpy: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Rotation matrix of fixed-axis roll-pitch-yaw, ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``.

    Args:
        rpy: (roll, pitch, yaw) in radians, shape (3,).

    Returns:
        Rotation matrix, shape (3, 3), float64.
    """
    r, p, y = np.asarray(rpy, dtype=np.float64)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def matrix_to_quat(rot: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) of a rotation matrix, with w >= 0.

    Args:
        rot: Rotation matrix, shape (3, 3).

    Returns:
        Quaternion in MuJoCo's (w, x, y, z) order, shape (4,), float64.
    """
    m = np.asarray(rot, dtype=np.float64)
    tr = np.trace(m)
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array(
            [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        )
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array(
            [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
        )
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array(
            [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
        )
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array(
            [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
        )
    q /= np.linalg.norm(q)
    return q if q[0] >= 0.0 else -q


def rpy_to_quat(rpy: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Quaternion (w, x, y, z) of fixed-axis roll-pitch-yaw (the MJCF ``quat`` of a frame).

    Args:
        rpy: (roll, pitch, yaw) in radians, shape (3,).

    Returns:
        Unit quaternion, shape (4,), float64, w >= 0.
    """
    return matrix_to_quat(rpy_to_matrix(rpy))


def transform(xyz: npt.ArrayLike, rpy: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Homogeneous transform of a frame given by its origin and fixed-axis rpy.

    Args:
        xyz: Origin, metres, shape (3,).
        rpy: Roll, pitch, yaw, radians, shape (3,).

    Returns:
        4x4 transform (float64) mapping child-frame coordinates to parent-frame ones.
    """
    out = np.eye(4)
    out[:3, :3] = rpy_to_matrix(rpy)
    out[:3, 3] = np.asarray(xyz, dtype=np.float64)
    return out


def rot_z(angle: float) -> npt.NDArray[np.float64]:
    """Homogeneous rotation about the local z axis (a revolute joint at ``angle`` rad)."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    return out


@dataclass(frozen=True)
class ArmPoses:
    """Poses of one arm's frames in the YuMi base frame, each a 4x4 float64 transform.

    Attributes:
        links: The seven link frames (after each joint's rotation) in chain order, shape
            (7, 4, 4); ``links[-1]`` is the flange (link_7).
        gripper_base: Gripper base frame, shape (4, 4).
        tcp: Tool centre point between the fingertips (gripper base orientation), (4, 4).
    """

    links: npt.NDArray[np.float64]
    gripper_base: npt.NDArray[np.float64]
    tcp: npt.NDArray[np.float64]

    @property
    def flange(self) -> npt.NDArray[np.float64]:
        """Flange (link_7) pose, shape (4, 4)."""
        return self.links[-1]


def arm_fk(side: Side, q: npt.ArrayLike) -> ArmPoses:
    """Forward kinematics of one arm.

    Args:
        side: ``"left"`` or ``"right"``.
        q: Joint angles in chain order (joint 1, 2, 7, 3, 4, 5, 6), radians, shape (7,).

    Returns:
        The link, gripper base and TCP poses in the YuMi base frame.
    """
    angles = np.asarray(q, dtype=np.float64)
    if angles.shape != (7,):
        raise InvalidParameterError(f"q must have shape (7,), got {angles.shape}")
    frame = np.eye(4)
    links = np.empty((7, 4, 4))
    for i, (joint, angle) in enumerate(zip(arm_joints(side), angles, strict=True)):
        frame = frame @ transform(joint.xyz, joint.rpy) @ rot_z(float(angle))
        links[i] = frame
    gripper = frame @ transform(*FLANGE_TO_GRIPPER_BASE)
    tcp = gripper.copy()
    tcp[:3, 3] += gripper[:3, 2] * TCP_IN_GRIPPER_BASE_Z
    return ArmPoses(links=links, gripper_base=gripper, tcp=tcp)
