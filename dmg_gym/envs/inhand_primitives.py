"""DMG primitives of YumiInHand-v0 with the measured robot-side procedures (paper VII)."""

from __future__ import annotations

from typing import Any, Protocol

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.envs.object_cache import EnvObject
from dmg_gym.envs.poses import other_side
from dmg_gym.envs.push_geometry import (
    contact_stays_on_face,
    fingers_clear,
    flat_patch,
    last_exit,
    rear_clear_after,
)
from dmg_gym.robot.handover import approach_and_grasp, grasp_state, release_and_retreat
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motions import DualArmController, detour
from dmg_gym.robot.primitive_execution import execute_rotation, execute_translation
from dmg_gym.robot.push_points import (
    fingertip_push_pose,
    rotation_push_point,
    translation_push_point,
)
from dmg_gym.sim.held_scene import FLIP_TURN_SIGN, hold_tcp_pose
from planners.errors import InvalidParameterError
from planners.gripper_model import sat_overlap

FloatArray = npt.NDArray[np.float64]
Pose = tuple[FloatArray, FloatArray]

#: Approach / retreat distance of grasps and releases, m.
STANDOFF_M = 0.05
#: Lever of arc pushes along the finger direction, m (shortened on short objects).
ARC_LEVER_M = 0.015
#: Levers tried when the default ones find no push point (the issue's 20, 12, 6 mm), m.
FALLBACK_LEVERS_M = (0.02, 0.012, 0.006)
#: Closest allowed distance between the two grippers' TCPs of a handover, m.
MIN_TCP_GAP_M = 0.03
#: Farthest translation push point from the grasp centre, m (longer levers tilt the object
#: in the grasp while the pusher comes in).
MAX_PUSH_LEVER_M = 0.04
#: Change of the grasp opening a slide may cause (the gripper is force-controlled and follows
#: a curved face; steps and edges change it by far more), m.
SLIDE_WIDTH_TOL_M = 0.003
#: Largest angle between a contact normal and the closing axis along a slide (the grasp
#: stays nearly antipodal, well inside the friction cone of mu = 1), rad.
SLIDE_MAX_NORMAL_ANGLE_RAD = float(np.radians(20.0))
#: Deepest the object may reach behind the holding TCP after a slide, m (the env's
#: candidates' own limit: 3 mm before the gripper's base face at 23.5 mm).
REAR_CLEARANCE_M = 0.0205
#: Largest angle between a translation push and the pushed face's outward normal, rad.
MAX_PUSH_OBLIQUITY_RAD = float(np.radians(30.0))
#: Clearance of the parked pusher's TCP beyond the object's swept sphere, m (its closed
#: fingers and base box reach 30 mm around the TCP across the push direction).
PARK_MARGIN_M = 0.05
#: Least distance of a taker's IK solution from its joint limits, rad.
JOINT_LIMIT_MARGIN_RAD = 0.05
#: Tries of the first gripper's grasp at the end of a regrasp.
REGRASP_ATTEMPTS = 2
_DOWN = np.array([0.0, 0.0, -1.0])


#: Pusher volume in its TCP frame, m: the closed fingers (end faces 6 mm beyond the TCP)
#: and the base box behind them (assets/yumi/yumi.xml: finger 6 x 20 x 40 mm, base
#: 80 x 50 x 76 mm starting 23.5 mm behind the TCP). Rows: centres / half sizes.
_PUSHER_CENTRES = np.array([[0.0, 0.0, -0.014], [0.0, 0.0, -0.0615]])
_PUSHER_HALF = np.array([[0.010, 0.010, 0.020], [0.040, 0.025, 0.038]])
#: Margin kept between the pusher and the holding gripper, m.
GRIPPER_MARGIN_M = 0.003


def _holder_boxes(opening_m: float) -> tuple[FloatArray, FloatArray]:
    """Centres and half sizes (TCP frame, m) of the holding gripper's fingers and base."""
    x = 0.5 * opening_m + 0.007
    centres = np.array([[x, 0.0, -0.014], [-x, 0.0, -0.014], [0.0, 0.0, -0.0615]])
    half = np.array([[0.003, 0.010, 0.020], [0.003, 0.010, 0.020], [0.040, 0.025, 0.038]])
    return centres, half


