"""A learned YumiPush-v0 policy run as one in-hand push primitive in another YuMi scene env."""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.base import YumiSceneEnv
from dmg_gym.envs.common.contacts import (
    HOLD_TIP_PRINCIPAL,
    HOLD_TIP_SECONDARY,
    PUSHER,
    ContactSensor,
)
from dmg_gym.envs.common.poses import other_side, pusher_tcp_pose
from dmg_gym.envs.common.push_geometry import rotation_push_point, translation_push_point
from dmg_gym.envs.push.env import OBS_DIM, YumiPushEnv, push_physics
from dmg_gym.envs.push.scripted import ScriptedPushPolicy
from dmg_gym.policies.load import load_run
from dmg_gym.policies.residual import ResidualPolicy
from dmg_gym.policies.run_config import env_kwargs
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motions import DualArmController
from dmg_gym.robot.twist_control import ArmTwistController
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]
#: A push point and its outward normal, object frame (m).
PushPoint = tuple[FloatArray, FloatArray]


class PushPolicy(Protocol):
    """An SB3-style ``YumiPush-v0`` policy (a trained model, the residual, the scripted push)."""

    def predict(
        self,
        observation: dict[str, FloatArray],
        state: Any = ...,
        episode_start: Any = ...,
        deterministic: bool = ...,
    ) -> tuple[Any, Any]:
        """``(action, state)`` of one observation."""
        ...


#: Pre-contact stand-off of the approach and the retreat, m (as the scripted executor).
STANDOFF_M = 0.04
#: Rotation push points tried, as fractions of the trained lateral offset ``push_offset_m``.
OFFSET_FRACTIONS = (1.0, 0.7, 0.45, 1.5)


@dataclass(frozen=True)
class PushSettings:
    """The YumiPush-v0 settings the policy was trained with (its action and goal scales).

    Attributes:
        frame_skip: Physics steps per policy step in the training env.
        timestep_s: Physics timestep of the training env, s.
        max_linear_speed: m/s of a unit linear action.
        max_angular_speed: rad/s of a unit angular action.
        grip_force_range: ``(low, high)`` holding grip force of actions -1 and 1, N.
        pos_tol_m: Success tolerance on the contact displacement, m.
        rot_tol_rad: Success tolerance on the finger angle, rad.
        start_gap_m: Gap between pusher and push point at the start, m.
        push_offset_m: Lateral offset of rotation push points, m.
        task: The YumiPush task trained (``"translation"``, ``"rotation"``, ``"mixed"``).
        layout: The holding layout trained (``"flat"`` or ``"side"``, YumiInHand-v0's).
    """

    frame_skip: int
    timestep_s: float
    max_linear_speed: float
    max_angular_speed: float
    grip_force_range: tuple[float, float]
    pos_tol_m: float
    rot_tol_rad: float
    start_gap_m: float
    push_offset_m: float = 0.02
    task: str = "translation"
    layout: str = "flat"

    @property
    def step_s(self) -> float:
        """Duration of one policy step, s (``timestep_s * frame_skip``)."""
        return self.timestep_s * self.frame_skip

    def physics_steps(self, timestep_s: float) -> int:
        """Physics steps of ``timestep_s`` seconds that last one policy step (at least 1)."""
        return max(1, round(self.step_s / timestep_s))

    def learned(self, kind: str) -> bool:
        """Whether the policy was trained on pushes of ``kind`` (translation / rotation)."""
        return self.task in (kind, "mixed")

    @classmethod
    def from_env_kwargs(cls, kwargs: dict[str, Any]) -> PushSettings:
        """Defaults of :class:`YumiPushEnv` overridden by the run's ``env_kwargs``."""
        sig = inspect.signature(YumiPushEnv.__init__).parameters
        v = {k: kwargs.get(k, p.default) for k, p in sig.items() if k != "self"}
        if v.get("alpha", 1.0) != 1.0:
            raise InvalidParameterError("the learned push supports alpha=1 policies only")
        tp = v.get("task_params")
        timestep_s, frame_skip = push_physics(str(v["layout"]), v["timestep_s"], v["frame_skip"])
        return cls(
            frame_skip,
            timestep_s,
            float(v["max_linear_speed"]),
            float(v["max_angular_speed"]),
            (float(v["grip_force_range"][0]), float(v["grip_force_range"][1])),
            float(v["success_pos_tol_m"]),
            float(np.radians(v["success_rot_tol_deg"])),
            float(v["start_gap_m"]),
            0.02 if tp is None else float(tp.push_offset_m),
            str(v["task"]),
            str(v["layout"]),
        )


