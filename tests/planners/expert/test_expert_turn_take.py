"""A turn in hand that makes a handover possible (planners.expert.turn_take)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest

import planners.expert.turn_take as turn_take
from planners.expert.steps import ROTATE, swept_free
from planners.planning.context import PlannerContext
from planners.planning.goal_grasp import direction_at
from planners.planning.grasp_map import node_state


class FakeEnv:
    """Feasibility queries of an env: every turn accepted, grasps assumed are recorded."""

    def __init__(self, rotation_ok: bool = True) -> None:
        self.rotation_ok = rotation_ok
        self.assumed: np.ndarray | None = None
        self.turns: list[float] = []

    def rotation_feasible(self, gamma: float) -> bool:
        self.turns.append(gamma)
        return self.rotation_ok

    @contextmanager
    def grasp_assumed(self, grasp6: np.ndarray) -> Iterator[bool]:
        self.assumed = np.array(grasp6)
        yield True
        self.assumed = None


@pytest.fixture(scope="module")
def box(builtin_context: Any) -> PlannerContext:
    return builtin_context("box")


def _wide_start(ctx: PlannerContext) -> Any:
    """A box state whose node has every angle free (a face far from the others)."""
    g = ctx.graph
    node = next(n for n in range(g.n_nodes) if g.node_angles[n].all())
    return node_state(ctx, node, 0.1)


def test_the_least_turn_after_which_a_handover_is_executable_is_sent(
    box: PlannerContext, monkeypatch: pytest.MonkeyPatch
) -> None:
    start = _wide_start(box)
    c, node = start.grasp.contact_in_object, start.state.node
    target = direction_at(box, node, start.angle_rad - math.radians(60.0), c)
    env = FakeEnv()

    def regrasps(env_: Any, firsts: Any, failed: Any) -> Iterator[np.ndarray]:
        assert env_.assumed is not None  # asked as if the object were held turned
        if np.allclose(env_.assumed[3:6], target, atol=1e-9):
            yield np.zeros(12)

    monkeypatch.setattr(turn_take, "executable_regrasps", regrasps)
    monkeypatch.setattr(turn_take, "goal_stand_ins", lambda *args: [])
    desired = np.concatenate([c, c - 0.03 * start.grasp.finger_direction_in_object, [0.0, 1.0]])
    steps = turn_take.turn_for_handover(env, box, start, desired, [])
    # +-30 and +60 deg found no handover; -60 deg did, sent as two turns of 30 deg
    assert [s.kind for s in steps] == [ROTATE, ROTATE]
    assert all(s.rotation_rad == pytest.approx(-math.radians(30.0)) for s in steps)
    np.testing.assert_allclose(steps[-1].expected_direction, target, atol=1e-9)
    np.testing.assert_allclose(steps[0].expected_contact, c)
    assert env.turns[:4] == pytest.approx([math.radians(a) for a in (30, -30, 30, -30)])
    assert env.assumed is None  # every assumption undone


def test_no_turn_when_the_env_refuses_every_turn_or_none_helps(
    box: PlannerContext, monkeypatch: pytest.MonkeyPatch
) -> None:
    start = _wide_start(box)
    c = start.grasp.contact_in_object
    desired = np.concatenate([c, c - 0.03 * start.grasp.finger_direction_in_object, [0.0, 1.0]])
    monkeypatch.setattr(turn_take, "goal_stand_ins", lambda *args: [])
    monkeypatch.setattr(turn_take, "executable_regrasps", lambda *a: iter([np.zeros(12)]))
    assert turn_take.turn_for_handover(FakeEnv(rotation_ok=False), box, start, desired, []) == []
    monkeypatch.setattr(turn_take, "executable_regrasps", lambda *a: iter(()))
    env = FakeEnv()
    assert turn_take.turn_for_handover(env, box, start, desired, []) == []
    assert len(env.turns) == 2 * len(turn_take.TAKE_TURNS_RAD)  # each turn, each way
    assert turn_take.turn_for_handover(object(), box, start, desired, []) == []  # no queries


def test_a_turn_sweeping_a_blocked_angle_is_not_tried(builtin_context: Any) -> None:
    """Stairs: a pair whose fingers collide at some angles (next to a step)."""
    from planners.planning.grasp_map import MappedGrasp, state_grasp
    from planners.planning.inhand_search import GraspState

    ctx = builtin_context("stairs")
    t, k = ctx.table, ctx.graph.params.n_angles
    free = t.joint.sum(axis=1)
    pair = int(np.flatnonzero((free > k // 4) & (free < k))[0])
    row = t.joint[pair]
    # the free bin with the longest free run after it, and that run's length
    runs = [
        next((j for j in range(k) if not row[(b + j) % k]), k) if row[b] else 0 for b in range(k)
    ]
    b0 = int(np.argmax(runs))
    run = runs[b0]
    assert 2 <= run < k
    st = GraspState(pair, int(t.principal[pair]), int(t.secondary[pair]), b0)
    res = ctx.graph.params.angle_res_rad
    start = MappedGrasp(state_grasp(ctx, st), st, b0 * res)
    assert swept_free(ctx, start, (run - 1) * res)
    assert not swept_free(ctx, start, (run + 0.5) * res)