def pusher_hits_holder(pusher: Pose, holder: Pose, opening_m: float) -> bool:
    """Whether the pusher's volume at a TCP pose meets the holding gripper's (world poses)."""
    hc, hh = _holder_boxes(opening_m)
    return bool(
        sat_overlap(
            pusher[1],
            pusher[0] + _PUSHER_CENTRES @ pusher[1].T,
            _PUSHER_HALF,
            holder[1],
            holder[0] + hc @ holder[1].T,
            hh,
            GRIPPER_MARGIN_M,
        ).any()
    )


def _axis_rotation(axis: FloatArray, angle: float) -> FloatArray:
    """(3, 3) rotation by ``angle`` rad about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


class PushPrimitive(Protocol):
    """A replacement for the scripted push (e.g. ``training.learned_push.LearnedPushPrimitive``).

    Both methods approach the push point with the pusher, push and leave the pusher at the
    object (``retreat=False``: the executor takes it home); their result has ``success``.
    """

    def translate(
        self, env: Any, ctl: Any, holder: Side, t_grasp: npt.ArrayLike, retreat: bool = True
    ) -> Any:
        """Slide the holder's contacts by ``t_grasp`` (holder TCP frame, m)."""
        ...

    def rotate(self, env: Any, ctl: Any, holder: Side, gamma: float, retreat: bool = True) -> Any:
        """Turn the finger by ``gamma`` rad on the object (the object turns by ``-gamma``)."""
        ...


def _rz(sign: float) -> FloatArray:
    """Quarter turn about z (sign +-1)."""
    return np.array([[0.0, -sign, 0.0], [sign, 0.0, 0.0], [0.0, 0.0, 1.0]])