@dataclass(frozen=True)
class PushOutcome:
    """Result of one learned push.

    Attributes:
        success: Both goal errors within tolerance at the end, object still held.
        steps: Policy steps taken.
        pos_error_m: Final contact displacement error, m.
        rot_error_rad: Final finger angle error, rad.
        dropped: Neither holding fingertip touched the object for 3 steps.
        policy: ``"learned"``, or ``"scripted"`` for a push kind the model was not trained
            on (the YumiPush scripted push ran instead).
    """

    success: bool
    steps: int
    pos_error_m: float
    rot_error_rad: float
    dropped: bool
    policy: str = "learned"


class LearnedPushPrimitive:
    """Runs a policy trained on ``YumiPush-v0`` for one translation or rotation primitive.

    Works on any :class:`dmg_gym.envs.common.base.YumiSceneEnv` (e.g. ``YumiInHand-v0``) whose
    holding gripper grips the object: :meth:`push` rebuilds the 30-d YumiPush observation
    (holding-TCP frame, fingertip/pusher forces, previous action) and goal, maps actions
    exactly as :meth:`YumiPushEnv.step` (pusher twist by per-step DLS, holder kept, grip
    force from ``a[6]``) and steps one training-env step (``timestep_s * frame_skip``) of
    physics per action. :meth:`translate` and :meth:`rotate` add the approach to the push
    point and the retreat with a :class:`dmg_gym.robot.motions.DualArmController`, like the
    scripted executor.

    A residual model (``residual_scale`` in its run config, :mod:`dmg_gym.policies.residual`) runs
    as scripted action plus residual, exactly as in training. A push kind the model was not
    trained on (a rotation for a ``task="translation"`` model) runs the YumiPush scripted
    push (:class:`~dmg_gym.envs.push.scripted.ScriptedPushPolicy`, same approach and
    observation) and says so in :attr:`PushOutcome.policy`. Models trained in the side
    layout (``layout="side"``) hold the object as ``YumiInHand-v0`` does; flat-layout models
    never saw gravity in the grasp plane.

    Args:
        model_path: ``model.zip`` written by ``dmg-gym train`` (its run config gives the
            env settings).
        max_steps: Largest number of policy steps of one push (100 = YumiPush episodes).
        stop_on_success: End the push at the first step within tolerance.

    Raises:
        InvalidParameterError: No such file, not an SB3 model of ``dmg-gym train``, or
            trained on another env.
    """

    def __init__(
        self, model_path: str | Path, max_steps: int = 100, stop_on_success: bool = True
    ) -> None:
        model, self.run_config = load_run(Path(model_path))
        if self.run_config.env_id != "dmg_gym/YumiPush-v0":
            raise InvalidParameterError(
                f"{model_path} was trained on {self.run_config.env_id}, not dmg_gym/YumiPush-v0"
            )
        s = PushSettings.from_env_kwargs(env_kwargs(self.run_config))
        self.settings = s
        self.scripted = ScriptedPushPolicy.from_limits(
            s.max_linear_speed, s.max_angular_speed, s.grip_force_range, s.pos_tol_m, s.rot_tol_rad
        )
        self.policy: PushPolicy = model
        if self.run_config.residual_scale:
            self.policy = ResidualPolicy(model, self.scripted, self.run_config.residual_scale)
        self.max_steps = int(max_steps)
        self.stop_on_success = stop_on_success

    # ------------------------------------------------------------------ full primitives
    def translate(
        self,
        env: YumiSceneEnv,
        ctl: DualArmController,
        holder: Side,
        t_grasp: npt.ArrayLike,
        retreat: bool = True,
    ) -> PushOutcome:
        """Approach, push so the holder's contact slides by ``t_grasp`` (``H``, m), retreat.

        Args:
            env: The scene env (``YumiSceneEnv``).
            ctl: Its ``DualArmController`` (its tracker is re-synced after the push).
            holder: Holding side.
            t_grasp: (3,) contact translation in the holding TCP frame; its grasp-plane part
                ``(0, y, z)`` is executed.
            retreat: Return the pusher to its start pose after backing it off the object
                (``False``: it stays :data:`STANDOFF_M` off the surface, the caller moves it,
                e.g. the executor's own retreat).
        """
        t = np.array([0.0, *np.asarray(t_grasp, dtype=np.float64)[1:3]])
        goal = np.zeros(4)
        goal[:3] = t
        hit = translation_push_point(env.env_object, _grasp_pose(env, holder), t)
        return self._primitive(env, ctl, holder, goal, hit, retreat)

    def rotate(
        self,
        env: YumiSceneEnv,
        ctl: DualArmController,
        holder: Side,
        gamma: float,
        retreat: bool = True,
    ) -> PushOutcome:
        """Approach, turn the finger by ``gamma`` rad on the object (about ``x_H``), retreat.

        The push point is YumiPush's (:func:`rotation_push_point`) at the trained lateral
        offset, else at :data:`OFFSET_FRACTIONS` of it (short or stepped objects); as in
        YumiPush's task sampler, a push along its normal there must turn the object by
        ``-gamma`` (moment arm about the grasp axis of that sign).
        """
        goal = np.array([0.0, 0.0, 0.0, float(gamma)])
        pose = _grasp_pose(env, holder)
        hit = None
        for f in OFFSET_FRACTIONS:
            hit = rotation_push_point(
                env.env_object, pose, float(gamma), f * self.settings.push_offset_m
            )
            if hit is not None and _moment_arm(pose, *hit) * -np.sign(gamma) > 0.0:
                break
            hit = None
        return self._primitive(env, ctl, holder, goal, hit, retreat)

    def _primitive(
        self,
        env: YumiSceneEnv,
        ctl: DualArmController,
        holder: Side,
        goal: FloatArray,
        hit: PushPoint | None,
        retreat: bool,
    ) -> PushOutcome:
        if hit is None:
            return PushOutcome(False, 0, float(np.linalg.norm(goal[:3])), abs(goal[3]), False)
        kind = "rotation" if abs(float(goal[3])) > 1e-9 else "translation"
        d = env.data
        o_pos, o_mat = d.xpos[env.object_body], d.xmat[env.object_body].reshape(3, 3)
        point, normal = o_pos + o_mat @ hit[0], o_mat @ hit[1]
        h_mat = d.site_xmat[env.tcp_site[holder]].reshape(3, 3)
        pusher = other_side(holder)
        home = ctl.tracker.tcp_pose(pusher)
        pos, mat = pusher_tcp_pose(point, normal, h_mat[:, 0], self.settings.start_gap_m)
        ctl.tracker.grippers[pusher].close(d, 20.0)
        ctl.move_to(pusher, pos + normal * STANDOFF_M, mat)
        ctl.move_to(pusher, pos, mat, speed=0.03)
        grip = ctl.tracker.grippers[holder].force_limit()
        policy = None if self.settings.learned(kind) else self.scripted
        out = self.push(env, holder, goal, policy)
        ctl.tracker.grippers[holder].set_force(grip)
        ctl.tracker.sync()
        # off the surface along the pusher's own axis (it turned with an arc push) before
        # anything else moves it: lifting it while it presses a side face drags the object
        ctl.leave_push(pusher, STANDOFF_M)
        if retreat:
            ctl.move_to(pusher, *home)
        return out

    # ------------------------------------------------------------------ the learned push
    def push(
        self,
        env: YumiSceneEnv,
        holder: Side,
        desired_goal: npt.ArrayLike,
        policy: PushPolicy | None = None,
    ) -> PushOutcome:
        """Run the policy from the current state (pusher at the push point) toward the goal.

        Args:
            env: The scene env; its ``model``/``data`` are stepped in place.
            holder: Holding side (the other arm pushes).
            desired_goal: (4,) YumiPush goal: contact displacement in the holding TCP frame
                at the start (m) and finger rotation about ``x_H`` (rad).
            policy: SB3-style policy run instead of the model (``None``: the model; the
                primitives pass :attr:`scripted` for push kinds the model did not learn).

        Returns:
            The outcome; the holder's grip force is left at the policy's last command.
        """
        s = self.settings
        actor = self.policy if policy is None else policy
        m, d = env.model, env.data
        pusher = other_side(holder)
        desired = np.asarray(desired_goal, dtype=np.float64).reshape(4).copy()
        ctl = ArmTwistController(m, pusher)
        ctl.reset(d)
        sensor = ContactSensor(m, env.object_geoms, holder)
        ref = _Reference(env, holder)
        lo, span = s.grip_force_range[0], s.grip_force_range[1] - s.grip_force_range[0]
        act = env.gripper_act[holder]
        speed = np.array([s.max_linear_speed] * 3 + [s.max_angular_speed] * 3)
        nstep = s.physics_steps(float(m.opt.timestep))
        dt = float(m.opt.timestep) * nstep
        last = np.zeros(7)
        no_grip, steps, dropped = 0, 0, False
        pos_err, rot_err = _errors(ref.achieved(), desired)
        for steps in range(1, self.max_steps + 1):  # noqa: B007
            obs = ref.observation(sensor, last, desired)
            a, _ = actor.predict(obs, deterministic=True)
            a = np.clip(np.asarray(a, dtype=np.float64).reshape(7), -1.0, 1.0)
            rot = d.site_xmat[env.tcp_site[holder]].reshape(3, 3)
            tw = a[:6] * speed
            ctl.apply(d, np.concatenate([rot @ tw[:3], rot @ tw[3:]]), dt)
            force = lo + 0.5 * (a[6] + 1.0) * span
            m.actuator_forcerange[act] = (-force, force)
            last = a
            mujoco.mj_step(m, d, nstep=nstep)
            f = sensor.forces(d)
            no_grip = 0 if (f[HOLD_TIP_PRINCIPAL] > 0 or f[HOLD_TIP_SECONDARY] > 0) else no_grip + 1
            dropped = no_grip >= 3
            pos_err, rot_err = _errors(ref.achieved(), desired)
            ok = pos_err < s.pos_tol_m and rot_err < s.rot_tol_rad
            if dropped or (ok and self.stop_on_success):
                break
        success = pos_err < s.pos_tol_m and rot_err < s.rot_tol_rad and not dropped
        who = "learned" if policy is None else "scripted"
        return PushOutcome(bool(success), steps, pos_err, rot_err, dropped, who)


