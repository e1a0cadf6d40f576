"""Which geoms belong to an arm, and whether an arm at a joint state meets the object or world."""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.kinematics import Side

FloatArray = npt.NDArray[np.float64]


def body_geoms(model: mujoco.MjModel, *prefixes: str) -> npt.NDArray[np.int64]:
    """Geom ids of the bodies whose names start with one of ``prefixes``."""
    ids = [
        g
        for g in range(model.ngeom)
        if (
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]) or ""
        ).startswith(prefixes)
    ]
    return np.asarray(ids, dtype=np.int64)


def arm_geoms(model: mujoco.MjModel, side: Side) -> npt.NDArray[np.int64]:
    """Geom ids of the bodies of one arm (names ``{side}/...``), its gripper included."""
    return body_geoms(model, f"{side}/")


def gripper_geoms(model: mujoco.MjModel, side: Side) -> npt.NDArray[np.int64]:
    """Geom ids of one gripper: base and fingers, tips included.

    The bodies ``{side}/gripper_*`` and ``{side}/finger_*``.
    """
    return body_geoms(model, f"{side}/finger", f"{side}/gripper")


def _penetrations(
    model: mujoco.MjModel, data: mujoco.MjData
) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int32]]:
    """Runs MuJoCo's position stage on ``data``; the geom pairs that penetrate."""
    mujoco.mj_fwdPosition(model, data)
    n = data.ncon
    deep = data.contact.dist[:n] < 0.0
    return data.contact.geom1[:n][deep], data.contact.geom2[:n][deep]


def arm_collides(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    geoms: npt.NDArray[np.int64],
    ignore: npt.NDArray[np.int64],
) -> bool:
    """Whether an arm's geoms penetrate anything but ``ignore`` (e.g. the object) at ``qpos``.

    Runs MuJoCo's position stage (kinematics and collision) on ``data``.
    """
    g1, g2 = _penetrations(model, data)
    hit = (np.isin(g1, geoms) & ~np.isin(g2, ignore)) | (np.isin(g2, geoms) & ~np.isin(g1, ignore))
    return bool(hit.any())


def links_meet(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    links: npt.NDArray[np.int64],
    others: npt.NDArray[np.int64],
) -> bool:
    """Whether any geom of ``links`` penetrates one of ``others`` at ``data.qpos``.

    Runs MuJoCo's position stage (kinematics and collision) on ``data``.
    """
    g1, g2 = _penetrations(model, data)
    hit = (np.isin(g1, links) & np.isin(g2, others)) | (np.isin(g2, links) & np.isin(g1, others))
    return bool(hit.any())


def set_free_pose(
    model: mujoco.MjModel, data: mujoco.MjData, body: int, pos: FloatArray, mat: FloatArray
) -> None:
    """Put the free-jointed ``body`` at world pose ``(pos (3,), mat (3, 3))`` in ``data.qpos``."""
    adr = int(model.jnt_qposadr[model.body_jntadr[body]])
    data.qpos[adr : adr + 3] = pos
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(mat, dtype=np.float64).reshape(9))
    data.qpos[adr + 3 : adr + 7] = quat
