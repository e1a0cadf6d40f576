"""A DMG plan as YumiInHand-v0 steps: one primitive each, with the grasp expected after it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from planners.dmg.angles import angle_to_bin
from planners.planning.context import PlannerContext
from planners.planning.goal_grasp import direction_at
from planners.planning.grasp import rotation_from_columns
from planners.planning.grasp_map import MappedGrasp, map_grasp
from planners.planning.plan_types import GraspConfig, InHandSequence, Plan
from planners.planning.primitives import Rotation, Translation

FloatArray = npt.NDArray[np.float64]

#: Action types of YumiInHand-v0.
TRANSLATE, ROTATE, REGRASP = 0, 1, 2
#: Longest translation and rotation of one step (the env clips at 0.05 m and 1 rad; its
#: primitives are measured accurate for 20 mm slides and ~30 deg turns).
MAX_TRANSLATION_M = 0.025
MAX_ROTATION_RAD = math.radians(35.0)
#: Shorter primitives are not issued: the env skips < 1e-4 m, and an arc push turns the
#: object by several degrees at least (approach and relaxed grip), so turns below 3 deg
#: would overshoot; they stay within the expert's angle tolerance instead.
MIN_TRANSLATION_M = 1e-3
MIN_ROTATION_RAD = math.radians(3.0)
#: Length of the env's regrasp action (two grasps, the ``S2`` slide and turn).
REGRASP_ACTION_DIM = 16


@dataclass(frozen=True, eq=False)
class Step:
    """One env action of a plan and the first gripper's grasp expected after it.

    Attributes:
        kind: :data:`TRANSLATE`, :data:`ROTATE` or :data:`REGRASP`.
        translation_in_object: (3,) fingertip displacement, object frame, m (translations).
        rotation_rad: Finger rotation in the DMG component frame, rad (rotations).
        regrasp: (16,) second grasp (contact m, direction) then first regrasp (contact,
            direction), object frame, then the ``S2`` slide (3, m, second TCP frame) and
            turn (rad) (regrasps; 12 values mean no ``S2``).
        expected_contact: (3,) principal contact after the step, object frame, m.
        expected_direction: (3,) unit finger direction after the step, object frame.
    """

    kind: int
    expected_contact: FloatArray
    expected_direction: FloatArray
    translation_in_object: FloatArray = field(default_factory=lambda: np.zeros(3))
    rotation_rad: float = 0.0
    regrasp: FloatArray = field(default_factory=lambda: np.zeros(12))

    def action(self, observation: FloatArray) -> dict[str, FloatArray | int]:
        """The env action of this step given the current (17,) ``observation`` vector.

        The env's actions are the plan's primitives (see ``YumiInHandEnv``): a rotation is
        the plan's ``gamma`` as it is; a translation's object-frame vector is expressed in
        the holding TCP frame with the object rotation read from the observation (columns
        x, y of ``R_TCP_object`` at indices 3..8).
        """
        out = noop_action()
        out["type"] = self.kind
        if self.kind == TRANSLATE:
            r_to = rotation_from_columns(observation[3:6], observation[6:9])
            out["translation_m"] = r_to @ self.translation_in_object
        elif self.kind == ROTATE:
            out["rotation_rad"] = np.array([self.rotation_rad])
        else:
            regrasp = np.zeros(REGRASP_ACTION_DIM)
            regrasp[: self.regrasp.shape[0]] = self.regrasp
            out["regrasp"] = regrasp
        return out


def noop_action() -> dict[str, FloatArray | int]:
    """The expert's no-op: a zero translation (the env returns at once, no physics)."""
    return {
        "type": TRANSLATE,
        "translation_m": np.zeros(3),
        "rotation_rad": np.zeros(1),
        "regrasp": np.zeros(REGRASP_ACTION_DIM),
    }


def _sequence_steps(
    ctx: PlannerContext,
    seq: InHandSequence,
    contact: FloatArray,
    node: int,
    angle_rad: float,
) -> list[Step]:
    """Steps of an in-hand sequence from ``contact`` at ``angle_rad`` (``node``'s frame)."""
    out: list[Step] = []
    c = np.array(contact, dtype=np.float64)
    a = angle_rad
    for prim in seq.primitives:
        if isinstance(prim, Rotation):
            if abs(prim.angle_rad) < MIN_ROTATION_RAD:
                a += prim.angle_rad
                continue
            n = max(1, math.ceil(abs(prim.angle_rad) / MAX_ROTATION_RAD))
            for _ in range(n):
                a += prim.angle_rad / n
                d = direction_at(ctx, node, a, c)
                out.append(Step(ROTATE, c.copy(), d, rotation_rad=prim.angle_rad / n))
        elif isinstance(prim, Translation):
            v = prim.vector_in_object
            if float(np.linalg.norm(v)) < MIN_TRANSLATION_M:
                c = c + v
                continue
            n = max(1, math.ceil(float(np.linalg.norm(v)) / MAX_TRANSLATION_M))
            for _ in range(n):
                c = c + v / n
                d = direction_at(ctx, node, a, c)
                out.append(Step(TRANSLATE, c.copy(), d, translation_in_object=v / n))
    return out


