"""Sampling of YumiPush-v0 tasks: a grasp, a desired in-hand motion and its push point."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.candidates import GraspCandidates
from dmg_gym.envs.common.object_cache import EnvObject
from dmg_gym.envs.common.push_geometry import (
    BASE_FACE_BEHIND_TCP_M,
    contact_stays_on_face,
    rear_clear_after,
    rotation_push_point,
    translation_push_point,
)
from dmg_gym.envs.push.rewards import GOAL_DIM
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]

TASKS = ("translation", "rotation", "mixed")
TRANSLATION, ROTATION = 0, 1


@dataclass(frozen=True)
class PushTaskParams:
    """Ranges of the sampled goals.

    Attributes:
        translation_range_m: ``(low, high)`` length of the contact translation, m.
        direction_range_rad: Largest angle of the translation direction from ``+z_H`` (the
            approach axis, toward the pusher) in the grasp plane, rad.
        rotation_range_rad: ``(low, high)`` magnitude of the finger rotation, rad (sign
            sampled).
        push_offset_m: Lateral offset ``d_p`` of the rotation push point from the grasp line.
        rear_clearance_m: The object may reach this far behind the TCP, m.
        min_face_alignment: Cosine bound between the push-point normal and the push axis.
        min_moment_arm_m: Smallest lever arm about the grasp axis of a rotation push, m.
    """

    translation_range_m: tuple[float, float] = (0.005, 0.025)
    direction_range_rad: float = float(np.radians(60.0))
    rotation_range_rad: tuple[float, float] = (float(np.radians(10.0)), float(np.radians(40.0)))
    push_offset_m: float = 0.02
    rear_clearance_m: float = BASE_FACE_BEHIND_TCP_M - 0.003
    min_face_alignment: float = 0.6
    min_moment_arm_m: float = 0.01

    def __post_init__(self) -> None:
        lo, hi = self.translation_range_m
        if not 0.0 < lo <= hi < 0.1:
            raise InvalidParameterError("translation_range_m must be 0 < low <= high < 0.1 m")
        lo, hi = self.rotation_range_rad
        if not 0.0 < lo <= hi < np.pi:
            raise InvalidParameterError("rotation_range_rad must be 0 < low <= high < pi")
        if not 0.0 <= self.direction_range_rad <= np.pi / 2:
            raise InvalidParameterError("direction_range_rad must be in [0, pi/2]")


@dataclass(frozen=True, eq=False)
class PushTask:
    """One sampled episode task.

    Attributes:
        kind: :data:`TRANSLATION` or :data:`ROTATION`.
        grasp: Index into the grasp candidates.
        desired_goal: (4,) goal vector (see :mod:`dmg_gym.envs.push.rewards`).
        push_point_in_object: (3,) push point, m.
        push_normal_in_object: (3,) outward normal at the push point.
    """

    kind: int
    grasp: int
    desired_goal: FloatArray
    push_point_in_object: FloatArray
    push_normal_in_object: FloatArray


def sample_task(
    rng: np.random.Generator,
    obj: EnvObject,
    cands: GraspCandidates,
    task: str,
    params: PushTaskParams,
) -> PushTask | None:
    """Draw one grasp and goal from ``rng``; ``None`` if this draw is infeasible.

    Translations ``t = d (0, sin th, cos th)`` in ``H`` must keep the grasp on its faces and
    the object in front of the gripper base; rotations must keep it clear of the base and
    have a push point facing the pusher.
    """
    c = int(rng.integers(len(cands.openings_m)))
    pose = cands.poses_in_object[c]
    kind = (
        TRANSLATION
        if task == "translation"
        else ROTATION
        if task == "rotation"
        else int(rng.integers(2))
    )
    goal = np.zeros(GOAL_DIM)
    if kind == TRANSLATION:
        d = float(rng.uniform(*params.translation_range_m))
        th = float(rng.uniform(-params.direction_range_rad, params.direction_range_rad))
        t = d * np.array([0.0, np.sin(th), np.cos(th)])
        if not contact_stays_on_face(obj, pose, t, float(cands.openings_m[c])):
            return None
        if not rear_clear_after(obj, pose, t, 0.0, params.rear_clearance_m):
            return None
        hit = translation_push_point(obj, pose, t)
        axis = t / d
        goal[:3] = t
    else:
        gamma = float(rng.uniform(*params.rotation_range_rad)) * (
            1.0 if rng.random() < 0.5 else -1.0
        )
        if not rear_clear_after(obj, pose, np.zeros(3), gamma, params.rear_clearance_m):
            return None
        hit = rotation_push_point(obj, pose, gamma, params.push_offset_m)
        axis = np.array([0.0, 0.0, 1.0])
        goal[3] = gamma
    if hit is None:
        return None
    point, normal = hit
    n_g = pose[:3, :3].T @ normal
    if float(n_g @ axis) < params.min_face_alignment:
        return None
    if kind == ROTATION:
        # moment about x_G of a push along -n at the push point: must turn the object by -gamma
        r = pose[:3, :3].T @ (point - pose[:3, 3])
        arm = float(r[2] * n_g[1] - r[1] * n_g[2])
        if arm * -np.sign(goal[3]) < params.min_moment_arm_m:
            return None
    return PushTask(kind, c, goal, point, normal)
