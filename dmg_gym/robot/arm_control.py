"""Cartesian tracking of both YuMi arms: desired TCP poses integrated from twists, DLS IK."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.gripper import Gripper
from dmg_gym.robot.ik import ArmIK, IKParams, as_index, clip_into
from dmg_gym.robot.kinematics import SIDES, Side, arm_joints
from dmg_gym.robot.model import arm_names
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]

#: Default control period, s: the YuMi's externally guided motion runs at 250 Hz.
CONTROL_PERIOD_S = 0.004


@dataclass(frozen=True)
class TrackingParams:
    """Gains and period of the Cartesian tracking loop.

    Attributes:
        pos_gain: Feedback gain on the TCP position error, 1/s.
        rot_gain: Feedback gain on the TCP orientation error, 1/s.
        max_lead: Largest allowed gap between commanded and measured joint angle, rad
            (anti-windup of the integrated joint targets while in contact).
        control_period: Time between two joint-target commands, s: each
            :meth:`ArmTracker.step` solves the IK once and runs the physics for this long
            (a whole number of model timesteps, checked when the tracker is built).
        hold_tol_m: An arm holding its desired pose (no twist: a wait, or the idle arm)
            keeps its joint targets without solving the IK while its TCP stays within
            this distance of the pose, m (0: it always solves).
        hold_tol_rad: The same for the TCP's rotation, rad (0: it always solves).
        ik: Damped-least-squares settings.
    """

    pos_gain: float = 20.0
    rot_gain: float = 10.0
    max_lead: float = 0.05
    control_period: float = CONTROL_PERIOD_S
    hold_tol_m: float = 1e-4
    hold_tol_rad: float = 1e-3
    ik: IKParams = field(default_factory=IKParams)

    def __post_init__(self) -> None:
        if self.pos_gain < 0.0 or self.rot_gain < 0.0 or self.max_lead <= 0.0:
            raise InvalidParameterError("TrackingParams: gains >= 0 and max_lead > 0 required")
        if not (math.isfinite(self.control_period) and 0.0 < self.control_period <= 0.1):
            raise InvalidParameterError(
                f"TrackingParams: control_period must be in (0, 0.1] s, got "
                f"{self.control_period!r}; the YuMi's controller runs at 0.004 s"
            )
        if not (0.0 <= self.hold_tol_m < 0.01 and 0.0 <= self.hold_tol_rad < 0.1):
            raise InvalidParameterError(
                "TrackingParams: need 0 <= hold_tol_m < 0.01 m and 0 <= hold_tol_rad < 0.1 rad"
                f", got {self.hold_tol_m!r} and {self.hold_tol_rad!r}"
            )

    def physics_steps(self, timestep: float) -> int:
        """Model timesteps per control period.

        Raises:
            InvalidParameterError: ``control_period`` is not a whole multiple of
                ``timestep`` (s).
        """
        k = round(self.control_period / timestep)
        if k < 1 or abs(k * timestep - self.control_period) > 1e-9 * self.control_period:
            raise InvalidParameterError(
                f"TrackingParams: control_period {self.control_period} s is not a whole "
                f"multiple of the model timestep {timestep} s; use e.g. "
                f"{max(k, 1) * timestep:g} s"
            )
        return k


class _Arm:
    """One arm of :class:`ArmTracker`: its views into ``MjData`` and working buffers."""

    def __init__(self, tracker: ArmTracker, side: Side) -> None:
        model, data = tracker.model, tracker.data
        names = arm_names(side)
        speeds = [j.max_speed for j in arm_joints(side)]
        self.side: Side = side
        self.ik = ArmIK(model, names.tcp_site, names.joints, speeds, params=tracker.params.ik)
        ids = np.array([model.actuator(a).id for a in names.actuators], dtype=np.int64)
        self.act_ids = ids
        # position servo: force = kp (ctrl - q) - kv qdot; leading the target by
        # (kv / kp) qdot cancels the velocity lag of the servo
        kp = model.actuator_gainprm[ids, 0]
        kv = -model.actuator_biasprm[ids, 2]
        self.lead_time = np.where(kp > 0, kv / np.maximum(kp, 1e-12), 0.0)
        n = len(ids)
        self.q_cmd = np.zeros(n)
        self.pos_des = np.zeros(3)
        self.mat_des = np.zeros((3, 3))
        # views into data (an arm's joints and actuators are consecutive: no gathers)
        self.qpos_ix = as_index(self.ik.qpos_adr)
        self.act_ix = as_index(ids)
        self.xpos = data.site_xpos[self.ik.site_id]
        self.xmat = data.site_xmat[self.ik.site_id].reshape(3, 3)
        # the commanded twist (6,) and its halves, feedback terms, IK output, temporaries
        self.x = np.zeros(6)
        self.x_lin, self.x_ang = self.x[:3], self.x[3:]
        self.err = np.zeros(3)
        self.rel = np.zeros((3, 3))
        self.rel_flat = self.rel.reshape(-1)
        self.quat, self.neg, self.omega = np.zeros(4), np.zeros(4), np.zeros(3)
        self.qdot, self.tmp = np.zeros(n), np.zeros(n)
        self.lead = np.zeros((2, n))
        self.lead_lo, self.lead_hi = self.lead[0], self.lead[1]
        self.lead_offsets = np.array([[-tracker.params.max_lead], [tracker.params.max_lead]])

    def rotate_desired(self, dt: float) -> None:
        """``mat_des <- exp([w] dt) mat_des`` for the angular part ``w`` of :attr:`x`."""
        mujoco.mju_mat2Quat(self.quat, self.mat_des.reshape(-1))
        mujoco.mju_negQuat(self.neg, self.quat)
        mujoco.mju_rotVecQuat(self.omega, self.x_ang, self.neg)  # world to TCP frame
        mujoco.mju_quatIntegrate(self.quat, self.omega, dt)
        mujoco.mju_quat2Mat(self.mat_des.reshape(-1), self.quat)


class ArmTracker:
    """Both arms tracking desired TCP poses; one :meth:`step` = one control period.

    Per arm and control period (``params.control_period``, a whole number
    :attr:`physics_steps` of model timesteps): the desired pose moves by the commanded
    twist; the IK asks for the feed-forward twist plus feedback on the measured TCP pose
    error; the joint targets of the position servos integrate the IK joint velocities
    (speed- and limit-clamped); then the physics runs for the period with the targets
    held, as a real controller's commands are (the YuMi's externally guided motion at
    250 Hz). Everything runs on buffers allocated once (MuJoCo's ``mj_jacSite`` and
    ``mju_`` routines, numpy ufuncs with ``out=``).

    The arrays of :attr:`pos_des`, :attr:`mat_des` and :attr:`q_cmd` are updated in
    place: copy one to keep it.

    Attributes:
        dt: Control period, s.
        physics_steps: Model timesteps per control period.
        timestep: Model timestep, s.
    """

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, params: TrackingParams = TrackingParams()
    ) -> None:
        """Bind to ``model``/``data`` and start from the current state (see :meth:`sync`).

        Raises:
            InvalidParameterError: ``params.control_period`` is not a whole multiple of
                the model's timestep.
        """
        self.model = model
        self.data = data
        self.params = params
        self.timestep = float(model.opt.timestep)
        self.physics_steps = params.physics_steps(self.timestep)
        self.dt = self.physics_steps * self.timestep
        # a zero tolerance holds nothing: every period solves (distance > -1, trace < inf)
        self._hold_m = params.hold_tol_m if params.hold_tol_m > 0.0 else -1.0
        tol_rad = params.hold_tol_rad
        self._hold_trace = 1.0 + 2.0 * math.cos(tol_rad) if tol_rad > 0.0 else math.inf
        self._arms = tuple(_Arm(self, side) for side in SIDES)
        self.ik: dict[Side, ArmIK] = {a.side: a.ik for a in self._arms}
        self.grippers: dict[Side, Gripper] = {side: Gripper(model, side) for side in SIDES}
        self.act_ids: dict[Side, npt.NDArray[np.int64]] = {a.side: a.act_ids for a in self._arms}
        self.lead_time: dict[Side, FloatArray] = {a.side: a.lead_time for a in self._arms}
        self.q_cmd: dict[Side, FloatArray] = {a.side: a.q_cmd for a in self._arms}
        self.pos_des: dict[Side, FloatArray] = {a.side: a.pos_des for a in self._arms}
        self.mat_des: dict[Side, FloatArray] = {a.side: a.mat_des for a in self._arms}
        self.sync()

    def sync(self) -> None:
        """Take the current measured state as commanded state (after a reset or a teleport).

        The nullspace target of each arm becomes its current configuration.
        """
        mujoco.mj_forward(self.model, self.data)
        for arm in self._arms:
            arm.q_cmd[:] = self.data.qpos[arm.ik.qpos_adr]
            arm.ik.q_home = arm.q_cmd.copy()
            arm.pos_des[:] = arm.xpos
            arm.mat_des[:] = arm.xmat
            self.data.ctrl[arm.act_ids] = arm.q_cmd

    def tcp_pose(self, side: Side) -> tuple[FloatArray, FloatArray]:
        """Measured TCP position (3,) m and rotation (3, 3) of ``side``, world frame."""
        return self.ik[side].site_pose(self.data)

    def step(self, twists: dict[Side, FloatArray] | None = None) -> None:
        """Advance the desired poses by ``twists``, send joint targets, run one period.

        Args:
            twists: Per side a (6,) TCP twist (v m/s, w rad/s), world frame, held for the
                control period :attr:`dt` (a zero twist holds the desired pose against
                disturbances); a side that is absent keeps its desired pose as in
                :meth:`hold` (its joint targets, and the IK only once it is off the pose).
        """
        twists = twists or {}
        dt = self.dt
        for arm in self._arms:
            tw = twists.get(arm.side)
            if tw is not None:
                self._track(arm, tw, dt)
            elif self._off_pose(arm):
                self._track(arm, None, dt)
            else:  # at its desired pose: the joint path is known, no IK
                self.data.ctrl[arm.act_ix] = arm.q_cmd
        mujoco.mj_step(self.model, self.data, self.physics_steps)

    def hold(self, physics_steps: int) -> None:
        """Keep every arm at its desired pose for ``physics_steps`` model timesteps.

        A wait's target joint path is known: per control period (the last one possibly
        shorter), an arm within ``params.hold_tol_m`` / ``params.hold_tol_rad`` of its
        desired pose keeps its joint targets :attr:`q_cmd` (sent without the velocity
        lead, no IK); one pushed farther off (a load taken up, a teleported arm sagging
        under gravity) is brought back by the IK as in :meth:`step` with a zero twist.
        """
        left = int(physics_steps)
        while left > 0:
            k = min(left, self.physics_steps)
            for arm in self._arms:
                if self._off_pose(arm):
                    self._track(arm, None, k * self.timestep)
                else:
                    self.data.ctrl[arm.act_ix] = arm.q_cmd
            mujoco.mj_step(self.model, self.data, k)
            left -= k

    def _off_pose(self, arm: _Arm) -> bool:
        """Whether ``arm``'s measured TCP is off its desired pose by more than the hold tolerance.

        The rotation angle between the two frames exceeds ``hold_tol_rad`` when
        ``trace(R_des^T R) = 1 + 2 cos(angle)`` falls below ``1 + 2 cos(hold_tol_rad)``.
        """
        if mujoco.mju_dist3(arm.pos_des, arm.xpos) > self._hold_m:
            return True
        return bool(np.vdot(arm.mat_des, arm.xmat) < self._hold_trace)

    def _track(self, arm: _Arm, tw: FloatArray | None, dt: float) -> None:
        """One command of ``arm``: desired pose advanced by ``tw`` (``None``: zero), IK, ctrl."""
        p, data, x = self.params, self.data, arm.x
        if tw is None:
            x.fill(0.0)
        else:
            x[:] = tw
            mujoco.mju_addToScl3(arm.pos_des, arm.x_lin, dt)
            if x[3] or x[4] or x[5]:
                arm.rotate_desired(dt)
        # feedback on the measured TCP pose: x += gains * (desired - measured)
        mujoco.mju_sub3(arm.err, arm.pos_des, arm.xpos)
        mujoco.mju_addToScl3(arm.x_lin, arm.err, p.pos_gain)
        mujoco.mju_mulMatMatT(arm.rel, arm.mat_des, arm.xmat)  # orientation_error()
        mujoco.mju_mat2Quat(arm.quat, arm.rel_flat)
        mujoco.mju_quat2Vel(arm.err, arm.quat, 1.0)
        mujoco.mju_addToScl3(arm.x_ang, arm.err, p.rot_gain)
        ik, qdot, q_cmd = arm.ik, arm.qdot, arm.q_cmd
        ik.velocity_into(data, x, dt, qdot)
        q = data.qpos[arm.qpos_ix]
        mujoco.mju_addToScl(q_cmd, qdot, dt)
        np.add(q, arm.lead_offsets, out=arm.lead)  # rows q - max_lead, q + max_lead
        clip_into(q_cmd, arm.lead_lo, arm.lead_hi, q_cmd)
        clip_into(q_cmd, ik.lower, ik.upper, q_cmd)
        np.multiply(arm.lead_time, qdot, out=arm.tmp)
        np.add(arm.tmp, q_cmd, out=arm.tmp)
        clip_into(arm.tmp, ik.lower, ik.upper, arm.tmp)
        data.ctrl[arm.act_ix] = arm.tmp

    def tracking_error(self, side: Side) -> float:
        """Distance between desired and measured TCP position of ``side``, m."""
        arm = self._arms[SIDES.index(side)]
        return float(mujoco.mju_dist3(arm.pos_des, arm.xpos))

    def teleport(self, side: Side, q: npt.ArrayLike) -> None:
        """Set the joints of ``side`` to ``q`` (rad), zero their velocity, and :meth:`sync`."""
        ik = self.ik[side]
        self.data.qpos[ik.qpos_adr] = np.asarray(q, dtype=np.float64)
        self.data.qvel[ik.dof_adr] = 0.0
        self.sync()
