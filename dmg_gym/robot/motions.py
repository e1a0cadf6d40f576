"""Scripted dual-arm motions: move, grasp, release, push (translation / arc rotation), retreat."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.arm_control import ArmTracker, TrackingParams
from dmg_gym.robot.ects import ects_split
from dmg_gym.robot.ik import orientation_error
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motion_types import MotionParams, MotionResult
from dmg_gym.robot.push_approach import PushApproach, detour
from dmg_gym.robot.push_motions import PushMotions, unit_vector
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]

__all__ = [
    "FINGER_FACE_OFFSET",
    "DualArmController",
    "MotionParams",
    "MotionResult",
    "detour",
]

#: Distance from the TCP to the outer face of a closed finger, along the gripper x, m
#: (fingertip apex at 0, finger box from 4 to 10 mm).
FINGER_FACE_OFFSET = 0.010


class DualArmController(PushMotions, PushApproach):
    """Scripted motions of both YuMi arms, stepping the simulation until each is done.

    Deterministic: no randomness, fixed step counts from the control period. A Cartesian
    motion sends one command per control period (``tracking.control_period``, 4 ms by
    default); a wait holds the joint targets while the physics runs, solving the IK only
    for an arm pushed off its pose.

    Attributes:
        tracker: The Cartesian :class:`ArmTracker` (grippers in ``tracker.grippers``).
        object_id: Body id of the manipulated object.
        dt: Control period, s (one :meth:`ArmTracker.step`).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        object_body: str = "object",
        params: MotionParams | None = None,
        tracking: TrackingParams | None = None,
    ) -> None:
        """Bind to a scene with an object body."""
        self.model = model
        self.data = data
        self.params = params or MotionParams()
        self.tracker = ArmTracker(model, data, tracking or TrackingParams())
        self.object_id = int(model.body(object_body).id)
        self.dt = self.tracker.dt

    # --- measurements ------------------------------------------------------------------
    def object_pose(self) -> tuple[FloatArray, FloatArray]:
        """Object frame position (3,) and rotation (3, 3), world."""
        d = self.data
        return np.array(d.xpos[self.object_id]), np.array(d.xmat[self.object_id]).reshape(3, 3)

    def tcp_in_object(self, side: Side) -> FloatArray:
        """(3,) TCP of ``side`` in the object frame, m (the grasp centre ``*_in_object``)."""
        pos, mat = self.object_pose()
        return mat.T @ (self.tracker.tcp_pose(side)[0] - pos)

    def object_in_gripper(self, side: Side) -> tuple[FloatArray, FloatArray]:
        """Object frame position (3,) and rotation (3, 3) in the TCP frame of ``side``."""
        pos, mat = self.object_pose()
        tp, tm = self.tracker.tcp_pose(side)
        return tm.T @ (pos - tp), tm.T @ mat

    # --- primitives --------------------------------------------------------------------
    def wait(self, duration: float) -> MotionResult:
        """Hold every arm at its desired pose for ``duration`` seconds (whole timesteps).

        The target joint path of a wait is known: the joint targets stay, and the IK runs
        only for an arm pushed off its pose beyond the hold tolerance
        (:meth:`ArmTracker.hold`).
        """
        tr = self.tracker
        n = round(duration / tr.timestep)
        tr.hold(n)
        return MotionResult(True, n * tr.timestep)

    def move_to(
        self,
        side: Side,
        pos: npt.ArrayLike,
        mat: npt.ArrayLike | None = None,
        speed: float | None = None,
        alpha: float = 1.0,
        other: Side | None = None,
        max_lag_m: float | None = None,
    ) -> MotionResult:
        """Move the TCP of ``side`` in a straight line to ``pos`` (and to ``mat``).

        With ``max_lag_m`` the motion is guarded: it starts from the TCP's measured pose,
        and once the TCP falls that far behind its desired pose (the arm is blocked: it
        presses on something, or a joint is at its limit), the desired pose is set to
        where the TCP is and the motion stops, unsuccessful, so that a blocked arm does
        not go on pushing.

        Args:
            side: Arm to move.
            pos: (3,) target TCP position, world, m.
            mat: (3, 3) target TCP rotation; ``None`` keeps the current one.
            speed: Linear speed, m/s (default ``params.speed``); rotation is timed to match.
            alpha: ECTS share if ``other`` is given: the motion is the relative motion of
                ``side`` with respect to ``other``, split by :func:`ects_split` (``side``
                is arm 2); 1 moves only ``side``.
            other: The other arm for a coordinated motion, or ``None``.
            max_lag_m: Largest tracking error of ``side`` before the motion stops, m
                (``None``: unguarded).

        Returns:
            Result with the largest tracking error of the moving arm(s); unsuccessful if
            a guarded motion stopped.
        """
        if max_lag_m is not None and not (math.isfinite(max_lag_m) and max_lag_m > 0.0):
            raise InvalidParameterError(
                f"max_lag_m must be a finite distance > 0 m or None, got {max_lag_m!r}"
            )
        v = self.params.speed if speed is None else speed
        tr = self.tracker
        if max_lag_m is not None:  # a guarded motion starts where the TCP is
            pos_now, mat_now = tr.tcp_pose(side)
            tr.pos_des[side][:] = pos_now
            tr.mat_des[side][:] = mat_now
        start = tr.pos_des[side].copy()
        delta = np.asarray(pos, dtype=np.float64) - start
        rot = np.zeros(3) if mat is None else orientation_error(tr.mat_des[side], mat)
        dist = float(np.linalg.norm(delta))
        duration = max(dist / v, float(np.linalg.norm(rot)) / 1.0, self.dt)
        n = max(1, round(duration / self.dt))
        ramp = min(0.1, duration / 4)
        twist_rel = np.concatenate([delta, rot]) / (n * self.dt)
        err = 0.0
        steps = n + round(ramp / self.dt) + round(0.05 / self.dt)
        for i in range(steps):
            t = i * self.dt
            # trapezoid in time: accelerate over `ramp`, cruise, decelerate (same area)
            scale = _trapezoid(t, n * self.dt, ramp)
            tw = twist_rel * scale
            if other is None:
                tr.step({side: tw})
            else:
                x1, x2 = ects_split(np.zeros(6), tw, alpha)
                tr.step({other: x1, side: x2})
                err = max(err, tr.tracking_error(other))
            lag = tr.tracking_error(side)
            err = max(err, lag)
            if max_lag_m is not None and lag > max_lag_m:
                pos_now, mat_now = tr.tcp_pose(side)
                tr.pos_des[side][:] = pos_now
                tr.mat_des[side][:] = mat_now
                return MotionResult(False, (i + 1) * self.dt, max_tracking_error=err)
        return MotionResult(True, steps * self.dt, max_tracking_error=err)

    def grasp(self, side: Side, force: float | None = None) -> MotionResult:
        """Close the gripper of ``side`` with ``force`` N (default ``hold_force``)."""
        self.tracker.grippers[side].close(self.data, force or self.params.hold_force)
        res = self.wait(0.3)
        return MotionResult(self._touching(side), res.duration)

    def release(self, side: Side, width: float = 0.05) -> MotionResult:
        """Open the gripper of ``side`` to ``width`` metres."""
        self.tracker.grippers[side].open(self.data, width)
        res = self.wait(0.3)
        return MotionResult(not self._touching(side), res.duration)

    def retreat(self, side: Side, direction: npt.ArrayLike, distance: float) -> MotionResult:
        """Move the TCP of ``side`` by ``distance`` metres along ``direction`` (world)."""
        target = self.tracker.pos_des[side] + distance * unit_vector(direction)
        return self.move_to(side, target)

    # --- helpers -----------------------------------------------------------------------
    def _rotation_about_x(self, side: Side, r0: FloatArray) -> float:
        """Object rotation about the TCP x axis of ``side`` since relative rotation ``r0``."""
        r1 = self.object_in_gripper(side)[1]
        rel = r1 @ r0.T
        return float(np.arctan2(rel[2, 1] - rel[1, 2], rel[1, 1] + rel[2, 2]))

    def _touching(self, side: Side) -> bool:
        forces = self.tracker.grippers[side].contact_forces(self.data, self.object_id)
        return min(forces) > 0.1


def _trapezoid(t: float, duration: float, ramp: float) -> float:
    """Speed profile scale so that its integral over [0, duration + ramp] equals duration."""
    if t < ramp:
        return t / ramp
    if t < duration:
        return 1.0
    if t < duration + ramp:
        return 1.0 - (t - duration) / ramp
    return 0.0
