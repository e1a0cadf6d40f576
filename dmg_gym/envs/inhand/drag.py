"""Drags: the second gripper holds the object and moves it through the holder's loosened grip.

A push moves the object only away from the pusher, so it cannot make a slide whose push
point faces the holder's palm (a pull, ``t_z < 0``), a slide along a face too oblique or
too curved for the flat pusher, or a turn without an arc push point. A drag makes any of
them as the same relative motion of the two arms (paper VII-A, ECTS with ``alpha = 1``):
the second gripper closes on the object beside the holder's fingers, the holder lowers its
grip to :data:`DRAG_HOLD_FORCE_N` (the paper's "the first gripper enlarges the grasp to
ease the motion"), the second gripper carries the object along the primitive's motion
relative to the holder's TCP (the contacts slide by ``t`` on the object, or the object
turns about the grasp axis), the holder grips again and the second gripper lets go. The
holder never opens: its contacts slide along the DMG path, as in a push.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from dmg_gym.envs.common.pusher_volumes import (
    FloatArray,
    Pose,
    axis_rotation,
    base_clear_over_turn,
    gripper_volumes_meet,
)
from dmg_gym.envs.inhand.arm_contacts import arm_collides
from dmg_gym.envs.inhand.feasibility import STANDOFF_M, slide_keeps_grasp
from dmg_gym.envs.inhand.handover_path import approach_vias
from dmg_gym.envs.inhand.regrasp import (
    JOINT_LIMIT_MARGIN_RAD,
    TAKER_MAX_COS,
    approach_width,
)
from dmg_gym.envs.inhand.result import grasp_motion
from dmg_gym.robot.handover import approach_and_grasp, grasp_state, release_and_retreat
from dmg_gym.robot.kinematics import MAX_GRIP_FORCE
from dmg_gym.robot.primitive_execution import bounding_sphere
from dmg_gym.robot.push_approach import detour

if TYPE_CHECKING:
    from dmg_gym.envs.inhand.primitives import PrimitiveExecutor

#: Holder's grip force while the object slides through it, N: the fingers keep touching
#: and follow the faces, and their friction (the load the second gripper's grip must
#: carry without turning in it) stays small.
DRAG_HOLD_FORCE_N = 0.5
#: Second gripper's grip force of a drag, N (the Smart gripper's maximum).
DRAG_PINCH_FORCE_N = MAX_GRIP_FORCE
#: Largest position error of the second gripper's TCP at its grasp to close with, m: an
#: arm held back on its way in closes its fingers off the grasp and shoves the object out
#: of the holder's fingers.
DRAG_TAKE_TOL_M = 0.003
#: Largest lag of the second gripper's TCP behind its path on the way to the take, m: an
#: arm that falls farther behind is blocked (by the object, the other arm or a joint
#: limit), and going on would shove the object out of the holder's fingers.
DRAG_MAX_LAG_M = 0.015
#: Closest the two TCPs come during a drag, m (the two finger pairs side by side).
MIN_DRAG_GAP_M = 0.035
#: Largest step between the poses of a drag's turn, rad.
DRAG_TURN_STEP_RAD = float(np.radians(10.0))
#: Candidate grasps of the second gripper tried per drag: closing axes across the
#: holder's first (a two-finger grip turns easily about its own closing axis, and the
#: holder's friction and a turn load it about the holder's), then nearest to
#: :data:`PREFERRED_GAP_M` from the holder.
MAX_PINCH_TRIES = 48
#: Preferred distance of the second gripper's TCP from the holder's, m: close enough for a
#: short arc in a turn, far enough for the two finger pairs.
PREFERRED_GAP_M = 0.05
#: A pinch within this distance (m) and approach-axis angle (rad) of one whose drag failed
#: in the episode is not planned again.
MISSED_PINCH_M = 0.005
MISSED_PINCH_RAD = float(np.radians(20.0))
#: Closed-loop corrections of a drag's end pose at most, and the error that ends them (m,
#: rad): each re-aims the second gripper from the two grips as they are.
DRAG_CORRECTIONS = 4
DRAG_TOL_M = 0.0005
DRAG_TOL_RAD = float(np.radians(0.5))


#: Margin of the holder's grip over the weight's twist at a drag's end (torsional friction
#: ``2 mu F`` against the weight's moment about the grasp axis).
GRIP_SAFETY = 1.5


def hold_force_after(ex: PrimitiveExecutor, object_pose: Pose) -> float | None:
    """The holder's grip force that keeps the object still at ``object_pose``, or ``None``.

    At least the controller's hold force; more (up to the Smart gripper's maximum) where
    the weight's moment about the grasp axis needs it with :data:`GRIP_SAFETY`; ``None``
    where even the maximum would let the object swing about the grasp axis once the
    second gripper lets go (a mug turned until its cup hangs beside the handle).
    """
    ctl = ex.ctl
    m, d = ctl.model, ctl.data
    body = ctl.object_id
    com_in_object = d.xmat[body].reshape(3, 3).T @ (d.xipos[body] - d.xpos[body])
    centre, mat = ex.hold_pose()
    lever = object_pose[0] + object_pose[1] @ com_in_object - centre
    weight = float(m.body_mass[body]) * m.opt.gravity
    torque = abs(float(np.cross(lever, weight) @ mat[:, 0]))
    tips = ctl.tracker.grippers[ex.holder].tip_geom_ids
    mu = float(min(m.geom_friction[g, 1] for g in tips))
    force = GRIP_SAFETY * torque / max(2.0 * mu, 1e-9)
    if force > MAX_GRIP_FORCE:
        return None
    return max(force, float(ctl.params.hold_force))


@dataclass(frozen=True)
class DragPlan:
    """A drag the second gripper can make.

    Attributes:
        pinch_in_object: (4, 4) ``T_O_G`` of the second gripper's grasp.
        opening_m: Distance between its two contacts, m.
        approach_width_m: Its opening as it comes in, m.
        hold_force_n: The holder's grip force after the drag, N (:func:`hold_force_after`).
    """

    pinch_in_object: FloatArray
    opening_m: float
    approach_width_m: float
    hold_force_n: float


def moved_grasp(
    pose_in_object: FloatArray, t_in_tcp: FloatArray | None, object_angle: float
) -> FloatArray:
    """The holder's ``T_O_G`` (4, 4) after a slide by ``t`` (G frame, m) or a turn.

    The turn: the object by ``object_angle`` rad about the holder's TCP ``x`` axis (the
    grasp axis through the contacts' midpoint), which keeps the TCP's position on the object.
    """
    out = pose_in_object.copy()
    if t_in_tcp is not None:
        out[:3, 3] = out[:3, 3] + out[:3, :3] @ np.asarray(t_in_tcp, dtype=np.float64)
    if object_angle != 0.0:
        # T_W_O' = Rx(a) T_W_O about the TCP, so T_O'_G = T_O_G Rx(-a) in the G frame
        out[:3, :3] = out[:3, :3] @ axis_rotation(np.array([1.0, 0.0, 0.0]), -object_angle)
    return out


def object_pose_for(holder_tcp: Pose, grasp_in_object: FloatArray) -> Pose:
    """World pose of the object that puts the holder's TCP at ``grasp_in_object``."""
    r_wo = holder_tcp[1] @ grasp_in_object[:3, :3].T
    return holder_tcp[0] - r_wo @ grasp_in_object[:3, 3], r_wo


