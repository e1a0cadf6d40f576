"""Geometric feasibility of the in-hand pushes: pusher poses, reach, flip state, levers."""

from __future__ import annotations

import hashlib
import itertools
from collections.abc import Callable
from typing import Any, TypeVar

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.object_cache import EnvObject
from dmg_gym.envs.common.poses import other_side
from dmg_gym.envs.common.push_geometry import (
    contact_stays_on_face,
    flat_patch,
    last_exit,
    rear_clear_after,
)
from dmg_gym.envs.common.pusher_volumes import (
    ARC_PUSHER_FINGER_POINTS,
    PUSHER_FINGER_POINTS,
    FloatArray,
    Pose,
    axis_rotation,
    base_clear_over_turn,
    pusher_hits_holder,
)
from dmg_gym.envs.inhand.arm_contacts import arm_geoms, gripper_geoms, links_meet, set_free_pose
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motions import DualArmController
from dmg_gym.robot.push_approach import detour
from dmg_gym.robot.push_points import (
    fingertip_push_pose,
    rotation_push_point,
    translation_push_point,
)
from dmg_gym.sim.held_scene import hold_tcp_pose
from planners.errors import InvalidParameterError
from planners.planning.gripper_model import REAR_CLEARANCE_M as GRIPPER_REAR_CLEARANCE_M

#: Approach / retreat distance of grasps and releases, m.
STANDOFF_M = 0.05
#: Lever of arc pushes along the finger direction, m (shortened on short objects).
ARC_LEVER_M = 0.015
#: Levers tried when the default ones find no push point (the issue's 20, 12, 6 mm), m.
FALLBACK_LEVERS_M = (0.02, 0.012, 0.006)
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
REAR_CLEARANCE_M = GRIPPER_REAR_CLEARANCE_M
#: Largest angle between a translation push and the pushed face's outward normal, rad.
MAX_PUSH_OBLIQUITY_RAD = float(np.radians(30.0))
#: Largest obliquity of a push made as one (rad): an obliquer one is made as two pushes,
#: along the face's normal and across it, where those are feasible. Friction carries the
#: pusher's motion along the face only partly, so an oblique push ends short across the
#: face while the pusher slides on it (see docs/tuning.md#split-obliquity).
SPLIT_OBLIQUITY_RAD = float(np.radians(15.0))
#: Half size of the flat patch a translation push point needs, m (the pusher's flat end
#: faces on a thin rim or an edge touch at one point and slip off it; see
#: docs/tuning.md#push-patch).
PUSH_PATCH_HALF_M = 0.003
#: Clearance of the parked pusher's TCP beyond the object's swept sphere, m (its closed
#: fingers and base box reach 30 mm around the TCP across the push direction).
PARK_MARGIN_M = 0.05
#: Longest step between the points of a pusher's way in that the IK follows, m (the
#: forearm, 40 mm thick, cannot pass through a wall of the object between two points).
WAY_IN_STEP_M = 0.02
#: Largest IK position error along the way in, m: beyond it the tracker falls behind
#: and the pusher arrives off its push point.
WAY_IN_TOL_M = 0.005
_DOWN = np.array([0.0, 0.0, -1.0])
#: Answers of the costly no-simulation queries kept per executor (cleared at reset).
QUERY_CACHE_SIZE = 4096
_T = TypeVar("_T")


def slide_keeps_grasp(obj: EnvObject, pose: FloatArray, t: FloatArray, opening_m: float) -> bool:
    """Whether a slide by ``t`` (G frame, m) from ``pose`` (``T_O_G``) keeps the grasp.

    The grasp must close on the same faces after the slide
    (:func:`~dmg_gym.envs.common.push_geometry.contact_stays_on_face` with the slide tolerances;
    margin points the fingertips already overhang at ``pose`` may stay off, e.g. a mug held
    1-2 mm inside its handle's outer edge) and the object must stay clear of the gripper
    base (:data:`REAR_CLEARANCE_M`).
    """
    on_face = contact_stays_on_face(
        obj,
        pose,
        t,
        opening_m,
        width_tol_m=SLIDE_WIDTH_TOL_M,
        max_normal_angle_rad=SLIDE_MAX_NORMAL_ANGLE_RAD,
        keep_overhang=True,
    )
    return on_face and rear_clear_after(obj, pose, t, 0.0, REAR_CLEARANCE_M)


