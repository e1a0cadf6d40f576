"""Regrasp of the in-hand object by a handover to the other gripper and back (VII-E)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from dmg_gym.envs.common.object_cache import EnvObject
from dmg_gym.envs.common.push_geometry import fingers_clear
from dmg_gym.envs.common.pusher_volumes import (
    FloatArray,
    Pose,
    fingers_meet_base,
    gripper_bases_meet,
)
from dmg_gym.envs.inhand.feasibility import STANDOFF_M
from dmg_gym.envs.inhand.handover_path import approach_vias, carry_route, take_path
from dmg_gym.envs.inhand.result import NO_MOTION, GraspMotion, PrimitiveResult, grasp_motion
from dmg_gym.envs.inhand.second_motion import (
    NO_S2,
    S2Motion,
    plan_second_motion,
    run_second_motion,
)
from dmg_gym.robot.handover import (
    approach_and_grasp,
    grasp_state,
    place_object,
    release_and_retreat,
)
from dmg_gym.robot.kinematics import MAX_GRIP_FORCE, Side
from dmg_gym.robot.path_check import PathPrediction
from dmg_gym.sim.held_scene import hold_tcp_pose

if TYPE_CHECKING:
    from dmg_gym.envs.inhand.primitives import PrimitiveExecutor

#: Closest allowed distance between the two grippers' TCPs of a handover, m.
MIN_TCP_GAP_M = 0.03
#: Largest cosine of a taker's approach axis with the vertical (it comes in from above or
#: from its own side, not from below) and with the holder's approach axis.
TAKER_MAX_COS = 0.3
#: Least distance of a taker's IK solution from its joint limits, rad.
JOINT_LIMIT_MARGIN_RAD = 0.05
#: Opening of a gripper coming in to a grasp, m (the widest; narrower where it would
#: touch the object, :func:`approach_width`).
OPEN_WIDTH_M = 0.05
#: Clearance of each fingertip from its contact when a gripper comes in narrowed, m.
NARROW_CLEARANCE_M = 0.006
#: Tries of the first gripper's grasp at the end of a regrasp.
REGRASP_ATTEMPTS = 2
#: Grip force of the second gripper's take across a thin wall, N (the Smart gripper's
#: maximum): at the hold force a thin rim rocks in the grip (one tip unloaded at times) and
#: falls out while the first gripper comes in. Thicker takes close with the hold force: an
#: instant close at the maximum on a thicker wall knocks the object out of the holder's
#: grasp (see docs/tuning.md#take-force).
TAKE_FORCE_N = MAX_GRIP_FORCE
#: Takes narrower than this (the second grasp's opening, m) are across a thin wall.
THIN_WALL_M = 0.008


def take_force(opening_m: float) -> float | None:
    """Grip force of a take whose grasp opens ``opening_m`` (m), N.

    :data:`TAKE_FORCE_N` across a thin wall (under :data:`THIN_WALL_M`; an opening not
    known, 0, counts as thin: the firmer grip), else ``None`` (the controller's hold force).
    """
    return TAKE_FORCE_N if opening_m < THIN_WALL_M else None


def approach_width(obj: EnvObject, pose_in_object: FloatArray, opening_m: float) -> float | None:
    """Opening a gripper can come in with to a grasp without touching the object, or ``None``.

    Fully open (:data:`OPEN_WIDTH_M`) if :func:`fingers_clear` allows it, else narrowed to
    ``opening_m`` plus :data:`NARROW_CLEARANCE_M` per fingertip (a grasp next to a step
    or in a corner, where the open fingers would land on the neighbouring face).
    """
    for width in (OPEN_WIDTH_M, opening_m + 2.0 * NARROW_CLEARANCE_M):
        if width <= OPEN_WIDTH_M and fingers_clear(obj, pose_in_object, width):
            return width
    return None


class Handover:
    """Regrasp of the object an executor's holder holds: a handover to the pusher and back.

    The pusher takes the object, the holder lets go and grasps it again at its new grasp
    (:mod:`dmg_gym.robot.handover`).

    Args:
        ex: The executor (its controller, object, sides, flip state and arm motions).
    """

    def __init__(self, ex: PrimitiveExecutor) -> None:
        self.ex = ex

    def release_width(self) -> float | None:
        """Opening (m) the holder can let go with and back off without touching the object.

        Its opening fingers must not land on a neighbouring face, nor drag the object along
        as it backs off: the approach to its grasp run in reverse (:func:`approach_width`
        of its current grasp and finger gap): a holder opened wide beside a step lands its
        finger side on the step and pulls the object out of the taker's grasp as it backs
        off (see docs/tuning.md#release-width). ``None`` if even narrowed its fingers touch.
        """
        ex = self.ex
        gap = ex.ctl.tracker.grippers[ex.holder].width(ex.ctl.data)
        return approach_width(ex.obj, ex.grasp_pose(ex.holder), gap)

    def _taker_ok(
        self,
        pos: FloatArray,
        mat: FloatArray,
        hold: Pose,
        start: mujoco.MjData | None = None,
        approach: bool = True,
    ) -> FloatArray | None:
        """Taker pose reachable without meeting the holder: from above or its own side.

        With ``approach``, the two grippers' base boxes must stay apart at the grasp pose
        and along the approach from the stand-off
        (:func:`~dmg_gym.envs.common.pusher_volumes.gripper_bases_meet`: a taker whose base runs
        into the holder's stops short of its grasp and closes on nothing).

        Returns the taker's joint angles there (``None`` if not reachable). The IK starts
        from ``start`` (an ``MjData``; default the current state) so that a chain of
        poses follows one arm configuration, as the Cartesian tracker does, and its
        solution must keep :data:`JOINT_LIMIT_MARGIN_RAD` from the joint limits (a joint
        pinned at its limit leaves the tracker short of the pose).
        """
        z, z_h = mat[:, 2], hold[1][:, 2]
        if z[2] > TAKER_MAX_COS or float(z @ z_h) > TAKER_MAX_COS:
            return None
        if float(np.linalg.norm(pos - hold[0])) < MIN_TCP_GAP_M:
            return None
        if approach and any(
            gripper_bases_meet((pos - f * STANDOFF_M * z, mat), hold) for f in (0.0, 0.5, 1.0)
        ):
            return None
        ik = self.ex.ctl.tracker.ik[self.ex.pusher]
        data = self.ex.ctl.data if start is None else start
        q = None
        for p in (pos, pos - STANDOFF_M * z):
            res = ik.solve(data, p, mat, pos_tol=1e-4, rot_tol=1e-3, max_iter=200)
            if not (res.pos_error < 1e-3 and res.rot_error < 0.02):
                return None
            q = res.q if q is None else q  # the grasp pose's solution
        assert q is not None
        margin = float(np.minimum(q - ik.lower, ik.upper - q).min())
        return q if margin >= JOINT_LIMIT_MARGIN_RAD else None

    def regrasp_plan(
        self,
        second_in_object: FloatArray,
        first_in_object: FloatArray,
        s2: S2Motion = NO_S2,
        widths_m: tuple[float, float] = (OPEN_WIDTH_M, OPEN_WIDTH_M),
    ) -> tuple[Pose, Pose, bool, list[Pose]] | None:
        """Taker poses (now, at the final object pose), flip state and carry vias, or ``None``.

        The vias are world TCP poses the taker carries the object through
        (:func:`~dmg_gym.envs.inhand.handover_path.carry_route`).

        The holder must be able to let go (:meth:`release_width`). The taker's closed
        fingers (``s2.opening_m``) must also stay clear of the holder's
        base as the holder backs off after the take
        (:func:`~dmg_gym.envs.common.pusher_volumes.fingers_meet_base`), and its arm must follow
        the straight lines of its motions, the approach, the carry and the retreat, with
        the tracker's velocity IK clear of its joint limits
        (:mod:`dmg_gym.envs.inhand.handover_path`; the IK solutions at their ends do not
        tell: a carry turning the object half a turn can pin a joint half-way).

        Args:
            second_in_object: (4, 4) ``T_O_G`` of the second gripper's grasp.
            first_in_object: (4, 4) ``T_O_G`` of the first gripper's new grasp.
            s2: The second gripper's in-hand motion between the first's release and regrasp.
            widths_m: Openings of the second and the first gripper as they come in, m.
        """
        ex = self.ex
        if not (
            fingers_clear(ex.obj, second_in_object, widths_m[0])
            and fingers_clear(ex.obj, first_in_object, widths_m[1])
        ):
            return None
        if self.release_width() is None:  # the holder cannot let go without touching
            return None
        o_pos, o_mat = ex.ctl.object_pose()
        take = (o_pos + o_mat @ second_in_object[:3, 3], o_mat @ second_in_object[:3, :3])
        q_take = self._taker_ok(*take, ex.hold_pose())
        if q_take is None:
            return None
        # the holder backs off twice its stand-off once the taker has the object
        if fingers_meet_base(take, s2.opening_m, ex.hold_pose(), 2.0 * STANDOFF_M):
            return None
        if s2.moves:
            after = plan_second_motion(ex, second_in_object, s2)
            if after is None:
                return None
            second_in_object = after  # the grasp the second gripper hands back with
        start = ex._scratch  # the IK reads qpos only (ArmIK.solve copies it)
        taken: PathPrediction | None = None
        for f in (ex.flipped, not ex.flipped):
            hold = ex.hold_pose(f)
            r_wo = hold[1] @ first_in_object[:3, :3].T
            p_wo = hold[0] - r_wo @ first_in_object[:3, 3]
            give = (p_wo + r_wo @ second_in_object[:3, 3], r_wo @ second_in_object[:3, :3])
            # the taker holds the object there, the first gripper comes in to its grasp
            start.qpos[:] = ex.ctl.data.qpos
            start.qpos[ex.ctl.tracker.ik[ex.pusher].qpos_adr] = q_take
            if self._taker_ok(*give, hold, start, approach=False) is None:
                continue
            if any(
                gripper_bases_meet(give, (hold[0] - t * STANDOFF_M * hold[1][:, 2], hold[1]))
                for t in (0.0, 0.5, 1.0)
            ):
                continue
            # the taker's arm must also follow the lines of the take (and of S2's carry
            # to its layout pose) and of the hand back clear of its joint limits (the
            # most costly check, last; ``start`` is its scratch state)
            if taken is None:
                layout = hold_tcp_pose(ex.pusher, False) if s2.moves else None
                taken = take_path(ex.ctl, ex.obj.mesh, ex.pusher, take, start, layout)
                if taken is None:
                    return None
            vias = carry_route(ex.ctl, ex.pusher, start, taken, give)
            if vias is not None:
                return take, give, f, vias
        return None

    def regrasp(
        self,
        second_in_object: FloatArray,
        first_in_object: FloatArray,
        s2: S2Motion = NO_S2,
        widths_m: tuple[float, float] = (OPEN_WIDTH_M, OPEN_WIDTH_M),
    ) -> PrimitiveResult:
        """Handover and back (VII-E): the object ends held by the holder at ``first``.

        The second gripper takes the object, the first releases and backs off, the second
        optionally moves the object in its own hand (``S2``: it holds the object at its
        layout pose and the first gripper pushes, :mod:`dmg_gym.envs.inhand.second_motion`),
        carries the object so that the first grasp lies at the layout pose, the first
        grasps it there, the second releases and goes home. Arguments as
        :meth:`regrasp_plan`.
        """
        plan = self.regrasp_plan(second_in_object, first_in_object, s2, widths_m)
        if plan is None:
            return PrimitiveResult(False, "no_handover")
        take, _give, f, vias = plan
        ex = self.ex
        ctl, h, p = ex.ctl, ex.holder, ex.pusher
        grasp0 = ex.grasp_pose(h)

        def result(
            ok: bool, failure: str = "", s2_motion: GraspMotion = NO_MOTION
        ) -> PrimitiveResult:
            return PrimitiveResult(ok, failure, grasp_motion(grasp0, ex.grasp_pose(h)), s2_motion)

        release = self.release_width() or OPEN_WIDTH_M  # not None: checked by the plan
        self._approach_clear(p, take)
        # re-aimed on the way in: the object may have sagged in the holder's grip while the
        # taker came round, moving a thin rim by more than its width
        # (docs/tuning.md#min-wall-depth)
        take = self._taken_at(second_in_object)
        ctl.move_to(p, take[0] - 0.5 * STANDOFF_M * take[1][:, 2], take[1])
        take = self._taken_at(second_in_object)
        if not (
            approach_and_grasp(
                ctl,
                p,
                *take,
                approach_distance=0.5 * STANDOFF_M,
                width=widths_m[0],
                force=take_force(s2.opening_m),
            ).success
            # the taker's own two tips decide: its closing may unload one of the
            # holder's to 0 N, which lets go next anyway (docs/tuning.md#taker-tips)
            and min(grasp_state(ctl, p).tip_forces) > 0.5
        ):
            # the second gripper did not get the object: the first keeps it
            release_and_retreat(ctl, p, STANDOFF_M, widths_m[0])
            ex._pusher_home()
            return result(False, "execution")
        first_before, flip_before = ex.grasp_pose(h), ex.flipped
        ok = release_and_retreat(ctl, h, STANDOFF_M, release).success
        ctl.leave_push(h, STANDOFF_M)
        s2_motion = NO_MOTION
        if s2.moves:
            before = ex.grasp_pose(p)
            moved = run_second_motion(ex, s2)
            s2_motion = grasp_motion(before, ex.grasp_pose(p))
            self._approach_clear(h, ex.hold_pose())
            if not moved.ok:  # S2 failed: the first gripper takes the object back as it is
                if self._hand_back(first_before, flip_before, 1):
                    release_and_retreat(ctl, p, STANDOFF_M)
                    ex._pusher_home()
                    ctl.wait(0.2)
                return result(False, moved.failure, s2_motion)
        for via in vias:  # a carry near a half turn: through its planned half-way pose
            ctl.move_to(p, *via)
        if not self._hand_back(first_in_object, f, REGRASP_ATTEMPTS, widths_m[1]):
            # the first gripper missed its new grasp twice: give the object back at the
            # grasp it had (reachable a moment ago), the regrasp itself failed
            if self._hand_back(first_before, flip_before, 1):
                release_and_retreat(ctl, p, STANDOFF_M)
                ex._pusher_home()
                ctl.wait(0.2)
            return result(False, "execution", s2_motion)  # else the object stays in the second
        ok = release_and_retreat(ctl, p, STANDOFF_M, widths_m[0]).success and ok
        ex._pusher_home()
        ctl.wait(0.2)
        return result(ok and grasp_state(ctl, h).held, "", s2_motion)

    def _taken_at(self, second_in_object: FloatArray) -> Pose:
        """World TCP pose of the second gripper's grasp at the object's current pose."""
        o_pos, o_mat = self.ex.ctl.object_pose()
        return o_pos + o_mat @ second_in_object[:3, 3], o_mat @ second_in_object[:3, :3]

    def _hand_back(
        self,
        first_in_object: FloatArray,
        flipped: bool,
        attempts: int,
        width_m: float = OPEN_WIDTH_M,
    ) -> bool:
        """Carry the object so ``first_in_object`` lies at the layout pose, grasp it there.

        The second gripper carries the object with its grasp as it actually landed (a take
        may shift it a little); the first gripper (wrist turned to ``flipped``) comes in and
        grasps (opened to ``width_m`` on the way in); a miss backs it off and, with
        ``attempts`` left, comes again with the object re-placed.

        Returns:
            Whether the first gripper's fingertips both press the object.
        """
        ex = self.ex
        ctl, h, p = ex.ctl, ex.holder, ex.pusher
        hold_f = ex.hold_pose(flipped)
        r_wo = hold_f[1] @ first_in_object[:3, :3].T
        p_wo = hold_f[0] - r_wo @ first_in_object[:3, 3]
        for _ in range(attempts):
            place_object(ctl, p, p_wo, r_wo)
            ex.set_flip(flipped, park=False)
            hold = ex.hold_pose()
            # placed again at half stand-off: the object sags in the carrier's grip while
            # the first gripper comes round (docs/tuning.md#place-object)
            ctl.tracker.grippers[h].open(ctl.data, width_m)
            ctl.move_to(h, hold[0] - STANDOFF_M * hold[1][:, 2], hold[1])
            ctl.move_to(h, hold[0] - 0.5 * STANDOFF_M * hold[1][:, 2])
            place_object(ctl, p, p_wo, r_wo)
            # closed gently: the other gripper's grip gives, and an instant close's force
            # spike turns the object in it (docs/tuning.md#close-speed)
            if approach_and_grasp(
                ctl, h, *hold, approach_distance=0.5 * STANDOFF_M, width=width_m, gentle=True
            ).success:
                return True
            release_and_retreat(ctl, h, STANDOFF_M, width_m)
        return False

    def _approach_clear(self, side: Side, grasp: Pose) -> None:
        """Bring ``side`` to its grasp's stand-off pose around the object's bounding sphere."""
        for via in approach_vias(self.ex.ctl, self.ex.obj.mesh, side, grasp):
            self.ex.ctl.move_to(side, via, grasp[1])
