"""The expert's lookahead: dry runs of its own next decisions, dead ends passed over."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
from planners.expert.lookahead import FAILS, GOAL, VIA_REGRASP, step_outcome
from planners.expert.policy import GAVE_UP, INFEASIBLE, REACHED, RUNNING, DmgExpertPolicy
from planners.expert.state import EpisodeState
from planners.expert.steps import REGRASP, ROTATE, TRANSLATE, Step, noop_action

ENV_ID = "dmg_gym/YumiInHand-v0"


class _Executor:
    def __init__(self) -> None:
        self.flipped = False

    def grasp_pose(self, side: str) -> np.ndarray:
        return np.diag([1.0, 1.0, -1.0, 1.0])  # the finger along +z of the object

    def flip_after(self, kind: int, value: Any) -> bool:
        return kind == ROTATE  # every turn leaves the wrist flipped


class _AssumingEnv:
    """Records the grasps and flip states assumed; grasps with a NaN do not map."""

    def __init__(self) -> None:
        self.executor = _Executor()
        self.first = "right"
        self.assumed: list[tuple[np.ndarray, bool | None]] = []
        self.inside = False

    @contextmanager
    def grasp_assumed(self, grasp6: Any, flipped: bool | None = None) -> Iterator[bool]:
        g = np.asarray(grasp6, dtype=np.float64)
        self.assumed.append((g, flipped))
        self.inside = True
        yield bool(np.isfinite(g).all())
        self.inside = False

    def observation_now(self) -> dict[str, np.ndarray]:
        assert self.inside  # observed at the assumed grasp
        g = self.assumed[-1][0]
        return {"observation": _observation(), "achieved_goal": np.r_[g[:3], np.zeros(5)]}


def _observation() -> np.ndarray:
    """A (17,) observation: the object square in the holding TCP frame, both tips loaded."""
    o = np.zeros(17)
    o[3], o[7], o[13:15] = 1.0, 1.0, 5.0
    return o


def _step(kind: int, x: float) -> Step:
    c = np.array([x, 0.0, 0.0])
    return Step(kind, c, np.array([0.0, 0.0, 1.0]), rotation_rad=0.3 if kind == ROTATE else 0.0)


def _decider(plan: list[Any]) -> Any:
    """A decision rule sending ``plan``'s steps in order; a str entry stops the episode."""

    def decide(ep: EpisodeState, o: Any, achieved: Any) -> dict[str, Any]:
        nxt = plan[ep.executed - 1]
        if isinstance(nxt, int):
            ep.status = nxt
            return noop_action()
        ep.last, ep.executed = nxt, ep.executed + 1
        return nxt.action(o)

    return decide


def _run(plan: list[Any], first: Step | None = None, **kw: Any) -> tuple[bool, Any, EpisodeState]:
    env, ep = _AssumingEnv(), EpisodeState()
    first = first or _step(ROTATE, 0.0)
    ok = step_outcome(env, _decider(plan), ep, first, np.zeros(8), _observation(), **kw) != FAILS
    return ok, env, ep


def test_the_dry_run_follows_each_expected_grasp_and_flip_to_the_goal() -> None:
    plan = [_step(TRANSLATE, 0.01), _step(ROTATE, 0.02), REACHED]
    ok, env, ep = _run(plan, turn_error=0.0)
    assert ok
    # the first step's grasp with the flip it leaves (a turn), then each decision's own
    xs = [float(g[0]) for g, _ in env.assumed]
    assert xs == [0.0, 0.01, 0.02]
    assert [f for _, f in env.assumed] == [True, False, True]
    assert ep.executed == 0 and ep.status == RUNNING and ep.last is None  # not changed


@pytest.mark.parametrize(
    ("plan", "expected"),
    [
        ([_step(TRANSLATE, 0.01), GAVE_UP], False),  # a refused step later on
        ([INFEASIBLE], False),
        ([_step(TRANSLATE, 0.01), _step(REGRASP, 0.02)], True),  # regrasps are checked
        ([_step(TRANSLATE, 0.01 * i) for i in range(1, 30)], True),  # too long to judge
    ],
    ids=["refused-later", "no-plan", "regrasp", "budget"],
)
def test_the_dry_run_fails_only_when_the_expert_would_stop(plan: list[Any], expected: bool) -> None:
    assert _run(plan, max_steps=5)[0] is expected


