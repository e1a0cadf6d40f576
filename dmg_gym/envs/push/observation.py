"""Observation, achieved goal, info and goal-batch functions (reward) of YumiPush-v0."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.base import YumiSceneEnv
from dmg_gym.envs.common.contacts import ContactSensor
from dmg_gym.envs.common.randomization import DomainRandomization, noisy_pose
from dmg_gym.envs.push.rewards import GoalMetric
from dmg_gym.envs.push.task import PushTask
from dmg_gym.robot.kinematics import Side

FloatArray = npt.NDArray[np.float64]

#: Length of the ``observation`` vector (layout in :class:`YumiPushEnv`).
OBS_DIM = 30


def _mat_t_vec(m: list[float], x: float, y: float, z: float) -> tuple[float, float, float]:
    """``M^T v`` for a row-major (9,) ``m`` on Python floats."""
    return (
        m[0] * x + m[3] * y + m[6] * z,
        m[1] * x + m[4] * y + m[7] * z,
        m[2] * x + m[5] * y + m[8] * z,
    )


class _StateViews(NamedTuple):
    """Views into one ``MjData``'s buffers (poses in the world frame, row-major rotations)."""

    hold_pos: FloatArray
    hold_mat: FloatArray
    push_pos: FloatArray
    push_mat: FloatArray
    obj_pos: FloatArray
    obj_mat: FloatArray
    tip_principal_pos: FloatArray
    tip_secondary_pos: FloatArray
    hold_opening: FloatArray


