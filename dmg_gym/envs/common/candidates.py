"""Grasp candidates of the env grippers: antipodal DMG pairs at free angle bins (T_O_G poses)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.object_cache import EnvObject
from dmg_gym.envs.common.push_geometry import MAX_GRASP_OPENING_M, fingers_clear
from dmg_gym.envs.common.pusher_volumes import holder_finger_points
from planners.errors import InvalidParameterError
from planners.planning.grasp_map import state_mapped
from planners.planning.inhand_search import GraspState

FloatArray = npt.NDArray[np.float64]

#: Least depth of a wall grasp's TCP below the wall's edge, along the approach, m. The
#: fingertip face then overlaps the wall by 15.5 mm (it reaches 5.5 mm past the contact);
#: with a smaller overlap a thin rim slips out of the taker's grip when the holder lets go
#: (see docs/tuning.md#min-wall-depth).
MIN_WALL_DEPTH_M = 0.01


@dataclass(frozen=True, eq=False)
class GraspCandidates:
    """Grasps a gripper can take: antipodal DMG pairs at free angle bins.

    Attributes:
        poses_in_object: (C, 4, 4) gripper poses ``T_O_G``.
        openings_m: (C,) distance between the two contacts.
        states: (C, 4) int64 DMG states (pair, node, secondary node, bin).
        fingertips_only: (C,) bool, the grasp touches the object with its fingertips only
            (:func:`closed_fingers_clear`). YumiInHand-v0 starts, aims and regrasps at
            these; the others stay in the list, so that seeds drawing none of them keep
            their states.
        n_task: The first ``n_task`` candidates are task grasps (starts, goals, the holding
            gripper's grasps); the rest only the second gripper's during a handover
            (:func:`with_handover_grasps`). ``None``: all of them.
    """

    poses_in_object: FloatArray
    openings_m: FloatArray
    states: npt.NDArray[np.int64]
    fingertips_only: npt.NDArray[np.bool_]
    n_task: int | None = None

    def __post_init__(self) -> None:
        c = len(self.openings_m)
        if self.n_task is None:
            object.__setattr__(self, "n_task", c)
        if not 0 <= int(self.n_task or 0) <= c:
            raise InvalidParameterError(f"n_task must be in 0..{c}, got {self.n_task}")
        shapes = (self.poses_in_object.shape, self.states.shape, self.fingertips_only.shape)
        if shapes != ((c, 4, 4), (c, 4), (c,)):
            raise InvalidParameterError(f"candidate arrays disagree in length: {shapes}, {c}")

    @property
    def handover_only(self) -> npt.NDArray[np.bool_]:
        """(C,) bool: candidates only the second gripper takes, during a handover."""
        return np.arange(len(self.openings_m)) >= int(self.n_task or 0)

    def tasks(self) -> GraspCandidates:
        """The task grasps alone (the first :attr:`n_task`; views, not copies)."""
        n = int(self.n_task or 0)
        return GraspCandidates(
            self.poses_in_object[:n], self.openings_m[:n], self.states[:n], self.fingertips_only[:n]
        )

    def grasps6(self) -> FloatArray:
        """(C, 6) principal contact (m) and finger direction of every grasp, object frame.

        The form of a regrasp action's grasps: the principal contact lies half the
        opening along ``-x_G`` from the TCP, the fingers point along ``-z_G``.
        """
        p = self.poses_in_object
        contacts = p[:, :3, 3] - 0.5 * self.openings_m[:, None] * p[:, :3, 0]
        return np.concatenate([contacts, -p[:, :3, 2]], axis=1)


def grasp_candidates(
    obj: EnvObject,
    *,
    max_opening_m: float = MAX_GRASP_OPENING_M,
    min_opening_m: float = 0.01,
    rear_clearance_m: float = 0.018,
    bin_stride: int = 1,
    wall_pairs: bool = False,
) -> GraspCandidates:
    """Antipodal grasps whose object stays clear of the gripper base.

    A grasp is kept if its pair is antipodal (:func:`planners.planning.antipodal.antipodal_pairs`),
    its angle bin is free for both fingers, the opening is in range, and no hull vertex lies
    more than ``rear_clearance_m`` behind the TCP (``z_G >= -rear_clearance_m``).

    With ``wall_pairs``, pairs whose secondary contact is not the ray's last exit (a wall
    held across its thickness, one finger inside a cavity: a cup's rim, one post of two)
    are kept too where their normals are antipodal (eq. 10 with the default tolerance),
    the open gripper can come in to the grasp without touching the object
    (:func:`fingers_clear`, which replaces the outward-ray test of eq. 10's pairs) and the
    fingertips hold the wall at least :data:`MIN_WALL_DEPTH_M` below its edge
    (:func:`wall_depth`).

    Args:
        obj: The env object.
        max_opening_m: Widest opening (the gripper opens 0.05 m).
        min_opening_m: Narrowest opening.
        rear_clearance_m: Allowed object depth behind the TCP, below
            :data:`~dmg_gym.envs.common.push_geometry.BASE_FACE_BEHIND_TCP_M`.
        bin_stride: Keep every ``bin_stride``-th angle bin (fewer, more distinct grasps).
        wall_pairs: Also keep reachable pairs whose secondary is not the last ray exit.

    Returns:
        The candidates, in DMG order (deterministic).
    """
    wall = _wall_pairs(obj) if wall_pairs else np.zeros_like(obj.antipodal)
    pairs = np.flatnonzero(obj.antipodal | wall)
    return _pair_candidates(
        obj, pairs, wall, (min_opening_m, max_opening_m), rear_clearance_m, bin_stride
    )


def wall_grasp_candidates(
    obj: EnvObject,
    *,
    max_opening_m: float = MAX_GRASP_OPENING_M,
    min_opening_m: float = 0.003,
    rear_clearance_m: float = 0.018,
) -> GraspCandidates:
    """The grasps across a wall alone (one finger in a cavity: a cup's rim), in DMG order.

    The pairs :func:`grasp_candidates` adds with ``wall_pairs`` that are not antipodal
    pairs of its own (the same tests; empty on a convex object).
    """
    wall = _wall_pairs(obj) & ~obj.antipodal
    pairs = np.flatnonzero(wall)
    return _pair_candidates(obj, pairs, wall, (min_opening_m, max_opening_m), rear_clearance_m, 1)


def with_handover_grasps(task: GraspCandidates, extra: GraspCandidates) -> GraspCandidates:
    """``task``'s grasps, then ``extra``'s for the second gripper of a handover only.

    Starts, goals and the holding gripper's landings stay on ``task``'s grasps (same
    indices, so seeds draw the same tasks); a handover's second gripper may also take one
    of ``extra``'s (the mug's rim: the handle alone offers no take 30 mm from the holder).
    """
    n = len(task.openings_m)
    return GraspCandidates(
        np.concatenate([task.poses_in_object, extra.poses_in_object]),
        np.concatenate([task.openings_m, extra.openings_m]),
        np.concatenate([task.states, extra.states]),
        np.concatenate([task.fingertips_only, extra.fingertips_only]),
        n_task=n,
    )


def _pair_candidates(
    obj: EnvObject,
    pairs: npt.NDArray[np.int64],
    wall: npt.NDArray[np.bool_],
    openings_m: tuple[float, float],
    rear_clearance_m: float,
    bin_stride: int,
) -> GraspCandidates:
    """Candidates of the given DMG pairs (``wall`` pairs must let the open gripper in)."""
    t = obj.ctx.table
    poses, openings, states = [], [], []
    for pair in pairs.tolist():
        opening = float(t.opening_m[pair])
        if not openings_m[0] <= opening <= openings_m[1]:
            continue
        for b in np.flatnonzero(t.joint[pair]).tolist():
            if b % bin_stride:
                continue
            st = GraspState(int(pair), int(t.principal[pair]), int(t.secondary[pair]), int(b))
            pose = state_mapped(obj.ctx, st).grasp.pose_in_object()
            v_g = (obj.hull_vertices - pose[:3, 3]) @ pose[:3, :3]
            if v_g[:, 2].min() < -rear_clearance_m:
                continue
            if wall[pair] and not (
                fingers_clear(obj, pose) and wall_depth(obj, pose) >= MIN_WALL_DEPTH_M
            ):
                continue
            poses.append(pose)
            openings.append(opening)
            states.append((st.pair, st.node, st.secondary_node, st.bin))
    poses_in_object = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    openings_arr = np.asarray(openings, dtype=np.float64)
    return GraspCandidates(
        poses_in_object,
        openings_arr,
        np.asarray(states, dtype=np.int64).reshape(-1, 4),
        closed_fingers_clear(obj, poses_in_object, openings_arr),
    )


def wall_depth(obj: EnvObject, pose_in_object: FloatArray) -> float:
    """How far a wall grasp's TCP lies inside the wall from its edge, back along ``-z_G``, m.

    The TCP of a wall grasp lies in the wall (between its two faces); the ray from it
    toward the gripper base leaves the wall at its edge (a cup's rim). ``inf`` if it
    never leaves.
    """
    hits = obj.ctx.rays.cast(pose_in_object[None, :3, 3], -pose_in_object[None, :3, 2])
    exits = np.flatnonzero(hits.exits)
    return float(hits.distance[exits[0]]) if exits.size else float("inf")


def closed_fingers_clear(
    obj: EnvObject, poses_in_object: FloatArray, openings_m: FloatArray
) -> npt.NDArray[np.bool_]:
    """(C,) whether each grasp touches the object with its fingertips only.

    The finger boxes behind the tips (:func:`~dmg_gym.envs.common.pusher_volumes.
    holder_finger_points`, 0.5 mm inside their faces) must lie outside the object at the
    grasp's opening: where they do not (the mug's handle widening towards the cup, a step
    of the stairs beside a finger), the fingers press the object with their sides, and it
    turns on them when the grip tightens (see docs/tuning.md#fingertips-only).

    Args:
        obj: The env object.
        poses_in_object: (C, 4, 4) gripper poses ``T_O_G``.
        openings_m: (C,) grasp openings, m.
    """
    if len(openings_m) == 0:
        return np.zeros(0, dtype=bool)
    pts = np.stack([holder_finger_points(float(w)) for w in openings_m])  # (C, P, 3)
    world = np.einsum("cij,cpj->cpi", poses_in_object[:, :3, :3], pts)
    world += poses_in_object[:, None, :3, 3]
    inside = obj.mesh.contains(world.reshape(-1, 3)).reshape(len(openings_m), -1)
    return np.asarray(~inside.any(axis=1), dtype=bool)


def _wall_pairs(obj: EnvObject, delta_c: float = 0.4) -> npt.NDArray[np.bool_]:
    """(P,) bool: pairs with antipodal normals whose secondary is not the last ray exit."""
    g, t = obj.ctx.graph, obj.ctx.table
    n1 = g.node_normals_in_object[t.principal]
    n2 = g.node_normals_in_object[t.secondary]
    cross = np.linalg.norm(np.cross(n1, n2), axis=1)
    dot = np.einsum("ij,ij->i", n1, n2)
    return np.asarray(~t.outermost & (cross < delta_c) & (dot < 0), dtype=bool)
