"""Observation, info and reward of YumiInHand-v0 (the grasp as the env reports it)."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.contacts import HOLD_TIP_PRINCIPAL, HOLD_TIP_SECONDARY, ContactSensor
from dmg_gym.envs.common.object_cache import EnvObject
from dmg_gym.envs.common.poses import other_side
from dmg_gym.envs.inhand.goals import GRASP_GOAL_DIM, goal_errors, grasp_vector
from dmg_gym.envs.inhand.primitives import PrimitiveExecutor
from dmg_gym.robot.gripper import fingertip_contacts_in_object
from dmg_gym.robot.kinematics import Side

FloatArray = npt.NDArray[np.float64]

#: Length of the ``observation`` vector.
OBS_DIM = 17


class InHandObservation:
    """``_get_obs``, ``_info`` and ``compute_reward`` of the env (mixin).

    The host env provides the MuJoCo ``data``, ids (``tcp_site``, ``object_body``,
    ``fingertip_geoms``, ``opening_tendon``), ``sensors``, ``env_object``, ``executor``,
    ``first``, ``_desired``, ``diverged`` and ``_get_reset_info``.
    """

    data: mujoco.MjData
    first: Side
    env_object: EnvObject
    executor: PrimitiveExecutor
    sensors: dict[Side, ContactSensor]
    tcp_site: dict[str, int]
    object_body: int
    fingertip_geoms: dict[str, tuple[int, ...]]
    fingertip_radius: float
    opening_tendon: dict[str, int]
    _desired: FloatArray
    diverged: Any
    _get_reset_info: Any

    def _true_direction(self) -> FloatArray:
        """(3,) the holding gripper's finger direction in the object frame (zeros if diverged)."""
        return np.zeros(3) if self.diverged() else self._tips(self.first)[2].copy()

    def _tips(self, side: Side) -> tuple[FloatArray, FloatArray, FloatArray]:
        d = self.data
        mat = d.site_xmat[self.tcp_site[side]].reshape(3, 3)
        o_mat = d.xmat[self.object_body].reshape(3, 3)
        principal, secondary = fingertip_contacts_in_object(
            d.geom_xpos[list(self.fingertip_geoms[side])],
            self.fingertip_radius,
            mat[:, 0],
            d.xpos[self.object_body],
            o_mat,
        )
        return principal, secondary, -(o_mat.T @ mat[:, 2])

    def _get_obs(self) -> dict[str, FloatArray]:
        d, h = self.data, self.first
        o = np.zeros(OBS_DIM)
        if not self.diverged():
            t_pos, t_mat = (
                d.site_xpos[self.tcp_site[h]],
                d.site_xmat[self.tcp_site[h]].reshape(3, 3),
            )
            o[0:3] = t_mat.T @ (d.xpos[self.object_body] - t_pos)
            o[3:9] = (t_mat.T @ d.xmat[self.object_body].reshape(3, 3)[:, :2]).T.reshape(-1)
            o[9 if h == "left" else 10] = 1.0
            o[11], o[12] = (d.ten_length[self.opening_tendon[s]] for s in ("left", "right"))
            fh, fo = self.sensors[h].forces(d).copy(), self.sensors[other_side(h)].forces(d)
            o[13:17] = (
                fh[HOLD_TIP_PRINCIPAL],
                fh[HOLD_TIP_SECONDARY],
                fo[HOLD_TIP_PRINCIPAL],
                fo[HOLD_TIP_SECONDARY],
            )
            achieved = grasp_vector(self.env_object, *self._tips(h))
        else:
            achieved = np.zeros(GRASP_GOAL_DIM)
        return {"observation": o, "achieved_goal": achieved, "desired_goal": self._desired.copy()}

    def _info(
        self, obs: dict[str, FloatArray], ok: bool, held: bool, unstable: bool
    ) -> dict[str, Any]:
        pos_err, ang_err = (
            float(e) for e in goal_errors(obs["achieved_goal"], obs["desired_goal"])
        )
        success = pos_err < 0.005 and ang_err < np.radians(10.0) and held and not unstable
        return {
            "is_success": bool(success),
            "contact_error_m": pos_err,
            "angle_error_rad": ang_err,
            "primitive_ok": bool(ok),
            "held": bool(held),
            "sim_unstable": bool(unstable),
            "sim_time_s": float(self.data.time),
            "failure": "",
            "reward_success": float(success) - 1.0,
            "contact_slip_m": 0.0,
            "grasp_contact_in_object": obs["achieved_goal"][:3].copy(),
            "grasp_secondary_contact_in_object": obs["achieved_goal"][3:6].copy(),
            "grasp_finger_direction_in_object": self._true_direction(),
            "s2_slide_m": float(self.executor.s2_measured[0]),
            "s2_turn_rad": float(self.executor.s2_measured[1]),
            **self._get_reset_info(),
        }

    def compute_reward(
        self, achieved_goal: npt.ArrayLike, desired_goal: npt.ArrayLike, info: Any
    ) -> Any:
        """Sparse reward of goal batches: 0 within 5 mm and 10 deg, else -1 (``(B,)``)."""
        pos, ang = goal_errors(achieved_goal, desired_goal)
        return ((pos < 0.005) & (ang < np.radians(10.0))).astype(np.float64) - 1.0