class _Reference:
    """YumiPush observation and achieved goal relative to the state at the push start."""

    def __init__(self, env: YumiSceneEnv, holder: Side) -> None:
        self.env, self.holder, self.pusher = env, holder, other_side(holder)
        d = env.data
        hold_mat = d.site_xmat[env.tcp_site[holder]].reshape(3, 3)
        obj_mat = d.xmat[env.object_body].reshape(3, 3)
        self.c0 = obj_mat.T @ (self._contact() - d.xpos[env.object_body])
        self.r_ho0 = hold_mat.T @ obj_mat

    def _contact(self) -> FloatArray:
        e, d = self.env, self.env.data
        x_axis = d.site_xmat[e.tcp_site[self.holder]].reshape(3, 3)[:, 0]
        return np.asarray(
            d.geom_xpos[e.fingertip_geoms[self.holder][0]] + e.fingertip_radius * x_axis
        )

    def achieved(self) -> FloatArray:
        """(4,) achieved goal as in ``YumiPushEnv._achieved``."""
        e, d = self.env, self.env.data
        hold_mat = d.site_xmat[e.tcp_site[self.holder]].reshape(3, 3)
        obj_pos, obj_mat = d.xpos[e.object_body], d.xmat[e.object_body].reshape(3, 3)
        out = np.empty(4)
        out[:3] = self.r_ho0 @ (obj_mat.T @ (self._contact() - obj_pos) - self.c0)
        rel = (hold_mat.T @ obj_mat) @ self.r_ho0.T
        out[3] = -np.arctan2(rel[2, 1] - rel[1, 2], rel[1, 1] + rel[2, 2])
        return out

    def observation(
        self, sensor: ContactSensor, last: FloatArray, desired: FloatArray
    ) -> dict[str, FloatArray]:
        """The YumiPush Dict observation (layout in ``YumiPushEnv``), no camera noise."""
        e, d, h, p = self.env, self.env.data, self.holder, self.pusher
        hold_pos = d.site_xpos[e.tcp_site[h]]
        hold_mat = d.site_xmat[e.tcp_site[h]].reshape(3, 3)
        obj_mat = d.xmat[e.object_body].reshape(3, 3)
        push_mat = d.site_xmat[e.tcp_site[p]].reshape(3, 3)
        o = np.empty(OBS_DIM)
        o[0:3] = hold_mat.T @ (d.xpos[e.object_body] - hold_pos)
        o[3:9] = (hold_mat.T @ obj_mat[:, :2]).T.reshape(-1)
        o[9:12] = hold_mat.T @ (d.site_xpos[e.tcp_site[p]] - hold_pos)
        o[12:18] = (hold_mat.T @ push_mat[:, :2]).T.reshape(-1)
        o[18] = d.ten_length[e.opening_tendon[h]]
        o[19] = e.model.actuator_forcerange[e.gripper_act[h], 1] / 20.0
        f = sensor.forces(d)
        o[20], o[21], o[22] = f[HOLD_TIP_PRINCIPAL], f[HOLD_TIP_SECONDARY], f[PUSHER]
        o[23:30] = last
        return {"observation": o, "achieved_goal": self.achieved(), "desired_goal": desired.copy()}


