"""Translation and arc-rotation pushes of the dual-arm controller (eqs. 12, 13)."""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.arm_control import ArmTracker
from dmg_gym.robot.ects import ects_split
from dmg_gym.robot.gripper import fingertip_contacts_in_object
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motion_types import MotionParams, MotionResult
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]


class PushMotions:
    """Pushes of :class:`~dmg_gym.robot.motions.DualArmController` (mixin).

    The pusher (the arm other than ``holder``) must already touch the object; the holder's
    grip is relaxed during the push and tightened after.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    params: MotionParams
    tracker: ArmTracker
    object_id: int
    dt: float
    tcp_in_object: Callable[[Side], FloatArray]
    object_in_gripper: Callable[[Side], tuple[FloatArray, FloatArray]]
    _rotation_about_x: Callable[[Side, FloatArray], float]
    wait: Callable[[float], MotionResult]

    def push_translation(
        self,
        holder: Side,
        direction: npt.ArrayLike,
        distance: float,
        *,
        alpha: float = 1.0,
        feedback: bool = True,
        timeout: float = 5.0,
    ) -> MotionResult:
        """Push the object so the holder's contact slides ``distance`` on it (eq. 12).

        The pusher (other arm) must already touch the object at the push point. The relative
        twist is ``(m t_hat, 0)`` with ``t_hat`` = ``direction`` and the speed
        ``m = min(push_speed, push_gain * remaining)``; ``remaining`` is measured from the
        contact displacement (``feedback``) or from the commanded travel (open loop). The
        grasp is enlarged (``push_force``) during the push and tightened after.

        Args:
            holder: Arm holding the object (arm 1 of the ECTS).
            direction: (3,) push direction (the object's motion), world frame.
            distance: Desired contact displacement, m (> 0).
            alpha: ECTS share; 1 moves only the pusher.
            feedback: Close the loop on the measured contact displacement.
            timeout: Time budget, s.
        """
        u = unit_vector(direction)
        if distance <= 0.0:
            raise InvalidParameterError(f"push distance must be positive, got {distance}")
        pusher: Side = "left" if holder == "right" else "right"
        p = self.params
        c0 = self.tcp_in_object(holder)
        r0 = self.object_in_gripper(holder)[1]
        self.tracker.grippers[holder].set_force(p.push_force)
        travelled, t, err = 0.0, 0.0, 0.0
        while t < timeout:
            moved = float(np.linalg.norm(self.tcp_in_object(holder) - c0))
            remaining = distance - (moved if feedback else travelled)
            if remaining < 2e-4:
                break
            m = min(p.push_speed, p.push_gain * remaining + 1e-3)
            x1, x2 = ects_split(np.zeros(6), np.concatenate([m * u, np.zeros(3)]), alpha)
            self.tracker.step({holder: x1, pusher: x2})
            travelled += m * self.dt
            t += self.dt
            err = max(err, self.tracker.tracking_error(pusher))
        done = t < timeout
        self.tracker.grippers[holder].set_force(p.hold_force)
        self.wait(p.settle_time)
        moved = float(np.linalg.norm(self.tcp_in_object(holder) - c0))
        return MotionResult(done, t + p.settle_time, moved, self._rotation_about_x(holder, r0), err)

    def push_rotation(
        self,
        holder: Side,
        angle: float,
        *,
        alpha: float = 1.0,
        feedback: bool = True,
        timeout: float = 6.0,
        omega_max: float = 0.5,
        reference: FloatArray | None = None,
    ) -> MotionResult:
        """Turn the object by ``angle`` about the holder's grasp axis by an arc push (eq. 13).

        The pusher must already touch the object. The relative motion is a rigid rotation of
        the pusher about the holder's x axis through the holder's TCP (the grasp contact):
        linear velocity ``w x (p_pusher - p_contact)`` and angular velocity ``w`` (so the
        pusher's contact on the object does not change), ``|w|`` P-controlled on the remaining
        angle (measured, or commanded if not ``feedback``). With ``feedback`` the push ends
        early, unfinished, once the object has turned less than ``stall_angle`` over
        ``stall_time`` (:class:`MotionParams`): the pusher has lost the object, and sweeping
        on along its arc it would knock the object out of the grasp with its base (see
        docs/tuning.md#stall-angle).

        Args:
            holder: Arm holding the object.
            angle: Desired object rotation about the holder's +x axis, rad (signed).
            alpha: ECTS share; 1 moves only the pusher.
            feedback: Close the loop on the measured rotation.
            timeout: Time budget, s.
            omega_max: Largest angular speed, rad/s.
            reference: (3, 3) object rotation in the holder's TCP frame the angle counts
                from (e.g. taken before the pusher's approach, which may already turn the
                object); default: now.
        """
        pusher: Side = "left" if holder == "right" else "right"
        p = self.params
        r0 = self.object_in_gripper(holder)[1] if reference is None else reference
        c0 = self.tcp_in_object(holder)
        centre, hold_mat = self.tracker.tcp_pose(holder)
        axis = hold_mat[:, 0] * np.sign(angle)
        self.tracker.grippers[holder].set_force(self.pivot_grip_force(holder))
        turned, t, err = 0.0, 0.0, 0.0
        checkpoint: tuple[float, float] | None = None  # (next stall check, s; angle, rad)
        stalled = False
        while t < timeout:
            # signed progress: a turn the wrong way (the object swinging under gravity
            # once the grip is relaxed) is not counted as done
            done_angle = (
                float(np.sign(angle)) * self._rotation_about_x(holder, r0) if feedback else turned
            )
            remaining = abs(angle) - done_angle
            if remaining < 2e-3:
                break
            if feedback and (checkpoint is None or t >= checkpoint[0]):
                stalled = checkpoint is not None and done_angle - checkpoint[1] < p.stall_angle
                if stalled:
                    break  # the pusher lost the object: stop before it sweeps into it
                checkpoint = (t + p.stall_time, done_angle)
            w = min(omega_max, p.push_gain * remaining + 0.01)
            lever = self.tracker.pos_des[pusher] - centre
            rel = np.concatenate([cross3(w * axis, lever), w * axis])
            x1, x2 = ects_split(np.zeros(6), rel, alpha)
            self.tracker.step({holder: x1, pusher: x2})
            turned += w * self.dt
            t += self.dt
            err = max(err, self.tracker.tracking_error(pusher))
        done = (t < timeout and not stalled) or remaining < np.radians(1.0)  # within 1 deg
        self.tracker.grippers[holder].set_force(p.hold_force)
        self.wait(p.settle_time)
        moved = float(np.linalg.norm(self.tcp_in_object(holder) - c0))
        return MotionResult(done, t + p.settle_time, moved, self._rotation_about_x(holder, r0), err)

    def pivot_grip_force(self, holder: Side, safety: float = 1.5) -> float:
        """Grip force of an arc push: the fingertips' torsional friction carries gravity.

        The object's weight twists it about the grasp axis with the lever of its centre of
        mass across that axis; relaxed below that, it would swing ahead of the pusher (which
        can only push). Returns ``safety`` times the force whose torsional friction
        (``2 mu_torsion F``) balances the largest such torque over the turn (the weight
        times the whole lever across the axis), clipped to ``[pivot_force, hold_force]``, N.
        """
        return self._torsion_grip_force(holder, safety, self.params.pivot_force, worst=True)

    def slide_grip_force(self, holder: Side, safety: float = 1.5) -> float:
        """Grip force of a slide: the enlarged grasp still carries the weight's twist.

        ``safety`` times the force whose torsional friction (``2 mu_torsion F``) balances
        the weight's torque about the grasp axis now, clipped to ``[push_force,
        hold_force]``, N. A light object or one whose centre of mass lies near the grasp
        axis or below the contact slides at ``push_force``; one whose weight acts far
        beyond the fingertips (a mug held by its handle) needs several times that, or it
        swings in the grasp and falls out as soon as the grip is relaxed (see
        docs/tuning.md#slide-grip-force).
        """
        return self._torsion_grip_force(holder, safety, self.params.push_force, worst=False)

    def _torsion_grip_force(self, holder: Side, safety: float, floor: float, worst: bool) -> float:
        """Grip force whose torsional friction carries ``safety`` x the weight's twist, N.

        ``worst``: the twist at the worst orientation (weight x lever across the grasp axis)
        instead of the current one (weight's moment about the axis).

        Raises:
            InvalidParameterError: ``safety`` is not a finite number > 0.
        """
        if not (math.isfinite(safety) and safety > 0.0):
            raise InvalidParameterError(f"safety must be a finite number > 0, got {safety!r}")
        m, d, p = self.model, self.data, self.params
        centre, mat = self.tracker.tcp_pose(holder)
        axis = mat[:, 0]
        lever = d.xipos[self.object_id] - centre
        weight = float(m.body_mass[self.object_id]) * m.opt.gravity
        if worst:
            lever = lever - axis * float(lever @ axis)
            torque = float(np.linalg.norm(weight)) * float(np.linalg.norm(lever))
        else:
            torque = abs(float(cross3(lever, weight) @ axis))
        tips = self.tracker.grippers[holder].tip_geom_ids
        mu = float(min(m.geom_friction[g, 1] for g in tips))
        force = safety * torque / max(2.0 * mu, 1e-9)
        return float(min(max(force, floor), p.hold_force))  # np.clip's value, finite force

    def contact_shift_in_tcp(
        self, holder: Side, c0_in_object: FloatArray, obj_in_tcp0: FloatArray
    ) -> FloatArray:
        """(3,) motion of the holder's grasp centre on the object since ``c0_in_object``.

        Args:
            holder: Holding arm.
            c0_in_object: (3,) grasp centre at the start, object frame, m.
            obj_in_tcp0: (3, 3) object rotation in the holder's TCP frame at the start.

        Returns:
            The displacement, in the holder's TCP frame at the start, m.
        """
        return obj_in_tcp0 @ (self.tcp_in_object(holder) - c0_in_object)

    def principal_contact_in_object(self, holder: Side) -> FloatArray:
        """(3,) the holder's principal fingertip contact in the object frame, m.

        The point of the principal fingertip sphere along the TCP's closing axis, as
        YumiInHand-v0 observes the grasp (``achieved_goal[:3]``). It moves with the grasp
        centre, except when the object tilts on the spherical tips about an axis across
        the grasp: then the two contacts move by different amounts.
        """
        d = self.data
        tips = list(self.tracker.grippers[holder].tip_geom_ids)
        return fingertip_contacts_in_object(
            d.geom_xpos[tips],
            float(self.model.geom_size[tips[0], 0]),
            self.tracker.tcp_pose(holder)[1][:, 0],
            d.xpos[self.object_id],
            d.xmat[self.object_id],
        )[0]

    def translate_in_grasp(
        self,
        holder: Side,
        t_in_tcp: npt.ArrayLike,
        *,
        alpha: float = 1.0,
        feedback: bool = True,
        timeout: float = 5.0,
        reference: tuple[FloatArray, FloatArray] | None = None,
    ) -> MotionResult:
        """Slide the holder's contacts on the object by ``t_in_tcp`` (eq. 12, with feedback).

        The pusher (other arm) must already touch the push point
        (:func:`~dmg_gym.robot.push_points.translation_push_point`). The relative twist is
        ``(m t_hat + k_lat R_g e, 0)``: ``t_hat = -R_g t / |t|`` the push direction (world),
        ``m = min(push_speed, push_gain * remaining)`` P-controlled on the measured progress
        of the principal contact along ``t`` (:meth:`principal_contact_in_object`, the
        contact the env's grasp is measured by; the object pose plays the camera), and
        ``e`` its measured error across ``t`` (holder frame), corrected with
        ``lateral_gain``. The grip
        is relaxed to :meth:`slide_grip_force` (``push_force`` unless the object's weight
        twists it in the grasp) during the push and tightened to ``hold_force`` after.
        The slide ends early, unfinished, once the contact, more than 1 mm short, has
        progressed less than ``stall_progress`` over ``stall_time`` (:class:`MotionParams`;
        the pusher has slipped past the face, or the object is blocked): pushing on would only
        twist the object in the relaxed grip until the timeout.

        Args:
            holder: Arm holding the object.
            t_in_tcp: (3,) desired contact translation in the holder's TCP frame, m (its
                norm is the distance, > 0); in the grasp plane (x component ignored).
            alpha: ECTS share; 1 moves only the pusher.
            feedback: Use the measured contact (else open loop on the commanded travel).
            timeout: Time budget, s.
            reference: ``(c0 (3,), r0 (3, 3))``: principal contact in the object frame and
                object rotation in the holder's TCP frame the slide counts from (e.g. taken
                before the pusher's approach); default: now.

        Returns:
            Result with ``contact_shift_in_tcp`` (the principal contact's achieved
            translation, holder frame) and ``contact_displacement`` (its component
            along ``t``).
        """
        t = np.asarray(t_in_tcp, dtype=np.float64).copy()
        t[0] = 0.0
        distance = float(np.linalg.norm(t))
        if distance <= 1e-6:
            raise InvalidParameterError(
                f"translation must have a component in the grasp plane, got {t_in_tcp!r}"
            )
        t_hat = t / distance
        pusher: Side = "left" if holder == "right" else "right"
        p = self.params
        c0, r0 = (
            (self.principal_contact_in_object(holder), self.object_in_gripper(holder)[1])
            if reference is None
            else reference
        )
        centre, hold_mat = self.tracker.tcp_pose(holder)
        u = -hold_mat @ t_hat
        grip = self.tracker.grippers[holder]
        travelled, time, err = 0.0, 0.0, 0.0
        w = np.zeros(3)
        checkpoint: tuple[float, float] | None = None  # (next stall check, s; progress, m)
        stalled = False
        while time < timeout:
            grip.set_force(self.slide_grip_force(holder))
            shift = r0 @ (self.principal_contact_in_object(holder) - c0)
            along = float(shift @ t_hat)
            remaining = distance - (along if feedback else travelled)
            if remaining < 2e-4:
                break
            if checkpoint is None or (feedback and time >= checkpoint[0]):
                stalled = (
                    checkpoint is not None
                    and remaining >= 1e-3  # short of the 1 mm a finished slide may stop at
                    and along - checkpoint[1] < p.stall_progress
                )
                if stalled:
                    break  # the contact no longer moves: stop with the grip tightened below
                checkpoint = (time + p.stall_time, along)
            m = min(p.push_speed, p.push_gain * remaining + 1e-3)
            v = m * u
            if feedback:
                across = shift - along * t_hat
                across[0] = 0.0  # the grasp axis is not controllable by a push
                # no faster than the push itself: an error the pusher cannot correct
                # (across the pushed face, which only friction carries) must not turn
                # the push into a slide of the pusher over the face
                lateral = p.lateral_gain * (hold_mat @ across)
                speed = float(np.linalg.norm(lateral))
                v = v + (lateral if speed <= m else lateral * (m / speed))
                # a slide leaves no torsional friction: turn the pusher about the grasp
                # axis against the object's own rotation (a face push can hold it)
                w = -p.tilt_gain * self._rotation_about_x(holder, r0) * hold_mat[:, 0]
                v = v + cross3(w, self.tracker.pos_des[pusher] - centre)
            x1, x2 = ects_split(np.zeros(6), np.concatenate([v, w]), alpha)
            self.tracker.step({holder: x1, pusher: x2})
            travelled += m * self.dt
            time += self.dt
            err = max(err, self.tracker.tracking_error(pusher))
        # reached (or stopped within 1 mm), not timed out or stalled farther off
        done = remaining < 1e-3 or (time < timeout and not stalled)
        self.tracker.grippers[holder].set_force(p.hold_force)
        self.wait(p.settle_time)
        shift = r0 @ (self.principal_contact_in_object(holder) - c0)
        return MotionResult(
            done,
            time + p.settle_time,
            float(shift @ t_hat),
            self._rotation_about_x(holder, r0),
            err,
            (float(shift[0]), float(shift[1]), float(shift[2])),
        )


def cross3(a: FloatArray, b: FloatArray) -> FloatArray:
    """``np.cross(a, b)`` of two (3,) vectors: the same products and differences, in floats.

    ``np.cross`` spends tens of microseconds in its axis handling; the push loops take a
    cross product every control period.
    """
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def unit_vector(v: npt.ArrayLike) -> FloatArray:
    """``v`` scaled to unit length (a non-zero 3-vector, else ``InvalidParameterError``)."""
    a = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(a))
    if a.shape != (3,) or n < 1e-12:
        raise InvalidParameterError(f"direction must be a non-zero 3-vector, got {v!r}")
    return a / n
