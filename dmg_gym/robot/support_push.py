"""Pushes against a fixed support: ECTS with alpha = 0, the holding arm makes the motion.

The paper (VII-B, "Comments on Single Arm Motions") keeps the ECTS formulation for a single
arm with ``alpha = 0``: the environment is an immobile second arm and the holding arm
alone makes the relative motion. The relative twist ``x_r`` of the "pusher" (here a fixed
support touching the object at the push point) with respect to the holder is the one of
the dual-arm pushes (:meth:`~dmg_gym.robot.push_motions.PushMotions.translate_in_grasp`,
:meth:`~dmg_gym.robot.push_motions.PushMotions.push_rotation`); :func:`ects_split` with
``alpha = 0`` gives the holder ``x1 = -x_r`` (referenced at the support's contact), shifted
to the holder's TCP by :func:`shift_twist` (a rigid-body twist; the first-order map of the
paper refers each twist to its own control point).

Both loops measure progress as the dual-arm ones do (the principal contact on the object,
the object's rotation in the holder's TCP frame: relative quantities, the same whoever
moves), relax the force-controlled grip during the push and tighten it after.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dmg_gym.robot.ects import ects_split, shift_twist
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motion_types import MotionResult
from dmg_gym.robot.motions import DualArmController
from dmg_gym.robot.push_motions import cross3
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]

#: ECTS share of the pushes against a support: the holding arm makes all of the motion.
SUPPORT_ALPHA = 0.0


def holder_twist(
    x_rel: FloatArray, support_point: FloatArray, holder_tcp: FloatArray
) -> FloatArray:
    """The holder's TCP twist realising the relative twist ``x_rel`` against a fixed support.

    Args:
        x_rel: (6,) relative twist of the support with respect to the holder, referenced at
            the support's contact point, world frame (m/s, rad/s).
        support_point: (3,) the support's contact point, world, m.
        holder_tcp: (3,) the holder's TCP position, world, m.

    Returns:
        (6,) the holder's twist at its TCP: ``x1`` of :func:`ects_split` with ``alpha = 0``
        (``-x_rel``), referenced at the TCP.
    """
    x1, _ = ects_split(np.zeros(6), x_rel, SUPPORT_ALPHA)
    return shift_twist(x1, support_point, holder_tcp)


def support_translation(
    ctl: DualArmController,
    holder: Side,
    t_in_tcp: npt.ArrayLike,
    support_point: npt.ArrayLike,
    *,
    feedback: bool = True,
    timeout: float = 5.0,
    reference: tuple[FloatArray, FloatArray] | None = None,
) -> MotionResult:
    """Slide the holder's contacts by ``t_in_tcp`` by moving the holder against a support.

    The object touches the fixed support at the push point. The relative twist is the one
    of :meth:`~dmg_gym.robot.push_motions.PushMotions.translate_in_grasp`: ``m t_hat`` with
    ``t_hat = -R_g t / |t|`` (the object's motion relative to the holder), the speed
    P-controlled on the measured progress of the principal contact, a lateral correction of
    the error across ``t`` and a turn about the grasp axis against the object's own rotation
    in the relaxed grip; the holder makes it (alpha = 0, :func:`holder_twist`). The grip is
    relaxed to :meth:`~dmg_gym.robot.push_motions.PushMotions.slide_grip_force` during the
    slide and tightened to ``hold_force`` after. Ends early, unfinished, on a stall.

    Args:
        ctl: Controller; ``holder`` grips the object, which touches the support.
        holder: Holding (and moving) arm.
        t_in_tcp: (3,) desired contact translation in the holder's TCP frame, m (its x
            component is ignored; the grasp-plane part must be non-zero).
        support_point: (3,) the support's contact point, world, m.
        feedback: Close the loop on the measured contact (else on the commanded travel).
        timeout: Time budget, s.
        reference: ``(c0, r0)``: principal contact (object frame, m) and object rotation in
            the holder's TCP frame the slide counts from; default: now.

    Returns:
        The result (``contact_displacement`` along ``t``, ``contact_shift_in_tcp``).

    Raises:
        InvalidParameterError: ``t_in_tcp`` has no grasp-plane part.
    """
    t = np.asarray(t_in_tcp, dtype=np.float64).copy()
    t[0] = 0.0
    distance = float(np.linalg.norm(t))
    if distance <= 1e-6:
        raise InvalidParameterError(
            f"translation must have a component in the grasp plane, got {t_in_tcp!r}"
        )
    t_hat = t / distance
    s = np.asarray(support_point, dtype=np.float64)
    p = ctl.params
    c0, r0 = (
        (ctl.principal_contact_in_object(holder), ctl.object_in_gripper(holder)[1])
        if reference is None
        else reference
    )
    grip = ctl.tracker.grippers[holder]
    tracker = ctl.tracker
    travelled, time, err = 0.0, 0.0, 0.0
    checkpoint: tuple[float, float] | None = None
    stalled = False
    remaining = distance
    while time < timeout:
        grip.set_force(ctl.slide_grip_force(holder))
        shift = r0 @ (ctl.principal_contact_in_object(holder) - c0)
        along = float(shift @ t_hat)
        remaining = distance - (along if feedback else travelled)
        if remaining < 2e-4:
            break
        if checkpoint is None or (feedback and time >= checkpoint[0]):
            stalled = (
                checkpoint is not None
                and remaining >= 1e-3
                and along - checkpoint[1] < p.stall_progress
            )
            if stalled:
                break
            checkpoint = (time + p.stall_time, along)
        centre, hold_mat = tracker.tcp_pose(holder)
        m = min(p.push_speed, p.push_gain * remaining + 1e-3)
        v = m * (-hold_mat @ t_hat)
        w = np.zeros(3)
        if feedback:
            across = shift - along * t_hat
            across[0] = 0.0
            lateral = p.lateral_gain * (hold_mat @ across)
            speed = float(np.linalg.norm(lateral))
            v = v + (lateral if speed <= m else lateral * (m / speed))
            w = -p.tilt_gain * ctl._rotation_about_x(holder, r0) * hold_mat[:, 0]
            v = v + cross3(w, s - centre)
        x1 = holder_twist(np.concatenate([v, w]), s, tracker.pos_des[holder])
        tracker.step({holder: x1})
        travelled += m * ctl.dt
        time += ctl.dt
        err = max(err, tracker.tracking_error(holder))
    done = remaining < 1e-3 or (time < timeout and not stalled)
    grip.set_force(p.hold_force)
    ctl.wait(p.settle_time)
    shift = r0 @ (ctl.principal_contact_in_object(holder) - c0)
    return MotionResult(
        done,
        time + p.settle_time,
        float(shift @ t_hat),
        ctl._rotation_about_x(holder, r0),
        err,
        (float(shift[0]), float(shift[1]), float(shift[2])),
    )


def support_rotation(
    ctl: DualArmController,
    holder: Side,
    angle: float,
    support_point: npt.ArrayLike,
    *,
    feedback: bool = True,
    timeout: float = 6.0,
    omega_max: float = 0.5,
    reference: FloatArray | None = None,
) -> MotionResult:
    """Turn the object by ``angle`` in the grasp by turning the holder against a support.

    The relative motion of :meth:`~dmg_gym.robot.push_motions.PushMotions.push_rotation`:
    the support's contact turns about the holder's grasp axis through the TCP (the fixed
    contact) with ``|w|`` P-controlled on the remaining angle. With alpha = 0 the holder
    makes it: its TCP stays and it turns by ``-w`` about its own closing axis, while the
    support holds the object at the push point. The grip is relaxed to
    :meth:`~dmg_gym.robot.push_motions.PushMotions.pivot_grip_force`; the turn ends early
    on a stall (``stall_angle`` over ``stall_time``).

    Args:
        ctl: Controller; ``holder`` grips the object, which touches the support.
        holder: Holding (and turning) arm.
        angle: Desired object rotation about the holder's +x axis, relative to the holder,
            rad (signed).
        support_point: (3,) the support's contact point, world, m.
        feedback: Close the loop on the measured rotation.
        timeout: Time budget, s.
        omega_max: Largest angular speed, rad/s.
        reference: (3, 3) object rotation in the holder's TCP frame the angle counts from;
            default: now.

    Returns:
        The result (``contact_displacement``: drift of the fixed contact, m).
    """
    p = ctl.params
    s = np.asarray(support_point, dtype=np.float64)
    tracker = ctl.tracker
    r0 = ctl.object_in_gripper(holder)[1] if reference is None else reference
    c0 = ctl.tcp_in_object(holder)
    centre, hold_mat = tracker.tcp_pose(holder)
    centre = tracker.pos_des[holder].copy()
    axis = hold_mat[:, 0] * np.sign(angle)
    tracker.grippers[holder].set_force(ctl.pivot_grip_force(holder))
    turned, t, err = 0.0, 0.0, 0.0
    checkpoint: tuple[float, float] | None = None
    stalled = False
    remaining = abs(angle)
    while t < timeout:
        done_angle = (
            float(np.sign(angle)) * ctl._rotation_about_x(holder, r0) if feedback else turned
        )
        remaining = abs(angle) - done_angle
        if remaining < 2e-3:
            break
        if feedback and (checkpoint is None or t >= checkpoint[0]):
            stalled = checkpoint is not None and done_angle - checkpoint[1] < p.stall_angle
            if stalled:
                break
            checkpoint = (t + p.stall_time, done_angle)
        w = min(omega_max, p.push_gain * remaining + 0.01)
        rel = np.concatenate([cross3(w * axis, s - centre), w * axis])
        tracker.step({holder: holder_twist(rel, s, tracker.pos_des[holder])})
        turned += w * ctl.dt
        t += ctl.dt
        err = max(err, tracker.tracking_error(holder))
    done = (t < timeout and not stalled) or remaining < np.radians(1.0)
    tracker.grippers[holder].set_force(p.hold_force)
    ctl.wait(p.settle_time)
    moved = float(np.linalg.norm(ctl.tcp_in_object(holder) - c0))
    return MotionResult(done, t + p.settle_time, moved, ctl._rotation_about_x(holder, r0), err)
