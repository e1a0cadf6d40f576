"""Parameters and results of the scripted dual-arm motions."""

from __future__ import annotations

from dataclasses import dataclass

from planners.errors import InvalidParameterError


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
        stall_time: A slide ends once its contact has progressed less than
            ``stall_progress`` along the translation over this long, s (a stalled push
            only twists the object in the relaxed grip: the pusher has slipped past the face,
            or the object is blocked; see docs/tuning.md#stall-progress).
        stall_progress: See ``stall_time``, m (the P-controlled push makes at least
            ``0.001 m/s * stall_time``).
        stall_angle: An arc push ends once the object has turned less than this over
            ``stall_time``, rad (the P-controlled turn makes at least
            ``0.01 rad/s * stall_time``): the pusher has lost the object and would sweep
            on along its arc into the object or the holder (docs/tuning.md#stall-angle).
        close_speed: Speed at which a handover grasp's commanded opening comes down until
            both fingertips touch, m/s (:func:`~dmg_gym.robot.handover.close_gently`;
            an instant close meets the object with a force spike that turns it in the
            other gripper's grip; see docs/tuning.md#close-speed).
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
    stall_time: float = 0.5
    stall_progress: float = 3e-4
    stall_angle: float = 2e-3
    close_speed: float = 0.05

    def __post_init__(self) -> None:
        if not (self.stall_time > 0.0 and 0.0 <= self.stall_progress < 1e-3 * self.stall_time):
            raise InvalidParameterError(
                "MotionParams: need stall_time > 0 s and 0 <= stall_progress < the slowest "
                "push's progress over it (0.001 m/s * stall_time)"
            )
        if not 0.0 <= self.stall_angle < 1e-2 * self.stall_time:
            raise InvalidParameterError(
                "MotionParams: need 0 <= stall_angle < the slowest turn's progress over "
                "stall_time (0.01 rad/s * stall_time)"
            )
        if self.lateral_gain < 0.0 or self.approach_speed <= 0.0:
            raise InvalidParameterError("MotionParams: lateral_gain >= 0, approach_speed > 0")
        if not 0.0 < self.close_speed <= 1.0:
            raise InvalidParameterError(
                f"MotionParams: close_speed must be in (0, 1] m/s, got {self.close_speed}"
            )
        if self.tilt_gain < 0.0 or self.clearance < 0.0:
            raise InvalidParameterError("MotionParams: tilt_gain >= 0 and clearance >= 0")
        if not 0.0 < self.pivot_force <= self.hold_force:
            raise InvalidParameterError("MotionParams: need 0 < pivot_force <= hold_force")
        if not min(self.speed, self.push_speed, self.push_gain, self.hold_force) > 0.0:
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
