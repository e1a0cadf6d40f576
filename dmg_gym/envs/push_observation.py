"""Observation, achieved goal, info and goal-batch functions (reward) of YumiPush-v0."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.base import YumiSceneEnv
from dmg_gym.envs.contacts import ContactSensor
from dmg_gym.envs.push_task import PushTask
from dmg_gym.envs.randomization import DomainRandomization, noisy_pose
from dmg_gym.envs.rewards import GOAL_DIM, GoalMetric
from dmg_gym.robot.kinematics import Side

FloatArray = npt.NDArray[np.float64]

#: Length of the ``observation`` vector (layout in :class:`YumiPushEnv`).
OBS_DIM = 30


class PushObservation(YumiSceneEnv):
    """Base of :class:`~dmg_gym.envs.push_env.YumiPushEnv`: observation and info dicts.

    :meth:`cache_ids` (called once after the model is compiled) stores the ids used every
    step, so the per-step code does no name or dict lookups. The attributes below are set
    by the env.
    """

    holding_side: Side
    pushing_side: Side
    metric: GoalMetric
    randomization: DomainRandomization
    sensor: ContactSensor
    task_sample: PushTask | None
    _r_ho0: FloatArray
    _c0_in_object: FloatArray
    _achieved_prev: FloatArray
    _last_action: FloatArray
    _desired: FloatArray
    _dr_sample: dict[str, float]

    def cache_ids(self) -> None:
        """Store the site, body, geom, tendon and actuator ids of the holding/pushing arms."""
        h, p = self.holding_side, self.pushing_side
        self._hold_site = self.tcp_site[h]
        self._push_site = self.tcp_site[p]
        self._tip_principal, self._tip_secondary = self.fingertip_geoms[h]
        self._hold_tendon = self.opening_tendon[h]
        self._hold_grip_act = self.gripper_act[h]
        self._grip_limit = self.model.actuator_forcerange[self._hold_grip_act, 1:]
        self._rows = np.empty((6, 3))  # vectors expressed in H by one product (_get_obs)
        self._tips = np.empty((3, 3))  # vectors expressed in the object frame (_tip_rows)
        self._tip_rows_now: FloatArray | None = None

    def _tip_rows(self) -> FloatArray:
        """(3, 3) rows in the object frame: principal and secondary contacts (m), finger axis.

        The contacts are where the fingertip spheres touch the object along ``x_H``; the
        finger axis is ``-z_H``. A new array each call (its rows go into the info dict).
        """
        d = self.data
        hold_mat = d.site_xmat[self._hold_site].reshape(3, 3)
        obj_pos = d.xpos[self.object_body]
        v = self._tips
        x_r = hold_mat[:, 0] * self.fingertip_radius
        np.add(d.geom_xpos[self._tip_principal], x_r, out=v[0])
        np.subtract(d.geom_xpos[self._tip_secondary], x_r, out=v[1])
        v[:2] -= obj_pos
        np.negative(hold_mat[:, 2], out=v[2])
        rows: FloatArray = v @ d.xmat[self.object_body].reshape(3, 3)
        return rows

    def _principal_contact(self) -> FloatArray:
        """World point where the principal holding fingertip touches the object, m."""
        d = self.data
        x_axis = d.site_xmat[self._hold_site].reshape(3, 3)[:, 0]
        return d.geom_xpos[self._tip_principal] + self.fingertip_radius * x_axis

    def _achieved(self, hold_mat: FloatArray, obj_mat: FloatArray, c_o: FloatArray) -> FloatArray:
        """(4,) achieved goal from the principal contact ``c_o`` in the object frame."""
        out = np.empty(GOAL_DIM)
        np.matmul(self._r_ho0, c_o - self._c0_in_object, out=out[:3])
        rel = (hold_mat.T @ obj_mat) @ self._r_ho0.T  # object rotation in H since reset
        out[3] = -math.atan2(rel[2, 1] - rel[1, 2], rel[1, 1] + rel[2, 2])
        return out

    def _get_obs(self) -> dict[str, FloatArray]:
        d = self.data
        hold_pos = d.site_xpos[self._hold_site]
        hold_mat = d.site_xmat[self._hold_site].reshape(3, 3)
        obj_pos = d.xpos[self.object_body]
        obj_mat = d.xmat[self.object_body].reshape(3, 3)
        push_mat = d.site_xmat[self._push_site].reshape(3, 3)
        o = np.empty(OBS_DIM)
        seen_pos, seen_mat = obj_pos, obj_mat
        if self.randomization.camera_noise:
            seen_pos, seen_mat = noisy_pose(obj_pos, obj_mat, self.randomization, self.np_random)
        # rows v^T of the six vectors, times hold_mat: (hold_mat^T v)^T, o[0:18] in one product
        rows = self._rows
        np.subtract(seen_pos, hold_pos, out=rows[0])
        rows[1:3] = seen_mat.T[:2]
        np.subtract(d.site_xpos[self._push_site], hold_pos, out=rows[3])
        rows[4:6] = push_mat.T[:2]
        np.matmul(rows, hold_mat, out=o[:18].reshape(6, 3))
        o[18] = d.ten_length[self._hold_tendon]
        o[19] = self._grip_limit[0] / 20.0
        o[20], o[21], o[22] = self.sensor.holding_forces(d)
        o[23:30] = self._last_action
        tips = self._tip_rows()
        self._tip_rows_now = tips
        return {
            "observation": o,
            "achieved_goal": self._achieved(hold_mat, obj_mat, tips[0]),
            "desired_goal": self._desired.copy(),
        }

    def _info(self, obs: dict[str, FloatArray], *, unstable: bool, dropped: bool) -> dict[str, Any]:
        """Info dict; ``info["reward_distance"]`` / ``["reward_success"]`` are the rewards."""
        ach, des = obs["achieved_goal"], obs["desired_goal"]
        pos_err, rot_err = self.metric.errors_one(ach, des)
        sx, sy, sz = (ach[:3] - self._achieved_prev[:3]).tolist()
        slip = math.sqrt(sx * sx + sy * sy + sz * sz)
        self._achieved_prev = ach.copy()
        tips = self._tip_rows_now if self._tip_rows_now is not None else self._tip_rows()
        self._tip_rows_now = None  # computed by the _get_obs of this step only
        success = bool(pos_err < self.metric.pos_tol_m and rot_err < self.metric.rot_tol_rad)
        return {
            "is_success": success and not unstable,
            "reward_distance": -float(pos_err + self.metric.rot_scale_m * rot_err),
            "reward_success": float(success) - 1.0,
            "pos_error_m": pos_err,
            "rot_error_rad": rot_err,
            "contact_slip_m": slip,
            "grasp_contact_in_object": tips[0],
            "grasp_secondary_contact_in_object": tips[1],
            "grasp_finger_direction_in_object": tips[2],
            "grip_force_n": float(obs["observation"][19] * 20.0),
            "task_kind": -1 if self.task_sample is None else self.task_sample.kind,
            "dropped": dropped,
            "sim_unstable": unstable,
            **self._dr_sample,
        }

    def _reward_of(self, info: dict[str, Any]) -> float:
        """The step reward, equal to :meth:`compute_reward` of the step's goals (same errors)."""
        return float(info["reward_success" if self.metric.sparse else "reward_distance"])

    def compute_reward(
        self, achieved_goal: npt.ArrayLike, desired_goal: npt.ArrayLike, info: Any
    ) -> Any:
        """Reward of goal batches (HER relabelling): shape ``(B,)`` for ``(B, 4)`` inputs.

        Dense ``-(pos_error_m + 0.05 m/rad * rot_error_rad)`` or, with
        ``reward_type="sparse"``, ``0`` on success and ``-1`` otherwise. ``info`` is unused.
        """
        return self.metric.reward(achieved_goal, desired_goal)

    def compute_terminated(
        self, achieved_goal: npt.ArrayLike, desired_goal: npt.ArrayLike, info: Any
    ) -> Any:
        """Termination of goal batches: only a drop terminates (from ``info["dropped"]``)."""
        return (
            np.asarray(info["dropped"])
            if isinstance(info, dict)
            else np.array([i["dropped"] for i in info])
        )

    def compute_truncated(
        self, achieved_goal: npt.ArrayLike, desired_goal: npt.ArrayLike, info: Any
    ) -> Any:
        """Truncation of goal batches: left to ``TimeLimit`` except for sim divergence."""
        return (
            np.asarray(info["sim_unstable"])
            if isinstance(info, dict)
            else np.array([i["sim_unstable"] for i in info])
        )