def _grasp_pose(env: YumiSceneEnv, side: Side) -> FloatArray:
    """TCP pose of ``side`` in the object frame (4x4)."""
    d = env.data
    o_pos, o_mat = d.xpos[env.object_body], d.xmat[env.object_body].reshape(3, 3)
    t_pos, t_mat = d.site_xpos[env.tcp_site[side]], d.site_xmat[env.tcp_site[side]].reshape(3, 3)
    out = np.eye(4)
    out[:3, :3] = o_mat.T @ t_mat
    out[:3, 3] = o_mat.T @ (t_pos - o_pos)
    return out


def _moment_arm(pose: FloatArray, point: FloatArray, normal: FloatArray) -> float:
    """Moment arm about the grasp axis ``x_G`` of a push along ``-normal`` at ``point``, m.

    ``pose`` is the TCP pose in the object frame; point and normal are in the object frame
    (the sign convention of :func:`dmg_gym.envs.push.task.sample_task`).
    """
    n_g = pose[:3, :3].T @ normal
    r = pose[:3, :3].T @ (point - pose[:3, 3])
    return float(r[2] * n_g[1] - r[1] * n_g[2])


def _errors(achieved: FloatArray, desired: FloatArray) -> tuple[float, float]:
    pos = float(np.linalg.norm(achieved[:3] - desired[:3]))
    rot = float(abs(np.angle(np.exp(1j * (achieved[3] - desired[3])))))
    return pos, rot
