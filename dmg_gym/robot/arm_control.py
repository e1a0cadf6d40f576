"""Cartesian tracking of both YuMi arms: desired TCP poses integrated from twists, DLS IK."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.gripper import Gripper
from dmg_gym.robot.ik import ArmIK, IKParams, orientation_error
from dmg_gym.robot.kinematics import SIDES, Side, arm_joints
from dmg_gym.robot.model import arm_names
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TrackingParams:
    """Gains of the Cartesian tracking loop.

    Attributes:
        pos_gain: Feedback gain on the TCP position error, 1/s.
        rot_gain: Feedback gain on the TCP orientation error, 1/s.
        max_lead: Largest allowed gap between commanded and measured joint angle, rad
            (anti-windup of the integrated joint targets while in contact).
        ik: Damped-least-squares settings.
    """

    pos_gain: float = 20.0
    rot_gain: float = 10.0
    max_lead: float = 0.05
    ik: IKParams = field(default_factory=IKParams)

    def __post_init__(self) -> None:
        if self.pos_gain < 0.0 or self.rot_gain < 0.0 or self.max_lead <= 0.0:
            raise InvalidParameterError("TrackingParams: gains >= 0 and max_lead > 0 required")


def _rotate(mat: FloatArray, omega: FloatArray, dt: float) -> FloatArray:
    """``exp([omega] dt) mat`` for a world-frame angular velocity (rad/s)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, mat.reshape(-1))
    mujoco.mju_quatIntegrate(quat, _world_to_body(quat, omega), dt)
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, quat)
    return out.reshape(3, 3)


def _world_to_body(quat: FloatArray, omega: FloatArray) -> FloatArray:
    neg = np.empty(4)
    mujoco.mju_negQuat(neg, quat)
    out = np.empty(3)
    mujoco.mju_rotVecQuat(out, np.asarray(omega, dtype=np.float64), neg)
    return out


class ArmTracker:
    """Both arms tracking desired TCP poses; one :meth:`step` = one physics step.

    Per arm and step: the desired pose moves by the commanded twist; the IK asks for the
    feed-forward twist plus feedback on the measured TCP pose error; the joint targets of the
    position servos integrate the IK joint velocities (speed- and limit-clamped).
    """

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, params: TrackingParams = TrackingParams()
    ) -> None:
        """Bind to ``model``/``data`` and start from the current state (see :meth:`sync`)."""
        self.model = model
        self.data = data
        self.params = params
        self.dt = float(model.opt.timestep)
        self.ik: dict[Side, ArmIK] = {}
        self.grippers: dict[Side, Gripper] = {}
        self.act_ids: dict[Side, npt.NDArray[np.int64]] = {}
        self.lead_time: dict[Side, FloatArray] = {}
        for side in SIDES:
            names = arm_names(side)
            speeds = [j.max_speed for j in arm_joints(side)]
            self.ik[side] = ArmIK(model, names.tcp_site, names.joints, speeds, params=params.ik)
            self.grippers[side] = Gripper(model, side)
            ids = np.array([model.actuator(a).id for a in names.actuators])
            self.act_ids[side] = ids
            # position servo: force = kp (ctrl - q) - kv qdot; leading the target by
            # (kv / kp) qdot cancels the velocity lag of the servo
            kp = model.actuator_gainprm[ids, 0]
            kv = -model.actuator_biasprm[ids, 2]
            self.lead_time[side] = np.where(kp > 0, kv / np.maximum(kp, 1e-12), 0.0)
        self.q_cmd: dict[Side, FloatArray] = {}
        self.pos_des: dict[Side, FloatArray] = {}
        self.mat_des: dict[Side, FloatArray] = {}
        self.sync()

    def sync(self) -> None:
        """Take the current measured state as commanded state (after a reset or a teleport).

        The nullspace target of each arm becomes its current configuration.
        """
        mujoco.mj_forward(self.model, self.data)
        for side, ik in self.ik.items():
            self.q_cmd[side] = ik.q(self.data)
            ik.q_home = self.q_cmd[side].copy()
            self.pos_des[side], self.mat_des[side] = ik.site_pose(self.data)
            self.data.ctrl[self.act_ids[side]] = self.q_cmd[side]

    def tcp_pose(self, side: Side) -> tuple[FloatArray, FloatArray]:
        """Measured TCP position (3,) m and rotation (3, 3) of ``side``, world frame."""
        return self.ik[side].site_pose(self.data)

    def step(self, twists: dict[Side, FloatArray] | None = None) -> None:
        """Advance the desired poses by ``twists``, send joint targets, take one ``mj_step``.

        Args:
            twists: Per side a (6,) TCP twist (v m/s, w rad/s), world frame; a side that
                is absent keeps its desired pose.
        """
        twists = twists or {}
        p = self.params
        for side, ik in self.ik.items():
            tw = np.asarray(twists.get(side, np.zeros(6)), dtype=np.float64)
            self.pos_des[side] = self.pos_des[side] + tw[:3] * self.dt
            if np.any(tw[3:]):
                self.mat_des[side] = _rotate(self.mat_des[side], tw[3:], self.dt)
            pos, mat = ik.site_pose(self.data)
            fb = np.concatenate(
                [
                    p.pos_gain * (self.pos_des[side] - pos),
                    p.rot_gain * orientation_error(mat, self.mat_des[side]),
                ]
            )
            qdot = ik.velocity(self.data, tw + fb, self.dt)
            q_meas = ik.q(self.data)
            q_new = self.q_cmd[side] + qdot * self.dt
            q_new = np.clip(q_new, q_meas - p.max_lead, q_meas + p.max_lead)
            self.q_cmd[side] = np.clip(q_new, ik.lower, ik.upper)
            lead = self.lead_time[side] * qdot
            self.data.ctrl[self.act_ids[side]] = np.clip(
                self.q_cmd[side] + lead, ik.lower, ik.upper
            )
        mujoco.mj_step(self.model, self.data)

    def tracking_error(self, side: Side) -> float:
        """Distance between desired and measured TCP position of ``side``, m."""
        return float(np.linalg.norm(self.pos_des[side] - self.tcp_pose(side)[0]))

    def teleport(self, side: Side, q: npt.ArrayLike) -> None:
        """Set the joints of ``side`` to ``q`` (rad), zero their velocity, and :meth:`sync`."""
        ik = self.ik[side]
        self.data.qpos[ik.qpos_adr] = np.asarray(q, dtype=np.float64)
        self.data.qvel[ik.dof_adr] = 0.0
        self.sync()
