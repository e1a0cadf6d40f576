"""Regrasp by handover (paper VII-E): approach and grasp, release and retreat, grasp checks."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.model import arm_names
from dmg_gym.robot.motions import DualArmController, MotionResult
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class GraspState:
    """Which geoms touch the object, and the grip of one gripper.

    Attributes:
        tip_forces: Normal force of each fingertip of the gripper on the object, N.
        touches_other_arm: A geom of the other arm (links or gripper) touches the object.
        touches_world: The table, floor or another world geom touches the object.
    """

    tip_forces: tuple[float, float]
    touches_other_arm: bool
    touches_world: bool

    @property
    def held(self) -> bool:
        """Both fingertips press (> 0.5 N) and nothing else supports the object."""
        return min(self.tip_forces) > 0.5 and not self.touches_other_arm and not self.touches_world


def grasp_state(ctl: DualArmController, side: Side) -> GraspState:
    """Contacts of the object with the gripper of ``side``, the other gripper and the world."""
    model, data = ctl.model, ctl.data
    other: Side = "left" if side == "right" else "right"
    other_arm = _subtree(model, model.body(arm_names(other).links[0]).id)
    world, touches_other = False, False
    for i in range(data.ncon):
        c = data.contact[i]
        b1, b2 = int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2])
        if ctl.object_id not in (b1, b2):
            continue
        partner = b2 if b1 == ctl.object_id else b1
        world |= partner == 0
        touches_other |= partner in other_arm
    forces = ctl.tracker.grippers[side].contact_forces(data, ctl.object_id)
    return GraspState(forces, touches_other, world)


def approach_and_grasp(
    ctl: DualArmController,
    side: Side,
    tcp_pos: npt.ArrayLike,
    tcp_mat: npt.ArrayLike,
    *,
    approach_distance: float = 0.05,
    width: float = 0.05,
    force: float | None = None,
) -> MotionResult:
    """Open, come in along the approach axis, and close on the object with ``force``.

    Args:
        ctl: Controller of the scene.
        side: Grasping arm.
        tcp_pos: (3,) grasp TCP position (centre between the future contacts), world, m.
        tcp_mat: (3, 3) grasp TCP rotation (x closing axis, z approach), world.
        approach_distance: Start this far back along the approach axis, m.
        width: Opening during the approach, m (<= 0.05).
        force: Grip force, N (default ``params.hold_force``).

    Returns:
        Result whose ``success`` says both fingertips press the object.
    """
    if approach_distance < 0.0:
        raise InvalidParameterError(f"approach_distance must be >= 0, got {approach_distance}")
    pos = np.asarray(tcp_pos, dtype=np.float64)
    mat = np.asarray(tcp_mat, dtype=np.float64).reshape(3, 3)
    ctl.tracker.grippers[side].open(ctl.data, width)
    a = ctl.move_to(side, pos - mat[:, 2] * approach_distance, mat)
    b = ctl.move_to(side, pos, speed=ctl.params.approach_speed)
    g = ctl.grasp(side, force)
    err = max(a.max_tracking_error, b.max_tracking_error)
    return MotionResult(g.success, a.duration + b.duration + g.duration, max_tracking_error=err)


def release_and_retreat(
    ctl: DualArmController, side: Side, distance: float = 0.05, width: float = 0.05
) -> MotionResult:
    """Open the gripper of ``side`` to ``width`` m and back off along its approach axis.

    Returns:
        Result whose ``success`` says the fingertips no longer touch the object.
    """
    ctl.tracker.grippers[side].open(ctl.data, width)
    r = ctl.wait(0.3)
    b = ctl.leave_push(side, distance)
    touching = max(ctl.tracker.grippers[side].contact_forces(ctl.data, ctl.object_id)) > 0.0
    return MotionResult(
        not touching, r.duration + b.duration, max_tracking_error=b.max_tracking_error
    )


def hand_over(
    ctl: DualArmController,
    giver: Side,
    tcp_pos: npt.ArrayLike,
    tcp_mat: npt.ArrayLike,
    *,
    approach_distance: float = 0.05,
    retreat_distance: float = 0.05,
) -> MotionResult:
    """Regrasp: the other arm grasps the object held by ``giver``, then ``giver`` lets go.

    Args:
        ctl: Controller of the scene.
        giver: Arm holding the object now.
        tcp_pos: (3,) grasp TCP position of the taker, world, m.
        tcp_mat: (3, 3) grasp TCP rotation of the taker, world.
        approach_distance: Taker's approach along its z axis, m.
        retreat_distance: Giver's retreat along its z axis, m.

    Returns:
        Result whose ``success`` says the taker holds the object alone afterwards.
    """
    taker: Side = "left" if giver == "right" else "right"
    a = approach_and_grasp(ctl, taker, tcp_pos, tcp_mat, approach_distance=approach_distance)
    b = release_and_retreat(ctl, giver, retreat_distance)
    c = ctl.wait(0.2)
    ok = a.success and b.success and grasp_state(ctl, taker).held
    err = max(a.max_tracking_error, b.max_tracking_error)
    return MotionResult(ok, a.duration + b.duration + c.duration, max_tracking_error=err)


def _subtree(model: mujoco.MjModel, root: int) -> set[int]:
    """Body ids of ``root`` and all its descendants."""
    out = {root}
    for b in range(root + 1, model.nbody):
        if int(model.body_parentid[b]) in out:
            out.add(b)
    return out