class PushObservation(YumiSceneEnv):
    """Base of :class:`~dmg_gym.envs.push.env.YumiPushEnv`: observation and info dicts.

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
    _c0_list: list[float]
    _obs_lists: tuple[list[float], list[float]]
    _r_ho0_list: list[float]
    _achieved_prev: list[float]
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
        self._tip_rows_now: FloatArray | None = None
        self._views_of: mujoco.MjData | None = None

    def _state(self) -> _StateViews:
        """Views of the current ``data``'s buffers read every step (rebuilt for a new ``data``)."""
        d = self.data
        if self._views_of is not d:
            ob, tip1, tip2 = self.object_body, self._tip_principal, self._tip_secondary
            self._views = _StateViews(
                d.site_xpos[self._hold_site],
                d.site_xmat[self._hold_site],
                d.site_xpos[self._push_site],
                d.site_xmat[self._push_site],
                d.xpos[ob],
                d.xmat[ob],
                d.geom_xpos[tip1],
                d.geom_xpos[tip2],
                d.ten_length[self._hold_tendon : self._hold_tendon + 1],
            )
            self._views_of = d
        return self._views

    # The per-step frame changes are 3x3 products on Python floats: a few dozen
    # multiplications cost less than the numpy calls (each slow right after mj_step).
    def _tip_lists(self, hold: list[float], obj_pos: list[float], obj: list[float]) -> list[float]:
        """Principal and secondary contacts (m) and finger axis in the object frame, (9,).

        ``hold``/``obj`` are row-major rotation matrices (9,). The contacts are where the
        fingertip spheres touch the object along ``x_H``; the finger axis is ``-z_H``.
        """
        views, r = self._state(), self.fingertip_radius
        x0, x1, x2 = r * hold[0], r * hold[3], r * hold[6]
        p0, p1, p2 = obj_pos
        a0, a1, a2 = views.tip_principal_pos.tolist()
        b0, b1, b2 = views.tip_secondary_pos.tolist()
        return [
            *_mat_t_vec(obj, (a0 + x0) - p0, (a1 + x1) - p1, (a2 + x2) - p2),
            *_mat_t_vec(obj, (b0 - x0) - p0, (b1 - x1) - p1, (b2 - x2) - p2),
            *_mat_t_vec(obj, -hold[2], -hold[5], -hold[8]),
        ]

    def _tip_rows(self) -> FloatArray:
        """(3, 3) rows of :meth:`_tip_lists` for the current state (a new array)."""
        d = self.data
        hold = d.site_xmat[self._hold_site].tolist()
        obj_pos, obj = d.xpos[self.object_body].tolist(), d.xmat[self.object_body].tolist()
        return np.array(self._tip_lists(hold, obj_pos, obj)).reshape(3, 3)

    def _achieved(self, hold: list[float], obj: list[float], c_o: list[float]) -> list[float]:
        """(4,) achieved goal from the principal contact ``c_o`` in the object frame."""
        r = self._r_ho0_list
        c0 = self._c0_list
        e0, e1, e2 = c_o[0] - c0[0], c_o[1] - c0[1], c_o[2] - c0[2]
        # rows 1, 2 of hold^T obj, then of (hold^T obj) r^T: the object rotation in H since reset
        m1 = _mat_t_vec(obj, hold[1], hold[4], hold[7])
        m2 = _mat_t_vec(obj, hold[2], hold[5], hold[8])
        r11 = m1[0] * r[3] + m1[1] * r[4] + m1[2] * r[5]
        r12 = m1[0] * r[6] + m1[1] * r[7] + m1[2] * r[8]
        r21 = m2[0] * r[3] + m2[1] * r[4] + m2[2] * r[5]
        r22 = m2[0] * r[6] + m2[1] * r[7] + m2[2] * r[8]
        return [
            r[0] * e0 + r[1] * e1 + r[2] * e2,
            r[3] * e0 + r[4] * e1 + r[5] * e2,
            r[6] * e0 + r[7] * e1 + r[8] * e2,
            -math.atan2(r21 - r12, r11 + r22),
        ]

    def set_goal_reference(self) -> None:
        """Take the current state as the zero of the achieved goal (end of reset)."""
        d = self.data
        hold_mat = d.site_xmat[self._hold_site].reshape(3, 3)
        obj_mat = d.xmat[self.object_body].reshape(3, 3)
        self._c0_in_object = self._tip_rows()[0].copy()  # as _get_obs computes it
        self._c0_list = self._c0_in_object.tolist()
        self._r_ho0 = hold_mat.T @ obj_mat
        self._r_ho0_list = self._r_ho0.reshape(-1).tolist()

    def _get_obs(self) -> dict[str, FloatArray]:
        d, views = self.data, self._state()
        ob = self.object_body
        hp = views.hold_pos.tolist()
        hold = views.hold_mat.tolist()
        pp = views.push_pos.tolist()
        push = views.push_mat.tolist()
        obj_pos, obj = views.obj_pos.tolist(), views.obj_mat.tolist()
        seen_pos, seen = obj_pos, obj
        if self.randomization.camera_noise:
            sp, sm = noisy_pose(
                d.xpos[ob], d.xmat[ob].reshape(3, 3), self.randomization, self.np_random
            )
            seen_pos, seen = sp.tolist(), sm.reshape(-1).tolist()
        f1, f2, f3 = self.sensor.holding_forces(d)
        vals = [
            *_mat_t_vec(hold, seen_pos[0] - hp[0], seen_pos[1] - hp[1], seen_pos[2] - hp[2]),
            *_mat_t_vec(hold, seen[0], seen[3], seen[6]),
            *_mat_t_vec(hold, seen[1], seen[4], seen[7]),
            *_mat_t_vec(hold, pp[0] - hp[0], pp[1] - hp[1], pp[2] - hp[2]),
            *_mat_t_vec(hold, push[0], push[3], push[6]),
            *_mat_t_vec(hold, push[1], push[4], push[7]),
            views.hold_opening.item(0),
            self._grip_limit.item(0) / 20.0,
            f1,
            f2,
            f3,
            *self._last_action.tolist(),
        ]
        tips = self._tip_lists(hold, obj_pos, obj)
        self._tip_rows_now = np.array(tips).reshape(3, 3)
        achieved = self._achieved(hold, obj, tips)
        self._obs_lists = (vals, achieved)  # fresh lists: the arrays below are the caller's
        return {
            "observation": np.array(vals),
            "achieved_goal": np.array(achieved),
            "desired_goal": self._desired.copy(),
        }

    def _info(self, obs: dict[str, FloatArray], *, unstable: bool, dropped: bool) -> dict[str, Any]:
        """Info dict; ``info["reward_distance"]`` / ``["reward_success"]`` are the rewards."""
        ach, des = obs["achieved_goal"], obs["desired_goal"]
        pos_err, rot_err = self.metric.errors_one(ach, des)
        now, prev = ach.tolist(), self._achieved_prev
        sx, sy, sz = now[0] - prev[0], now[1] - prev[1], now[2] - prev[2]
        slip = math.sqrt(sx * sx + sy * sy + sz * sz)
        self._achieved_prev = now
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
