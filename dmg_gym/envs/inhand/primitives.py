"""DMG primitives of YumiInHand-v0 with the measured robot-side procedures (paper VII)."""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.base import YumiSceneEnv
from dmg_gym.envs.common.object_cache import EnvObject
from dmg_gym.envs.common.pusher_volumes import (
    GRIPPER_MARGIN_M,
    FloatArray,
    Pose,
    pusher_hits_holder,
)
from dmg_gym.envs.inhand.drag import (
    DragPlan,
    leave_round_object,
    plan_drag,
    run_drag,
)
from dmg_gym.envs.inhand.feasibility import (
    ARC_LEVER_M,
    FALLBACK_LEVERS_M,
    MAX_PUSH_LEVER_M,
    MAX_PUSH_OBLIQUITY_RAD,
    PARK_MARGIN_M,
    REAR_CLEARANCE_M,
    SLIDE_MAX_NORMAL_ANGLE_RAD,
    SLIDE_WIDTH_TOL_M,
    STANDOFF_M,
    PushFeasibility,
)
from dmg_gym.envs.inhand.regrasp import (
    JOINT_LIMIT_MARGIN_RAD,
    MIN_TCP_GAP_M,
    OPEN_WIDTH_M,
    Handover,
)
from dmg_gym.envs.inhand.result import PrimitiveResult, grasp_motion
from dmg_gym.envs.inhand.second_motion import NO_S2, S2Motion
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motions import DualArmController
from dmg_gym.robot.primitive_execution import execute_rotation, execute_translation
from dmg_gym.robot.push_approach import segment_clearance
from dmg_gym.sim.held_scene import FLIP_TURN_SIGN
from planners.errors import InvalidParameterError

__all__ = [
    "ARC_LEVER_M",
    "FALLBACK_LEVERS_M",
    "GRIPPER_MARGIN_M",
    "HOME_PATH_CLEARANCE_M",
    "JOINT_LIMIT_MARGIN_RAD",
    "MAX_PUSH_LEVER_M",
    "MAX_PUSH_OBLIQUITY_RAD",
    "MIN_TCP_GAP_M",
    "PARK_MARGIN_M",
    "REAR_CLEARANCE_M",
    "SLIDE_MAX_NORMAL_ANGLE_RAD",
    "SLIDE_WIDTH_TOL_M",
    "STANDOFF_M",
    "PrimitiveExecutor",
    "PrimitiveResult",
    "PushOutcomeLike",
    "PushPrimitive",
    "pusher_hits_holder",
]

#: Closest the pusher's TCP may pass the object's surface on the straight way home (up,
#: then across), m: about the half-width of the open fingers.
HOME_PATH_CLEARANCE_M = 0.03


class PushOutcomeLike(Protocol):
    """The result of a :class:`PushPrimitive` push (it may also tell its policy ``steps``)."""

    @property
    def success(self) -> bool:
        """Whether the push reached its goal."""
        ...


class PushPrimitive(Protocol):
    """A replacement for the scripted push (the learned push of :mod:`dmg_gym.policies`).

    Both methods approach the push point with the pusher, push and leave the pusher at the
    object (``retreat=False``: the executor takes it home); their result has ``success``
    (and ``steps``: 0 means no push point was found).
    """

    def translate(
        self,
        env: YumiSceneEnv,
        ctl: DualArmController,
        holder: Side,
        t_grasp: npt.ArrayLike,
        retreat: bool = True,
    ) -> PushOutcomeLike:
        """Slide the holder's contacts by ``t_grasp`` (holder TCP frame, m)."""
        ...

    def rotate(
        self,
        env: YumiSceneEnv,
        ctl: DualArmController,
        holder: Side,
        gamma: float,
        retreat: bool = True,
    ) -> PushOutcomeLike:
        """Turn the finger by ``gamma`` rad on the object (the object turns by ``-gamma``)."""
        ...


def _rz(sign: float) -> FloatArray:
    """Quarter turn about z (sign +-1)."""
    return np.array([[0.0, -sign, 0.0], [sign, 0.0, 0.0], [0.0, 0.0, 1.0]])


