"""Which geoms belong to an arm, and whether an arm at a joint state meets the object or world."""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.kinematics import Side

FloatArray = npt.NDArray[np.float64]


def arm_geoms(model: mujoco.MjModel, side: Side) -> npt.NDArray[np.int64]:
    """Geom ids of the bodies of one arm (names ``{side}/...``), its gripper included."""
    prefix = f"{side}/"
    ids = [
        g
        for g in range(model.ngeom)
        if (
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]) or ""
        ).startswith(prefix)
    ]
    return np.asarray(ids, dtype=np.int64)


def arm_collides(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    geoms: npt.NDArray[np.int64],
    ignore: npt.NDArray[np.int64],
) -> bool:
    """Whether an arm's geoms penetrate anything but ``ignore`` (e.g. the object) at ``qpos``.

    Runs MuJoCo's position stage (kinematics and collision) on ``data``.
    """
    mujoco.mj_fwdPosition(model, data)
    n = data.ncon
    if n == 0:
        return False
    g1 = data.contact.geom1[:n]
    g2 = data.contact.geom2[:n]
    hit = (np.isin(g1, geoms) & ~np.isin(g2, ignore)) | (np.isin(g2, geoms) & ~np.isin(g1, ignore))
    return bool((hit & (data.contact.dist[:n] < 0.0)).any())


def gripper_geoms(model: mujoco.MjModel, side: Side) -> npt.NDArray[np.int64]:
    """Geom ids of one gripper: base and fingers, tips included.

    The bodies ``{side}/gripper_*`` and ``{side}/finger_*``.
    """
    prefixes = (f"{side}/finger", f"{side}/gripper")
    ids = [
        g
        for g in range(model.ngeom)
        if (
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]) or ""
        ).startswith(prefixes)
    ]
    return np.asarray(ids, dtype=np.int64)


def set_free_pose(
    model: mujoco.MjModel, data: mujoco.MjData, body: int, pos: FloatArray, mat: FloatArray
) -> None:
    """Put the free-jointed ``body`` at world pose ``(pos (3,), mat (3, 3))`` in ``data.qpos``."""
    adr = int(model.jnt_qposadr[model.body_jntadr[body]])
    data.qpos[adr : adr + 3] = pos
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(mat, dtype=np.float64).reshape(9))
    data.qpos[adr + 3 : adr + 7] = quat


def links_meet(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    links: npt.NDArray[np.int64],
    others: npt.NDArray[np.int64],
) -> bool:
    """Whether any geom of ``links`` penetrates one of ``others`` at ``data.qpos``.

    Runs MuJoCo's position stage (kinematics and collision) on ``data``.
    """
    mujoco.mj_fwdPosition(model, data)
    n = data.ncon
    if n == 0:
        return False
    g1 = data.contact.geom1[:n]
    g2 = data.contact.geom2[:n]
    hit = (np.isin(g1, links) & np.isin(g2, others)) | (np.isin(g2, links) & np.isin(g1, others))
    return bool((hit & (data.contact.dist[:n] < 0.0)).any())
