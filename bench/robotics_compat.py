"""Run Gymnasium-Robotics 1.4 on MuJoCo 4: its joint helpers compare numpy ints to enums.

``gymnasium_robotics.utils.mujoco_utils`` reads ``model.jnt_type[id]`` (a ``numpy.int32``)
and compares it with ``mujoco.mjtJoint`` members, which MuJoCo 4's enums do not equal,
so every joint falls to ``assert joint_type in (HINGE, SLIDE)`` (HandManipulateBlock-v1
fails at reset). :func:`patch` replaces the four joint helpers with ones that compare
Python ints; nothing else of the library changes. Benchmark use only.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

#: qpos / qvel widths by joint type (free, ball, slide, hinge).
_QPOS = {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}
_QVEL = {int(mujoco.mjtJoint.mjJNT_FREE): 6, int(mujoco.mjtJoint.mjJNT_BALL): 3}


def _joint(model: Any, name: str, velocity: bool) -> tuple[int, int]:
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
        raise KeyError(f"joint {name!r} is not part of the model")
    kind = int(model.jnt_type[jid])
    if velocity:
        return int(model.jnt_dofadr[jid]), _QVEL.get(kind, 1)
    return int(model.jnt_qposadr[jid]), _QPOS.get(kind, 1)


def get_joint_qpos(model: Any, data: Any, name: str) -> np.ndarray:
    a, n = _joint(model, name, False)
    return data.qpos[a : a + n].copy()


def get_joint_qvel(model: Any, data: Any, name: str) -> np.ndarray:
    a, n = _joint(model, name, True)
    return data.qvel[a : a + n].copy()


def set_joint_qpos(model: Any, data: Any, name: str, value: Any) -> None:
    a, n = _joint(model, name, False)
    data.qpos[a : a + n] = np.asarray(value, dtype=np.float64).reshape(-1)[:n] if n > 1 else value


def set_joint_qvel(model: Any, data: Any, name: str, value: Any) -> None:
    a, n = _joint(model, name, True)
    data.qvel[a : a + n] = np.asarray(value, dtype=np.float64).reshape(-1)[:n] if n > 1 else value


def patch() -> bool:
    """Install the helpers in ``gymnasium_robotics.utils.mujoco_utils``; False if absent."""
    try:
        from gymnasium_robotics.utils import mujoco_utils
    except ImportError:
        return False
    for f in (get_joint_qpos, get_joint_qvel, set_joint_qpos, set_joint_qvel):
        setattr(mujoco_utils, f.__name__, f)
    return True