class PushFeasibility:
    """The holder's frames and the pushes' geometric feasibility (base of the executor).

    Where the pusher goes for a translation or an arc push, whether its IK reaches there
    clear of the holding gripper, in which flip state of the holder's wrist, and where it
    parks out of the object's swept sphere. The state is the executor's
    (:class:`~dmg_gym.envs.inhand.primitives.PrimitiveExecutor`, which moves the arms).

    Args:
        ctl: Controller bound to the env's model and data.
        obj: The env object.
        holder: The holding gripper (the other one pushes).
    """

    def __init__(self, ctl: DualArmController, obj: EnvObject, holder: Side) -> None:
        self.ctl = ctl
        self.obj = obj
        self.holder: Side = holder
        self.pusher: Side = other_side(holder)
        #: Whether the holder's wrist is turned half a turn (:func:`hold_tcp_pose`).
        self.flipped = False
        #: Joint positions the pusher's IK also starts from (the arms' home state, set by the
        #: env at reset; the IK is local, and a parked arm may start it in another basin).
        self.home_qpos: FloatArray | None = None
        self._scratch = mujoco.MjData(ctl.model)
        #: Geom ids of the object (set by the env; the pusher's links must stay out of it).
        self.obj_geoms: npt.NDArray[np.int64] = np.zeros(0, dtype=np.int64)
        self._arm_geoms: dict[Side, npt.NDArray[np.int64]] = {}
        self._links: dict[Side, npt.NDArray[np.int64]] = {}
        self._links_scratch = mujoco.MjData(ctl.model)
        self._way_scratch = mujoco.MjData(ctl.model)
        self._answers: dict[tuple[Any, ...], Any] = {}

    def state_key(self) -> bytes:
        """Digest of all the state the feasibility queries read besides their arguments.

        The joint and object positions (``qpos``), both arms' commanded TCP positions, the
        holder side, its flip state and the IK's home start. Inside a ``grasp_assumed``
        block this is the assumed state.
        """
        h = hashlib.blake2b(digest_size=16)
        h.update(self.ctl.data.qpos.tobytes())
        for side in ("left", "right"):
            h.update(self.ctl.tracker.pos_des[side].tobytes())
        h.update(f"{self.holder}:{int(self.flipped)}".encode())
        if self.home_qpos is not None:
            h.update(np.asarray(self.home_qpos, dtype=np.float64).tobytes())
        return h.digest()

    def cached(self, name: str, args: tuple[Any, ...], compute: Callable[[], _T]) -> _T:
        """``compute()``, or its answer from an earlier call in the same state.

        The queries are pure functions of their arguments and :meth:`state_key` (no
        simulation; the model is fixed between resets, see :meth:`clear_cache`), and the
        expert asks the same ones many times: for a step and its alternatives, for the
        flip state a step leaves, and again in its lookahead's dry runs.
        """
        parts: list[Any] = [name, self.state_key()]
        for a in args:
            parts.append(None if a is None else np.asarray(a, dtype=np.float64).tobytes())
        key = tuple(parts)
        if key not in self._answers:
            if len(self._answers) >= QUERY_CACHE_SIZE:
                self._answers.clear()
            self._answers[key] = compute()
        return self._answers[key]

    def clear_cache(self) -> None:
        """Forget the cached answers (the model's physics may change at reset)."""
        self._answers.clear()

    def arm_geoms(self, side: Side) -> npt.NDArray[np.int64]:
        """Geom ids of one arm (:func:`~dmg_gym.envs.inhand.arm_contacts.arm_geoms`, cached)."""
        if side not in self._arm_geoms:
            self._arm_geoms[side] = arm_geoms(self.ctl.model, side)
        return self._arm_geoms[side]

    def link_geoms(self, side: Side) -> npt.NDArray[np.int64]:
        """Geom ids of one arm's links (not its gripper): what must not touch the object.

        The gripper's fingers and base are checked against the object by their own volume
        tests (:meth:`approach_clear`, :func:`~dmg_gym.envs.common.pusher_volumes.
        pusher_hits_holder`), which allow the contact a push needs.
        """
        if side not in self._links:
            gripper = gripper_geoms(self.ctl.model, side)
            self._links[side] = np.setdiff1d(self.arm_geoms(side), gripper)
        return self._links[side]

    def links_clear(self, q: FloatArray, start: mujoco.MjData, object_pose: Pose) -> bool:
        """Whether the pusher's links (:meth:`link_geoms`) at joints ``q`` miss the object.

        The object at ``object_pose`` (world), the rest of the scene as in ``start``. A
        push pose the IK reaches may still put the forearm or wrist into the object (a
        push point low on the far side): the arm would knock the object out of the grasp
        on its way in.
        """
        if not len(self.obj_geoms):
            return True
        m, work = self.ctl.model, self._links_scratch
        work.qpos[:] = start.qpos
        work.qpos[self.ctl.tracker.ik[self.pusher].qpos_adr] = q
        set_free_pose(m, work, self.ctl.object_id, *object_pose)
        return not links_meet(m, work, self.link_geoms(self.pusher), self.obj_geoms)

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

    def approach_vias(
        self, standoff: Pose, object_pose: Pose, start: FloatArray | None = None
    ) -> list[Pose]:
        """The pusher's way in to ``standoff`` (world TCP pose) round the object's sphere.

        What :meth:`~dmg_gym.robot.push_approach.PushApproachMixin.approach_push` moves
        through from ``start`` (default: where the pusher is now): round the sphere of the
        object (at ``object_pose``, world) plus ``params.clearance``
        (:func:`~dmg_gym.robot.push_approach.detour`) to the approach line outside it,
        in the stand-off's rotation; the stand-off itself is not among them.
        """
        o_pos, o_mat = object_pose
        lo, hi = np.asarray(self.obj.mesh.bounds, dtype=np.float64)
        c = o_pos + o_mat @ (0.5 * (lo + hi))
        r = 0.5 * float(np.linalg.norm(hi - lo)) + self.ctl.params.clearance
        pre, mat = standoff
        d, z = pre - c, mat[:, 2]
        dz = float(d @ z)
        s = dz + float(np.sqrt(max(dz * dz - float(d @ d) + r * r, 0.0)))
        far = pre - z * max(s, 0.0)
        here = self.ctl.tracker.pos_des[self.pusher] if start is None else start
        return [(v, mat) for v in detour(here, far, c, r)]

    def pusher_reachable(
        self,
        poses: list[Pose],
        flipped: bool | None = None,
        opening_m: float | None = None,
        object_pose: Pose | None = None,
    ) -> bool:
        """Whether the pusher's IK reaches every TCP pose (world) within 1 mm / 0.02 rad.

        With ``opening_m``, the pusher must also stay clear of the holding gripper (at its
        layout pose of ``flipped``) at every pose but the stand-off (the first). With
        ``object_pose`` (world, the object where the push starts), its way in must be
        clear too (:meth:`way_in_clear`).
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
                if object_pose is None:
                    return True
                flip = self.flipped if flipped is None else flipped
                if self.way_in_clear(start, poses[0], poses[1], object_pose, flip):
                    return True
        return False

    def way_in_clear(
        self,
        start: mujoco.MjData,
        standoff: Pose,
        contact: Pose,
        object_pose: Pose,
        flipped: bool,
        vias: list[FloatArray] | None = None,
    ) -> bool:
        """Whether the pusher follows its way in with its links out of the object.

        The way in is what the executor moves through (no physics): from where the pusher
        is (moved out of the swept sphere first if the holder's wrist turns to
        ``flipped``), round the object's sphere (:meth:`approach_vias`), to the stand-off
        and the contact, at most :data:`WAY_IN_STEP_M` apart. The IK follows it from the
        joints of ``start``, each point from the last, as the tracker does; every point
        must be reached within :data:`WAY_IN_TOL_M` and keep the arm's links
        (:meth:`link_geoms`) out of the object at ``object_pose`` (:meth:`links_clear`).
        A push point the arm reaches only through the object (a forearm sweeping through
        it on the way in) knocks the object out of the grasp before the fingers touch it,
        and a way in the tracker cannot follow leaves the pusher short of the push point.
        ``vias``: the way round the object to the stand-off where it is not a push's (a
        drag's take goes straight to its stand-off).
        """
        here = self.ctl.tracker.pos_des[self.pusher].copy()
        if flipped != self.flipped:
            parked = self.parked(here)
            here = here if parked is None else parked
        if vias is None:
            vias = [v[0] for v in self.approach_vias(standoff, object_pose, here)]
        points = [here, *vias, standoff[0], contact[0]]
        mat = standoff[1]
        path: list[FloatArray] = []
        for a, b in itertools.pairwise(points):
            n = max(1, int(np.ceil(float(np.linalg.norm(b - a)) / WAY_IN_STEP_M)))
            path += [a + (b - a) * (k / n) for k in range(1, n + 1)]
        ik = self.ctl.tracker.ik[self.pusher]
        work = self._way_scratch
        work.qpos[:] = start.qpos
        for pos in path:
            res = ik.solve(work, pos, mat, pos_tol=1e-4, rot_tol=1e-3, max_iter=50)
            if not (res.pos_error < WAY_IN_TOL_M and res.rot_error < 0.05):
                return False
            if not self.links_clear(res.q, work, object_pose):
                return False
            work.qpos[ik.qpos_adr] = res.q
        return True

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

    def rotation_poses(
        self, object_angle: float, lever: float, flipped: bool, grasp: FloatArray | None = None
    ) -> list[Pose]:
        """Pusher TCP poses of an arc push: stand-off, contact, end of the arc (world).

        ``grasp``: the holder's ``T_O_G`` (4x4) to assume (default: the current one).
        """
        g = self.grasp_pose(self.holder) if grasp is None else grasp
        o_pos, o_mat = self.object_pose_at(flipped, g)
        r = g[:3, :3]
        pp = rotation_push_point(self.obj.mesh, g[:3, 3], r[:, 0], r[:, 2], object_angle, lever)
        if not flat_patch(self.obj, pp.point, pp.normal):
            raise InvalidParameterError("the arc push point is not on a flat patch")
        pos, mat = fingertip_push_pose(
            o_pos + o_mat @ pp.point, -(o_mat @ pp.normal), o_mat @ r[:, 0]
        )
        axis = o_mat @ r[:, 0]
        centre = o_pos + o_mat @ g[:3, 3]
        arc = [axis_rotation(axis, f * object_angle) for f in (0.5, 1.0)]
        ends = [(centre + turn @ (pos - centre), turn @ mat) for turn in arc]
        return [(pos - STANDOFF_M * mat[:, 2], mat), (pos, mat), *ends]

    def approach_clear(
        self,
        standoff: Pose,
        contact: Pose,
        object_pose: Pose,
        finger_points: FloatArray = PUSHER_FINGER_POINTS,
    ) -> bool:
        """Whether the pusher's closed fingers stay out of the object on the way in.

        From the stand-off to the contact pose (world TCP poses, same rotation) the finger
        points (:data:`PUSHER_FINGER_POINTS`; arc pushes pass
        :data:`ARC_PUSHER_FINGER_POINTS`) must lie outside the object at ``object_pose``
        (world): a push point beside a higher step or wall passes the flat-patch test, but
        the 20 mm wide fingers would land on the step and push the object out of the
        grasp before touching the push point.
        """
        o_pos, o_mat = object_pose
        pts = [
            (1.0 - f) * standoff[0] + f * contact[0] + finger_points @ contact[1].T
            for f in (0.0, 0.25, 0.5, 0.75, 1.0)
        ]
        local = (np.concatenate(pts) - o_pos) @ o_mat
        return not bool(np.any(self.obj.mesh.contains(local)))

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
        self, t_in_tcp: npt.ArrayLike, opening_m: float, grasp: FloatArray | None = None
    ) -> list[FloatArray] | None:
        """Pushes (holder TCP frame, m) that make the translation, or ``None``.

        :meth:`find_translation_legs`, cached (:meth:`cached`); the legs are copies.
        """
        legs = self.cached(
            "translation_legs",
            (t_in_tcp, opening_m, grasp),
            lambda: self.find_translation_legs(t_in_tcp, opening_m, grasp),
        )
        return None if legs is None else [leg.copy() for leg in legs]

    def find_translation_legs(
        self, t_in_tcp: npt.ArrayLike, opening_m: float, grasp: FloatArray | None = None
    ) -> list[FloatArray] | None:
        """Pushes (holder TCP frame, m) that make the translation, or ``None``.

        One push along ``t`` if :meth:`push_feasible` and it meets the pushed face within
        :data:`SPLIT_OBLIQUITY_RAD` of its normal; else two, along the grasp-plane part of
        the pushed face's normal and across it, in either order (a box held across two faces
        slides diagonally in two pushes); else the one oblique push if feasible.
        ``grasp``: the holder's ``T_O_G`` (4x4) to assume (default: the current one).
        """
        t = np.array([0.0, *np.asarray(t_in_tcp, dtype=np.float64).reshape(-1)[1:3]])
        if float(np.linalg.norm(t)) < 1e-4:
            return None
        pose = self.grasp_pose(self.holder) if grasp is None else grasp.copy()
        one = [t] if self.push_feasible(t, opening_m, pose) else None
        t_hat_o = pose[:3, :3] @ (t / np.linalg.norm(t))
        hit = last_exit(self.obj, pose[:3, 3], t_hat_o)
        if hit is None or (one and float(hit[1] @ t_hat_o) >= np.cos(SPLIT_OBLIQUITY_RAD)):
            return one
        n = pose[:3, :3].T @ hit[1]
        n[0] = 0.0
        if float(np.linalg.norm(n)) < 1e-6:
            return one
        n /= np.linalg.norm(n)
        along = float(t @ n) * n
        for legs in ([along, t - along], [t - along, along]):
            if any(float(np.linalg.norm(leg)) < 1e-3 for leg in legs):
                continue
            moved = pose.copy()
            for leg in legs:
                if not self.push_feasible(leg, opening_m, moved):
                    break
                moved[:3, 3] = moved[:3, 3] + moved[:3, :3] @ leg
            else:
                return legs
        return one

    def push_feasible(self, t: FloatArray, opening_m: float, pose: FloatArray) -> bool:
        """Whether one push slides the grasp at ``pose`` (``T_O_G``) by ``t`` (G frame, m).

        The push point (Fig. 10a) must be at most :data:`MAX_PUSH_LEVER_M` from the grasp
        centre on a face whose normal is within :data:`MAX_PUSH_OBLIQUITY_RAD` of ``t`` (a
        flat pusher on an oblique face slips sideways), flat over
        :data:`PUSH_PATCH_HALF_M` around it (:func:`~dmg_gym.envs.common.push_geometry.
        flat_patch`: a flat pusher end touches a thin rim or an edge at one point and slips
        off, see docs/tuning.md#push-patch), the
        pusher must come in clear of the object (:meth:`approach_clear`) and reach its
        poses clear of the holding gripper, and the grasp must stay on its faces and clear
        of the gripper base (:func:`slide_keeps_grasp`).
        """
        return self.push_refusal(t, opening_m, pose) == ""

    def push_refusal(self, t: FloatArray, opening_m: float, pose: FloatArray) -> str:
        """Why one push cannot slide the grasp at ``pose`` by ``t``, or ``""`` if it can.

        The checks of :meth:`push_feasible` in order; the reasons: ``"pull"`` (the pusher
        would come from the holder's side or from below), ``"lever"``, ``"oblique"``,
        ``"patch"``, ``"grasp"`` (the slide leaves the faces or reaches the base),
        ``"approach"``, ``"reach"``.
        """
        why = self.push_point_refusal(t, opening_m, pose)
        flip = self.translation_flip(t)
        if why or flip is None:
            return why or "pull"
        poses = self.translation_poses(t, flip, pose)
        if not self.approach_clear(poses[0], poses[1], self.object_pose_at(flip, pose)):
            return "approach"
        at = self.object_pose_at(flip, pose)
        return "" if self.pusher_reachable(poses, flip, opening_m, at) else "reach"

    def push_point_refusal(self, t: FloatArray, opening_m: float, pose: FloatArray) -> str:
        """The tests of a push's point and slide whoever pushes, ``""`` if they pass.

        ``"pull"`` (no flip state pushes from away from the holder), ``"lever"``,
        ``"oblique"``, ``"patch"``, ``"grasp"``: see :meth:`push_feasible`.
        """
        if self.translation_flip(t) is None:
            return "pull"
        t_hat_o = pose[:3, :3] @ (t / np.linalg.norm(t))
        hit = last_exit(self.obj, pose[:3, 3], t_hat_o)
        if hit is None or float(np.linalg.norm(hit[0] - pose[:3, 3])) > MAX_PUSH_LEVER_M:
            return "lever"
        if float(hit[1] @ t_hat_o) < np.cos(MAX_PUSH_OBLIQUITY_RAD):
            return "oblique"
        if not flat_patch(self.obj, hit[0], hit[1], half_size_m=PUSH_PATCH_HALF_M):
            return "patch"
        if not slide_keeps_grasp(self.obj, pose, t, opening_m):
            return "grasp"
        return ""

    def rotation_flip(self, object_angle: float) -> bool:
        """Flip state in which a top-face arc push turns the object by ``object_angle``."""
        for f in (self.flipped, not self.flipped):
            _, mat = self.hold_pose(f)
            torque = float(np.cross(mat[:, 2], _DOWN) @ mat[:, 0])
            if torque * object_angle > 0.0:
                return f
        return self.flipped

    def rotation_lever(
        self,
        object_angle: float,
        grasp: FloatArray | None = None,
        opening_m: float | None = None,
    ) -> float | None:
        """:meth:`find_rotation_lever`, cached (:meth:`cached`)."""
        return self.cached(
            "rotation_lever",
            (object_angle, grasp, opening_m),
            lambda: self.find_rotation_lever(object_angle, grasp, opening_m),
        )

    def find_rotation_lever(
        self,
        object_angle: float,
        grasp: FloatArray | None = None,
        opening_m: float | None = None,
    ) -> float | None:
        """Longest lever (<= :data:`ARC_LEVER_M`) with an arc push point, or ``None``.

        The line of Fig. 10b, ``d_p`` along the finger, must meet the object on the side
        that turns it by the sign of ``object_angle`` (shorter levers are tried on short or
        stepped objects, then :data:`FALLBACK_LEVERS_M` up to 80 % of the object's length
        beyond the grasp centre). ``grasp`` / ``opening_m``: the holder's ``T_O_G`` and
        opening to assume (default: the current ones). ``None`` also when the turn would
        bring the object into the holder's own base box (:func:`~dmg_gym.envs.
        pusher_volumes.base_clear_over_turn`: it would be pushed out of the grasp).
        """
        pose = self.grasp_pose(self.holder) if grasp is None else grasp
        if not base_clear_over_turn(self.obj.surface_points, pose, object_angle):
            return None
        ahead = float(((self.obj.hull_vertices - pose[:3, 3]) @ pose[:3, 2]).max())
        first = [min(ARC_LEVER_M, 0.6 * ahead) * f for f in (1.0, 0.7, 0.45)]
        flip = self.rotation_flip(object_angle)
        opening = (
            self.ctl.tracker.grippers[self.holder].width(self.ctl.data)
            if opening_m is None
            else opening_m
        )
        for d_p in first + [x for x in FALLBACK_LEVERS_M if x <= 0.8 * ahead]:
            origin = pose[:3, 3] + d_p * pose[:3, 2]
            if float(self.obj.ctx.rays.closest_surface_point(origin[None])[1][0]) < 1e-3:
                continue  # the push line would start on the surface: no stable push point
            try:
                poses = self.rotation_poses(object_angle, d_p, flip, pose)
            except InvalidParameterError:
                continue
            at = self.object_pose_at(flip, pose)
            if self.approach_clear(
                poses[0], poses[1], at, ARC_PUSHER_FINGER_POINTS
            ) and self.pusher_reachable(poses, flip, opening, at):
                return d_p
        return None

    def parked(self, pusher_pos: FloatArray) -> FloatArray | None:
        """``pusher_pos`` moved out of the object's swept sphere, or ``None`` if outside.

        The sphere is centred at the holder's TCP with the object's farthest hull vertex
        as radius, plus :data:`PARK_MARGIN_M` for the pusher's own fingers and base.
        """
        c = self.ctl.tracker.tcp_pose(self.holder)[0]
        o_pos, o_mat = self.ctl.object_pose()
        reach = float(np.linalg.norm(o_pos + self.obj.hull_vertices @ o_mat.T - c, axis=1).max())
        d = np.asarray(pusher_pos, dtype=np.float64) - c
        dist = float(np.linalg.norm(d))
        if dist >= reach + PARK_MARGIN_M:
            return None
        up = np.array([0.0, 0.0, 1.0])
        return c + (d / dist if dist > 1e-9 else up) * (reach + PARK_MARGIN_M)
