"""DMG primitives of YumiInHand-v0 with the measured robot-side procedures (paper VII)."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.object_cache import EnvObject
from dmg_gym.envs.poses import other_side
from dmg_gym.envs.push_geometry import contact_stays_on_face, last_exit, rear_clear_after
from dmg_gym.robot.handover import approach_and_grasp, grasp_state, release_and_retreat
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motions import DualArmController
from dmg_gym.robot.primitive_execution import execute_rotation, execute_translation
from dmg_gym.robot.push_points import rotation_push_point
from dmg_gym.sim.held_scene import FLIP_TURN_SIGN, hold_tcp_pose
from planners.errors import InvalidParameterError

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
_DOWN = np.array([0.0, 0.0, -1.0])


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
        """Whether the translation is reachable and keeps the grasp on its faces."""
        t = np.array([0.0, *np.asarray(t_in_tcp, dtype=np.float64).reshape(-1)[1:3]])
        if float(np.linalg.norm(t)) < 1e-4 or self.translation_flip(t) is None:
            return False
        pose = self.grasp_pose(self.holder)
        hit = last_exit(self.obj, pose[:3, 3], pose[:3, :3] @ (t / np.linalg.norm(t)))
        if hit is None or float(np.linalg.norm(hit[0] - pose[:3, 3])) > MAX_PUSH_LEVER_M:
            return False
        return contact_stays_on_face(self.obj, pose, t, opening_m) and rear_clear_after(
            self.obj, pose, t, 0.0, 0.02
        )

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
        r = pose[:3, :3]
        first = [min(ARC_LEVER_M, 0.6 * ahead) * f for f in (1.0, 0.7, 0.45)]
        for d_p in first + [x for x in FALLBACK_LEVERS_M if x <= 0.8 * ahead]:
            try:
                rotation_push_point(self.obj.mesh, pose[:3, 3], r[:, 0], r[:, 2], object_angle, d_p)
            except InvalidParameterError:
                continue
            return d_p
        return None

    # --- motions -------------------------------------------------------------------------
    def set_flip(self, flipped: bool) -> None:
        """Turn the holder's wrist half a turn (two quarter turns) to the flip state."""
        if flipped == self.flipped:
            return
        pos, mat = self.ctl.tracker.tcp_pose(self.holder)
        s = FLIP_TURN_SIGN[self.holder] * (1.0 if flipped else -1.0)
        self.ctl.move_to(self.holder, pos, mat @ _rz(s))
        self.ctl.move_to(self.holder, pos, mat @ _rz(s) @ _rz(s))
        self.ctl.wait(0.2)
        self.flipped = flipped

    def _pusher_home(self) -> None:
        """Pusher up and clear of the object, then to its home pose."""
        if self.pusher in self.homes:
            pos = self.ctl.tracker.pos_des[self.pusher]
            top = max(float(pos[2]), float(self.homes[self.pusher][0][2])) + 0.05
            self.ctl.move_to(self.pusher, np.array([pos[0], pos[1], top]))
            self.ctl.move_to(self.pusher, *self.homes[self.pusher])

    def translate(self, t_in_tcp: FloatArray) -> bool:
        """Slide the holder's contacts by ``t`` (grasp-plane part, holder TCP frame, m)."""
        t = np.array([0.0, t_in_tcp[1], t_in_tcp[2]])
        if float(np.linalg.norm(t)) < 1e-4:
            return True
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
    def _taker_ok(self, pos: FloatArray, mat: FloatArray, hold: Pose) -> bool:
        """Taker pose reachable without meeting the holder: from above or its own side."""
        z, z_h = mat[:, 2], hold[1][:, 2]
        if z[2] > 0.3 or float(z @ z_h) > 0.3:
            return False
        if float(np.linalg.norm(pos - hold[0])) < MIN_TCP_GAP_M:
            return False
        ik = self.ctl.tracker.ik[self.pusher]
        for p in (pos, pos - STANDOFF_M * z):
            res = ik.solve(self.ctl.data, p, mat, pos_tol=1e-4, rot_tol=1e-3, max_iter=200)
            if not (res.pos_error < 1e-3 and res.rot_error < 0.02):
                return False
        return True

    def regrasp_plan(
        self, second_in_object: FloatArray, first_in_object: FloatArray
    ) -> tuple[Pose, Pose, bool] | None:
        """Taker poses (now, at the final object pose) and final flip state, or ``None``.

        Args:
            second_in_object: (4, 4) ``T_O_G`` of the second gripper's grasp.
            first_in_object: (4, 4) ``T_O_G`` of the first gripper's new grasp.
        """
        o_pos, o_mat = self.ctl.object_pose()
        take = (o_pos + o_mat @ second_in_object[:3, 3], o_mat @ second_in_object[:3, :3])
        if not self._taker_ok(*take, self.hold_pose()):
            return None
        for f in (self.flipped, not self.flipped):
            hold = self.hold_pose(f)
            r_wo = hold[1] @ first_in_object[:3, :3].T
            p_wo = hold[0] - r_wo @ first_in_object[:3, 3]
            give = (p_wo + r_wo @ second_in_object[:3, 3], r_wo @ second_in_object[:3, :3])
            if self._taker_ok(*give, hold):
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
        take, give, f = plan
        ctl, h, p = self.ctl, self.holder, self.pusher
        ok = approach_and_grasp(ctl, p, *take, approach_distance=STANDOFF_M).success
        ok = release_and_retreat(ctl, h, STANDOFF_M).success and ok
        ctl.leave_push(h, STANDOFF_M)
        ctl.move_to(p, *give)
        self.set_flip(f)
        hold = self.hold_pose()
        ok = approach_and_grasp(ctl, h, *hold, approach_distance=STANDOFF_M).success and ok
        ok = release_and_retreat(ctl, p, STANDOFF_M).success and ok
        self._pusher_home()
        ctl.wait(0.2)
        return ok and grasp_state(ctl, h).held