def test_a_regrasp_is_not_dry_run_and_an_unmapped_grasp_is_a_dead_end() -> None:
    ok, env, _ = _run([REACHED], first=_step(REGRASP, 0.0))
    assert ok and env.assumed == []
    bad = Step(TRANSLATE, np.full(3, np.nan), np.array([0.0, 0.0, 1.0]))
    assert _run([REACHED], first=bad)[0] is False


def test_a_turn_ended_short_or_over_turns_the_direction_about_the_same_axis() -> None:
    from planners.expert.lookahead import turned_by

    before = np.array([1.0, 0.0, 0.0])
    step = Step(ROTATE, np.zeros(3), np.array([0.0, 1.0, 0.0]), rotation_rad=math.pi / 2)
    for scale, deg in ((1.1, 99.0), (0.9, 81.0), (1.0, 90.0)):
        d = turned_by(step, before, scale).expected_direction
        assert np.linalg.norm(d) == pytest.approx(1.0) and d[2] == pytest.approx(0.0)
        assert math.degrees(math.atan2(d[1], d[0])) == pytest.approx(deg)
    assert turned_by(step, step.expected_direction, 1.1) is step  # no turn to scale


def test_a_turn_must_lead_to_the_goal_also_ended_short_and_over() -> None:
    env, ep = _AssumingEnv(), EpisodeState()
    turn = Step(ROTATE, np.zeros(3), np.array([0.0, 1.0, 0.0]), rotation_rad=math.pi / 2)
    seen: list[np.ndarray] = []

    def decide(ep_: EpisodeState, o: Any, achieved: Any) -> dict[str, Any]:
        seen.append(env.assumed[-1][0][3:6])
        ep_.status = REACHED
        return noop_action()

    assert step_outcome(env, decide, ep, turn, np.zeros(8), _observation()) != FAILS
    # planned, 10 % over, 10 % short (from +z toward +y)
    tilts = [math.degrees(math.atan2(d[1], d[2])) for d in seen]
    assert tilts == pytest.approx([90.0, 99.0, 81.0])


@pytest.fixture(scope="module")
def mug() -> gym.Env:
    e = gym.make(ENV_ID, object="mug", task="in-hand", drags=False)  # pushes only
    yield e
    e.close()


def _episode(env: gym.Env, expert: DmgExpertPolicy, seed: int) -> tuple[dict[str, Any], Any]:
    obs, _ = env.reset(seed=seed)
    expert.reset()
    info: dict[str, Any] = {}
    for _ in range(8):
        action, status = expert.predict(obs)
        if int(status) != RUNNING:
            break
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            break
    return info, obs


@pytest.mark.sim
def test_a_turn_into_a_dead_end_is_passed_over_for_one_that_reaches_the_goal(mug: gym.Env) -> None:
    # mug in-hand seed 25: the first executable step, a turn, flips the holder's wrist;
    # from there no further turn and no handover is accepted (the expert without its
    # lookahead gives up after it, 25 mm off). The lookahead passes it over.
    blind = DmgExpertPolicy(mug, lookahead=False)
    _episode(mug, blind, 25)
    assert blind.episode_summary()["status"] == "gave-up"
    assert blind.episode_summary()["executed"] >= 1
    seeing = DmgExpertPolicy(mug)
    info, _ = _episode(mug, seeing, 25)
    assert seeing.episode_summary()["status"] == "reached", seeing.episode_summary()
    assert info["is_success"] and info["held"]
    assert info["contact_error_m"] <= 0.003 and info["angle_error_rad"] <= math.radians(5.0)


@pytest.mark.sim
def test_an_episode_of_dead_ends_only_is_infeasible_before_any_motion(mug: gym.Env) -> None:
    # mug in-hand seed 23: every step the env accepts from the start (a turn) ends in a
    # refused one; without the lookahead the expert turns the cup and gives up there
    # (tests/training/test_rollouts.py::test_no_lookahead_runs_the_expert_without_its_dry_runs)
    seeing = DmgExpertPolicy(mug)
    obs, _ = mug.reset(seed=23)
    q = np.array(mug.unwrapped.data.qpos)
    action, status = seeing.predict(obs)
    summary = seeing.episode_summary()
    assert status.shape == () and int(status) == INFEASIBLE and summary["executed"] == 0, summary
    assert "lookahead" in summary["reason"]
    assert action["type"] == TRANSLATE and not np.any(action["translation_m"])  # the no-op
    assert np.array_equal(mug.unwrapped.data.qpos, q)  # the dry runs left no trace


