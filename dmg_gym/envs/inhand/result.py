"""What one primitive of the in-hand executor did: ran or not, why not, how the grasp moved."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from dmg_gym.envs.common.pusher_volumes import FloatArray


class GraspMotion(NamedTuple):
    """How far a grasp moved on the object: TCP slide (m) and turn (rad), ``T_O_G`` frames."""

    slide_m: float = 0.0
    turn_rad: float = 0.0


#: No motion (a refused or zero-length primitive, a regrasp without ``S2``).
NO_MOTION = GraspMotion()


def grasp_motion(before: FloatArray, after: FloatArray) -> GraspMotion:
    """Distance (m) between two ``T_O_G`` TCP positions and the angle (rad) between them."""
    cos = (float(np.trace(after[:3, :3].T @ before[:3, :3])) - 1.0) / 2.0
    dist = float(np.linalg.norm(after[:3, 3] - before[:3, 3]))
    return GraspMotion(dist, float(np.arccos(np.clip(cos, -1.0, 1.0))))


@dataclass(frozen=True)
class PrimitiveResult:
    """Outcome of a translation, rotation or regrasp of the executor.

    Attributes:
        ok: The primitive ran and succeeded (a zero-length one succeeds without motion).
        failure: Why it was refused or failed, one of
            :data:`dmg_gym.envs.inhand.env.FAILURES` (``unreachable``, ``no_push_point``,
            ``no_handover``, ``execution``), or ``""``: it ran (or failed without a
            reason; the env reports ``execution`` then).
        motion: The holding gripper's grasp on the object, measured from the start of the
            primitive's motion to its end (zero when refused before any motion).
        s2_motion: A regrasp's second gripper's grasp, measured over its ``S2`` (the
            env's ``info["s2_slide_m"]`` / ``["s2_turn_rad"]``; zero without ``S2``).
        method: How it ran: ``"push"`` (one or two translation pushes), ``"arc"`` (an arc
            push), ``"drag"`` (:mod:`dmg_gym.envs.inhand.drag`), ``"regrasp"``, or ``""``
            (refused, or nothing to do).
    """

    ok: bool
    failure: str = ""
    motion: GraspMotion = NO_MOTION
    s2_motion: GraspMotion = NO_MOTION
    method: str = ""