class PrimitiveExecutor:
    """Translation, rotation and regrasp of the object held by ``holder`` in the side layout.

    The holder sits at :func:`dmg_gym.sim.held_scene.hold_tcp_pose` (grasp plane vertical,
    base behind the contacts); the other gripper pushes from above / from its own side,
    tip first (:mod:`dmg_gym.robot.primitive_execution`). Pushes that would need the pusher
    below the object are made reachable by flipping the holder's wrist half a turn first
    (:attr:`flipped`); pushes from the holder's side (contacts toward the fingertips,
    ``t_z < 0``) are infeasible. Regrasps use :mod:`dmg_gym.robot.handover`.

    Args:
        ctl: Controller bound to the env's model and data.
        obj: The env object.
        holder: The first (holding) gripper.
        push: A :class:`PushPrimitive` run instead of the scripted translation and rotation
            pushes (``None``: the scripted push of the paper).
        scene: The env ``push`` steps (its ``model``/``data``), required with ``push``.
    """

    def __init__(
        self,
        ctl: DualArmController,
        obj: EnvObject,
        holder: Side,
        push: PushPrimitive | None = None,
        scene: Any = None,
    ) -> None:
        if push is not None and scene is None:
            raise InvalidParameterError("PrimitiveExecutor: a push primitive needs its scene env")
        self.push = push
        self.scene = scene
        self.ctl = ctl
        self.obj = obj
        self.holder: Side = holder
        self.pusher: Side = other_side(holder)
        self.flipped = False
        self.homes: dict[Side, Pose] = {}
        #: Joint positions the pusher's IK also starts from (the arms' home state, set by the
        #: env at reset; the IK is local, and a parked arm may start it in another basin).
        self.home_qpos: FloatArray | None = None
        self._scratch = mujoco.MjData(ctl.model)
        #: Why the last primitive was refused or failed ("" if it ran): see
        #: :data:`dmg_gym.envs.inhand_env.FAILURES`.
        self.failure = ""

    # --- frames --------------------------------------------------------------------------
    def hold_pose(self, flipped: bool | None = None) -> Pose:
        """Layout TCP pose of the holder (current flip state by default), world."""
        return hold_tcp_pose(self.holder, self.flipped if flipped is None else flipped)

    def grasp_pose(self, side: Side) -> FloatArray:
        """Current TCP pose of ``side`` in the object frame ``T_O_G`` (4x4)."""
        o_pos, o_mat = self.ctl.object_pose()
        t_pos, t_mat = self.ctl.tracker.tcp_pose(side)
        out = np.eye(4)
        out[:3, :3] = o_mat.T @ t_mat
        out[:3, 3] = o_mat.T @ (t_pos - o_pos)
        return out

    def object_pose_at(self, flipped: bool, grasp: FloatArray | None = None) -> Pose:
        """World pose of the object with the holder at its layout pose of ``flipped``.

        ``grasp``: the holder's ``T_O_G`` (4x4) to assume (default: the current one).
        """
        hold = self.hold_pose(flipped)
        g = self.grasp_pose(self.holder) if grasp is None else grasp
        r_wo = hold[1] @ g[:3, :3].T
        return hold[0] - r_wo @ g[:3, 3], r_wo

    def pusher_reachable(
        self, poses: list[Pose], flipped: bool | None = None, opening_m: float | None = None
    ) -> bool:
        """Whether the pusher's IK reaches every TCP pose (world) within 1 mm / 0.02 rad.

        With ``opening_m``, the pusher must also stay clear of the holding gripper (at its
        layout pose of ``flipped``) at every pose but the stand-off (the first).
        """
        if opening_m is not None:
            hold = self.hold_pose(flipped)
            if any(pusher_hits_holder(p, hold, opening_m) for p in poses[1:]):
                return False
        ik = self.ctl.tracker.ik[self.pusher]
        starts = [self.ctl.data]
        if self.home_qpos is not None:
            self._scratch.qpos[:] = self.home_qpos
            starts.append(self._scratch)
        for start in starts:
            for pos, mat in poses:
                res = ik.solve(start, pos, mat, pos_tol=1e-4, rot_tol=1e-3, max_iter=200)
                if not (res.pos_error < 1e-3 and res.rot_error < 0.02):
                    break
            else:
                return True
        return False

    def translation_poses(
        self, t_in_tcp: FloatArray, flipped: bool, grasp: FloatArray | None = None
    ) -> list[Pose]:
        """Pusher TCP poses of a translation: stand-off, contact, mid and end of the push."""
        g = self.grasp_pose(self.holder) if grasp is None else grasp
        o_pos, o_mat = self.object_pose_at(flipped, g)
        pp = translation_push_point(self.obj.mesh, g[:3, 3], g[:3, :3] @ t_in_tcp)
        pos, mat = fingertip_push_pose(
            o_pos + o_mat @ pp.point, -(o_mat @ pp.normal), o_mat @ g[:3, 0]
        )
        travel = -(o_mat @ g[:3, :3]) @ t_in_tcp
        return [
            (pos - STANDOFF_M * mat[:, 2], mat),
            (pos, mat),
            (pos + 0.5 * travel, mat),
            (pos + travel, mat),
        ]

    def rotation_poses(self, object_angle: float, lever: float, flipped: bool) -> list[Pose]:
        """Pusher TCP poses of an arc push: stand-off, contact, end of the arc (world)."""
        o_pos, o_mat = self.object_pose_at(flipped)
        g = self.grasp_pose(self.holder)
        r = g[:3, :3]
        pp = rotation_push_point(self.obj.mesh, g[:3, 3], r[:, 0], r[:, 2], object_angle, lever)
        if not flat_patch(self.obj, pp.point, pp.normal):
            raise InvalidParameterError("the arc push point is not on a flat patch")
        pos, mat = fingertip_push_pose(
            o_pos + o_mat @ pp.point, -(o_mat @ pp.normal), o_mat @ r[:, 0]
        )
        axis = o_mat @ r[:, 0]
        centre = o_pos + o_mat @ g[:3, 3]
        arc = [_axis_rotation(axis, f * object_angle) for f in (0.5, 1.0)]
        ends = [(centre + turn @ (pos - centre), turn @ mat) for turn in arc]
        return [(pos - STANDOFF_M * mat[:, 2], mat), (pos, mat), *ends]

    def _down_in_tcp(self, flipped: bool) -> FloatArray:
        return self.hold_pose(flipped)[1].T @ _DOWN

    # --- feasibility ---------------------------------------------------------------------
    def translation_flip(self, t_in_tcp: FloatArray) -> bool | None:
        """Flip state in which a contact translation is pushed from above, or ``None``.

        The object moves by ``-t``: its world motion must not point up (no pusher below)
        and ``t_z`` must be >= 0 (no pusher on the holder's side).
        """
        if t_in_tcp[2] < -1e-9:
            return None
        for f in (self.flipped, not self.flipped):
            if float(-t_in_tcp @ self._down_in_tcp(f)) >= -1e-9:
                return f
        return None

    def translation_feasible(self, t_in_tcp: npt.ArrayLike, opening_m: float) -> bool:
        """Whether the translation is executable (:meth:`translation_legs` finds pushes)."""
        return self.translation_legs(t_in_tcp, opening_m) is not None

    def translation_legs(
        self, t_in_tcp: npt.ArrayLike, opening_m: float
    ) -> list[FloatArray] | None:
        """Pushes (holder TCP frame, m) that make the translation, or ``None``.

        One push along ``t`` if :meth:`push_feasible`; else two, along the grasp-plane part
        of the pushed face's normal and across it, in either order (a box held across two
        faces slides diagonally in two pushes).
        """
        t = np.array([0.0, *np.asarray(t_in_tcp, dtype=np.float64).reshape(-1)[1:3]])
        if float(np.linalg.norm(t)) < 1e-4:
            return None
        pose = self.grasp_pose(self.holder)
        if self.push_feasible(t, opening_m, pose):
            return [t]
        hit = last_exit(self.obj, pose[:3, 3], pose[:3, :3] @ (t / np.linalg.norm(t)))
        if hit is None:
            return None
        n = pose[:3, :3].T @ hit[1]
        n[0] = 0.0
        if float(np.linalg.norm(n)) < 1e-6:
            return None
        n /= np.linalg.norm(n)
        along = float(t @ n) * n
        for legs in ([along, t - along], [t - along, along]):
            if any(float(np.linalg.norm(leg)) < 1e-3 for leg in legs):
                continue
            moved = pose.copy()
            ok = True
            for leg in legs:
                if not self.push_feasible(leg, opening_m, moved):
                    ok = False
                    break
                moved[:3, 3] = moved[:3, 3] + moved[:3, :3] @ leg
            if ok:
                return legs
        return None

    def push_feasible(self, t: FloatArray, opening_m: float, pose: FloatArray) -> bool:
        """Whether one push slides the grasp at ``pose`` (``T_O_G``) by ``t`` (G frame, m).

        The push point (Fig. 10a) must be at most :data:`MAX_PUSH_LEVER_M` from the grasp
        centre on a face whose normal is within :data:`MAX_PUSH_OBLIQUITY_RAD` of ``t`` (a
        flat pusher on an oblique face slips sideways), the pusher must reach its poses
        clear of the holding gripper, and the grasp must stay on its faces and clear of the
        gripper base.
        """
        flip = self.translation_flip(t)
        if flip is None:
            return False
        t_hat_o = pose[:3, :3] @ (t / np.linalg.norm(t))
        hit = last_exit(self.obj, pose[:3, 3], t_hat_o)
        if hit is None or float(np.linalg.norm(hit[0] - pose[:3, 3])) > MAX_PUSH_LEVER_M:
            return False
        if float(hit[1] @ t_hat_o) < np.cos(MAX_PUSH_OBLIQUITY_RAD):
            return False
        on_face = contact_stays_on_face(
            self.obj,
            pose,
            t,
            opening_m,
            width_tol_m=SLIDE_WIDTH_TOL_M,
            max_normal_angle_rad=SLIDE_MAX_NORMAL_ANGLE_RAD,
        )
        if not (on_face and rear_clear_after(self.obj, pose, t, 0.0, REAR_CLEARANCE_M)):
            return False
        return self.pusher_reachable(self.translation_poses(t, flip, pose), flip, opening_m)

    def rotation_flip(self, object_angle: float) -> bool:
        """Flip state in which a top-face arc push turns the object by ``object_angle``."""
        for f in (self.flipped, not self.flipped):
            _, mat = self.hold_pose(f)
            torque = float(np.cross(mat[:, 2], _DOWN) @ mat[:, 0])
            if torque * object_angle > 0.0:
                return f
        return self.flipped

    def rotation_lever(self, object_angle: float) -> float | None:
        """Longest lever (<= :data:`ARC_LEVER_M`) with an arc push point, or ``None``.

        The line of Fig. 10b, ``d_p`` along the finger, must meet the object on the side
        that turns it by the sign of ``object_angle`` (shorter levers are tried on short or
        stepped objects, then :data:`FALLBACK_LEVERS_M` up to 80 % of the object's length
        beyond the grasp centre).
        """
        pose = self.grasp_pose(self.holder)
        ahead = float(((self.obj.hull_vertices - pose[:3, 3]) @ pose[:3, 2]).max())
        first = [min(ARC_LEVER_M, 0.6 * ahead) * f for f in (1.0, 0.7, 0.45)]
        for d_p in first + [x for x in FALLBACK_LEVERS_M if x <= 0.8 * ahead]:
            origin = pose[:3, 3] + d_p * pose[:3, 2]
            if float(self.obj.ctx.rays.closest_surface_point(origin[None])[1][0]) < 1e-3:
                continue  # the push line would start on the surface: no stable push point
            try:
                poses = self.rotation_poses(object_angle, d_p, self.rotation_flip(object_angle))
            except InvalidParameterError:
                continue
            opening = self.ctl.tracker.grippers[self.holder].width(self.ctl.data)
            if self.pusher_reachable(poses, self.rotation_flip(object_angle), opening):
                return d_p
        return None

    # --- motions -------------------------------------------------------------------------
    def set_flip(self, flipped: bool, park: bool = True) -> None:
        """Turn the holder's wrist half a turn (two quarter turns) to the flip state.

        With ``park`` the pusher first leaves the object's swept sphere (not while the
        other gripper carries the object, in a regrasp).
        """
        if flipped == self.flipped:
            return
        if park:
            self._park_pusher()
        pos, mat = self.ctl.tracker.tcp_pose(self.holder)
        s = FLIP_TURN_SIGN[self.holder] * (1.0 if flipped else -1.0)
        self.ctl.move_to(self.holder, pos, mat @ _rz(s))
        self.ctl.move_to(self.holder, pos, mat @ _rz(s) @ _rz(s))
        self.ctl.wait(0.2)
        self.flipped = flipped

    def _park_pusher(self) -> None:
        """Move the pusher out of the sphere the object sweeps when the wrist turns.

        The sphere is centred at the holder's TCP with the object's farthest hull vertex
        as radius, plus :data:`PARK_MARGIN_M` for the pusher's own fingers and base.
        """
        p = self.ctl.tracker.pos_des[self.pusher]
        q = self.parked(p)
        if q is not None:
            self.ctl.move_to(self.pusher, q)

    def parked(self, pusher_pos: FloatArray) -> FloatArray | None:
        """``pusher_pos`` moved out of the object's swept sphere, or ``None`` if outside.

        The sphere is centred at the holder's TCP with the object's farthest hull vertex
        as radius, plus :data:`PARK_MARGIN_M` for the pusher's own fingers and base.
        """
        c = self.ctl.tracker.tcp_pose(self.holder)[0]
        o_pos, o_mat = self.ctl.object_pose()
        reach = float(np.linalg.norm(o_pos + self.obj.hull_vertices @ o_mat.T - c, axis=1).max())
        d = np.asarray(pusher_pos, dtype=np.float64) - c
        if float(np.linalg.norm(d)) >= reach + PARK_MARGIN_M:
            return None
        return c + d / np.linalg.norm(d) * (reach + PARK_MARGIN_M)

    def _pusher_home(self) -> None:
        """Pusher up and clear of the object, then to its home pose."""
        if self.pusher in self.homes:
            pos = self.ctl.tracker.pos_des[self.pusher]
            top = max(float(pos[2]), float(self.homes[self.pusher][0][2])) + 0.05
            self.ctl.move_to(self.pusher, np.array([pos[0], pos[1], top]))
            home_pos, home_mat = self.homes[self.pusher]
            parked = self.parked(home_pos)  # a large object may reach the home pose
            self.ctl.move_to(self.pusher, home_pos if parked is None else parked, home_mat)

    def translate(self, t_in_tcp: FloatArray) -> bool:
        """Slide the holder's contacts by ``t`` (grasp-plane part, holder TCP frame, m).

        Runs the pushes of :meth:`translation_legs` (one, or two for a push that would be
        oblique to the pushed face).
        """
        t = np.array([0.0, t_in_tcp[1], t_in_tcp[2]])
        if float(np.linalg.norm(t)) < 1e-4:
            return True
        opening = self.ctl.tracker.grippers[self.holder].width(self.ctl.data)
        legs = self.translation_legs(t, opening)
        if legs is None:
            self.failure = "unreachable" if self.translation_flip(t) is None else "no_push_point"
            return False
        return all(self._push(leg) for leg in legs)

    def _push(self, t: FloatArray) -> bool:
        """One translation push by ``t`` (holder TCP frame, m), flipping the wrist if needed."""
        f = self.translation_flip(t)
        if f is None:
            self.failure = "unreachable"
            return False
        self.set_flip(f)
        try:
            if self.push is not None:
                return bool(
                    self.push.translate(self.scene, self.ctl, self.holder, t, False).success
                )
            res = execute_translation(self.ctl, self.holder, self.obj.mesh, t)
        except InvalidParameterError:
            self.failure = "no_push_point"
            return False
        finally:
            self._pusher_home()
        return res.success

    def rotate(self, gamma: float) -> bool:
        """Turn the finger by ``gamma`` rad on the object (the object turns by ``-gamma``)."""
        if abs(gamma) < 1e-3:
            return True
        lever = self.rotation_lever(-gamma)
        if lever is None:
            self.failure = "no_push_point"
            return False
        self.set_flip(self.rotation_flip(-gamma))
        lever = self.rotation_lever(-gamma) or lever  # the flip may shift the grasp a little
        try:
            if self.push is not None:
                return bool(
                    self.push.rotate(self.scene, self.ctl, self.holder, gamma, False).success
                )
            res = execute_rotation(self.ctl, self.holder, self.obj.mesh, -gamma, lever)
        except InvalidParameterError:
            self.failure = "no_push_point"
            return False
        finally:
            self._pusher_home()
        return res.success

    # --- regrasp -------------------------------------------------------------------------
    def _taker_ok(
        self, pos: FloatArray, mat: FloatArray, hold: Pose, start: Any = None
    ) -> FloatArray | None:
        """Taker pose reachable without meeting the holder: from above or its own side.

        Returns the taker's joint angles there (``None`` if not reachable). The IK starts
        from ``start`` (an ``MjData``; default the current state) so that a chain of
        poses follows one arm configuration, as the Cartesian tracker does, and its
        solution must keep :data:`JOINT_LIMIT_MARGIN_RAD` from the joint limits (a joint
        pinned at its limit leaves the tracker short of the pose).
        """
        z, z_h = mat[:, 2], hold[1][:, 2]
        if z[2] > 0.3 or float(z @ z_h) > 0.3:
            return None
        if float(np.linalg.norm(pos - hold[0])) < MIN_TCP_GAP_M:
            return None
        ik = self.ctl.tracker.ik[self.pusher]
        data = self.ctl.data if start is None else start
        qs = []
        for p in (pos, pos - STANDOFF_M * z):
            res = ik.solve(data, p, mat, pos_tol=1e-4, rot_tol=1e-3, max_iter=200)
            if not (res.pos_error < 1e-3 and res.rot_error < 0.02):
                return None
            qs.append(res.q)
        q = qs[0]
        margin = float(np.minimum(q - ik.lower, ik.upper - q).min())
        return q if margin >= JOINT_LIMIT_MARGIN_RAD else None

    def regrasp_plan(
        self, second_in_object: FloatArray, first_in_object: FloatArray
    ) -> tuple[Pose, Pose, bool] | None:
        """Taker poses (now, at the final object pose) and final flip state, or ``None``.

        Args:
            second_in_object: (4, 4) ``T_O_G`` of the second gripper's grasp.
            first_in_object: (4, 4) ``T_O_G`` of the first gripper's new grasp.
        """
        if not (
            fingers_clear(self.obj, second_in_object) and fingers_clear(self.obj, first_in_object)
        ):
            return None
        o_pos, o_mat = self.ctl.object_pose()
        take = (o_pos + o_mat @ second_in_object[:3, 3], o_mat @ second_in_object[:3, :3])
        q_take = self._taker_ok(*take, self.hold_pose())
        if q_take is None:
            return None
        start = mujoco.MjData(self.ctl.model)
        start.qpos[:] = self.ctl.data.qpos
        start.qpos[self.ctl.tracker.ik[self.pusher].qpos_adr] = q_take
        for f in (self.flipped, not self.flipped):
            hold = self.hold_pose(f)
            r_wo = hold[1] @ first_in_object[:3, :3].T
            p_wo = hold[0] - r_wo @ first_in_object[:3, 3]
            give = (p_wo + r_wo @ second_in_object[:3, 3], r_wo @ second_in_object[:3, :3])
            if self._taker_ok(*give, hold, start) is not None:
                return take, give, f
        return None

    def regrasp(self, second_in_object: FloatArray, first_in_object: FloatArray) -> bool:
        """Handover and back (VII-E): the object ends held by the holder at ``first``.

        The second gripper takes the object, the first releases and backs off, the second
        carries the object so that the first grasp lies at the layout pose, the first
        grasps it there, the second releases and goes home.
        """
        plan = self.regrasp_plan(second_in_object, first_in_object)
        if plan is None:
            self.failure = "no_handover"
            return False
        take, _give, f = plan
        ctl, h, p = self.ctl, self.holder, self.pusher
        self._approach_clear(p, take)
        if not (
            approach_and_grasp(ctl, p, *take, approach_distance=STANDOFF_M).success
            and grasp_state(ctl, p).tip_forces[0] > 0.5
            and grasp_state(ctl, h).tip_forces[0] > 0.5
        ):
            # the second gripper did not get the object: the first keeps it
            release_and_retreat(ctl, p, STANDOFF_M)
            self._pusher_home()
            self.failure = "execution"
            return False
        ok = release_and_retreat(ctl, h, STANDOFF_M).success
        ctl.leave_push(h, STANDOFF_M)
        # carry the object to where the first gripper's new grasp lies at its layout pose,
        # with the second grasp as it actually landed (the take may shift it a little)
        hold_f = self.hold_pose(f)
        r_wo = hold_f[1] @ first_in_object[:3, :3].T
        p_wo = hold_f[0] - r_wo @ first_in_object[:3, 3]
        for attempt in range(REGRASP_ATTEMPTS):
            taken = self.grasp_pose(p)
            ctl.move_to(p, p_wo + r_wo @ taken[:3, 3], r_wo @ taken[:3, :3])
            if attempt == 0:
                self.set_flip(f, park=False)
            hold = self.hold_pose()
            if approach_and_grasp(ctl, h, *hold, approach_distance=STANDOFF_M).success:
                break
            # the first gripper missed (the object moved in the second one): back off and
            # come again with the object re-placed
            release_and_retreat(ctl, h, STANDOFF_M)
        else:
            self.failure = "execution"  # the object stays in the second gripper
            return False
        ok = release_and_retreat(ctl, p, STANDOFF_M).success and ok
        self._pusher_home()
        ctl.wait(0.2)
        return ok and grasp_state(ctl, h).held

    def _approach_clear(self, side: Side, grasp: Pose) -> None:
        """Bring ``side`` to its grasp's stand-off pose around the object's bounding sphere."""
        o_pos, o_mat = self.ctl.object_pose()
        lo, hi = np.asarray(self.obj.mesh.bounds, dtype=np.float64)
        centre = o_pos + o_mat @ (0.5 * (lo + hi))
        radius = 0.5 * float(np.linalg.norm(hi - lo)) + self.ctl.params.clearance
        pre = grasp[0] - STANDOFF_M * grasp[1][:, 2]
        for via in detour(self.ctl.tracker.pos_des[side], pre, centre, radius)[:-1]:
            self.ctl.move_to(side, via, grasp[1])
