"""The planning entry point: in-hand when possible, else a dual-arm regrasp (Algorithm 7)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Union

import numpy as np
import numpy.typing as npt
import trimesh

from planners.dmg.graph import DexterousManipulationGraph
from planners.errors import InvalidParameterError, PlanningError
from planners.planning.angle_sequence import STRATEGIES
from planners.planning.antipodal import RegraspParams
from planners.planning.context import PlannerContext
from planners.planning.grasp import Grasp
from planners.planning.grasp_map import (
    InfeasibleGrasp,
    MappedGrasp,
    map_grasp,
    map_pose,
    node_state,
)
from planners.planning.gripper_model import GripperGeometry
from planners.planning.inhand_path import mapped_waypoint, plan_in_hand
from planners.planning.inhand_search import CostModel
from planners.planning.plan_types import GraspConfig, Plan
from planners.planning.regrasp import plan_regrasp


@dataclass(frozen=True)
class PointAngle:
    """A query grasp as a principal contact (object frame, metres) and a finger angle.

    The angle (radians) is in the frame of the contact node's component.
    """

    contact_in_object: tuple[float, float, float]
    angle_rad: float


@dataclass(frozen=True)
class NodeAngle:
    """A query grasp as a DMG node and a finger angle (radians, node's component frame)."""

    node: int
    angle_rad: float


#: What ``plan`` accepts as a start or goal: also a 4x4 gripper pose ``T_object_gripper``.
GraspQuery = Union[Grasp, PointAngle, NodeAngle, npt.NDArray[np.float64]]  # noqa: UP007


def resolve(ctx: PlannerContext, q: GraspQuery) -> MappedGrasp:
    """Map a query grasp onto the DMG (raises PlanningError or InfeasibleGrasp)."""
    if isinstance(q, MappedGrasp):
        return q
    if isinstance(q, Grasp):
        return map_grasp(
            ctx,
            q.contact_in_object,
            direction_in_object=q.finger_direction_in_object,
            secondary_contact_in_object=q.secondary_contact_in_object,
        )
    if isinstance(q, PointAngle):
        return map_grasp(ctx, q.contact_in_object, angle_rad=q.angle_rad)
    if isinstance(q, NodeAngle):
        return node_state(ctx, q.node, q.angle_rad)
    try:
        arr = np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.empty(0)
    if arr.shape == (4, 4) and np.isfinite(arr).all():
        return map_pose(ctx, arr)
    raise PlanningError(
        f"cannot read a grasp from {q!r}: give a Grasp, PointAngle, NodeAngle or 4x4 pose"
    )


def grasp_config(ctx: PlannerContext, m: MappedGrasp) -> GraspConfig:
    """The JSON-able config of a mapped grasp."""
    return mapped_waypoint(ctx, m)


def plan(
    graph: DexterousManipulationGraph,
    mesh: trimesh.Trimesh | None,
    start: GraspQuery,
    goal: GraspQuery,
    angles: str = "fewest-rotations",
    *,
    cost: CostModel | None = None,
    regrasp: RegraspParams | None = None,
    gripper: GripperGeometry | None = None,
    context: PlannerContext | None = None,
) -> Plan:
    """Plan from a start grasp to a goal grasp of the first gripper.

    Args:
        graph: The DMG.
        mesh: The object mesh (metres); may be None when ``context`` is given.
        start: Start grasp (see :data:`GraspQuery`).
        goal: Goal grasp.
        angles: Angle strategy, ``"fewest-rotations"`` or ``"closest-to-goal"``.
        cost: In-hand search cost model.
        regrasp: Regrasp parameters (opening, ``delta_c``, ``zeta``, sides).
        gripper: Gripper volumes for the gripper/gripper collision test.
        context: A :class:`PlannerContext` to reuse (caches rays, tables, search index).

    Returns:
        An ``in-hand`` plan when both fingers can slide/rotate to the goal (same DMG
        components), else a ``regrasp`` plan, else ``infeasible`` with the reason.

    Raises:
        PlanningError: Malformed query (point off the object, angle out of range).
        InvalidParameterError: Unknown angle strategy, or no mesh and no context.
    """
    t0 = time.perf_counter()
    if angles not in STRATEGIES:
        raise InvalidParameterError(
            f"--angles must be one of {', '.join(STRATEGIES)}, got {angles!r}"
        )
    if context is None:
        if mesh is None:
            raise InvalidParameterError(
                "plan() needs the object mesh (for rays) or a PlannerContext"
            )
        context = PlannerContext(graph, mesh)
    ctx = context

    def done(**kw: object) -> Plan:
        return Plan(planning_time_s=time.perf_counter() - t0, angle_strategy=angles, **kw)  # type: ignore[arg-type]

    try:
        s = resolve(ctx, start)
    except InfeasibleGrasp as exc:
        return done(kind="infeasible", reason=f"start grasp: {exc}")
    try:
        g = resolve(ctx, goal)
    except InfeasibleGrasp as exc:
        return done(kind="infeasible", reason=f"goal grasp: {exc}")
    seq, why = plan_in_hand(ctx, s, g, angles, cost)
    if seq is not None:
        return done(kind="in-hand", in_hand=seq)
    sol = plan_regrasp(ctx, s, g, angles, cost, regrasp, gripper)
    if isinstance(sol, str):
        return done(kind="infeasible", reason=f"in-hand: {why}; regrasp: {sol}")
    return done(
        kind="regrasp",
        reason=f"in-hand: {why}",
        sequences={"S0": sol.s0, "S2": sol.s2, "S1": sol.s1},
        grasps={
            "release_first": grasp_config(ctx, sol.release_first),
            "grasp_second": grasp_config(ctx, sol.grasp_second),
            "release_second": grasp_config(ctx, sol.release_second),
            "grasp_first": grasp_config(ctx, sol.grasp_first),
        },
    )
