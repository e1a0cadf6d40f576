"""Put an object straight into a gripper's grasp (for tests and episode resets)."""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]


def object_in_tcp(
    contact_a: npt.ArrayLike, contact_b: npt.ArrayLike, approach: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Pose of the object frame in the TCP frame for a grasp at two object points.

    The TCP x axis (closing axis) runs from ``contact_a`` to ``contact_b``, the TCP sits at
    their midpoint, and the TCP z axis (approach, palm to fingertips) is ``approach`` made
    orthogonal to x.

    Args:
        contact_a: (3,) contact of the finger on the TCP's -x side, object frame, m.
        contact_b: (3,) contact on the +x side, object frame, m.
        approach: (3,) approach direction in the object frame.

    Returns:
        ``(pos (3,), mat (3, 3))``: object origin and axes in the TCP frame.
    """
    a = np.asarray(contact_a, dtype=np.float64)
    b = np.asarray(contact_b, dtype=np.float64)
    x = b - a
    if np.linalg.norm(x) < 1e-6:
        raise InvalidParameterError("grasp contacts must be distinct points")
    x /= np.linalg.norm(x)
    z = np.asarray(approach, dtype=np.float64)
    z = z - x * float(z @ x)
    if np.linalg.norm(z) < 1e-6:
        raise InvalidParameterError("approach must not be parallel to the grasp axis")
    z /= np.linalg.norm(z)
    tcp_in_obj = np.column_stack([x, np.cross(z, x), z])  # TCP axes in the object frame
    mat = tcp_in_obj.T
    return -mat @ ((a + b) / 2.0), mat


def place_in_grasp(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    tcp_site: str,
    finger_joints: tuple[str, str],
    contact_a: npt.ArrayLike,
    contact_b: npt.ArrayLike,
    approach: npt.ArrayLike,
    object_joint: str = "object",
    clearance: float = 0.001,
) -> float:
    """Teleport the free object into the open grasp of a gripper.

    The fingers are set to the grasp width plus ``clearance``; close the gripper afterwards.

    Args:
        model: Compiled scene.
        data: State to modify (kinematics are recomputed).
        tcp_site: TCP site name of the gripper.
        finger_joints: Its two finger slide joints.
        contact_a: (3,) first contact, object frame, m.
        contact_b: (3,) second contact, object frame, m.
        approach: (3,) approach direction in the object frame.
        object_joint: Free joint of the object.
        clearance: Extra opening, m.

    Returns:
        The grasp width (distance between the contacts), m.
    """
    mujoco.mj_kinematics(model, data)
    rel_pos, rel_mat = object_in_tcp(contact_a, contact_b, approach)
    site = model.site(tcp_site).id
    tp = data.site_xpos[site]
    tm = data.site_xmat[site].reshape(3, 3)
    pos = tp + tm @ rel_pos
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (tm @ rel_mat).reshape(-1))
    jnt = model.joint(object_joint)
    adr, dof = int(jnt.qposadr[0]), int(jnt.dofadr[0])
    data.qpos[adr : adr + 3] = pos
    data.qpos[adr + 3 : adr + 7] = quat
    data.qvel[dof : dof + 6] = 0.0
    width = float(np.linalg.norm(np.asarray(contact_b, float) - np.asarray(contact_a, float)))
    for name in finger_joints:
        data.qpos[model.joint(name).qposadr[0]] = (width + clearance) / 2.0
    mujoco.mj_forward(model, data)
    return width