def _world(object_pose: Pose, pose_in_object: FloatArray) -> Pose:
    o_pos, o_mat = object_pose
    return o_pos + o_mat @ pose_in_object[:3, 3], o_mat @ pose_in_object[:3, :3]


def drag_grasps_in_object(
    start_in_object: FloatArray, t_in_tcp: FloatArray | None, object_angle: float
) -> list[FloatArray]:
    """The holder's ``T_O_G`` along a drag: every :data:`DRAG_TURN_STEP_RAD` of a turn."""
    n = max(1, int(np.ceil(abs(object_angle) / DRAG_TURN_STEP_RAD)))
    if t_in_tcp is not None:
        return [moved_grasp(start_in_object, f * t_in_tcp, 0.0) for f in (0.5, 1.0)]
    return [moved_grasp(start_in_object, None, object_angle * (k / n)) for k in range(1, n + 1)]


def plan_drag(
    ex: PrimitiveExecutor,
    t_in_tcp: FloatArray | None,
    object_angle: float,
    opening_m: float,
    grasp: FloatArray | None = None,
) -> DragPlan | None:
    """A drag that slides the holder's grasp by ``t`` or turns the object, or ``None``.

    No simulation. The slide must keep the grasp on its faces
    (:func:`~dmg_gym.envs.inhand.feasibility.slide_keeps_grasp`), a turn keep the object out
    of the holder's base (:func:`~dmg_gym.envs.common.pusher_volumes.base_clear_over_turn`).
    A grasp of the second gripper among the env's candidates (``ex.pinch_candidates``)
    must come in from above or beside, its open fingers clear of the object
    (:func:`~dmg_gym.envs.inhand.regrasp.approach_width`), its volume clear of the
    holder's at every pose of the motion (:data:`MIN_DRAG_GAP_M`), its arm's IK must
    reach the stand-off, the grasp and every pose of the motion in one chain, clear of the
    joint limits, and follow its way in round the object's sphere with the arm's links
    out of the object (:meth:`~dmg_gym.envs.inhand.feasibility.PushFeasibility.
    way_in_clear`). The holder must be able to keep the object still at the end
    (:func:`hold_force_after`). A pinch near one whose drag failed in this episode
    (``ex.missed_pinches``) is passed over.

    Args:
        ex: The executor (its holder holds the object).
        t_in_tcp: (3,) slide (holder TCP frame, m), or ``None`` for a turn.
        object_angle: The turn of the object about the holder's TCP ``x`` axis, rad.
        opening_m: The holder's grasp opening, m.
        grasp: The holder's ``T_O_G`` to assume (default: the current one).
    """
    cands = ex.pinch_candidates
    if cands is None:
        return None
    pose = ex.grasp_pose(ex.holder) if grasp is None else grasp
    if t_in_tcp is not None:
        if not slide_keeps_grasp(ex.obj, pose, t_in_tcp, opening_m):
            return None
    elif abs(object_angle) < 1e-3 or not base_clear_over_turn(
        ex.obj.surface_points, pose, object_angle
    ):
        return None
    hold = ex.hold_pose()
    o_start = object_pose_for(hold, pose)
    steps = [object_pose_for(hold, g) for g in drag_grasps_in_object(pose, t_in_tcp, object_angle)]
    end_force = hold_force_after(ex, steps[-1])
    if end_force is None:
        return None
    poses, openings = cands
    # vectorised first tests: approach axis and TCP gap at the start and the end
    z = poses[:, :3, 2] @ o_start[1].T
    gaps = [
        np.linalg.norm(o[0] + poses[:, :3, 3] @ o[1].T - hold[0], axis=1)
        for o in (o_start, steps[-1])
    ]
    ok = (z[:, 2] <= TAKER_MAX_COS) & (z @ hold[1][:, 2] <= TAKER_MAX_COS)
    ok &= (gaps[0] >= MIN_DRAG_GAP_M) & (gaps[1] >= MIN_DRAG_GAP_M)
    for missed in ex.missed_pinches:  # a take that failed fails again from about here
        near = np.linalg.norm(poses[:, :3, 3] - missed[:3, 3], axis=1) < MISSED_PINCH_M
        ok &= ~(near & (poses[:, :3, 2] @ missed[:3, 2] > np.cos(MISSED_PINCH_RAD)))
    order = np.flatnonzero(ok)
    across = np.round(np.abs(poses[order, :3, 0] @ pose[:3, 0]), 1)  # |cos| of the axes
    order = order[np.lexsort((np.abs(gaps[0][order] - PREFERRED_GAP_M), across))]
    lo, hi = np.asarray(ex.obj.mesh.bounds, dtype=np.float64)
    sphere = (
        o_start[0] + o_start[1] @ (0.5 * (lo + hi)),
        0.5 * float(np.linalg.norm(hi - lo)) + ex.ctl.params.clearance,
    )
    for c in order[:MAX_PINCH_TRIES]:
        cand = poses[c]
        width = approach_width(ex.obj, cand, float(openings[c]))
        if width is None:
            continue
        take = _world(o_start, cand)
        moving = [take, *(_world(o, cand) for o in steps)]
        standoff = (take[0] - STANDOFF_M * take[1][:, 2], take[1])
        if any(
            gripper_volumes_meet(p, float(openings[c]), hold, opening_m) for p in moving
        ) or gripper_volumes_meet(standoff, width, hold, opening_m):
            continue
        chain = [standoff, *moving]
        if not (
            _ik_chain_from(ex, ex.ctl.data.qpos, chain)
            or (ex.home_qpos is not None and _ik_chain_from(ex, ex.home_qpos, chain))
        ):
            continue
        vias = detour(ex.ctl.tracker.pos_des[ex.pusher], standoff[0], *sphere)[:-1]
        if ex.way_in_clear(ex.ctl.data, standoff, take, o_start, ex.flipped, vias):
            return DragPlan(cand.copy(), float(openings[c]), float(width), end_force)
    return None


