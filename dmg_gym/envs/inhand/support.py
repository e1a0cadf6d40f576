"""Single-arm in-hand primitives: a fixed support in the scene is the pusher (paper VII-B).

``YumiInHand-v0(pusher="support")``: a vertical post with a flat square pad on top (the size
of the pusher's closed finger ends) stands on the table (:class:`SupportParams`,
:func:`add_support`); the second arm is parked out of the way at reset and never moves
(:func:`park_other_arm`). The holding arm makes every push itself (ECTS with alpha = 0,
:mod:`dmg_gym.robot.support_push`): it carries the object so that the push point of the
dual-arm push (paper Fig. 10) rests on the support's pad with the pushed face's inward
normal along the post, then moves so that the relative motion between its TCP and the push
point is the dual-arm push's (a slide along ``-t``, or a turn about the grasp axis through
the fixed contact), with the grip loosened as in the dual-arm pushes, lifts the object off
and returns to the layout's holding pose (:func:`~dmg_gym.sim.held_scene.hold_tcp_pose`).
Regrasps need a second gripper and are unavailable (``failure = "unavailable"``); so are
drags and the holder's wrist flips (the holder turns the object to the support instead).

:class:`SupportExecutor` answers the feasibility queries the same way for the support: a
push is feasible if its push point passes the arm's geometric tests (lever, obliquity,
flat patch, the grasp stays on its faces) and the holder's IK reaches every pose of the
plan (above the support, the stand-off, the contact and the end of the push) with the
object, the holding arm and its gripper clear of the support, the table and the parked
arm (MuJoCo's collision detection on a scratch state). Several turns of the whole set-up
about the post's axis (:data:`YAWS_RAD`, the contact is the same) are tried in order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.object_cache import EnvObject
from dmg_gym.envs.common.push_geometry import flat_patch
from dmg_gym.envs.common.pusher_volumes import Pose, axis_rotation
from dmg_gym.envs.inhand.primitives import PrimitiveExecutor
from dmg_gym.envs.inhand.queries import FeasibilityQueries
from dmg_gym.envs.inhand.result import PrimitiveResult, grasp_motion
from dmg_gym.envs.inhand.second_motion import NO_S2, S2Motion
from dmg_gym.robot.ik import orientation_error
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motions import DualArmController
from dmg_gym.robot.push_points import rotation_push_point, translation_push_point
from dmg_gym.robot.support_push import support_rotation, support_translation
from planners.errors import InvalidParameterError

if TYPE_CHECKING:
    from dmg_gym.envs.inhand.env import YumiInHandEnv

FloatArray = npt.NDArray[np.float64]

#: ``pusher`` values of ``YumiInHand-v0``: the second arm's gripper, or the fixed support.
PUSHERS = ("arm", "support")
#: Default contact point (centre of the pad's top face) of the support when the right arm
#: holds, world, m: in front of the layout's holding pose, 60 mm above the table (the
#: left arm's default is mirrored through y = 0).
DEFAULT_SUPPORT_TIP_M = (0.46, -0.06, 0.06)
#: Radius of the post, m.
DEFAULT_SUPPORT_RADIUS_M = 0.005
#: Half side of the square flat pad on top of the post, m: the size of the pusher's
#: closed finger ends (20 mm wide). A flat pad flush with the pushed face holds the object
#: against turning in the relaxed grip, as the finger ends do; a point (a rounded tip)
#: cannot, and a slide then turns the object by tens of degrees (see
#: docs/tuning.md#support-pad).
DEFAULT_SUPPORT_PAD_HALF_M = 0.008
#: Thickness of the pad, m.
SUPPORT_PAD_THICKNESS_M = 0.004
#: Height of the carry pose above the stand-off, m (the object comes down onto the pad).
OVER_M = 0.05
#: Distance of the stand-off from the contact along the post, m.
SUPPORT_STANDOFF_M = 0.03
#: Travel into the pad at the end of the approach, m (the dual-arm pushes' preload).
SUPPORT_PRELOAD_M = 0.0005
#: Lift of the contact and end poses in the clearance test, m (the pad's own contact
#: with the push point is not a collision).
CLEARANCE_LIFT_M = 0.002
#: Turns of the whole set-up about the post's axis tried, in order, rad.
YAWS_RAD = tuple(math.radians(a) for a in (0.0, 45.0, -45.0, 90.0, -90.0, 135.0, -135.0, 180.0))
#: TCP position of the parked second arm when the right arm holds, world, m (mirrored for
#: the left arm): beside the robot's torso, clear of every pose of the holding arm.
PARK_TCP_M = (0.25, 0.40, 0.30)
#: The post's contact parameters: the fingertips' (assets/yumi/yumi.xml, class fingertip).
SUPPORT_FRICTION = (1.0, 0.005, 0.0001)
SUPPORT_SOLREF = (0.004, 1.0)
SUPPORT_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)
SUPPORT_BODY = "support"
_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class SupportParams:
    """The fixed support: a vertical post with a flat square pad on top, on the table.

    Attributes:
        tip_m: (3,) the contact point at the centre of the pad's top face, world, m (the
            post stands on the table top, z = 0, below it).
        radius_m: Radius of the post, m.
        pad_half_m: Half side of the square pad, m (its edges along world x and y).
    """

    tip_m: tuple[float, float, float] = DEFAULT_SUPPORT_TIP_M
    radius_m: float = DEFAULT_SUPPORT_RADIUS_M
    pad_half_m: float = DEFAULT_SUPPORT_PAD_HALF_M
    _tip: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        tip = np.asarray(self.tip_m, dtype=np.float64).reshape(-1)
        if tip.shape != (3,) or not np.isfinite(tip).all():
            raise InvalidParameterError(
                "support_pos must be 3 finite numbers (x, y, z of the pad's top centre, m), "
                f"got {self.tip_m!r}"
            )
        x, y, z = tip.tolist()
        if not (0.2 <= x <= 0.65 and abs(y) <= 0.4 and 0.02 <= z <= 0.3):
            raise InvalidParameterError(
                "support_pos must be on the table in the holding arm's reach: x in [0.2, 0.65] m, "
                f"|y| <= 0.4 m, pad height z in [0.02, 0.3] m; got {tuple(tip.tolist())}"
            )
        if not (math.isfinite(self.radius_m) and 0.002 <= self.radius_m <= 0.02):
            raise InvalidParameterError(
                f"support radius must be in [0.002, 0.02] m, got {self.radius_m!r}"
            )
        if not (math.isfinite(self.pad_half_m) and self.radius_m <= self.pad_half_m <= 0.03):
            raise InvalidParameterError(
                "support pad half side must be in [radius, 0.03] m, got "
                f"{self.pad_half_m!r} (radius {self.radius_m})"
            )
        object.__setattr__(self, "tip_m", (x, y, z))
        object.__setattr__(self, "_tip", tip)

    @property
    def tip(self) -> FloatArray:
        """(3,) the contact point at the centre of the pad's top face, world, m (a copy)."""
        return self._tip.copy()


