"""Feasibility queries of YumiInHand-v0: whether a primitive is executable, without simulating."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.inhand_primitives import PrimitiveExecutor
from dmg_gym.envs.object_cache import EnvObject
from dmg_gym.robot.kinematics import Side
from planners.errors import DmgError
from planners.grasp_map import InfeasibleGrasp, map_grasp

FloatArray = npt.NDArray[np.float64]


class FeasibilityQueries:
    """``translation_feasible`` / ``rotation_feasible`` / ``regrasp_feasible`` (env mixin).

    The host env provides ``env_object``, ``executor``, ``first`` and ``_get_obs``.
    """

    env_object: EnvObject
    executor: PrimitiveExecutor
    first: Side
    _get_obs: Any

    def _regrasp_poses(self, regrasp: FloatArray) -> tuple[FloatArray, FloatArray] | None:
        """``T_O_G`` (4x4) of the second and first grippers' grasps of a regrasp action."""
        ctx = self.env_object.ctx
        try:
            return tuple(  # type: ignore[return-value]
                map_grasp(ctx, v[:3], direction_in_object=v[3:6]).grasp.pose_in_object()
                for v in (regrasp[:6], regrasp[6:12])
            )
        except (InfeasibleGrasp, DmgError, ValueError):
            return None

    def translation_feasible(self, t_in_tcp: npt.ArrayLike) -> bool:
        """Whether a translation action (holder TCP frame, m) is executable from here.

        Non-finite input is not executable (``False``).

        The pusher works from above and from its own side: ``t_z >= 0`` (contacts toward
        the palm or none), either sign of ``t_y`` (the holder's wrist flips half a turn if
        needed), and the grasp must stay on its faces and clear of the gripper base.
        """
        if not np.isfinite(np.asarray(t_in_tcp, dtype=np.float64)).all():
            return False
        o = self._get_obs()["observation"]
        return self.executor.translation_feasible(
            t_in_tcp, float(o[11 if self.first == "left" else 12])
        )

    def rotation_feasible(self, rotation_rad: float) -> bool:
        """Whether a rotation action (``gamma``, rad) has an arc push point from here.

        Either sign is reachable (the holder's wrist flips half a turn when the top-face
        push of the current state turns the other way).
        """
        if not np.isfinite(rotation_rad):
            return False
        return abs(rotation_rad) >= 1e-3 and self.executor.rotation_lever(rotation_rad) is not None

    def regrasp_feasible(self, regrasp: npt.ArrayLike) -> bool:
        """Whether a regrasp action (12,) is executable from here (no simulation).

        The second gripper must reach its grasp from above or from its own side, without
        coming closer than 30 mm to the first gripper's TCP, both now and at the object pose
        that puts the first gripper's new grasp at the layout's holding pose.
        """
        a = np.asarray(regrasp, dtype=np.float64).reshape(-1)
        if a.shape != (12,) or not np.isfinite(a).all():
            return False
        poses = self._regrasp_poses(a)
        return poses is not None and self.executor.regrasp_plan(*poses) is not None
