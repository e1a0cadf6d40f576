"""DMG primitives of YumiInHand-v0 with the measured robot-side procedures (paper VII)."""

from __future__ import annotations

from typing import Any, Protocol

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.object_cache import EnvObject
from dmg_gym.envs.common.poses import other_side
from dmg_gym.envs.common.pusher_volumes import (
    GRIPPER_MARGIN_M,
    FloatArray,
    Pose,
    pusher_hits_holder,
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
from dmg_gym.envs.inhand.regrasp import JOINT_LIMIT_MARGIN_RAD, MIN_TCP_GAP_M, RegraspMixin
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motions import DualArmController
from dmg_gym.robot.primitive_execution import execute_rotation, execute_translation
from dmg_gym.sim.held_scene import FLIP_TURN_SIGN, hold_tcp_pose
from planners.errors import InvalidParameterError

__all__ = [
    "ARC_LEVER_M",
    "FALLBACK_LEVERS_M",
    "GRIPPER_MARGIN_M",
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
    "PushPrimitive",
    "pusher_hits_holder",
]


class PushPrimitive(Protocol):
    """A replacement for the scripted push (the learned push of :mod:`dmg_gym.policies`).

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


class PrimitiveExecutor(PushFeasibility, RegraspMixin):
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
        #: :data:`dmg_gym.envs.inhand.env.FAILURES`.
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

    def _learned(self, outcome: Any) -> bool:
        """Success of a :class:`PushPrimitive` push; no policy step means no push point."""
        if int(getattr(outcome, "steps", 1)) == 0:
            self.failure = "no_push_point"
        return bool(outcome.success)

    def _push(self, t: FloatArray) -> bool:
        """One translation push by ``t`` (holder TCP frame, m), flipping the wrist if needed."""
        f = self.translation_flip(t)
        if f is None:
            self.failure = "unreachable"
            return False
        self.set_flip(f)
        try:
            if self.push is not None:
                return self._learned(
                    self.push.translate(self.scene, self.ctl, self.holder, t, False)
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
        flip = self.rotation_flip(-gamma)
        if flip != self.flipped:
            self.set_flip(flip)
            lever = self.rotation_lever(-gamma) or lever  # the flip may shift the grasp
        try:
            if self.push is not None:
                return self._learned(
                    self.push.rotate(self.scene, self.ctl, self.holder, gamma, False)
                )
            res = execute_rotation(self.ctl, self.holder, self.obj.mesh, -gamma, lever)
        except InvalidParameterError:
            self.failure = "no_push_point"
            return False
        finally:
            self._pusher_home()
        return res.success