def _regrasp_vector(ctx: PlannerContext, plan: Plan) -> FloatArray:
    """(16,) regrasp action of a regrasp plan: its two grasps and its ``S2`` motion.

    ``S2`` (the second gripper's in-hand motion of the VI-D fallback) is sent as one slide
    (the sum of its translations, in the second gripper's TCP frame at ``grasp_second``)
    then one turn (the sum of its rotations); exact for a pure slide or turn, and the
    first gripper's new grasp is in the object frame, so it does not depend on it.
    """
    second, first = plan.grasps["grasp_second"], plan.grasps["grasp_first"]
    out = np.zeros(REGRASP_ACTION_DIM)
    out[:12] = np.concatenate(
        [second.contact_m, second.finger_direction, first.contact_m, first.finger_direction]
    )
    seq = plan.sequences["S2"]
    slide = sum(
        (p.vector_in_object for p in seq.primitives if isinstance(p, Translation)), np.zeros(3)
    )
    turn = sum(p.angle_rad for p in seq.primitives if isinstance(p, Rotation))
    if float(np.linalg.norm(slide)) > 0.0:
        out[12:15] = _tcp_rotation(ctx, second).T @ slide
    out[15] = float(turn)
    return out


def _tcp_rotation(ctx: PlannerContext, grasp: GraspConfig) -> FloatArray:
    """(3, 3) ``R_O_G`` of a plan grasp (TCP axes in the object frame)."""
    mapped = map_grasp(
        ctx, np.asarray(grasp.contact_m), direction_in_object=np.asarray(grasp.finger_direction)
    )
    return np.asarray(mapped.grasp.pose_in_object()[:3, :3])


def plan_steps(
    ctx: PlannerContext, plan: Plan, start_contact: FloatArray, start_node: int, start_angle: float
) -> list[Step]:
    """The env steps of a plan (empty for an infeasible plan).

    Args:
        ctx: Planner context of the graph the plan was made on.
        plan: An ``in-hand`` or ``regrasp`` plan.
        start_contact: (3,) principal contact of the plan's start, object frame, m.
        start_node: Principal node of the start (its component frame holds the angle).
        start_angle: Start finger angle, rad.

    Returns:
        In-hand: one step per (split) primitive. Regrasp: ``S0``, one regrasp step
        (second gripper at ``grasp_second``, its ``S2`` motion, first gripper at
        ``grasp_first``), ``S1``.
    """
    if plan.kind == "in-hand":
        return _sequence_steps(ctx, plan.in_hand, start_contact, start_node, start_angle)
    if plan.kind != "regrasp":
        return []
    steps = _sequence_steps(ctx, plan.sequences["S0"], start_contact, start_node, start_angle)
    g1 = plan.grasps["grasp_first"]
    steps.append(
        Step(
            REGRASP,
            np.array(g1.contact_m),
            np.array(g1.finger_direction),
            regrasp=_regrasp_vector(ctx, plan),
        )
    )
    a1 = math.radians(g1.angle_deg)
    steps += _sequence_steps(ctx, plan.sequences["S1"], np.array(g1.contact_m), g1.node, a1)
    return steps


def swept_free(ctx: PlannerContext, start: MappedGrasp, total_rad: float) -> bool:
    """Whether every angle bin a turn by ``total_rad`` from ``start`` sweeps is free.

    Free for both fingers at the start's DMG pair: a turn keeps the principal and the
    secondary contact where they are.
    """
    k = ctx.graph.params.n_angles
    n_sweep = max(2, math.ceil(abs(total_rad) / (2.0 * math.pi / k)) * 2 + 1)
    sweep = start.angle_rad + np.linspace(0.0, total_rad, n_sweep)
    return bool(ctx.table.joint[start.state.pair, angle_to_bin(sweep, k)].all())


def turn_steps(ctx: PlannerContext, start: MappedGrasp, total_rad: float) -> list[Step]:
    """A turn by ``total_rad`` at ``start`` as steps of at most :data:`MAX_ROTATION_RAD`.

    Each step's expected grasp keeps the contact and turns the finger direction on.
    """
    n = max(1, math.ceil(abs(total_rad) / MAX_ROTATION_RAD - 1e-9))
    c = np.asarray(start.grasp.contact_in_object, dtype=np.float64)
    node = start.state.node
    return [
        Step(
            ROTATE,
            c.copy(),
            direction_at(ctx, node, start.angle_rad + total_rad * (i + 1) / n, c),
            rotation_rad=total_rad / n,
        )
        for i in range(n)
    ]
