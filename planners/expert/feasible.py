"""Executable alternatives of an expert step: the env's feasibility checks, no simulation."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import replace
from typing import Any

import numpy as np

from planners.expert.env_protocol import InHandEnvLike
from planners.expert.goal_grasps import (
    goal_stand_ins,
    near_goal_grasps,
    nearest_node_grasps,
    same_grasp,
)
from planners.expert.steps import (
    MAX_ROTATION_RAD,
    MIN_ROTATION_RAD,
    MIN_TRANSLATION_M,
    REGRASP,
    ROTATE,
    TRANSLATE,
    Step,
    swept_free,
    turn_steps,
)
from planners.planning.context import PlannerContext
from planners.planning.goal_grasp import vector_grasp
from planners.planning.grasp import rotation_from_columns
from planners.planning.grasp_map import MappedGrasp
from planners.planning.gripper_model import REAR_CLEARANCE_M
from planners.planning.inhand_search import CostModel

#: Cost factor of "pull" translations (fingertip toward the gripper base): YumiInHand-v0
#: refuses them (no push from the holder's side), so the planner avoids them.
PULL_PENALTY = 20.0
#: The same where the env makes no pulls at all (no drags, or the fixed support): a route
#: with a pull is taken only where the DMG has no other.
NO_PULL_PENALTY = 1000.0


def expert_cost(makes_pulls: bool = True) -> CostModel:
    """The in-hand cost model of the expert.

    Pulls cost :data:`PULL_PENALTY` times more (:data:`NO_PULL_PENALTY` if the env cannot
    make them: ``makes_pulls`` False), and the search keeps the object clear of
    the holder's palm (:data:`~planners.planning.gripper_model.REAR_CLEARANCE_M`, the
    env's own limit on slides): the DMG models the fingers only, and a route through
    states deeper in the hand is one the env refuses.
    """
    penalty = PULL_PENALTY if makes_pulls else NO_PULL_PENALTY
    return CostModel(pull_penalty=penalty, rear_clearance_m=REAR_CLEARANCE_M)


def step_feasible(env: InHandEnvLike | None, step: Step, action: dict[str, Any]) -> bool:
    """Whether the env reports the step's action executable from its current state.

    Args:
        env: The unwrapped YumiInHand-v0 env (``translation_feasible`` etc.), or None
            (then every step counts as feasible).
        step: The expert step.
        action: Its env action (translation already in the holding TCP frame).
    """
    if env is None:
        return True
    if step.kind == TRANSLATE:
        return bool(env.translation_feasible(action["translation_m"]))
    if step.kind == ROTATE:
        return bool(env.rotation_feasible(float(np.asarray(action["rotation_rad"])[0])))
    return bool(env.regrasp_feasible(action["regrasp"]))


def alternatives(step: Step, observation: Any = None) -> Iterator[list[Step]]:
    """Other step lists reaching (nearly) the same grasp, tried when ``step`` is refused.

    Rotations: the other way round (``gamma - 2 pi sign gamma``, split into turns of at
    most :data:`MAX_ROTATION_RAD`) if that is not longer than half a turn. Translations:
    with the (17,) env ``observation``, the slide's components along the holding TCP's
    ``y`` and ``z`` axes as two slides (either order; pushes square to the faces of a
    grasp held square); then the first half, then the first quarter (a push point nearer
    the grasp centre, and shorter slides stay on their face).
    """
    if step.kind == ROTATE:
        total = step.rotation_rad - math.copysign(2.0 * math.pi, step.rotation_rad)
        if abs(total) <= math.pi:  # not the long way round a small refused turn
            n = max(1, math.ceil(abs(total) / MAX_ROTATION_RAD))
            yield [replace(step, rotation_rad=total / n) for _ in range(n)]
    elif step.kind == TRANSLATE:
        if observation is not None:
            r_to = rotation_from_columns(observation[3:6], observation[6:9])
            t = r_to @ step.translation_in_object
            legs = [r_to.T @ np.array([0.0, t[1], 0.0]), r_to.T @ np.array([0.0, 0.0, t[2]])]
            if min(float(np.linalg.norm(v)) for v in legs) >= MIN_TRANSLATION_M:
                start = step.expected_contact - step.translation_in_object
                for a, b in (legs, legs[::-1]):
                    yield [
                        replace(step, translation_in_object=a, expected_contact=start + a),
                        replace(step, translation_in_object=b),
                    ]
        for frac in (0.5, 0.25):
            v = step.translation_in_object * frac
            if float(np.linalg.norm(v)) >= MIN_TRANSLATION_M:
                c = step.expected_contact - step.translation_in_object + v
                yield [replace(step, translation_in_object=v, expected_contact=c)]


def turns_before_slide(ctx: PlannerContext, start: MappedGrasp, rest: list[Step]) -> list[Step]:
    """The plan's next turns made at the start grasp, before its slides, if the DMG allows.

    ``rest`` are the plan's steps after a refused translation; the rotations of the first
    run of rotations before any regrasp are summed and turned at the start state (its
    DMG pair: principal and secondary contact stay where they are), if every angle bin
    swept is free for both fingers there. The next plan then slides from the turned grasp.

    Returns:
        The turn split into steps of at most :data:`MAX_ROTATION_RAD`, or ``[]``.
    """
    total, seen = 0.0, False
    for s in rest:
        if s.kind == ROTATE:
            total, seen = total + s.rotation_rad, True
        elif seen or s.kind == REGRASP:
            break
    if abs(total) < MIN_ROTATION_RAD:
        return []
    if not swept_free(ctx, start, total):
        return []
    return turn_steps(ctx, start, total)


#: Second-gripper candidates tried for an executable regrasp (nearest to the object's
#: centre of mass first, ``REGRASP_TRIES`` of them spread evenly over that order).
REGRASP_TRIES = 120


def candidate_grasp6(env: InHandEnvLike, i: int) -> np.ndarray:
    """(6,) principal contact (m) and finger direction of the env's grasp candidate ``i``."""
    return np.asarray(env.candidates.grasps6()[i], dtype=np.float64)


