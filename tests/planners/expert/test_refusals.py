"""Refused in-hand steps: the next plans keep out of them (hand-made box DMG, known routes)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.expert.alternatives import reroutes
from planners.expert.refusals import (
    REFUSAL_RADIUS_M,
    SLIDE_CONE_RAD,
    avoiding,
    refusal,
    same_refusal,
)
from planners.expert.state import EpisodeState
from planners.expert.steps import ROTATE, TRANSLATE, Step, plan_steps
from planners.planning.context import PlannerContext
from planners.planning.grasp_map import map_grasp
from planners.planning.inhand_path import plan_in_hand
from planners.planning.inhand_search import CostModel
from planners.planning.plan_types import Plan
from planners.planning.primitives import Rotation, Translation, total_translation


def top(x_mm: float, y_mm: float) -> np.ndarray:
    """A point of the hand-made box's top face (60 x 40 x 30 mm, top at z = 30 mm)."""
    return np.array([x_mm, y_mm, 30.0]) * 1e-3


@pytest.fixture(scope="module")
def box_ctx(handmade_box) -> PlannerContext:
    return PlannerContext(*handmade_box)


def first_steps(ctx, start, goal, cost=None) -> list[Step]:
    seq, why = plan_in_hand(ctx, start, goal, cost=cost)
    assert seq is not None, why
    assert np.allclose(
        total_translation(seq.primitives),
        goal.grasp.contact_in_object - start.grasp.contact_in_object,
        atol=1e-9,
    )
    plan = Plan(kind="in-hand", in_hand=seq)
    return plan_steps(ctx, plan, start.grasp.contact_in_object, start.state.node, start.angle_rad)


def turns_near_start(ctx, start, seq) -> list[float]:
    """Signed turns (rad) the sequence makes within the refusal radius of the start."""
    c, out = start.grasp.contact_in_object.copy(), []
    for p in seq.primitives:
        if isinstance(p, Translation):
            c = c + p.vector_in_object
        elif (
            isinstance(p, Rotation)
            and abs(p.angle_rad) > 1e-9
            and np.linalg.norm(c - start.grasp.contact_in_object) <= REFUSAL_RADIUS_M
        ):
            out.append(p.angle_rad)
    return out


def test_a_refused_turn_is_not_planned_again_at_that_contact(box_ctx) -> None:
    start = map_grasp(box_ctx, top(30, 20), angle_rad=math.radians(90))
    goal = map_grasp(box_ctx, top(30, 20), angle_rad=math.radians(150))
    plain = first_steps(box_ctx, start, goal)
    assert plain[0].kind == ROTATE and plain[0].rotation_rad > 0  # the direct +60 deg
    refused = refusal(start, plain[0])
    assert refused is not None
    cost = avoiding(box_ctx, CostModel(), [refused])
    assert cost.blocked_states  # the bins the turn sweeps into, near the contact
    seq, why = plan_in_hand(box_ctx, start, goal, cost=cost)
    assert seq is not None, why
    # at the refused contact the fingers turn only the other way (or not at all)
    assert all(a < 0 for a in turns_near_start(box_ctx, start, seq))


def test_a_refused_slide_is_not_planned_again_from_that_grasp(box_ctx) -> None:
    start = map_grasp(box_ctx, top(5, 15), angle_rad=math.radians(90))
    goal = map_grasp(box_ctx, top(55, 15), angle_rad=math.radians(90))
    plain = first_steps(box_ctx, start, goal)
    assert plain[0].kind == TRANSLATE and plain[0].translation_in_object[0] > 0
    refused = refusal(start, plain[0])
    assert refused is not None
    rerouted = first_steps(box_ctx, start, goal, avoiding(box_ctx, CostModel(), [refused]))
    s0 = rerouted[0]
    if s0.kind == TRANSLATE:  # a slide from the start must head elsewhere
        t = s0.translation_in_object
        cos = float(t @ plain[0].translation_in_object) / (
            np.linalg.norm(t) * np.linalg.norm(plain[0].translation_in_object)
        )
        assert cos < math.cos(SLIDE_CONE_RAD) + 1e-9
    else:  # or the fingers turn first, out of the refused slide's angle bins
        assert s0.kind == ROTATE and abs(s0.rotation_rad) >= 2 * box_ctx.graph.params.angle_res_rad
    assert not same_refusal(refused, refusal(start, s0))


