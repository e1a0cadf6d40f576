"""Regrasp by handover (paper VII-E): approach and grasp, release and retreat, grasp checks."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.ik import orientation_error
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.model import arm_names
from dmg_gym.robot.motions import DualArmController, MotionResult
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]

#: Time step of :func:`close_gently`'s commanded opening, s.
CLOSE_TICK_S = 0.01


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
    gentle: bool = False,
    max_position_error_m: float | None = None,
    max_lag_m: float | None = None,
) -> MotionResult:
    """Open, come in along the approach axis, and close on the object with ``force``.

    With ``max_position_error_m``, the gripper closes only if its TCP arrived within that
    distance of ``tcp_pos``: an arm held back on its way in (by a joint limit, or the
    other arm) would close its fingers off the grasp and shove the object.

    Args:
        ctl: Controller of the scene.
        side: Grasping arm.
        tcp_pos: (3,) grasp TCP position (centre between the future contacts), world, m.
        tcp_mat: (3, 3) grasp TCP rotation (x closing axis, z approach), world.
        approach_distance: Start this far back along the approach axis, m.
        width: Opening during the approach, m (<= 0.05).
        force: Grip force, N (default ``params.hold_force``).
        gentle: Close at ``params.close_speed`` (:func:`close_gently`) instead of at once.
        max_position_error_m: Largest TCP position error at the grasp to close with, m
            (``None``: always close).
        max_lag_m: Guard the two motions in (:meth:`~dmg_gym.robot.motions.
            DualArmController.move_to`): a blocked arm stops, and the gripper does not close.

    Returns:
        Result whose ``success`` says both fingertips press the object.
    """
    if approach_distance < 0.0:
        raise InvalidParameterError(f"approach_distance must be >= 0, got {approach_distance}")
    if max_position_error_m is not None and not max_position_error_m > 0.0:
        raise InvalidParameterError(
            f"max_position_error_m must be > 0 m or None, got {max_position_error_m!r}"
        )
    pos = np.asarray(tcp_pos, dtype=np.float64)
    mat = np.asarray(tcp_mat, dtype=np.float64).reshape(3, 3)
    ctl.tracker.grippers[side].open(ctl.data, width)
    a = ctl.move_to(side, pos - mat[:, 2] * approach_distance, mat, max_lag_m=max_lag_m)
    if not a.success:
        return MotionResult(False, a.duration, max_tracking_error=a.max_tracking_error)
    b = ctl.move_to(side, pos, speed=ctl.params.approach_speed, max_lag_m=max_lag_m)
    err = max(a.max_tracking_error, b.max_tracking_error)
    if not b.success:
        return MotionResult(False, a.duration + b.duration, max_tracking_error=err)
    if max_position_error_m is not None:
        off = float(np.linalg.norm(ctl.tracker.tcp_pose(side)[0] - pos))
        if off > max_position_error_m:
            return MotionResult(False, a.duration + b.duration, max_tracking_error=err)
    g = close_gently(ctl, side, force) if gentle else ctl.grasp(side, force)
    return MotionResult(g.success, a.duration + b.duration + g.duration, max_tracking_error=err)


def close_gently(ctl: DualArmController, side: Side, force: float | None = None) -> MotionResult:
    """Close the gripper of ``side`` on the object at ``params.close_speed``, then grip.

    The servo's commanded opening comes down in steps of :data:`CLOSE_TICK_S` until both
    fingertips touch the object (or it reaches 0), with the force limit at the grip force
    already, so the fingertips meet the object slowly and the force builds up smoothly.

    Args:
        ctl: Controller of the scene.
        side: Closing arm.
        force: Grip force, N (default ``params.hold_force``).

    Returns:
        Result whose ``success`` says both fingertips press the object.
    """
    gripper = ctl.tracker.grippers[side]
    gripper.set_force(force or ctl.params.hold_force)
    width = gripper.width(ctl.data)
    step = ctl.params.close_speed * CLOSE_TICK_S
    duration = 0.0
    while width > 0.0 and min(gripper.contact_forces(ctl.data, ctl.object_id)) <= 0.0:
        width = max(0.0, width - step)
        gripper.command_width(ctl.data, width)
        duration += ctl.wait(CLOSE_TICK_S).duration
    g = ctl.grasp(side, force)
    return MotionResult(g.success, duration + g.duration)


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


def place_object(
    ctl: DualArmController,
    carrier: Side,
    obj_pos: npt.ArrayLike,
    obj_mat: npt.ArrayLike,
    *,
    tol_m: float = 5e-4,
    tol_rad: float = 0.009,
    moves: int = 3,
    max_correction_m: float = 0.02,
    max_correction_rad: float = 0.2,
) -> MotionResult:
    """Carry the object held by ``carrier`` until its frame lies at (``obj_pos``, ``obj_mat``).

    The first move carries the object with the grasp as it is (the TCP's measured pose in
    the object frame). Each further move, while the object is still within
    ``max_correction_m`` and ``max_correction_rad`` of its target but not within the
    tolerances, maps the carrier's commanded TCP pose by the object's remaining error, so
    the object's sag in the grip and the arm's tracking error under its weight are taken
    out (mug held by its rim: 3 mm). A larger miss means the arm cannot get there, and
    another move would not help.

    Args:
        ctl: Controller of the scene.
        carrier: Arm holding the object.
        obj_pos: (3,) target position of the object frame, world, m.
        obj_mat: (3, 3) target rotation of the object frame, world.
        tol_m: Position error at which it stops, m.
        tol_rad: Rotation error at which it stops, rad.
        moves: Largest number of moves (the first is the carry itself).
        max_correction_m: Largest position error a further move corrects, m.
        max_correction_rad: Largest rotation error a further move corrects, rad.

    Returns:
        Result whose ``success`` says the object ended within both tolerances.
    """
    if moves < 1 or not (
        tol_m > 0.0 and tol_rad > 0.0 and max_correction_m > 0.0 and max_correction_rad > 0.0
    ):
        raise InvalidParameterError(
            f"place_object needs moves >= 1 and positive tolerances, got moves={moves}, "
            f"tol_m={tol_m}, tol_rad={tol_rad}, max_correction_m={max_correction_m}, "
            f"max_correction_rad={max_correction_rad}"
        )
    pos = np.asarray(obj_pos, dtype=np.float64).reshape(-1)
    flat = np.asarray(obj_mat, dtype=np.float64).reshape(-1)
    if (
        pos.shape != (3,)
        or flat.shape != (9,)
        or not (np.isfinite(pos).all() and np.isfinite(flat).all())
    ):
        raise InvalidParameterError(
            "place_object needs a finite (3,) position and (3, 3) rotation of the object, "
            f"got {pos.size} and {flat.size} values"
        )
    mat = flat.reshape(3, 3)
    tr = ctl.tracker
    duration, err = 0.0, 0.0
    for k in range(moves):
        o_pos, o_mat = ctl.object_pose()
        miss_m, miss_rad = _pose_error(o_pos, o_mat, pos, mat)
        if miss_m <= tol_m and miss_rad <= tol_rad:
            break
        if k == 0:  # the carry: from the TCP's measured pose
            tcp_pos, tcp_mat = tr.tcp_pose(carrier)
        elif miss_m <= max_correction_m and miss_rad <= max_correction_rad:
            tcp_pos, tcp_mat = tr.pos_des[carrier], tr.mat_des[carrier]
        else:
            break
        d_rot = mat @ o_mat.T
        r = ctl.move_to(carrier, d_rot @ (tcp_pos - o_pos) + pos, d_rot @ tcp_mat)
        duration, err = duration + r.duration, max(err, r.max_tracking_error)
    miss_m, miss_rad = _pose_error(*ctl.object_pose(), pos, mat)
    return MotionResult(miss_m <= tol_m and miss_rad <= tol_rad, duration, max_tracking_error=err)


def _pose_error(
    pos: FloatArray, mat: FloatArray, target_pos: FloatArray, target_mat: FloatArray
) -> tuple[float, float]:
    """Distance (m) and rotation angle (rad) of the pose (pos, mat) from the target."""
    return float(np.linalg.norm(target_pos - pos)), float(
        np.linalg.norm(orientation_error(mat, target_mat))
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