def default_support_tip(holding_side: Side) -> tuple[float, float, float]:
    """:data:`DEFAULT_SUPPORT_TIP_M`, mirrored through y = 0 when the left arm holds."""
    x, y, z = DEFAULT_SUPPORT_TIP_M
    return (x, y if holding_side == "right" else -y, z)


def check_pusher(
    pusher: object, support_pos: object, task: str, holding_side: Side, drags: bool
) -> SupportParams | None:
    """Check ``pusher`` / ``support_pos`` / ``task`` of ``YumiInHand-v0``.

    Returns:
        The support's parameters with ``pusher="support"``, ``None`` with ``"arm"``.

    Raises:
        InvalidParameterError: An unknown pusher, a ``support_pos`` without the support or
            out of range, or a task that needs regrasps with the support.
    """
    if pusher not in PUSHERS:
        raise InvalidParameterError(f"pusher must be one of {PUSHERS}, got {pusher!r}")
    if pusher == "arm":
        if support_pos is not None:
            raise InvalidParameterError(
                'support_pos places the fixed support of pusher="support"; drop it or pass '
                'pusher="support"'
            )
        return None
    if task != "in-hand":
        raise InvalidParameterError(
            f'pusher="support" makes in-hand primitives only (no regrasps without a second '
            f'gripper), so task={task!r} cannot be set up; use task="in-hand" (the '
            'default with the support) or pusher="arm"'
        )
    tip = default_support_tip(holding_side) if support_pos is None else support_pos
    try:
        values = tuple(float(v) for v in np.asarray(tip, dtype=np.float64).reshape(-1))
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(
            "support_pos must be 3 numbers (x, y, z of the pad's top centre, m), "
            f"got {support_pos!r}"
        ) from exc
    if len(values) != 3:
        raise InvalidParameterError(
            "support_pos must be 3 numbers (x, y, z of the pad's top centre, m), "
            f"got {support_pos!r}"
        )
    return SupportParams((values[0], values[1], values[2]))


