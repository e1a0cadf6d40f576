"""Joint path of the taker through a handover, predicted before it runs (no simulation).

The taker of a regrasp (:mod:`dmg_gym.envs.inhand.regrasp`) comes in round the object's
bounding sphere to its stand-off and grasp (approach), carries the object to the pose at
which the first gripper takes it back (carry), and backs off after letting go (retreat):
straight ``move_to`` motions, each tracked by the velocity IK. IK solutions at the take and
give poses do not tell whether the redundant arm gets from one to the other: a carry that
turns the object far may drive a joint of the taker into its limit half-way, and the object
falls (see docs/tuning.md#handover-path). These helpers list the motions exactly as the
regrasp runs them and
follow them with :func:`~dmg_gym.robot.path_check.predict_path`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import trimesh

from dmg_gym.envs.common.pusher_volumes import FloatArray, Pose, axis_rotation
from dmg_gym.envs.inhand.feasibility import STANDOFF_M
from dmg_gym.robot.ik import orientation_error
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motions import DualArmController, detour
from dmg_gym.robot.path_check import PathParams, PathPrediction, Segment, predict_path
from dmg_gym.robot.primitive_execution import bounding_sphere

#: Acceptance of a handover's taker path: TCP within 25 mm and 0.05 rad of its line, joints
#: inside the IK's own clamp (``IKParams.limit_margin``, 0.02 rad: a joint at the clamp
#: is tracked if the TCP stays on its line). IK solutions at the take and give poses do not
#: tell whether the redundant arm gets from one to the other; the bounds accept the worst
#: predicted errors of traced handovers that succeed and refuse those of handovers that
#: drop the object (see docs/tuning.md#handover-path).
HANDOVER_PATH = PathParams(limit_margin_rad=0.01, max_pos_error_m=0.025, max_rot_error_rad=0.05)


def approach_vias(
    ctl: DualArmController, mesh: trimesh.Trimesh, side: Side, grasp: Pose
) -> list[FloatArray]:
    """Via points (3,) m of ``side`` to its grasp's stand-off round the object's sphere.

    The stand-off itself is not among them. The sphere is the object's bounding sphere
    (:func:`~dmg_gym.robot.primitive_execution.bounding_sphere`) plus ``params.clearance``.
    """
    centre, radius = bounding_sphere(ctl, mesh)
    pre = grasp[0] - STANDOFF_M * grasp[1][:, 2]
    return detour(ctl.tracker.pos_des[side], pre, centre, radius + ctl.params.clearance)[:-1]


def approach_segments(
    ctl: DualArmController, mesh: trimesh.Trimesh, side: Side, grasp: Pose
) -> list[Segment]:
    """The motions of ``side`` from where it is to ``grasp`` (world TCP pose).

    Round the object's sphere (:func:`approach_vias`) turned to the grasp's rotation, to
    the stand-off :data:`STANDOFF_M` back along the approach axis, then in at
    ``approach_speed`` (what ``_approach_clear`` and ``approach_and_grasp`` run).
    """
    pos, mat = grasp
    v = ctl.params.speed
    vias = approach_vias(ctl, mesh, side, grasp)
    return [
        *(Segment(via, mat, v) for via in vias),
        Segment(pos - STANDOFF_M * mat[:, 2], mat, v),
        Segment(pos, None, ctl.params.approach_speed),
    ]


#: Carries turning the object more than this go through a half-way pose, both ways round,
#: rad. Near a half turn the rotation's direction is not fixed by the end poses (its
#: axis-angle flips sign with a small change of the start), so the prediction may go one
#: way round and ``move_to`` the other, into the arm's joint limits. 5 deg from a half
#: turn, the re-aimed take (about 1 deg) cannot flip it (see docs/tuning.md#carry-split).
CARRY_SPLIT_RAD = math.radians(175.0)


def carry_vias(start: Pose, give: Pose) -> list[Pose | None]:
    """Half-way TCP poses (world) of a carry from ``start`` to ``give``, to try in order.

    ``[None]`` (straight) for a turn up to :data:`CARRY_SPLIT_RAD`; otherwise the poses
    half-way along the turn the short way and the long way round, each about a quarter
    turn from both ends, so ``move_to`` turns through them unambiguously.
    """
    rot = orientation_error(start[1], give[1])
    angle = float(np.linalg.norm(rot))
    if not angle > CARRY_SPLIT_RAD:  # also a non-finite pose: predict_path refuses it
        return [None]
    axis = rot / angle
    mid_pos = 0.5 * (start[0] + give[0])
    return [
        (mid_pos, axis_rotation(axis, 0.5 * angle) @ start[1]),
        (mid_pos, axis_rotation(axis, 0.5 * angle - math.pi) @ start[1]),
    ]


def carry_segments(ctl: DualArmController, give: Pose, via: Pose | None = None) -> list[Segment]:
    """The taker's carry to ``give`` (world TCP pose), through ``via``, and its retreat."""
    pos, mat = give
    v = ctl.params.speed
    through = [] if via is None else [Segment(via[0], via[1], v)]
    return [*through, Segment(pos, mat, v), Segment(pos - STANDOFF_M * mat[:, 2], None, v)]


def take_path(
    ctl: DualArmController,
    mesh: trimesh.Trimesh,
    taker: Side,
    take: Pose,
    work: mujoco.MjData,
    layout: Pose | None = None,
) -> PathPrediction | None:
    """The taker's path from where it is to ``take``, or ``None`` if it leaves the bounds.

    With ``layout`` (an ``S2`` motion), the path goes on to that TCP pose, where the taker
    holds the object for the first gripper's pushes. ``work`` is a scratch ``MjData``: its
    ``qpos`` becomes the scene's, then the taker's along the path.

    Args:
        ctl: Controller of the scene (the taker's joints and desired pose now).
        mesh: The object's mesh (its bounding sphere is gone round).
        taker: The arm that takes the object.
        take: World TCP pose of its grasp.
        work: Scratch state of ``ctl.model``.
        layout: World TCP pose to carry the object to after the take, or ``None``.
    """
    ik, tr = ctl.tracker.ik[taker], ctl.tracker
    work.qpos[:] = ctl.data.qpos
    segments = approach_segments(ctl, mesh, taker, take)
    if layout is not None:
        segments.append(Segment(layout[0], layout[1], ctl.params.speed))
    path = predict_path(ik, work, tr.pos_des[taker], tr.mat_des[taker], segments, HANDOVER_PATH)
    return path if path.ok(HANDOVER_PATH) else None


def carry_route(
    ctl: DualArmController, taker: Side, work: mujoco.MjData, taken: PathPrediction, give: Pose
) -> list[Pose] | None:
    """Via poses of a clear carry from the end of ``taken`` to ``give`` (world), or ``None``.

    ``[]`` is a straight carry; otherwise the one half-way pose of :func:`carry_vias`
    along which the taker follows the carry and backs off clear of its joint limits.

    ``work``: scratch ``MjData`` holding the rest of the scene's joints (as
    :func:`take_path` left it); the taker's joints in it are overwritten.
    """
    ik = ctl.tracker.ik[taker]
    for via in carry_vias((taken.pos, taken.mat), give):
        work.qpos[ik.qpos_adr] = taken.q
        segments = carry_segments(ctl, give, via)
        path = predict_path(ik, work, taken.pos, taken.mat, segments, HANDOVER_PATH)
        if path.ok(HANDOVER_PATH):
            return [] if via is None else [via]
    return None
