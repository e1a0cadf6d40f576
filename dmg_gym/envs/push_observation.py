"""Observation, achieved goal, info and goal-batch functions (reward) of YumiPush-v0."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.base import YumiSceneEnv
from dmg_gym.envs.contacts import HOLD_TIP_PRINCIPAL, HOLD_TIP_SECONDARY, PUSHER, ContactSensor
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

    def _principal_contact(self) -> FloatArray:
        """World point where the principal holding fingertip touches the object, m."""
        d = self.data
        x_axis = d.site_xmat[self._hold_site].reshape(3, 3)[:, 0]
        return d.geom_xpos[self._tip_principal] + self.fingertip_radius * x_axis

    def _achieved(
        self, hold_mat: FloatArray, obj_pos: FloatArray, obj_mat: FloatArray
    ) -> FloatArray:
        c_o = obj_mat.T @ (self._principal_contact() - obj_pos)
        out = np.empty(GOAL_DIM)
        out[:3] = self._r_ho0 @ (c_o - self._c0_in_object)
        rel = (hold_mat.T @ obj_mat) @ self._r_ho0.T  # object rotation in H since reset
        out[3] = -np.arctan2(rel[2, 1] - rel[1, 2], rel[1, 1] + rel[2, 2])
        return out

    def _get_obs(self) -> dict[str, FloatArray]:
        d = self.data
        hold_pos = d.site_xpos[self._hold_site]
        hold_mat = d.site_xmat[self._hold_site].reshape(3, 3)
        obj_pos = d.xpos[self.object_body]
        obj_mat = d.xmat[self.object_body].reshape(3, 3)
        push_pos = d.site_xpos[self._push_site]
        push_mat = d.site_xmat[self._push_site].reshape(3, 3)
        o = np.empty(OBS_DIM)
        seen_pos, seen_mat = obj_pos, obj_mat
        if self.randomization.camera_noise:
            seen_pos, seen_mat = noisy_pose(obj_pos, obj_mat, self.randomization, self.np_random)
        hold_t = hold_mat.T
        o[0:3] = hold_t @ (seen_pos - hold_pos)
        o[3:9] = (hold_t @ seen_mat[:, :2]).T.reshape(-1)
        o[9:12] = hold_t @ (push_pos - hold_pos)
        o[12:18] = (hold_t @ push_mat[:, :2]).T.reshape(-1)
        o[18] = d.ten_length[self._hold_tendon]
        o[19] = self.model.actuator_forcerange[self._hold_grip_act, 1] / 20.0
        f = self.sensor.forces(d)
        o[20], o[21], o[22] = f[HOLD_TIP_PRINCIPAL], f[HOLD_TIP_SECONDARY], f[PUSHER]
        o[23:30] = self._last_action
        return {
            "observation": o,
            "achieved_goal": self._achieved(hold_mat, obj_pos, obj_mat),
            "desired_goal": self._desired.copy(),
        }

    def _info(self, obs: dict[str, FloatArray], *, unstable: bool, dropped: bool) -> dict[str, Any]:
        """Info dict; ``info["reward_distance"]`` / ``["reward_success"]`` are the rewards."""
        ach, des = obs["achieved_goal"], obs["desired_goal"]
        pos_err, rot_err = self.metric.errors_one(ach, des)
        slip = float(np.linalg.norm(ach[:3] - self._achieved_prev[:3]))
        self._achieved_prev = ach.copy()
        d = self.data
        obj_pos = d.xpos[self.object_body]
        obj_mat_t = d.xmat[self.object_body].reshape(3, 3).T
        hold_mat = d.site_xmat[self._hold_site].reshape(3, 3)
        r_x = self.fingertip_radius * hold_mat[:, 0]
        c1 = obj_mat_t @ (d.geom_xpos[self._tip_principal] + r_x - obj_pos)
        c2 = obj_mat_t @ (d.geom_xpos[self._tip_secondary] - r_x - obj_pos)
        success = bool(pos_err < self.metric.pos_tol_m and rot_err < self.metric.rot_tol_rad)
        return {
            "is_success": success and not unstable,
            "reward_distance": -float(pos_err + self.metric.rot_scale_m * rot_err),
            "reward_success": float(success) - 1.0,
            "pos_error_m": pos_err,
            "rot_error_rad": rot_err,
            "contact_slip_m": slip,
            "grasp_contact_in_object": c1,
            "grasp_secondary_contact_in_object": c2,
            "grasp_finger_direction_in_object": -(obj_mat_t @ hold_mat[:, 2]),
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
