"""Execution of one DMG primitive with H4's scripted dual-arm motions (paper section VII)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.object_cache import EnvObject
from dmg_gym.envs.poses import other_side, pusher_tcp_pose
from dmg_gym.envs.push_geometry import rotation_push_point, translation_push_point
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motions import DualArmController
from planners.grasp import Grasp

FloatArray = npt.NDArray[np.float64]

#: Pre-contact stand-off of approaches and retreats, m.
STANDOFF_M = 0.04


class PrimitiveExecutor:
    """Approach, push and retreat (in-hand primitives) and the regrasp sequence (VII-E).

    Args:
        ctl: H4's :class:`DualArmController` bound to the env's model and data.
        obj: The env object.
        push_offset_m: Lateral offset of rotation push points, m.
    """

    def __init__(self, ctl: DualArmController, obj: EnvObject, push_offset_m: float = 0.02) -> None:
        self.ctl = ctl
        self.obj = obj
        self.push_offset_m = push_offset_m

    def grasp_pose(self, side: Side) -> FloatArray:
        """Current TCP pose of ``side`` in the object frame ``T_O_G`` (4x4)."""
        o_pos, o_mat = self.ctl.object_pose()
        t_pos, t_mat = self.ctl.tracker.tcp_pose(side)
        out = np.eye(4)
        out[:3, :3] = o_mat.T @ t_mat
        out[:3, 3] = o_mat.T @ (t_pos - o_pos)
        return out

    def _to_world(self, point: FloatArray, normal: FloatArray) -> tuple[FloatArray, FloatArray]:
        o_pos, o_mat = self.ctl.object_pose()
        return o_pos + o_mat @ point, o_mat @ normal

    def _approach(
        self, pusher: Side, point: FloatArray, normal: FloatArray, x_hint: FloatArray
    ) -> FloatArray:
        pos, mat = pusher_tcp_pose(point, normal, x_hint, 0.0)
        self.ctl.tracker.grippers[pusher].close(self.ctl.data, 20.0)
        self.ctl.move_to(pusher, pos + normal * STANDOFF_M, mat)
        self.ctl.move_to(pusher, pos, mat, speed=0.03)
        return pos

    def _leave(self, pusher: Side, normal: FloatArray, home: tuple[FloatArray, FloatArray]) -> None:
        self.ctl.retreat(pusher, normal, STANDOFF_M)
        self.ctl.move_to(pusher, *home)

    def translate(
        self, holder: Side, t_grasp: FloatArray, home: tuple[FloatArray, FloatArray]
    ) -> bool:
        """Slide the holder's contact by ``t_grasp`` (grasp-plane part, holder frame, m)."""
        t = np.array([0.0, t_grasp[1], t_grasp[2]])
        dist = float(np.linalg.norm(t))
        if dist < 1e-4:
            return True
        hit = translation_push_point(self.obj, self.grasp_pose(holder), t)
        if hit is None:
            return False
        point, normal = self._to_world(*hit)
        h_mat = self.ctl.tracker.tcp_pose(holder)[1]
        pusher = other_side(holder)
        self._approach(pusher, point, normal, h_mat[:, 0])
        res = self.ctl.push_translation(holder, -(h_mat @ t) / dist, dist)
        self._leave(pusher, normal, home)
        return res.success

    def rotate(self, holder: Side, gamma: float, home: tuple[FloatArray, FloatArray]) -> bool:
        """Turn the finger by ``gamma`` rad on the object (object turns by ``-gamma``)."""
        if abs(gamma) < 1e-3:
            return True
        hit = rotation_push_point(self.obj, self.grasp_pose(holder), gamma, self.push_offset_m)
        if hit is None:
            return False
        point, normal = self._to_world(*hit)
        h_mat = self.ctl.tracker.tcp_pose(holder)[1]
        pusher = other_side(holder)
        self._approach(pusher, point, normal, h_mat[:, 0])
        res = self.ctl.push_rotation(holder, -gamma)
        self._leave(pusher, normal, home)
        return res.success

    def _take(self, side: Side, grasp: Grasp) -> bool:
        pose = grasp.pose_in_object()
        o_pos, o_mat = self.ctl.object_pose()
        pos, mat = o_pos + o_mat @ pose[:3, 3], o_mat @ pose[:3, :3]
        self.ctl.release(side, 0.05)
        self.ctl.move_to(side, pos - mat[:, 2] * STANDOFF_M, mat)
        self.ctl.move_to(side, pos, mat, speed=0.03)
        return self.ctl.grasp(side).success

    def _let_go(self, side: Side) -> None:
        mat = self.ctl.tracker.tcp_pose(side)[1]
        self.ctl.release(side, 0.05)
        self.ctl.retreat(side, -mat[:, 2], STANDOFF_M)

    def regrasp(
        self,
        first: Side,
        second_grasp: Grasp,
        first_grasp: Grasp,
        homes: dict[Side, tuple[FloatArray, FloatArray]],
    ) -> bool:
        """Second gripper grasps, first releases and regrasps, second releases (VII-E)."""
        second = other_side(first)
        ok = self._take(second, second_grasp)
        self._let_go(first)
        ok = self._take(first, first_grasp) and ok
        self._let_go(second)
        self.ctl.move_to(second, *homes[second])
        return ok