def test_reroutes_yield_in_hand_routes_round_the_refused_step(box_ctx) -> None:
    start = map_grasp(box_ctx, top(5, 15), angle_rad=math.radians(90))
    goal = map_grasp(box_ctx, top(55, 15), angle_rad=math.radians(90))
    plain = first_steps(box_ctx, start, goal)
    ep = EpisodeState(start=start, goal=goal, steps=plain[1:])
    obs = np.zeros(17)
    obs[3:9] = [1, 0, 0, 0, 1, 0]  # object frame = holding TCP frame
    routes = list(reroutes(None, box_ctx, ep, plain[0], obs, "fewest-rotations", CostModel()))
    assert routes, "the box's top face has other routes"
    firsts = [refusal(start, r[0]) for r in routes]
    refused = refusal(start, plain[0])
    assert refused is not None
    for i, r in enumerate(firsts):  # each route avoids the refused step and those before
        assert r is not None and not same_refusal(refused, r)
        assert not any(same_refusal(a, r) for a in firsts[:i] if a is not None)
    assert ep.refusals == []  # no env said no: nothing is kept for the episode


def test_same_refusal_needs_the_same_kind_place_and_way(box_ctx) -> None:
    start = map_grasp(box_ctx, top(30, 20), angle_rad=math.radians(90))
    far = map_grasp(box_ctx, top(40, 20), angle_rad=math.radians(90))
    c = start.grasp.contact_in_object
    d = start.grasp.finger_direction_in_object
    turn = Step(ROTATE, c, d, rotation_rad=0.5)
    r = refusal(start, turn)
    assert r is not None
    assert same_refusal(r, refusal(start, Step(ROTATE, c, d, rotation_rad=0.2)))
    assert not same_refusal(r, refusal(start, Step(ROTATE, c, d, rotation_rad=-0.2)))
    assert not same_refusal(r, refusal(far, turn))
    slide = Step(TRANSLATE, c, d, translation_in_object=np.array([0.01, 0.0, 0.0]))
    rs = refusal(start, slide)
    assert rs is not None and not same_refusal(r, rs)
    side = Step(TRANSLATE, c, d, translation_in_object=np.array([0.0, 0.01, 0.0]))
    assert not same_refusal(rs, refusal(start, side))
    assert refusal(start, Step(2, c, d)) is None  # regrasps are not kept


class _NoTurnsEnv:
    """The unwrapped env with every turn refused and every slide accepted (regrasps asked)."""

    def __init__(self, inner) -> None:
        self._inner = inner
        self.candidates = inner.candidates
        self.env_object = inner.env_object

    def __getattr__(self, name: str):
        if name == "grasp_assumed":  # no lookahead: the first executable choice is sent
            raise AttributeError(name)
        return getattr(self._inner, name)

    def rotation_feasible(self, r) -> bool:
        return False

    def translation_feasible(self, t) -> bool:
        return True


@pytest.mark.sim
def test_a_refused_turn_is_replaced_by_an_in_hand_route_before_a_regrasp() -> None:
    import gymnasium as gym

    import dmg_gym  # noqa: F401
    from planners.expert.policy import DmgExpertPolicy

    env = gym.make("dmg_gym/YumiInHand-v0", object="box", task="in-hand")
    ex = DmgExpertPolicy(env)
    ex.env = _NoTurnsEnv(env.unwrapped)
    tried = 0
    for seed in range(12):
        obs, _ = env.reset(seed=seed)
        ex.reset()
        action, _ = ex.predict(obs)
        ep = ex.episodes[0]
        if not any(r.kind == ROTATE for r in ep.refusals):
            continue  # the plan did not start with a turn
        tried += 1
        # the DMG's box faces have routes that slide first: one is sent, not a handover
        assert int(action["type"]) == TRANSLATE, seed
        assert ep.regrasp_reasons == []
    assert tried >= 2
    env.close()


@pytest.mark.parametrize("state", [(10**6, 0), (0, 10**6), (-1, 0)])
def test_a_blocked_state_off_the_dmg_is_refused_with_its_name(box_ctx, state) -> None:
    from planners.errors import InvalidParameterError

    start = map_grasp(box_ctx, top(5, 15), angle_rad=math.radians(90))
    goal = map_grasp(box_ctx, top(55, 15), angle_rad=math.radians(90))
    with pytest.raises(InvalidParameterError, match="blocked state"):
        plan_in_hand(box_ctx, start, goal, cost=CostModel(blocked_states=frozenset({state})))
