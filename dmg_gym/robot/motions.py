"""Scripted dual-arm motions: move, grasp, release, push (translation / arc rotation), retreat."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.arm_control import ArmTracker, TrackingParams
from dmg_gym.robot.ects import ects_split
from dmg_gym.robot.ik import orientation_error
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.push_points import fingertip_push_pose
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]

#: Distance from the TCP to the outer face of a closed finger, along the gripper x, m
#: (fingertip apex at 0, finger box from 4 to 10 mm).
FINGER_FACE_OFFSET = 0.010


@dataclass(frozen=True)
class MotionParams:
    """Speeds and forces of the scripted motions.

    Attributes:
        speed: Free-space TCP speed, m/s.
        push_speed: Maximum push speed, m/s.
        push_gain: P gain of the push speed on the remaining distance (or angle), 1/s.
        hold_force: Grip force while holding, N.
        push_force: Grip force while pushed ("enlarged" grasp), N.
        settle_time: Pause after a grip-force change, s.
        lateral_gain: Feedback gain (1/s) of :meth:`DualArmController.translate_in_grasp`
            on the contact's error across the translation direction (visual feedback).
        approach_speed: TCP speed of the last, contact-making centimetres of an approach,
            m/s.
        tilt_gain: Feedback gain (1/s) of :meth:`DualArmController.translate_in_grasp` on
            the object's rotation about the grasp axis during a slide (the pusher turns
            about the grasp axis against it).
        clearance: Margin kept between a pusher's free-space path and the object's
            bounding sphere, m.
        pivot_force: Smallest grip force of an arc push, N: the object turns in the
            torsional friction of the contacts while their sliding friction (200 times
            larger per metre of lever) keeps the grasp in place against the push.
    """

    speed: float = 0.1
    push_speed: float = 0.02
    push_gain: float = 2.0
    hold_force: float = 15.0
    push_force: float = 3.0
    settle_time: float = 0.2
    lateral_gain: float = 4.0
    approach_speed: float = 0.02
    tilt_gain: float = 4.0
    clearance: float = 0.03
    pivot_force: float = 6.0

    def __post_init__(self) -> None:
        if self.lateral_gain < 0.0 or self.approach_speed <= 0.0:
            raise InvalidParameterError("MotionParams: lateral_gain >= 0, approach_speed > 0")
        if self.tilt_gain < 0.0 or self.clearance < 0.0:
            raise InvalidParameterError("MotionParams: tilt_gain >= 0 and clearance >= 0")
        if not 0.0 < self.pivot_force <= self.hold_force:
            raise InvalidParameterError("MotionParams: need 0 < pivot_force <= hold_force")
        if min(self.speed, self.push_speed, self.push_gain, self.hold_force) <= 0.0:
            raise InvalidParameterError("MotionParams: speeds, gain and forces must be > 0")
        if not 0.0 < self.push_force <= self.hold_force <= 20.0:
            raise InvalidParameterError("MotionParams: need 0 < push_force <= hold_force <= 20 N")


@dataclass(frozen=True)
class MotionResult:
    """Outcome of one scripted motion.

    Attributes:
        success: The motion reached its goal within its time budget.
        duration: Simulated time spent, s.
        contact_displacement: Motion of the holding gripper's TCP in the object frame
            (how far the grasp contact slid on the object), m; 0 if not measured.
        rotation: Rotation of the object about the holding gripper's x (grasp) axis, rad.
        max_tracking_error: Largest desired-vs-measured TCP distance of a moving arm, m.
        contact_shift_in_tcp: (3,) motion of the grasp contact on the object, expressed in
            the holding TCP frame at the start (x grasp axis, z approach), m; zeros if not
            measured.
    """

    success: bool
    duration: float
    contact_displacement: float = 0.0
    rotation: float = 0.0
    max_tracking_error: float = 0.0
    contact_shift_in_tcp: tuple[float, float, float] = (0.0, 0.0, 0.0)


class DualArmController:
    """Scripted motions of both YuMi arms, stepping the simulation until each is done.

    Deterministic: no randomness, fixed step counts from the model's timestep.

    Attributes:
        tracker: The Cartesian :class:`ArmTracker` (grippers in ``tracker.grippers``).
        object_id: Body id of the manipulated object.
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
        self.dt = float(model.opt.timestep)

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
        """Hold every desired pose for ``duration`` seconds."""
        n = round(duration / self.dt)
        for _ in range(n):
            self.tracker.step()
        return MotionResult(True, n * self.dt)

    def move_to(
        self,
        side: Side,
        pos: npt.ArrayLike,
        mat: npt.ArrayLike | None = None,
        speed: float | None = None,
        alpha: float = 1.0,
        other: Side | None = None,
    ) -> MotionResult:
        """Move the TCP of ``side`` in a straight line to ``pos`` (and to ``mat``).

        Args:
            side: Arm to move.
            pos: (3,) target TCP position, world, m.
            mat: (3, 3) target TCP rotation; ``None`` keeps the current one.
            speed: Linear speed, m/s (default ``params.speed``); rotation is timed to match.
            alpha: ECTS share if ``other`` is given: the motion is the relative motion of
                ``side`` with respect to ``other``, split by :func:`ects_split` (``side``
                is arm 2); 1 moves only ``side``.
            other: The other arm for a coordinated motion, or ``None``.

        Returns:
            Result with the largest tracking error of the moving arm(s).
        """
        v = self.params.speed if speed is None else speed
        tr = self.tracker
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
            err = max(err, tr.tracking_error(side))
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
        u = _unit(direction)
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
        angle (measured, or commanded if not ``feedback``).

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
        while t < timeout:
            # signed progress: a turn the wrong way (the object swinging under gravity
            # once the grip is relaxed) is not counted as done
            done_angle = (
                float(np.sign(angle)) * self._rotation_about_x(holder, r0) if feedback else turned
            )
            remaining = abs(angle) - done_angle
            if remaining < 2e-3:
                break
            w = min(omega_max, p.push_gain * remaining + 0.01)
            lever = self.tracker.pos_des[pusher] - centre
            rel = np.concatenate([np.cross(w * axis, lever), w * axis])
            x1, x2 = ects_split(np.zeros(6), rel, alpha)
            self.tracker.step({holder: x1, pusher: x2})
            turned += w * self.dt
            t += self.dt
            err = max(err, self.tracker.tracking_error(pusher))
        done = t < timeout or remaining < np.radians(1.0)  # stalled within 1 deg
        self.tracker.grippers[holder].set_force(p.hold_force)
        self.wait(p.settle_time)
        moved = float(np.linalg.norm(self.tcp_in_object(holder) - c0))
        return MotionResult(done, t + p.settle_time, moved, self._rotation_about_x(holder, r0), err)

    def pivot_grip_force(self, holder: Side, safety: float = 1.5) -> float:
        """Grip force of an arc push: the fingertips' torsional friction carries gravity.

        The object's weight twists it about the grasp axis with the lever of its centre of
        mass across that axis; relaxed below that, it would swing ahead of the pusher (which
        can only push). Returns ``safety`` times the force whose torsional friction
        (``2 mu_torsion F``) balances the largest such torque over the turn, clipped to
        ``[pivot_force, hold_force]``, N.
        """
        m, d, p = self.model, self.data, self.params
        centre, mat = self.tracker.tcp_pose(holder)
        lever = d.xipos[self.object_id] - centre
        lever = lever - mat[:, 0] * float(lever @ mat[:, 0])
        torque = float(m.body_mass[self.object_id]) * 9.81 * float(np.linalg.norm(lever))
        tips = self.tracker.grippers[holder].tip_geom_ids
        mu = float(min(m.geom_friction[g, 1] for g in tips))
        force = safety * torque / max(2.0 * mu, 1e-9)
        return float(np.clip(force, p.pivot_force, p.hold_force))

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
        ``m = min(push_speed, push_gain * remaining)`` P-controlled on the measured contact
        progress along ``t`` (the object pose plays the camera), and ``e`` the measured
        contact error across ``t`` (holder frame), corrected with ``lateral_gain``. The grip
        is relaxed to ``push_force`` during the push and tightened to ``hold_force`` after.

        Args:
            holder: Arm holding the object.
            t_in_tcp: (3,) desired contact translation in the holder's TCP frame, m (its
                norm is the distance, > 0); in the grasp plane (x component ignored).
            alpha: ECTS share; 1 moves only the pusher.
            feedback: Use the measured contact (else open loop on the commanded travel).
            timeout: Time budget, s.
            reference: ``(c0 (3,), r0 (3, 3))``: grasp centre in the object frame and object
                rotation in the holder's TCP frame the slide counts from (e.g. taken before
                the pusher's approach); default: now.

        Returns:
            Result with ``contact_shift_in_tcp`` (the achieved translation, holder frame)
            and ``contact_displacement`` (its component along ``t``).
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
            (self.tcp_in_object(holder), self.object_in_gripper(holder)[1])
            if reference is None
            else reference
        )
        centre, hold_mat = self.tracker.tcp_pose(holder)
        u = -hold_mat @ t_hat
        self.tracker.grippers[holder].set_force(p.push_force)
        travelled, time, err = 0.0, 0.0, 0.0
        w = np.zeros(3)
        while time < timeout:
            shift = self.contact_shift_in_tcp(holder, c0, r0)
            along = float(shift @ t_hat)
            remaining = distance - (along if feedback else travelled)
            if remaining < 2e-4:
                break
            m = min(p.push_speed, p.push_gain * remaining + 1e-3)
            v = m * u
            if feedback:
                across = shift - along * t_hat
                across[0] = 0.0  # the grasp axis is not controllable by a push
                v = v + p.lateral_gain * (hold_mat @ across)
                # a slide leaves no torsional friction: turn the pusher about the grasp
                # axis against the object's own rotation (a face push can hold it)
                w = -p.tilt_gain * self._rotation_about_x(holder, r0) * hold_mat[:, 0]
                v = v + np.cross(w, self.tracker.pos_des[pusher] - centre)
            x1, x2 = ects_split(np.zeros(6), np.concatenate([v, w]), alpha)
            self.tracker.step({holder: x1, pusher: x2})
            travelled += m * self.dt
            time += self.dt
            err = max(err, self.tracker.tracking_error(pusher))
        done = time < timeout or remaining < 1e-3  # stalled within 1 mm
        self.tracker.grippers[holder].set_force(p.hold_force)
        self.wait(p.settle_time)
        shift = self.contact_shift_in_tcp(holder, c0, r0)
        return MotionResult(
            done,
            time + p.settle_time,
            float(shift @ t_hat),
            self._rotation_about_x(holder, r0),
            err,
            (float(shift[0]), float(shift[1]), float(shift[2])),
        )

    def approach_push(
        self,
        pusher: Side,
        point: npt.ArrayLike,
        direction: npt.ArrayLike,
        closing_hint: npt.ArrayLike,
        *,
        standoff: float = 0.03,
        preload: float = 0.0005,
        avoid: tuple[npt.ArrayLike, float] | None = None,
    ) -> MotionResult:
        """Bring the closed fingers' end faces of ``pusher`` onto a push point, tip first.

        The gripper closes (width 0), moves to ``standoff`` before the point with its
        approach axis along ``direction``, then goes in at ``approach_speed`` to touch
        the point and press ``preload`` metres into it. With ``avoid``, the free-space part
        keeps ``params.clearance`` from that sphere: it ends on the approach line outside
        the sphere and goes round the sphere (:func:`detour`) on the way there.

        Args:
            pusher: Pushing arm.
            point: (3,) push point, world frame, m.
            direction: (3,) push direction (inward surface normal), world frame.
            closing_hint: (3,) preferred closing axis of the pusher, world frame.
            standoff: Distance of the pre-contact pose, m.
            preload: Travel into the surface, m.
            avoid: ``(centre (3,), radius)`` of a sphere (world, m) enclosing the object.
        """
        pos, mat = fingertip_push_pose(point, direction, closing_hint, preload)
        self.tracker.grippers[pusher].close(self.data, self.params.hold_force)
        pre = pos - mat[:, 2] * standoff
        legs: list[MotionResult] = []
        if avoid is not None:
            c, r = np.asarray(avoid[0], dtype=np.float64), float(avoid[1]) + self.params.clearance
            # back along the approach axis to the sphere: |pre - c - s z| = r
            d, z = pre - c, mat[:, 2]
            dz = float(d @ z)
            s = dz + float(np.sqrt(max(dz * dz - float(d @ d) + r * r, 0.0)))
            far = pre - z * max(s, 0.0)
            for via in detour(self.tracker.pos_des[pusher], far, c, r):
                legs.append(self.move_to(pusher, via, mat))
        legs.append(self.move_to(pusher, pre, mat))
        legs.append(self.move_to(pusher, pos, speed=self.params.approach_speed))
        return MotionResult(
            True,
            sum(leg.duration for leg in legs),
            max_tracking_error=max(leg.max_tracking_error for leg in legs),
        )

    def leave_push(self, pusher: Side, distance: float = 0.03) -> MotionResult:
        """Back ``pusher`` off the object along its own approach axis by ``distance`` m.

        After an arc push the pusher has turned with the object, so backing off along its
        current axis (not the initial push direction) leaves the contact without dragging.
        """
        return self.retreat(pusher, -self.tracker.tcp_pose(pusher)[1][:, 2], distance)

    def retreat(self, side: Side, direction: npt.ArrayLike, distance: float) -> MotionResult:
        """Move the TCP of ``side`` by ``distance`` metres along ``direction`` (world)."""
        target = self.tracker.pos_des[side] + distance * _unit(direction)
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