def _ik_chain_from(ex: PrimitiveExecutor, qpos: FloatArray, poses: list[Pose]) -> bool:
    """:func:`_ik_chain` with the IK started at ``qpos``.

    The IK is local: the arm where it is now and at its home state may lie in different
    basins, so a plan tries both.
    """
    start = ex._scratch
    start.qpos[:] = qpos
    return _ik_chain(ex, start, poses)


def _ik_chain(ex: PrimitiveExecutor, start: mujoco.MjData, poses: list[Pose]) -> bool:
    """Whether the pusher's IK reaches every pose in turn from ``start``, collision-free.

    Each solution must keep :data:`JOINT_LIMIT_MARGIN_RAD` from the joint limits and its
    arm must not touch the world or the other arm (:func:`arm_collides`): a reachable pose
    whose wrist meets the table leaves the tracker short of it and pulls the object out of
    the holder's grip.
    """
    ik = ex.ctl.tracker.ik[ex.pusher]
    geoms, ignore = ex.arm_geoms(ex.pusher), ex.obj_geoms
    for pos, mat in poses:
        res = ik.solve(start, pos, mat, pos_tol=1e-4, rot_tol=1e-3, max_iter=200)
        if not (res.pos_error < 1e-3 and res.rot_error < 0.02):
            return False
        margin = float(np.minimum(res.q - ik.lower, ik.upper - res.q).min())
        if margin < JOINT_LIMIT_MARGIN_RAD:
            return False
        start.qpos[ik.qpos_adr] = res.q
        if arm_collides(ex.ctl.model, start, geoms, ignore):
            return False
    return True