def executable_regrasps(
    env: InHandEnvLike, firsts: list[np.ndarray], avoid: list[np.ndarray] | None = None
) -> Iterator[np.ndarray]:
    """(12,) regrasp actions the env accepts: a candidate second grasp, then a first grasp.

    The second gripper's grasp is one of the env's DMG grasp candidates (antipodal, free
    angle bin, clear of the gripper base, touching with the fingertips only), nearest to
    the object's centre of mass first
    (the object hangs still while it changes hands); for each
    first-gripper grasp of ``firsts`` ((6,) contact + direction, in order of preference)
    the candidates are tried until ``regrasp_feasible`` accepts one, first
    :data:`REGRASP_TRIES` of them spread over that order, then (if none is accepted with
    any first grasp) the env's handover-only grasps (``candidates.n_task`` onwards: the
    mug's rim), then all the others. Second grasps in ``avoid`` ((6,) each: ones that
    failed in this episode), and those the taker cannot come in to from here
    (``env.takeable_candidates``, a vectorized first test), are skipped.
    """
    avoid = avoid or []
    poses = env.candidates.poses_in_object
    n_task = int(getattr(env.candidates, "n_task", None) or len(poses))
    com = np.asarray(env.env_object.mesh.center_mass, dtype=np.float64)
    dist = np.linalg.norm(poses[:, :3, 3] - com, axis=1)
    order = np.argsort(dist[:n_task], kind="stable")
    tried = order[:: max(1, -(-len(order) // REGRASP_TRIES))].tolist()
    rest = [int(i) for i in order.tolist() if i not in set(tried)]
    walls = (n_task + np.argsort(dist[n_task:], kind="stable")).tolist()
    takeable = (
        env.takeable_candidates()
        if hasattr(env, "takeable_candidates")
        else np.ones(len(poses), dtype=bool)
    )
    for seconds in (tried, walls, rest):
        for first in firsts:
            for s in seconds:
                if not (env.candidates.fingertips_only[s] and takeable[s]):
                    continue  # finger sides would touch the object, or no way in
                second = candidate_grasp6(env, int(s))
                if any(np.allclose(second, b, atol=1e-6) for b in avoid):
                    continue
                a = np.concatenate([second, first])
                if env.regrasp_feasible(a):
                    yield a
                elif getattr(env, "exhausted", False):
                    return  # the decision's budget of checks is spent


def regrasp_firsts(
    env: InHandEnvLike,
    goal6: np.ndarray,
    plan_first: np.ndarray | None,
    avoid: list[np.ndarray],
    stand_ins: list[np.ndarray] | None = None,
    executable: Callable[[np.ndarray], bool] | None = None,
) -> list[np.ndarray]:
    """First-gripper grasps of an alternative regrasp, in order of preference.

    The goal grasp ``goal6``, its ``stand_ins`` (:func:`goal_stand_ins`), the plan's
    ``grasp_first`` (if any), then :func:`near_goal_grasps` (those ``executable``
    accepts, if given); but for the goal, grasps
    near one of ``avoid`` (:func:`same_grasp`: the current grasp, and those the episode's
    regrasps reached before, from where the next step was refused again) are left out,
    so that alternatives do not loop.
    """
    rest = list(stand_ins or [])
    rest += [] if plan_first is None else [plan_first]
    rest += near_goal_grasps(env, goal6, executable)
    return [goal6] + [f for f in rest if not any(same_grasp(f, v) for v in avoid)]


def regrasp_alternative(
    env: InHandEnvLike,
    ctx: PlannerContext,
    desired: np.ndarray,
    step: Step,
    avoid: list[np.ndarray],
    failed: list[np.ndarray],
    executable: Callable[[np.ndarray], bool] | None = None,
) -> Iterator[list[Step]]:
    """An executable regrasp for a refused step (one at most): to the goal, else the plan's.

    The first gripper's new grasp is the goal grasp of the (8,) ``desired`` goal vector
    (then no ``S1`` is needed; a grasp within the goal tolerances if no gripper can come in
    to the goal itself, :func:`goal_stand_ins`) or, for a refused regrasp, the plan's
    ``grasp_first``; the
    second gripper's grasp is an env grasp candidate (:func:`executable_regrasps`, second
    grasps in ``failed`` skipped). A refused in-hand primitive is thus replaced by a
    regrasp to the goal (the paper's fallback when the in-hand path cannot be executed);
    failing that, the first gripper's new grasp is one of the env's candidates nearest
    the goal on its DMG component, from where the next plan slides / turns in-hand to the
    goal (:func:`regrasp_firsts`, grasps near ``avoid`` left out).
    """
    g = vector_grasp(ctx, desired)
    goal6 = np.concatenate([g.contact_in_object, g.finger_direction_in_object])
    plan_first = step.regrasp[6:12].copy() if step.kind == REGRASP else None
    stand_ins = goal_stand_ins(env, ctx, goal6)
    firsts = regrasp_firsts(env, goal6, plan_first, avoid, stand_ins, executable)
    for a in executable_regrasps(env, firsts, failed):
        yield [Step(REGRASP, a[6:9].copy(), a[9:12].copy(), regrasp=a)]
        return
    if executable is None:
        return
    # no regrasp lands where the in-hand plan can start: the nearest grasps, one per node
    seen = firsts + avoid
    more = [f for f in nearest_node_grasps(env, goal6) if not any(same_grasp(f, v) for v in seen)]
    for a in executable_regrasps(env, more, failed):
        yield [Step(REGRASP, a[6:9].copy(), a[9:12].copy(), regrasp=a)]
        return