def test_a_dry_run_changes_none_of_the_episodes_lists() -> None:
    """What a dry run's decisions append (its steps, regrasp reasons, ...) stays in its copy.

    Known bug: the copy shared ``regrasp_reasons``, so regrasps only dry-run were listed
    as sent.
    """
    from dataclasses import fields

    from planners.expert.lookahead import episode_copy

    ep = EpisodeState()
    trial = episode_copy(ep)
    for f in fields(EpisodeState):
        value = getattr(trial, f.name)
        if isinstance(value, list):
            value.append("dry run")
            assert getattr(ep, f.name) == [], f.name


def test_a_turn_ended_short_or_over_off_the_dmg_is_not_judged() -> None:
    """The over/short outcomes of a turn whose grasp maps to no DMG node (the fingers
    would collide with the object there) cannot happen and do not fail the dry run; the
    planned outcome must still map."""
    turn = Step(ROTATE, np.zeros(3), np.array([0.0, 1.0, 0.0]), rotation_rad=math.pi / 2)

    def deciding(planned_maps: bool) -> tuple[Any, _AssumingEnv]:
        env = _AssumingEnv()

        def decide(ep_: EpisodeState, o: Any, achieved: Any) -> dict[str, Any]:
            d = env.assumed[-1][0][3:6]
            planned = abs(math.degrees(math.atan2(d[1], d[2])) - 90.0) < 1e-6
            if planned and planned_maps:
                ep_.status = REACHED
            else:  # what the expert does where the observed grasp does not map
                ep_.status, ep_.unmapped = GAVE_UP, True
            return noop_action()

        return decide, env

    decide, env = deciding(planned_maps=True)
    assert step_outcome(env, decide, EpisodeState(), turn, np.zeros(8), _observation()) != FAILS
    assert len(env.assumed) == 3  # planned, over, short: all asked
    decide, env = deciding(planned_maps=False)
    assert step_outcome(env, decide, EpisodeState(), turn, np.zeros(8), _observation()) == FAILS


def _turn_decider(env: _AssumingEnv, planned: Step, on_plan: Any, off_plan: Any) -> Any:
    """Decides ``on_plan`` at the planned turn's grasp, ``off_plan`` at its short/over ones."""
    decide_on, decide_off = _decider([on_plan]), _decider([off_plan])

    def decide(ep: EpisodeState, o: Any, achieved: Any) -> dict[str, Any]:
        d = env.assumed[-1][0][3:6]
        on = np.allclose(d, planned.expected_direction, atol=1e-9)
        return (decide_on if on else decide_off)(ep, o, achieved)

    return decide


@pytest.mark.parametrize(
    ("on_plan", "off_plan", "expected"),
    [
        (REACHED, REACHED, GOAL),
        (REACHED, _step(REGRASP, 0.0), GOAL),  # off plan the real decision may do better
        (_step(REGRASP, 0.0), REACHED, VIA_REGRASP),  # as planned it needs a regrasp
        (REACHED, GAVE_UP, FAILS),  # a dead end off plan fails the turn
    ],
    ids=["goal", "regrasp-off-plan", "regrasp-on-plan", "dead-end-off-plan"],
)
def test_a_turn_is_judged_by_its_planned_outcome_and_dead_ends_of_the_others(
    on_plan: Any, off_plan: Any, expected: str
) -> None:
    env, ep = _AssumingEnv(), EpisodeState()
    a = 0.3
    turn = Step(ROTATE, np.zeros(3), np.array([0.0, math.sin(a), math.cos(a)]), rotation_rad=a)
    decide = _turn_decider(env, turn, on_plan, off_plan)
    out = step_outcome(env, decide, ep, turn, np.zeros(8), _observation(), turn_error=0.1)
    assert out == expected
    # the planned grasp, then 10 % over and 10 % short (a dead end ends the judging)
    assert len(env.assumed) == (2 if expected == FAILS else 3)
