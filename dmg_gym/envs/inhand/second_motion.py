"""In-hand motion of the object in the second gripper during a regrasp (``S2``, paper VI-D)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.pusher_volumes import FloatArray, axis_rotation
from dmg_gym.envs.inhand.result import PrimitiveResult

if TYPE_CHECKING:
    from dmg_gym.envs.inhand.primitives import PrimitiveExecutor

#: Length of a regrasp action: second grasp (6), first grasp (6), ``S2`` translation (3)
#: and rotation (1).
REGRASP_DIM = 16
#: Smallest ``S2`` slide (m) and turn (rad) that are executed.
MIN_SLIDE_M = 1e-4
MIN_TURN_RAD = 1e-3


@dataclass(frozen=True, eq=False)
class S2Motion:
    """The second gripper's in-hand motion of a regrasp: a slide, then a turn.

    Attributes:
        slide_m: (3,) slide of its contacts on the object in its own TCP frame, m (the
            grasp-plane part ``y, z`` is used).
        turn_rad: Turn ``gamma`` in the plan's convention (the env's ``rotation_rad``).
        opening_m: The second grasp's opening, m (for the pushes' clearance checks).
    """

    slide_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    turn_rad: float = 0.0
    opening_m: float = 0.0

    @property
    def slides(self) -> bool:
        """Whether the slide is long enough to be executed."""
        return float(np.linalg.norm(self.slide_m)) >= MIN_SLIDE_M

    @property
    def turns(self) -> bool:
        """Whether the turn is large enough to be executed."""
        return abs(self.turn_rad) >= MIN_TURN_RAD

    @property
    def moves(self) -> bool:
        """Whether there is any motion."""
        return self.slides or self.turns


#: No ``S2``.
NO_S2 = S2Motion()


def split_regrasp(action: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """The parts of a regrasp action (12 or 16 values; 12 means no ``S2``).

    Returns:
        ``(second (6,), first (6,), s2_slide_m (3,), s2_turn_rad)``: the grasps as
        (contact, finger direction) in the object frame; the second gripper's slide in its
        own TCP frame (its ``x`` zeroed) and turn (see :class:`S2Motion`).

    Raises:
        ValueError: Not 12 or 16 values.
    """
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.shape[0] not in (12, REGRASP_DIM):
        raise ValueError(f"a regrasp action has 12 or {REGRASP_DIM} values, got {a.shape[0]}")
    if a.shape[0] == 12:
        return a[:6].copy(), a[6:12].copy(), np.zeros(3), 0.0
    return a[:6].copy(), a[6:12].copy(), np.array([0.0, a[13], a[14]]), float(a[15])


def moved_grasp(grasp: FloatArray, legs: list[FloatArray], gamma: float) -> FloatArray:
    """``T_O_G`` (4x4) after slides by ``legs`` (TCP frame, m), then a turn by ``gamma``.

    The finger turns by ``-gamma`` about the TCP closing axis ``x_G`` (the env's rotation
    convention), about the grasp centre.
    """
    out = np.array(grasp, dtype=np.float64)
    for leg in legs:
        out[:3, 3] = out[:3, 3] + out[:3, :3] @ leg
    if abs(gamma) >= MIN_TURN_RAD:
        out[:3, :3] = axis_rotation(out[:3, 0], -gamma) @ out[:3, :3]
    return out


def second_executor(ex: PrimitiveExecutor) -> PrimitiveExecutor:
    """An executor of the same class with the roles swapped (the second gripper holds).

    It shares the controller, the object, the arms' homes and the IK start state.
    """
    other = ex._second_executor
    if other is None:
        other = type(ex)(ex.ctl, ex.obj, ex.pusher)
        ex._second_executor = other
    other.homes = ex.homes
    other.home_qpos = ex.home_qpos
    other.flipped = False
    return other


def plan_second_motion(
    ex: PrimitiveExecutor, second_in_object: FloatArray, s2: S2Motion
) -> FloatArray | None:
    """The second gripper's grasp after ``S2`` if its pushes are feasible, else ``None``.

    The second gripper holds the object at its own layout pose (the mirror of the first's)
    and the first gripper pushes (the executor's own feasibility with the roles swapped):
    the slide (one push or two legs), then the arc push of the turn.

    Args:
        ex: The env's executor (first gripper holding).
        second_in_object: (4, 4) ``T_O_G`` of the second gripper's grasp before ``S2``.
        s2: The motion.
    """
    ex2 = second_executor(ex)
    legs: list[FloatArray] = []
    if s2.slides:
        found = ex2.translation_legs(s2.slide_m, s2.opening_m, second_in_object)
        if found is None:
            return None
        legs = found
    slid = moved_grasp(second_in_object, legs, 0.0)
    if s2.turns and ex2.rotation_lever(s2.turn_rad, slid, s2.opening_m) is None:
        return None
    return moved_grasp(second_in_object, legs, s2.turn_rad)


def run_second_motion(ex: PrimitiveExecutor, s2: S2Motion) -> PrimitiveResult:
    """Execute ``S2``: the first gripper pushes the object held by the second.

    The second gripper carries the object to its layout pose, the first pushes it there
    (slide, then turn), the second's wrist turns back unflipped. Called while the second
    gripper holds the object and the first has let go.

    Returns:
        Whether every push succeeded, and why not (``execution`` if no reason is known);
        no motion (the regrasp measures the second grasp's over the whole ``S2``).
    """
    ex2 = second_executor(ex)
    ex2._pusher_home()  # the first gripper out of the way
    ex.ctl.move_to(ex2.holder, *ex2.hold_pose(False))
    res = PrimitiveResult(True)
    failure = ""
    if s2.slides:
        res = ex2.translate(s2.slide_m)
        failure = res.failure or failure
    if res.ok and s2.turns:
        res = ex2.rotate(-s2.turn_rad)
        failure = res.failure or failure
    ex2.set_flip(False)
    return PrimitiveResult(res.ok, "" if res.ok else failure or "execution")
