"""Feasibility queries of YumiInHand-v0: whether a primitive is executable, without simulating."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.push_geometry import MAX_GRASP_OPENING_M
from dmg_gym.envs.inhand.regrasp import MIN_TCP_GAP_M, TAKER_MAX_COS, approach_width
from dmg_gym.envs.inhand.second_motion import REGRASP_DIM, S2Motion, split_regrasp
from planners.errors import DmgError
from planners.planning.grasp import Grasp
from planners.planning.grasp_map import InfeasibleGrasp, MappedGrasp, map_grasp

if TYPE_CHECKING:
    from dmg_gym.envs.inhand.env import YumiInHandEnv

FloatArray = npt.NDArray[np.float64]
#: The executor's regrasp arguments of a regrasp action: ``T_O_G`` of the second and of the
#: first gripper's grasp (4, 4), the ``S2`` motion, the (second, first) approach openings m.
RegraspArgs = tuple[FloatArray, FloatArray, S2Motion, tuple[float, float]]

#: Grasps whose DMG mapping and approach opening one env keeps (about 1 kB each).
APPROACH_CACHE_SIZE = 4096


class FeasibilityQueries:
    """Whether a primitive is executable from the env's state, without simulating.

    The implementation of ``YumiInHand-v0``'s ``translation_feasible``,
    ``rotation_feasible``, ``regrasp_feasible``, ``grasp_approachable``,
    ``takeable_candidates`` and ``grasp_assumed``, which the env delegates here.

    Args:
        env: The env asked about (its state, object, candidates and executor).
    """

    def __init__(self, env: YumiInHandEnv) -> None:
        self.env = env
        #: One ``MjData`` backup per nesting level of :meth:`grasp_assumed`.
        self._assumed_backups: list[mujoco.MjData] = []
        self._assumed_depth = 0
        #: :meth:`_grasp_approach` by the grasp's bytes: a pure function of the object's
        #: shape, asked for the same candidate grasps again and again by the expert.
        self._approaches: dict[bytes, tuple[FloatArray, float, float | None] | None] = {}

    @contextmanager
    def grasp_assumed(self, grasp: npt.ArrayLike, flipped: bool | None = None) -> Iterator[bool]:
        """Ask the feasibility queries as if the holding gripper held the object at ``grasp``.

        Inside the ``with`` block the object is placed (kinematics only, ``mj_forward``) so
        that the holding TCP grasps it at the (6,) grasp: principal contact (m) and finger
        direction, object frame, as the grasps of a regrasp action. The arms stay where
        they are, so this is the state a slide or a turn predicts (the object moves in the
        grasp, the holder does not). On exit every ``MjData`` field is restored exactly
        (``mj_copyData``), so the simulation goes on as if nothing had been asked. Only
        queries belong in the block, never ``step``. Blocks nest (each level keeps its own
        backup): a query asked inside one may assume another grasp in turn.
        ``flipped``: the holder's wrist flip state to assume as well (its joints set by IK,
        :meth:`~dmg_gym.envs.inhand.primitives.PrimitiveExecutor.assume_flip`; default: as
        it is), e.g. the state a turn leaves it in (``executor.flip_after``).

        Yields:
            Whether the grasp maps to the DMG and the flip state was reached (``False``:
            the state is as it was).
        """
        v = np.asarray(grasp, dtype=np.float64).reshape(-1)
        try:
            if v.shape != (6,) or not np.isfinite(v).all():
                raise ValueError(v)
            t_og = self._map6(v).grasp
        except (InfeasibleGrasp, DmgError, ValueError):
            yield False
            return
        pose = t_og.pose_in_object()
        env = self.env
        m, d = env.model, env.data
        if len(self._assumed_backups) <= self._assumed_depth:
            self._assumed_backups.append(mujoco.MjData(m))
        backup = self._assumed_backups[self._assumed_depth]
        mujoco.mj_copyData(backup, m, d)
        self._assumed_depth += 1
        flip_before = env.executor.flipped
        try:
            mujoco.mj_forward(m, d)  # the TCP of this qpos (a step leaves xpos one behind)
            if flipped is not None and not env.executor.assume_flip(bool(flipped)):
                mujoco.mj_copyData(d, m, backup)
                yield False
                return
            site = env.tcp_site[env.first]
            r_wo = d.site_xmat[site].reshape(3, 3) @ pose[:3, :3].T
            env.set_object_pose(d.site_xpos[site] - r_wo @ pose[:3, 3], r_wo)
            mujoco.mj_forward(m, d)
            yield True
        finally:
            self._assumed_depth -= 1
            env.executor.flipped = flip_before
            mujoco.mj_copyData(d, m, backup)

    def regrasp_args(self, regrasp: FloatArray) -> RegraspArgs | None:
        """Arguments of the executor's regrasp for a regrasp action (12 or 16 values).

        ``(T_O_G second (4, 4), T_O_G first (4, 4), S2Motion, (second, first) approach
        openings m)``, or ``None`` if a grasp does not map to the DMG, the length is wrong,
        or a gripper cannot come in to its grasp even narrowed
        (:func:`~dmg_gym.envs.inhand.regrasp.approach_width`).
        """
        try:
            second, first, t2, gamma2 = split_regrasp(regrasp)
        except ValueError:
            return None
        a2, a1 = self._grasp_approach(second), self._grasp_approach(first)
        if a2 is None or a1 is None:
            return None
        (p2, o2, w2), (p1, _, w1) = a2, a1
        if w2 is None or w1 is None:
            return None
        return p2.copy(), p1.copy(), S2Motion(t2, gamma2, o2), (w2, w1)

    def _grasp_approach(self, v: FloatArray) -> tuple[FloatArray, float, float | None] | None:
        """:meth:`_approach` of the DMG grasp of a (6,) grasp, or ``None`` if it maps to none.

        Cached per env (the object does not change); at most :data:`APPROACH_CACHE_SIZE`
        grasps are kept.
        """
        key = np.ascontiguousarray(v, dtype=np.float64).tobytes()
        if key not in self._approaches:
            try:
                entry = self._approach(self._map6(v).grasp)
            except (InfeasibleGrasp, DmgError, ValueError):
                entry = None
            if len(self._approaches) >= APPROACH_CACHE_SIZE:
                self._approaches.clear()
            self._approaches[key] = entry
        return self._approaches[key]

    def _map6(self, v: FloatArray) -> MappedGrasp:
        """DMG grasp of a (6,) grasp (principal contact m, finger direction), object frame.

        Its secondary contact is the outermost the gripper can open to
        (:data:`~dmg_gym.envs.common.push_geometry.MAX_GRASP_OPENING_M`): on a cup's rim, the
        wall's inner face (a rim candidate of ``wall_grasps``), not the far side of the cup.
        """
        return map_grasp(
            self.env.env_object.ctx,
            v[:3],
            direction_in_object=v[3:6],
            max_opening_m=MAX_GRASP_OPENING_M,
        )

    def _approach(self, g: Grasp) -> tuple[FloatArray, float, float | None]:
        """``T_O_G`` (4, 4), opening (m) and approach opening (m, or ``None``) of a grasp."""
        opening = float(np.linalg.norm(g.secondary_contact_in_object - g.contact_in_object))
        pose = g.pose_in_object()
        return pose, opening, approach_width(self.env.env_object, pose, opening)

    def grasp_approachable(self, grasp: npt.ArrayLike) -> bool:
        """Whether a gripper can come in to a (6,) grasp (principal contact m, direction).

        Object frame, as the two grasps of a regrasp action: the grasp must map to the DMG
        and the open (or narrowed) fingers must not touch the object on the way in
        (:func:`~dmg_gym.envs.inhand.regrasp.approach_width`). Non-finite or wrong-length
        input is not approachable (``False``).
        """
        v = np.asarray(grasp, dtype=np.float64).reshape(-1)
        if v.shape != (6,) or not np.isfinite(v).all():
            return False
        try:
            g = self._map6(v).grasp
        except (InfeasibleGrasp, DmgError, ValueError):
            return False
        return self._approach(g)[2] is not None

    def translation_feasible(self, t_in_tcp: npt.ArrayLike) -> bool:
        """Whether a translation action (holder TCP frame, m) is executable from here.

        Non-finite input is not executable (``False``).

        The pusher works from above and from its own side: ``t_z >= 0`` (contacts toward
        the palm or none), either sign of ``t_y`` (the holder's wrist flips half a turn if
        needed), and the grasp must stay on its faces and clear of the gripper base.
        """
        if not np.isfinite(np.asarray(t_in_tcp, dtype=np.float64)).all():
            return False
        o = self.env.observation_vector()
        return self.env.executor.translation_executable(
            t_in_tcp, float(o[11 if self.env.first == "left" else 12])
        )

    def rotation_feasible(self, rotation_rad: float) -> bool:
        """Whether a rotation action (``gamma``, rad) has an arc push point from here.

        Either sign is reachable (the holder's wrist flips half a turn when the top-face
        push of the current state turns the other way).
        """
        if not np.isfinite(rotation_rad):
            return False
        return self.env.executor.rotation_executable(float(rotation_rad))

    def regrasp_feasible(self, regrasp: npt.ArrayLike) -> bool:
        """Whether a regrasp action (16 values, or 12 without ``S2``) is executable from here.

        No simulation. The second gripper must reach its grasp from above or from its own
        side, without coming closer than 30 mm to the first gripper's TCP, both now and at
        the object pose that puts the first gripper's new grasp at the layout's holding
        pose; an ``S2`` motion must have feasible pushes with the roles swapped; and its
        arm's predicted joint path along the approach, the carry and the retreat must
        keep clear of the joint limits and on its lines
        (:mod:`dmg_gym.envs.inhand.handover_path`).
        Non-finite or wrong-length input is not executable (``False``).
        """
        a = np.asarray(regrasp, dtype=np.float64).reshape(-1)
        if a.shape not in ((12,), (REGRASP_DIM,)) or not np.isfinite(a).all():
            return False
        args = self.regrasp_args(a)
        return args is not None and self.env.executor.regrasp_plan(*args) is not None

    def takeable_candidates(self, slack: float = 0.05) -> npt.NDArray[np.bool_]:
        """(C,) grasp candidates the second gripper might take from here, vectorized.

        The first tests of :meth:`regrasp_feasible`'s take at the object's current pose
        (inside ``grasp_assumed``, the assumed one): the approach axis from above or the
        taker's own side (cosines with the vertical and with the holder's approach at
        most :data:`~dmg_gym.envs.inhand.regrasp.TAKER_MAX_COS`) and the TCP at least
        :data:`~dmg_gym.envs.inhand.regrasp.MIN_TCP_GAP_M` from the holder's, each with
        ``slack`` (cosine, and m / 2), since a regrasp action's grasp is mapped onto the
        DMG again. A candidate outside is never accepted; one inside may still be refused.
        """
        ex = self.env.executor
        o_pos, o_mat = ex.ctl.object_pose()
        poses = self.env.candidates.poses_in_object
        z = poses[:, :3, 2] @ o_mat.T  # (C, 3) approach axes, world
        pos = o_pos + poses[:, :3, 3] @ o_mat.T
        hold_pos, hold_mat = ex.hold_pose()
        gap = np.linalg.norm(pos - hold_pos, axis=1)
        return np.asarray(
            (z[:, 2] <= TAKER_MAX_COS + slack)
            & (z @ hold_mat[:, 2] <= TAKER_MAX_COS + slack)
            & (gap >= MIN_TCP_GAP_M - 0.5 * slack),
            dtype=bool,
        )