class PrimitiveExecutor(PushFeasibility):
    """Translation, rotation and regrasp of the object held by ``holder`` in the side layout.

    The holder sits at :func:`dmg_gym.sim.held_scene.hold_tcp_pose` (grasp plane vertical,
    base behind the contacts); the other gripper pushes from above / from its own side,
    tip first (:mod:`dmg_gym.robot.primitive_execution`). Pushes that would need the pusher
    below the object are made reachable by flipping the holder's wrist half a turn first
    (:attr:`flipped`); pushes from the holder's side (contacts toward the fingertips,
    ``t_z < 0``) are infeasible. Regrasps are handovers
    (:class:`~dmg_gym.envs.inhand.regrasp.Handover`, :mod:`dmg_gym.robot.handover`). Each
    primitive returns a :class:`~dmg_gym.envs.inhand.result.PrimitiveResult`.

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
        scene: YumiSceneEnv | None = None,
    ) -> None:
        if push is not None and scene is None:
            raise InvalidParameterError("PrimitiveExecutor: a push primitive needs its scene env")
        super().__init__(ctl, obj, holder)
        self.push = push
        self.scene = scene
        self.homes: dict[Side, Pose] = {}
        #: The regrasps (handovers to the pusher and back).
        self.handover = Handover(self)
        #: The executor with the roles swapped, for a regrasp's ``S2``
        #: (:func:`~dmg_gym.envs.inhand.second_motion.second_executor`).
        self._second_executor: PrimitiveExecutor | None = None
        #: ``(T_O_G (C, 4, 4), openings (C,) m)`` of the grasps the second gripper may
        #: take for a drag (set by the env; ``None``: no drags).
        self.pinch_candidates: tuple[FloatArray, FloatArray] | None = None
        #: ``T_O_G`` of the second gripper's grasps whose drag failed in this episode
        #: (:func:`~dmg_gym.envs.inhand.drag.plan_drag` passes over them; cleared at reset).
        self.missed_pinches: list[FloatArray] = []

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
        pos, mats = self._flip_turns(flipped)
        for mat in mats:
            self.ctl.move_to(self.holder, pos, mat)
        self.ctl.wait(0.2)
        self.flipped = flipped

    def _flip_turns(self, flipped: bool) -> tuple[FloatArray, list[FloatArray]]:
        """The holder's TCP position and the two quarter-turn rotations toward ``flipped``."""
        pos, mat = self.ctl.tracker.tcp_pose(self.holder)
        s = FLIP_TURN_SIGN[self.holder] * (1.0 if flipped else -1.0)
        return pos, [mat @ _rz(s), mat @ _rz(s) @ _rz(s)]

    def flip_after(self, kind: int, value: FloatArray) -> bool:
        """The flip state the holder's wrist is in after a translation or rotation action.

        The state :meth:`translate` (``kind`` 0, ``value`` the action's (3,) holder-TCP
        ``translation_m``) or :meth:`rotate` (``kind`` 1, ``value`` the action's
        ``(rotation_rad,)``: the object turns by it) would turn the wrist to before its
        (last) push; the current state for anything else or a refused push.
        """
        v = np.asarray(value, dtype=np.float64).reshape(-1)
        if kind == 1 and v.size == 1 and abs(float(v[0])) >= 1e-3:
            if self.rotation_lever(float(v[0])) is None:  # a drag, or refused: no flip
                return self.flipped
            return self.rotation_flip(float(v[0]))
        if kind != 0 or v.size != 3:
            return self.flipped
        t = np.array([0.0, v[1], v[2]])
        opening = self.ctl.tracker.grippers[self.holder].width(self.ctl.data)
        legs = self.translation_legs(t, opening) if float(np.linalg.norm(t)) >= 1e-4 else None
        now = self.flipped
        try:
            for leg in legs or []:
                f = self.translation_flip(leg)
                self.flipped = self.flipped if f is None else f
            return self.flipped
        finally:
            self.flipped = now

    def assume_flip(self, flipped: bool) -> bool:
        """Put the holder's wrist in flip state ``flipped`` kinematically (no dynamics).

        For queries only (``YumiInHand-v0.grasp_assumed``, which restores the state): the
        holder's joints are set by IK to the two quarter turns :meth:`set_flip` moves
        through, and :attr:`flipped` is set. ``False`` if the IK misses a quarter turn by
        more than 1 mm / 0.02 rad (the state is then partly changed).
        """
        if flipped == self.flipped:
            return True
        d = self.ctl.data
        ik = self.ctl.tracker.ik[self.holder]
        pos, mats = self._flip_turns(flipped)
        for mat in mats:
            res = ik.solve(d, pos, mat, max_iter=200)
            if not (res.pos_error < 1e-3 and res.rot_error < 0.02):
                return False
            d.qpos[ik.qpos_adr] = res.q
            mujoco.mj_forward(self.ctl.model, d)
        self.flipped = flipped
        return True

    def _park_pusher(self) -> None:
        """Move the pusher out of the sphere the object sweeps when the wrist turns."""
        p = self.ctl.tracker.pos_des[self.pusher]
        q = self.parked(p)
        if q is not None:
            self.ctl.move_to(self.pusher, q)

    def _pusher_home(self) -> None:
        """Pusher up and clear of the object, then to its home pose.

        Straight up, then across, where both legs keep the TCP :data:`HOME_PATH_CLEARANCE_M`
        from the object's surface; otherwise (a pusher below or beside the object, a home
        pose behind it) round the object's sphere (:func:`~dmg_gym.envs.inhand.drag.
        leave_round_object`): a straight way home through the object would knock it out
        of the holder's grip.
        """
        if self.pusher not in self.homes:
            return
        pos = self.ctl.tracker.pos_des[self.pusher].copy()
        top = max(float(pos[2]), float(self.homes[self.pusher][0][2])) + 0.05
        up = np.array([pos[0], pos[1], top])
        home_pos, home_mat = self.homes[self.pusher]
        parked = self.parked(home_pos)  # a large object may reach the home pose
        goal = home_pos if parked is None else parked
        o_pos, o_mat = self.ctl.object_pose()
        surface = o_pos + self.obj.surface_points @ o_mat.T
        clear = min(segment_clearance(pos, up, surface), segment_clearance(up, goal, surface))
        if clear < HOME_PATH_CLEARANCE_M:
            leave_round_object(self)
            return
        self.ctl.move_to(self.pusher, up)
        self.ctl.move_to(self.pusher, goal, home_mat)

    def translate(self, t_in_tcp: FloatArray) -> PrimitiveResult:
        """Slide the holder's contacts by ``t`` (grasp-plane part, holder TCP frame, m).

        Runs the pushes of :meth:`translation_legs` (one, or two for a push that would be
        oblique to the pushed face).
        """
        t = np.array([0.0, t_in_tcp[1], t_in_tcp[2]])
        if float(np.linalg.norm(t)) < 1e-4:
            return PrimitiveResult(True)
        opening = self.ctl.tracker.grippers[self.holder].width(self.ctl.data)
        legs = self.translation_legs(t, opening)
        if legs is None:
            plan = self.drag_plan(t, 0.0, opening)
            if plan is not None:
                return self._drag(plan, t, 0.0)
            failure = "unreachable" if self.translation_flip(t) is None else "no_push_point"
            return PrimitiveResult(False, failure)
        before = self.grasp_pose(self.holder)
        ok, failure = True, ""
        for leg in legs:
            ok, why = self._push(leg)
            failure = why or failure
            if not ok:
                break
        motion = grasp_motion(before, self.grasp_pose(self.holder))
        return PrimitiveResult(ok, failure, motion, method="push")

    def translation_executable(self, t_in_tcp: npt.ArrayLike, opening_m: float) -> bool:
        """Whether a push (:meth:`translation_legs`) or a drag makes the translation."""
        t = np.array([0.0, *np.asarray(t_in_tcp, dtype=np.float64).reshape(-1)[1:3]])
        if float(np.linalg.norm(t)) < 1e-4:
            return False
        if self.translation_legs(t, opening_m) is not None:
            return True
        return self.drag_plan(t, 0.0, opening_m) is not None

    def rotation_executable(self, object_angle: float) -> bool:
        """Whether an arc push (:meth:`rotation_lever`) or a drag turns the object so."""
        if abs(object_angle) < 1e-3:
            return False
        if self.rotation_lever(object_angle) is not None:
            return True
        opening = self.ctl.tracker.grippers[self.holder].width(self.ctl.data)
        return self.drag_plan(None, object_angle, opening) is not None

    def drag_plan(
        self, t_in_tcp: FloatArray | None, object_angle: float, opening_m: float
    ) -> DragPlan | None:
        """:func:`~dmg_gym.envs.inhand.drag.plan_drag` from the current state (cached)."""
        return self.cached(
            "drag",
            (t_in_tcp, object_angle, opening_m),
            lambda: plan_drag(self, t_in_tcp, object_angle, opening_m),
        )

    def _drag(self, plan: DragPlan, t: FloatArray | None, object_angle: float) -> PrimitiveResult:
        """Run a drag; a miss of the take or a lost grasp is an execution failure."""
        before = self.grasp_pose(self.holder)
        ok = run_drag(self, plan, t, object_angle)
        if not ok:  # not planned again this episode (the queries read this list)
            self.missed_pinches.append(plan.pinch_in_object.copy())
            self.clear_cache()
        motion = grasp_motion(before, self.grasp_pose(self.holder))
        return PrimitiveResult(ok, "" if ok else "execution", motion, method="drag")

    def _learned(self, outcome: PushOutcomeLike) -> tuple[bool, str]:
        """Success of a :class:`PushPrimitive` push; no policy step means no push point."""
        why = "no_push_point" if int(getattr(outcome, "steps", 1)) == 0 else ""
        return bool(outcome.success), why

    def _push(self, t: FloatArray) -> tuple[bool, str]:
        """One translation push by ``t`` (holder TCP frame, m), flipping the wrist if needed.

        Returns:
            Whether it succeeded, and why not (``""``: no reason known, or it succeeded).
        """
        f = self.translation_flip(t)
        if f is None:
            return False, "unreachable"
        self.set_flip(f)
        try:
            if self.push is not None and self.scene is not None:  # both or neither
                return self._learned(
                    self.push.translate(self.scene, self.ctl, self.holder, t, False)
                )
            res = execute_translation(self.ctl, self.holder, self.obj.mesh, t)
        except InvalidParameterError:
            return False, "no_push_point"
        finally:
            self._pusher_home()
        return res.success, ""

    def rotate(self, gamma: float) -> PrimitiveResult:
        """Turn the finger by ``gamma`` rad on the object (the object turns by ``-gamma``)."""
        if abs(gamma) < 1e-3:
            return PrimitiveResult(True)
        lever = self.rotation_lever(-gamma)
        if lever is None:
            opening = self.ctl.tracker.grippers[self.holder].width(self.ctl.data)
            plan = self.drag_plan(None, -gamma, opening)
            if plan is not None:
                return self._drag(plan, None, -gamma)
            return PrimitiveResult(False, "no_push_point")
        before = self.grasp_pose(self.holder)
        flip = self.rotation_flip(-gamma)
        if flip != self.flipped:
            self.set_flip(flip)
            lever = self.rotation_lever(-gamma) or lever  # the flip may shift the grasp
        try:
            if self.push is not None and self.scene is not None:  # both or neither
                ok, failure = self._learned(
                    self.push.rotate(self.scene, self.ctl, self.holder, gamma, False)
                )
            else:
                res = execute_rotation(self.ctl, self.holder, self.obj.mesh, -gamma, lever)
                ok, failure = res.success, ""
        except InvalidParameterError:
            ok, failure = False, "no_push_point"
        finally:
            self._pusher_home()
        motion = grasp_motion(before, self.grasp_pose(self.holder))
        return PrimitiveResult(ok, failure, motion, method="arc")

    # --- regrasp -------------------------------------------------------------------------
    def release_width(self) -> float | None:
        """Opening (m) the holder can let go with (:meth:`Handover.release_width`)."""
        return self.handover.release_width()

    def regrasp_plan(
        self,
        second_in_object: FloatArray,
        first_in_object: FloatArray,
        s2: S2Motion = NO_S2,
        widths_m: tuple[float, float] = (OPEN_WIDTH_M, OPEN_WIDTH_M),
    ) -> tuple[Pose, Pose, bool, list[Pose]] | None:
        """The handover's poses, or ``None`` if infeasible (:meth:`Handover.regrasp_plan`)."""
        return self.handover.regrasp_plan(second_in_object, first_in_object, s2, widths_m)

    def regrasp(
        self,
        second_in_object: FloatArray,
        first_in_object: FloatArray,
        s2: S2Motion = NO_S2,
        widths_m: tuple[float, float] = (OPEN_WIDTH_M, OPEN_WIDTH_M),
    ) -> PrimitiveResult:
        """Handover and back: the holder ends at ``first`` (:meth:`Handover.regrasp`)."""
        return self.handover.regrasp(second_in_object, first_in_object, s2, widths_m)
