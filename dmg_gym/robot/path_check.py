"""Joint path of straight TCP motions, predicted with the tracker's velocity IK (no physics).

:meth:`~dmg_gym.robot.motions.DualArmController.move_to` moves a TCP along a straight
line while the rotation turns at a constant rate, and the Cartesian tracker follows it with
the differential IK of :class:`~dmg_gym.robot.ik.ArmIK` (DLS, nullspace pull toward
``q_home``, speed limits, joints clamped inside their ranges). IK solutions at the two ends
of a motion do not tell whether the redundant arm gets there: on the way a joint may run
into its limit, the clamp locks it, and the TCP falls behind. :func:`predict_path`
integrates the same velocity IK kinematically along the line in short steps, on a scratch
``MjData``, and reports the joints' least distance from their limits and the largest
tracking error on the way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.ik import ArmIK, orientation_error
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PathParams:
    """Resolution and acceptance of :func:`predict_path`.

    The tracking error left after a prediction step grows with the step (the DLS step
    falls short of its target by a share of it, and the next step makes that up), and at
    coarse steps it exceeds the arm's own tracking error in simulation. The default steps
    keep that artefact well inside ``max_pos_error_m`` (see docs/tuning.md#path-steps).

    Attributes:
        step_m: Longest TCP advance per prediction step, m.
        step_rad: Largest TCP turn per prediction step, rad.
        turn_speed: TCP turn rate of ``move_to``, rad/s (a motion lasts the longer of its
            distance over its speed and its angle over this).
        limit_margin_rad: Least distance of every joint from its limits along the path, rad
            (the IK itself stops joints ``IKParams.limit_margin`` inside).
        max_pos_error_m: Largest TCP position error along the path, m.
        max_rot_error_rad: Largest TCP orientation error along the path, rad.
    """

    step_m: float = 0.001
    step_rad: float = 0.01
    turn_speed: float = 1.0
    limit_margin_rad: float = 0.05
    max_pos_error_m: float = 0.002
    max_rot_error_rad: float = 0.02

    def __post_init__(self) -> None:
        values = (
            self.step_m,
            self.step_rad,
            self.turn_speed,
            self.max_pos_error_m,
            self.max_rot_error_rad,
        )
        if not all(math.isfinite(v) and v > 0.0 for v in values):
            raise InvalidParameterError(
                "PathParams: steps, turn speed and error bounds must be finite and > 0"
            )
        if not (math.isfinite(self.limit_margin_rad) and self.limit_margin_rad >= 0.0):
            raise InvalidParameterError("PathParams: limit_margin_rad must be finite and >= 0")


@dataclass(frozen=True)
class Segment:
    """One straight TCP motion (one ``move_to``).

    Attributes:
        pos: (3,) target TCP position, world, m.
        mat: (3, 3) target TCP rotation, world; ``None`` keeps the rotation.
        speed: Linear TCP speed, m/s (> 0).
    """

    pos: FloatArray
    mat: FloatArray | None
    speed: float


@dataclass(frozen=True)
class PathPrediction:
    """Outcome of :func:`predict_path`.

    Attributes:
        q: (n,) joint angles at the end, rad.
        pos: (3,) desired TCP position at the end (the last target), world, m.
        mat: (3, 3) desired TCP rotation at the end, world.
        min_margin_rad: Least distance of any joint from its limits on the way, rad.
        max_pos_error_m: Largest TCP position error on the way, m.
        max_rot_error_rad: Largest TCP orientation error on the way, rad.
    """

    q: FloatArray
    pos: FloatArray
    mat: FloatArray
    min_margin_rad: float
    max_pos_error_m: float
    max_rot_error_rad: float

    def ok(self, params: PathParams) -> bool:
        """Whether the joints keep their margin and the TCP tracks within the bounds."""
        worst = [self.max_pos_error_m, self.max_rot_error_rad]
        return _within(self.min_margin_rad, worst, params)


def predict_path(
    ik: ArmIK,
    work: mujoco.MjData,
    start_pos: npt.ArrayLike,
    start_mat: npt.ArrayLike,
    segments: Sequence[Segment],
    params: PathParams = PathParams(),
) -> PathPrediction:
    """Follow ``segments`` from the joints in ``work`` with the tracker's velocity IK.

    Each segment is cut into steps of at most ``step_m`` and ``step_rad`` that last as long
    as ``move_to`` takes for them; each step asks :meth:`ArmIK.velocity` for the twist that
    closes the error to the step's target (so the error left over is what the IK could not
    follow) and integrates it. Stops early once a joint is closer than
    ``limit_margin_rad`` to a limit or the TCP falls out of the error bounds.

    Args:
        ik: The arm (its ``q_home`` and ``params`` are the tracker's).
        work: Scratch state whose ``qpos`` holds the start joints; the arm's joints are
            overwritten with the path's (the caller's ``MjData`` copy, not the live one).
        start_pos: (3,) desired TCP position at the start (the tracker's), world, m.
        start_mat: (3, 3) desired TCP rotation at the start, world.
        segments: The motions, in order.
        params: Resolution and acceptance.

    Returns:
        The prediction (joints, errors and margin up to where it stopped).

    Raises:
        InvalidParameterError: A segment's speed is not positive or a pose is not finite.
    """
    pos = np.asarray(start_pos, dtype=np.float64).reshape(3).copy()
    mat = np.asarray(start_mat, dtype=np.float64).reshape(3, 3).copy()
    if not (np.isfinite(pos).all() and np.isfinite(mat).all()):
        raise InvalidParameterError("predict_path: the start pose must be finite")
    adr = ik.qpos_adr
    margin = _margin(ik, work.qpos[adr])
    worst = [0.0, 0.0]  # largest position (m) and orientation (rad) error so far
    last: tuple[FloatArray, FloatArray] | None = None
    for seg in segments:
        target = np.asarray(seg.pos, dtype=np.float64).reshape(3)
        if not (math.isfinite(seg.speed) and seg.speed > 0.0 and np.isfinite(target).all()):
            raise InvalidParameterError("predict_path: segment speeds must be > 0 and poses finite")
        delta = target - pos
        rot = np.zeros(3) if seg.mat is None else orientation_error(mat, seg.mat)
        dist, angle = float(np.linalg.norm(delta)), float(np.linalg.norm(rot))
        n = max(1, math.ceil(max(dist / params.step_m, angle / params.step_rad)))
        dt = max(dist / seg.speed, angle / params.turn_speed, 1e-3) / n
        p0, m0 = pos, mat
        for k in range(1, n + 1):
            pos, mat = p0 + (k / n) * delta, _turned(rot * (k / n)) @ m0
            tcp = _tcp(ik, work)
            if last is not None:  # what the last step left over
                _track(worst, tcp, last)
            last = (pos, mat)
            twist = np.concatenate([pos - tcp[0], orientation_error(tcp[1], mat)]) / dt
            work.qpos[adr] += ik.velocity(work, twist, dt) * dt
            margin = min(margin, _margin(ik, work.qpos[adr]))
            if not _within(margin, worst, params):
                return PathPrediction(work.qpos[adr].copy(), pos, mat, margin, *worst)
    if last is not None:
        _track(worst, _tcp(ik, work), last)
    return PathPrediction(work.qpos[adr].copy(), pos, mat, margin, *worst)


def _tcp(ik: ArmIK, work: mujoco.MjData) -> tuple[FloatArray, FloatArray]:
    """TCP position (3,) m and rotation (3, 3) of the joints in ``work``, world."""
    mujoco.mj_kinematics(ik.model, work)
    mujoco.mj_comPos(ik.model, work)
    return ik.site_pose(work)


def _track(
    worst: list[float], tcp: tuple[FloatArray, FloatArray], target: tuple[FloatArray, FloatArray]
) -> None:
    """Raise ``worst`` (position m, orientation rad) to the errors of ``tcp`` to ``target``."""
    worst[0] = max(worst[0], float(np.linalg.norm(target[0] - tcp[0])))
    worst[1] = max(worst[1], float(np.linalg.norm(orientation_error(tcp[1], target[1]))))


def _within(margin: float, worst: list[float], params: PathParams) -> bool:
    """Whether the margin (rad) and the errors (m, rad) are acceptable."""
    return (
        margin >= params.limit_margin_rad
        and worst[0] <= params.max_pos_error_m
        and worst[1] <= params.max_rot_error_rad
    )


def _margin(ik: ArmIK, q: FloatArray) -> float:
    """Least distance (rad) of the joints ``q`` (n,) from their limits."""
    return float(np.minimum(q - ik.lower, ik.upper - q).min())


def _turned(rotvec: FloatArray) -> FloatArray:
    """(3, 3) rotation of a world-frame rotation vector (rad), Rodrigues' formula."""
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.eye(3)
    k = rotvec / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * (kx @ kx)
