"""Observation, info and reward of YumiInHand-v0 (the grasp as the env reports it)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.base import YumiSceneEnv
from dmg_gym.envs.common.contacts import HOLD_TIP_PRINCIPAL, HOLD_TIP_SECONDARY, ContactSensor
from dmg_gym.envs.common.poses import other_side
from dmg_gym.envs.inhand.goals import GRASP_GOAL_DIM, goal_errors, grasp_vector
from dmg_gym.envs.inhand.result import GraspMotion
from dmg_gym.robot.gripper import fingertip_contacts_in_object
from dmg_gym.robot.kinematics import Side

FloatArray = npt.NDArray[np.float64]

#: Length of the ``observation`` vector.
OBS_DIM = 17


class InHandObserver:
    """The env's observation, achieved goal and step info, read from the scene's state.

    Args:
        scene: The env (its MuJoCo ``data``, ids, object and divergence check).
        sensors: Fingertip contact sensors of both grippers on the object.
        holder: The holding gripper.
    """

    def __init__(
        self, scene: YumiSceneEnv, sensors: dict[Side, ContactSensor], holder: Side
    ) -> None:
        self.scene = scene
        self.sensors = sensors
        self.holder: Side = holder

    def true_direction(self) -> FloatArray:
        """(3,) the holding gripper's finger direction in the object frame (zeros if diverged)."""
        return np.zeros(3) if self.scene.diverged() else self.tips(self.holder)[2].copy()

    def tips(self, side: Side) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Principal and secondary contact (m) and finger direction of ``side``, object frame."""
        s = self.scene
        d = s.data
        mat = d.site_xmat[s.tcp_site[side]].reshape(3, 3)
        o_mat = d.xmat[s.object_body].reshape(3, 3)
        principal, secondary = fingertip_contacts_in_object(
            d.geom_xpos[list(s.fingertip_geoms[side])],
            s.fingertip_radius,
            mat[:, 0],
            d.xpos[s.object_body],
            o_mat,
        )
        return principal, secondary, -(o_mat.T @ mat[:, 2])

    def observe(self, desired: FloatArray) -> dict[str, FloatArray]:
        """The observation dict toward the ``desired`` goal (zeros once diverged)."""
        s, h = self.scene, self.holder
        d = s.data
        o = np.zeros(OBS_DIM)
        if not s.diverged():
            t_pos, t_mat = (
                d.site_xpos[s.tcp_site[h]],
                d.site_xmat[s.tcp_site[h]].reshape(3, 3),
            )
            o[0:3] = t_mat.T @ (d.xpos[s.object_body] - t_pos)
            o[3:9] = (t_mat.T @ d.xmat[s.object_body].reshape(3, 3)[:, :2]).T.reshape(-1)
            o[9 if h == "left" else 10] = 1.0
            o[11], o[12] = (d.ten_length[s.opening_tendon[side]] for side in ("left", "right"))
            fh, fo = self.sensors[h].forces(d).copy(), self.sensors[other_side(h)].forces(d)
            o[13:17] = (
                fh[HOLD_TIP_PRINCIPAL],
                fh[HOLD_TIP_SECONDARY],
                fo[HOLD_TIP_PRINCIPAL],
                fo[HOLD_TIP_SECONDARY],
            )
            achieved = grasp_vector(s.env_object, *self.tips(h))
        else:
            achieved = np.zeros(GRASP_GOAL_DIM)
        return {"observation": o, "achieved_goal": achieved, "desired_goal": desired.copy()}

    def info(
        self,
        obs: dict[str, FloatArray],
        ok: bool,
        held: bool,
        unstable: bool,
        s2_motion: GraspMotion,
    ) -> dict[str, Any]:
        """A step's ``info`` (the env adds its reset info, the slip and the failure)."""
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
            "sim_time_s": float(self.scene.data.time),
            "failure": "",
            "reward_success": float(success) - 1.0,
            "contact_slip_m": 0.0,
            "grasp_contact_in_object": obs["achieved_goal"][:3].copy(),
            "grasp_secondary_contact_in_object": obs["achieved_goal"][3:6].copy(),
            "grasp_finger_direction_in_object": self.true_direction(),
            "s2_slide_m": float(s2_motion[0]),
            "s2_turn_rad": float(s2_motion[1]),
        }


def sparse_reward(achieved_goal: npt.ArrayLike, desired_goal: npt.ArrayLike) -> FloatArray:
    """Sparse reward of goal batches: 0 within 5 mm and 10 deg, else -1 (``(B,)``)."""
    pos, ang = goal_errors(achieved_goal, desired_goal)
    return ((pos < 0.005) & (ang < np.radians(10.0))).astype(np.float64) - 1.0