def add_support(spec: mujoco.MjSpec, params: SupportParams) -> None:
    """Add the post (a static body :data:`SUPPORT_BODY`) to the scene's spec.

    A cylinder from the table top to a square pad whose top face's centre is
    ``params.tip_m``; the fingertips' contact parameters (condim 4, friction, solref,
    solimp); it collides with the object (contype 1) and the arms (conaffinity 2).
    """
    x, y, z = params.tip_m
    r = params.radius_m
    pad, th = params.pad_half_m, SUPPORT_PAD_THICKNESS_M
    body = spec.worldbody.add_body(name=SUPPORT_BODY, pos=[x, y, 0.0])
    common = {
        "contype": 1,
        "conaffinity": 3,
        "condim": 4,
        "friction": list(SUPPORT_FRICTION),
        "solref": list(SUPPORT_SOLREF),
        "solimp": list(SUPPORT_SOLIMP),
        "rgba": [0.2, 0.6, 0.3, 1.0],
    }
    body.add_geom(
        name=f"{SUPPORT_BODY}/post",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[r, 0.5 * (z - th), 0.0],
        pos=[0.0, 0.0, 0.5 * (z - th)],
        **common,
    )
    body.add_geom(
        name=f"{SUPPORT_BODY}/pad",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[pad, pad, 0.5 * th],
        pos=[0.0, 0.0, z - 0.5 * th],
        **common,
    )


def park_other_arm(env: YumiInHandEnv) -> bool:
    """Teleport the second arm to its parked pose (:data:`PARK_TCP_M`, home rotation).

    Called at reset before the settling, so the arm rests there for the whole episode.

    Returns:
        Whether the IK reached the parked pose (else the arm stays at home).
    """
    from dmg_gym.envs.common.poses import arm_ik, other_side, solve_tcp

    side = other_side(env.first)
    x, y, z = PARK_TCP_M
    target = np.array([x, y if env.first == "right" else -y, z])
    mat = env.ctl.tracker.tcp_pose(side)[1]
    q, ok = solve_tcp(arm_ik(env.model, side), env.data, target, mat)
    if ok:
        env.data.qpos[env.arm_qpos_adr[side]] = q
        mujoco.mj_forward(env.model, env.data)
        env.ctl.tracker.sync()
    return ok


def _align(a: FloatArray, b: FloatArray, fallback_axis: FloatArray) -> FloatArray:
    """Smallest rotation taking unit ``a`` to unit ``b`` (about ``fallback_axis`` if opposite)."""
    c = float(np.clip(a @ b, -1.0, 1.0))
    axis = np.cross(a, b)
    s = float(np.linalg.norm(axis))
    if s < 1e-9:
        if c > 0.0:
            return np.eye(3)
        axis = fallback_axis - a * float(fallback_axis @ a)
        if float(np.linalg.norm(axis)) < 1e-9:
            axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return axis_rotation(axis / np.linalg.norm(axis), math.pi)
    return axis_rotation(axis / s, math.atan2(s, c))