def leave_round_object(ex: PrimitiveExecutor) -> None:
    """The second gripper home round the object's sphere (it may be beside or below it).

    Straight out of the sphere from its centre, then :func:`~dmg_gym.robot.push_approach.
    detour` legs round it, then home: the pusher's way home (up, then across) would
    sweep through an object held beside or above the place a drag let go of it.
    """
    ctl, p = ex.ctl, ex.pusher
    if p not in ex.homes:
        return
    centre, radius = bounding_sphere(ctl, ex.obj.mesh)
    radius += ctl.params.clearance
    here = ctl.tracker.pos_des[p].copy()
    d = here - centre
    dist = float(np.linalg.norm(d))
    if dist < radius:
        here = centre + (d / dist if dist > 1e-9 else np.array([0.0, 0.0, 1.0])) * radius
        ctl.move_to(p, here)
    home_pos, home_mat = ex.homes[p]
    parked = ex.parked(home_pos)  # a large object may reach the home pose
    goal = home_pos if parked is None else parked
    for via in detour(here, goal, centre, radius)[:-1]:
        ctl.move_to(p, via)
    ctl.move_to(p, goal, home_mat)


def _way_in(ex: PrimitiveExecutor, plan: DragPlan) -> bool:
    """The second gripper to half its stand-off before the take, by guarded motions.

    Round the object's sphere to the stand-off, then to half of it (the take re-aimed at
    the object as it is before each leg); ``False`` if the arm fell
    :data:`DRAG_MAX_LAG_M` behind on the way (it stops where it is).
    """
    ctl, p = ex.ctl, ex.pusher
    take = ex.handover._taken_at(plan.pinch_in_object)
    for via in approach_vias(ctl, ex.obj.mesh, p, take):
        if not ctl.move_to(p, via, take[1], max_lag_m=DRAG_MAX_LAG_M).success:
            return False
    take = ex.handover._taken_at(plan.pinch_in_object)
    half = take[0] - 0.5 * STANDOFF_M * take[1][:, 2]
    return ctl.move_to(p, half, take[1], max_lag_m=DRAG_MAX_LAG_M).success