def detour(
    start: npt.ArrayLike, goal: npt.ArrayLike, centre: npt.ArrayLike, radius: float
) -> list[FloatArray]:
    """Waypoints from ``start`` to ``goal`` (the last one) keeping out of a sphere.

    If the straight segment passes closer than ``radius`` to ``centre``, one via point is
    inserted on the far side of the segment's closest point (at ``radius / cos 45``, so
    both legs clear the sphere when the ends are outside it), else none. Ends inside the
    sphere are the caller's business.

    Args:
        start: (3,) start point, m.
        goal: (3,) end point, m.
        centre: (3,) sphere centre, m.
        radius: Sphere radius, m.

    Returns:
        The points to move through, ``goal`` last.
    """
    a, b, c = (np.asarray(v, dtype=np.float64) for v in (start, goal, centre))
    d = b - a
    s = float(np.clip((c - a) @ d / max(float(d @ d), 1e-12), 0.0, 1.0))
    away = a + s * d - c
    if float(np.linalg.norm(away)) >= radius:
        return [b]
    if float(np.linalg.norm(away)) < 1e-6:  # through the centre: go over the top
        away = np.array([0.0, 0.0, 1.0]) - d * (d[2] / max(float(d @ d), 1e-12))
    return [c + away / np.linalg.norm(away) * radius * np.sqrt(2.0), b]


def _unit(v: npt.ArrayLike) -> FloatArray:
    a = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(a))
    if a.shape != (3,) or n < 1e-12:
        raise InvalidParameterError(f"direction must be a non-zero 3-vector, got {v!r}")
    return a / n


def _trapezoid(t: float, duration: float, ramp: float) -> float:
    """Speed profile scale so that its integral over [0, duration + ramp] equals duration."""
    if t < ramp:
        return t / ramp
    if t < duration:
        return 1.0
    if t < duration + ramp:
        return 1.0 - (t - duration) / ramp
    return 0.0