def _rot_x(angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@dataclass(frozen=True)
class SupportPlan:
    """The holder's TCP poses of one push against the support (world).

    Attributes:
        over: Above the stand-off (the carry's end).
        standoff: The push point :data:`SUPPORT_STANDOFF_M` above the pad.
        contact: The push point on the pad.
        ends: The poses along the push (for a turn, halfway and at the end).
    """

    over: Pose
    standoff: Pose
    contact: Pose
    ends: tuple[Pose, ...]


class SupportExecutor(PrimitiveExecutor):
    """The in-hand primitives with the fixed support as the pusher (alpha = 0).

    Overrides :class:`~dmg_gym.envs.inhand.primitives.PrimitiveExecutor`'s translation,
    rotation, regrasp and their feasibility; the geometry of the push points, the flat
    patch and the slide's grasp tests are the arm's. The holder's wrist never flips
    (:attr:`flipped` stays ``False``): the holder turns the object to the support instead.

    Args:
        ctl: Controller bound to the env's model and data.
        obj: The env object.
        holder: The holding (and only moving) gripper.
        support: The support's parameters.
    """

    def __init__(
        self, ctl: DualArmController, obj: EnvObject, holder: Side, support: SupportParams
    ) -> None:
        super().__init__(ctl, obj, holder)
        self.support = support
        m = ctl.model
        self._check = mujoco.MjData(m)
        self._ik_work = mujoco.MjData(m)
        body = int(m.body(SUPPORT_BODY).id)
        fixed = np.flatnonzero(m.geom_bodyid == body).tolist()
        fixed.append(int(m.geom("table").id))
        self._fixed = set(fixed)
        self._parked_arm = set(self.arm_geoms(self.pusher).tolist())
        self._holder_arm = set(self.arm_geoms(holder).tolist())

    # --- no flips, no drags, no regrasps -------------------------------------------------
    def translation_flip(self, t_in_tcp: FloatArray) -> bool | None:
        """``False`` (no flip) if ``t_z >= 0``; ``None``: a push from the holder's side."""
        return None if t_in_tcp[2] < -1e-9 else False

    def rotation_flip(self, object_angle: float) -> bool:
        """Always ``False``: the holder turns the object to the support instead."""
        return False

    def flip_after(self, kind: int, value: FloatArray) -> bool:
        """Always ``False``: the wrist never flips with the support."""
        return False

    def set_flip(self, flipped: bool, park: bool = True) -> None:
        """Refuse a flip (the support mode never flips the holder's wrist)."""
        if flipped:
            raise InvalidParameterError('the holder does not flip with pusher="support"')

    def _park_pusher(self) -> None:
        """The second arm stays parked: nothing to do."""

    def _pusher_home(self) -> None:
        """The second arm stays parked: nothing to do."""

    def release_width(self) -> float | None:
        """``None``: the holder never lets go (no regrasps with the support)."""
        return None

    def regrasp_plan(
        self,
        second_in_object: FloatArray,
        first_in_object: FloatArray,
        s2: S2Motion = NO_S2,
        widths_m: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[Pose, Pose, bool, list[Pose]] | None:
        """``None``: no regrasp without a second gripper."""
        return None

    def regrasp(
        self,
        second_in_object: FloatArray,
        first_in_object: FloatArray,
        s2: S2Motion = NO_S2,
        widths_m: tuple[float, float] = (0.0, 0.0),
    ) -> PrimitiveResult:
        """Refused: ``failure = "unavailable"`` (no second gripper)."""
        return PrimitiveResult(False, "unavailable", method="regrasp")

    # --- feasibility ---------------------------------------------------------------------
    def push_refusal(self, t: FloatArray, opening_m: float, pose: FloatArray) -> str:
        """Why one push against the support cannot slide the grasp at ``pose`` by ``t``.

        The arm's tests of the push point (``"pull"``, ``"lever"``, ``"oblique"``,
        ``"patch"``, ``"grasp"``, see :meth:`PushFeasibility.push_point_refusal`), then
        ``"reach"``: no :meth:`translation_plan`.
        """
        why = self.push_point_refusal(t, opening_m, pose)
        if why:
            return why
        return "" if self.translation_plan(t, pose) is not None else "reach"

    def translation_executable(self, t_in_tcp: npt.ArrayLike, opening_m: float) -> bool:
        """Whether pushes against the support (:meth:`translation_legs`) make it."""
        t = np.array([0.0, *np.asarray(t_in_tcp, dtype=np.float64).reshape(-1)[1:3]])
        if float(np.linalg.norm(t)) < 1e-4:
            return False
        return self.translation_legs(t, opening_m) is not None

    def rotation_executable(self, object_angle: float) -> bool:
        """Whether an arc push against the support (:meth:`support_lever`) turns it so."""
        return abs(object_angle) >= 1e-3 and self.support_lever(object_angle) is not None

    def rotation_lever(
        self,
        object_angle: float,
        grasp: FloatArray | None = None,
        opening_m: float | None = None,
    ) -> float | None:
        """The support's lever (:meth:`support_lever`)."""
        return self.support_lever(object_angle, grasp)

    def translation_plan(self, t: FloatArray, pose: FloatArray) -> SupportPlan | None:
        """The holder's poses of a slide by ``t`` (TCP frame, m) from ``pose`` (``T_O_G``).

        The push point of Fig. 10a rests on the pad; the holder moves by ``R_g t`` (the
        contacts slide by ``t`` on the object, which the support holds).
        """
        try:
            pp = translation_push_point(self.obj.mesh, pose[:3, 3], pose[:3, :3] @ t)
        except InvalidParameterError:
            return None
        end = pose.copy()
        end[:3, 3] = pose[:3, 3] + pose[:3, :3] @ t
        mid = pose.copy()
        mid[:3, 3] = pose[:3, 3] + 0.5 * (pose[:3, :3] @ t)
        return self._plan(pp.point, pp.normal, pose, (mid, end))

    def rotation_plan(
        self, object_angle: float, lever: float, pose: FloatArray
    ) -> SupportPlan | None:
        """The holder's poses of an arc push turning the object by ``object_angle`` (rad).

        The push point of Fig. 10b (``lever`` m along the finger) rests on the pad; the
        holder turns about its own closing axis by ``-object_angle`` (the contact stays).
        """
        r = pose[:3, :3]
        try:
            pp = rotation_push_point(
                self.obj.mesh, pose[:3, 3], r[:, 0], r[:, 2], object_angle, lever
            )
        except InvalidParameterError:
            return None
        if not flat_patch(self.obj, pp.point, pp.normal):
            return None
        ends = []
        for f in (0.5, 1.0):
            g = pose.copy()
            g[:3, :3] = r @ _rot_x(-f * object_angle)
            ends.append(g)
        return self._plan(pp.point, pp.normal, pose, tuple(ends))

    def support_lever(self, object_angle: float, grasp: FloatArray | None = None) -> float | None:
        """Longest lever with an arc push point the support can make, or ``None``.

        The levers of :meth:`PushFeasibility.rotation_lever` (:data:`ARC_LEVER_M` and
        shorter, then the fallbacks), each with a :meth:`rotation_plan`.
        """
        from dmg_gym.envs.common.pusher_volumes import base_clear_over_turn
        from dmg_gym.envs.inhand.feasibility import ARC_LEVER_M, FALLBACK_LEVERS_M

        pose = self.grasp_pose(self.holder) if grasp is None else grasp
        if not base_clear_over_turn(self.obj.surface_points, pose, object_angle):
            return None
        ahead = float(((self.obj.hull_vertices - pose[:3, 3]) @ pose[:3, 2]).max())
        first = [min(ARC_LEVER_M, 0.6 * ahead) * f for f in (1.0, 0.7, 0.45)]
        for d_p in first + [x for x in FALLBACK_LEVERS_M if x <= 0.8 * ahead]:
            origin = pose[:3, 3] + d_p * pose[:3, 2]
            if float(self.obj.ctx.rays.closest_surface_point(origin[None])[1][0]) < 1e-3:
                continue
            if self.rotation_plan(object_angle, d_p, pose) is not None:
                return d_p
        return None

    def _plan(
        self,
        point_o: FloatArray,
        normal_o: FloatArray,
        pose: FloatArray,
        ends: tuple[FloatArray, ...],
    ) -> SupportPlan | None:
        """The first set-up turn (:data:`YAWS_RAD`) whose poses are reached and clear."""
        _, r_layout = self.object_pose_at(False, pose)
        hold_z = self.hold_pose(False)[1][:, 2]
        base = _align(r_layout @ -normal_o, _UP, hold_z) @ r_layout
        tip = self.support.tip
        for yaw in YAWS_RAD:
            r_wo = axis_rotation(_UP, yaw) @ base
            p_wo = tip - r_wo @ point_o

            def tcp(
                g: FloatArray, lift: float = 0.0, r_wo: FloatArray = r_wo, p_wo: FloatArray = p_wo
            ) -> Pose:
                return p_wo + r_wo @ g[:3, 3] + lift * _UP, r_wo @ g[:3, :3]

            plan = SupportPlan(
                tcp(pose, SUPPORT_STANDOFF_M + OVER_M),
                tcp(pose, SUPPORT_STANDOFF_M),
                tcp(pose),
                tuple(tcp(g) for g in ends),
            )
            if self._plan_ok(plan, pose, ends, p_wo, r_wo):
                return plan
        return None

    def _plan_ok(
        self,
        plan: SupportPlan,
        pose: FloatArray,
        ends: tuple[FloatArray, ...],
        p_wo: FloatArray,
        r_wo: FloatArray,
    ) -> bool:
        """Whether the holder's IK reaches the plan's poses in order, all clear."""
        ik = self.ctl.tracker.ik[self.holder]
        work = self._ik_work
        work.qpos[:] = self.ctl.data.qpos
        lift = CLEARANCE_LIFT_M * _UP
        start_pos, start_mat = self.ctl.tracker.tcp_pose(self.holder)
        e = orientation_error(start_mat, plan.over[1])
        half = axis_rotation(
            e / max(float(np.linalg.norm(e)), 1e-12), 0.5 * float(np.linalg.norm(e))
        )
        carry_mid = (0.5 * (start_pos + plan.over[0]), half @ start_mat)
        checks: list[tuple[Pose, FloatArray, Pose]] = []
        # carry midpoint: object at the same grasp, rigidly with the holder
        for hp in (carry_mid, plan.over, plan.standoff):
            checks.append((hp, pose, self._object_at(hp, pose)))
        checks.append(((plan.contact[0] + lift, plan.contact[1]), pose, (p_wo + lift, r_wo)))
        for hp, g in zip(plan.ends, ends, strict=True):
            checks.append(((hp[0] + lift, hp[1]), g, (p_wo + lift, r_wo)))
        for (pos, mat), _, obj_pose in checks:
            res = ik.solve(work, pos, mat, pos_tol=1e-4, rot_tol=1e-3, max_iter=200)
            if not (res.pos_error < 1e-3 and res.rot_error < 0.02):
                return False
            work.qpos[ik.qpos_adr] = res.q
            if not self._clear(work, obj_pose):
                return False
        return True

    @staticmethod
    def _object_at(holder_pose: Pose, grasp: FloatArray) -> Pose:
        """World pose of the object held at ``grasp`` (``T_O_G``) by a TCP at ``holder_pose``."""
        pos, mat = holder_pose
        r_wo = mat @ grasp[:3, :3].T
        return pos - r_wo @ grasp[:3, 3], r_wo

    def _clear(self, state: mujoco.MjData, object_pose: Pose) -> bool:
        """Whether the object and the holding arm touch nothing fixed nor the parked arm."""
        from dmg_gym.envs.inhand.arm_contacts import set_free_pose

        m, d = self.ctl.model, self._check
        d.qpos[:] = state.qpos
        set_free_pose(m, d, self.ctl.object_id, *object_pose)
        mujoco.mj_fwdPosition(m, d)
        moving = self._holder_arm | set(self.obj_geoms.tolist())
        blocking = self._fixed | self._parked_arm
        for i in range(d.ncon):
            g1, g2 = int(d.contact[i].geom1), int(d.contact[i].geom2)
            if (g1 in moving and g2 in blocking) or (g2 in moving and g1 in blocking):
                if g1 in self._holder_arm and g2 in self._holder_arm:
                    continue
                return False
        return True

    # --- execution -----------------------------------------------------------------------
    def _carry_in(self, plan: SupportPlan) -> None:
        """Carry the object over the support and down onto its tip."""
        ctl = self.ctl
        ctl.move_to(self.holder, *plan.over)
        ctl.move_to(self.holder, *plan.standoff)
        pos, mat = plan.contact
        ctl.move_to(
            self.holder, pos - SUPPORT_PRELOAD_M * _UP, mat, speed=ctl.params.approach_speed
        )

    def _carry_out(self) -> None:
        """Lift the object off the tip and carry it back to the layout's holding pose."""
        ctl = self.ctl
        pos = ctl.tracker.pos_des[self.holder].copy()
        ctl.move_to(self.holder, pos + SUPPORT_STANDOFF_M * _UP, speed=ctl.params.approach_speed)
        ctl.move_to(self.holder, pos + (SUPPORT_STANDOFF_M + OVER_M) * _UP)
        ctl.move_to(self.holder, *self.hold_pose(False))
        ctl.wait(0.2)

    def translate(self, t_in_tcp: FloatArray) -> PrimitiveResult:
        """Slide the holder's contacts by ``t`` (grasp-plane part, TCP frame, m).

        One or two pushes against the support (:meth:`translation_legs`).
        """
        t = np.array([0.0, t_in_tcp[1], t_in_tcp[2]])
        if float(np.linalg.norm(t)) < 1e-4:
            return PrimitiveResult(True)
        opening = self.ctl.tracker.grippers[self.holder].width(self.ctl.data)
        legs = self.translation_legs(t, opening)
        if legs is None:
            failure = "unreachable" if self.translation_flip(t) is None else "no_push_point"
            return PrimitiveResult(False, failure)
        before = self.grasp_pose(self.holder)
        ok, failure = True, ""
        for leg in legs:
            plan = self.translation_plan(leg, self.grasp_pose(self.holder))
            if plan is None:
                ok, failure = False, "no_push_point"
                break
            ref = (
                self.ctl.principal_contact_in_object(self.holder),
                self.ctl.object_in_gripper(self.holder)[1],
            )
            self._carry_in(plan)
            res = support_translation(self.ctl, self.holder, leg, self.support.tip, reference=ref)
            self._carry_out()
            ok = res.success
            if not ok:
                break
        motion = grasp_motion(before, self.grasp_pose(self.holder))
        return PrimitiveResult(ok, failure, motion, method="push")

    def rotate(self, gamma: float) -> PrimitiveResult:
        """Turn the finger by ``gamma`` rad on the object (the object turns by ``-gamma``)."""
        if abs(gamma) < 1e-3:
            return PrimitiveResult(True)
        pose = self.grasp_pose(self.holder)
        lever = self.support_lever(-gamma, pose)
        plan = None if lever is None else self.rotation_plan(-gamma, lever, pose)
        if plan is None:
            return PrimitiveResult(False, "no_push_point")
        r0 = self.ctl.object_in_gripper(self.holder)[1]
        self._carry_in(plan)
        res = support_rotation(self.ctl, self.holder, -gamma, self.support.tip, reference=r0)
        self._carry_out()
        motion = grasp_motion(pose, self.grasp_pose(self.holder))
        return PrimitiveResult(res.success, "", motion, method="arc")


class SupportQueries(FeasibilityQueries):
    """The feasibility queries with the support: no regrasp is ever executable."""

    def regrasp_feasible(self, regrasp: npt.ArrayLike) -> bool:
        """``False``: no regrasp without a second gripper."""
        return False

    def takeable_candidates(self, slack: float = 0.05) -> npt.NDArray[np.bool_]:
        """(C,) all ``False``: no second gripper takes the object."""
        return np.zeros(len(self.env.candidates.poses_in_object), dtype=bool)