def run_drag(
    ex: PrimitiveExecutor,
    plan: DragPlan,
    t_in_tcp: FloatArray | None,
    object_angle: float,
) -> bool:
    """Carry out a drag planned by :func:`plan_drag` (simulates).

    The targets of the second gripper follow from the holder's measured TCP pose and the
    second gripper's measured grasp on the object, so the end pose is corrected
    :data:`DRAG_CORRECTIONS` times for the slip of either grip.

    Returns:
        Whether the holder holds the object at the end (the env measures the motion).
    """
    ctl, h, p = ex.ctl, ex.holder, ex.pusher
    start_grasp = ex.grasp_pose(h)
    got = _way_in(ex, plan)
    if got:
        take = ex.handover._taken_at(plan.pinch_in_object)
        got = (
            approach_and_grasp(
                ctl,
                p,
                *take,
                approach_distance=0.5 * STANDOFF_M,
                width=plan.approach_width_m,
                force=DRAG_PINCH_FORCE_N,
                gentle=True,
                max_position_error_m=DRAG_TAKE_TOL_M,
                max_lag_m=DRAG_MAX_LAG_M,
            ).success
            and min(grasp_state(ctl, p).tip_forces) > 0.5
        )
    if not got:
        release_and_retreat(ctl, p, STANDOFF_M, plan.approach_width_m)
        ex._pusher_home()
        return False
    gripper = ctl.tracker.grippers[h]
    hold_force = gripper.force_limit()
    gripper.set_force(DRAG_HOLD_FORCE_N)
    try:
        targets = drag_grasps_in_object(start_grasp, t_in_tcp, object_angle)
        for k in range(len(targets) + DRAG_CORRECTIONS):
            goal = targets[min(k, len(targets) - 1)]
            if k >= len(targets):
                dist, ang = grasp_motion(goal, ex.grasp_pose(h))
                if dist < DRAG_TOL_M and ang < DRAG_TOL_RAD:
                    break
            pinch = ex.grasp_pose(p)  # as it holds now (its grip may have slipped)
            o_pos, o_mat = object_pose_for(ctl.tracker.tcp_pose(h), goal)
            ctl.move_to(p, o_pos + o_mat @ pinch[:3, 3], o_mat @ pinch[:3, :3])
        ctl.wait(0.1)
    finally:
        gripper.set_force(hold_force)
    ctl.grasp(h, max(hold_force, plan.hold_force_n))
    release_and_retreat(ctl, p, STANDOFF_M, plan.approach_width_m)
    leave_round_object(ex)
    ctl.wait(0.1)
    return grasp_state(ctl, h).held
