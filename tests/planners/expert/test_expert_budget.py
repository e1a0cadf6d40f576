"""The per-decision budget of handover checks: counted, bounded, reported."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import planners.expert.feasible as feasible
from dmg_gym.envs.common.candidates import GraspCandidates
from planners.errors import InvalidParameterError
from planners.expert.budget import BudgetedQueries, QueryBudget


class _Counting:
    """Stand-in env: counts the handover checks it answers (every one refused)."""

    def __init__(self, n: int) -> None:
        poses = np.repeat(np.eye(4)[None], n, axis=0)
        poses[:, 0, 3] = np.arange(n) * 1e-3
        self.candidates = GraspCandidates(
            poses, np.zeros(n), np.zeros((n, 4), dtype=np.int64), np.ones(n, dtype=bool)
        )
        self.env_object = SimpleNamespace(mesh=SimpleNamespace(center_mass=np.zeros(3)))
        self.calls = 0
        self.marker = "the env's own"

    def regrasp_feasible(self, a) -> bool:
        self.calls += 1
        return False


@pytest.mark.parametrize("bad", [-1, 2.5, True, "10"])
def test_bad_budget_is_refused_with_its_name(bad) -> None:
    with pytest.raises(InvalidParameterError, match="max_regrasp_checks"):
        QueryBudget(bad)


def test_budget_passes_other_attributes_through_and_refuses_past_the_bound() -> None:
    env = _Counting(3)
    q = BudgetedQueries(env, QueryBudget(2))
    assert q.marker == "the env's own" and q.candidates is env.candidates
    assert [q.regrasp_feasible(np.zeros(12)) for _ in range(5)] == [False] * 5
    assert env.calls == 2 and q.regrasp_checks == 2 and q.exhausted


def test_unbounded_budget_never_runs_out() -> None:
    env = _Counting(3)
    q = BudgetedQueries(env, QueryBudget(None))
    for _ in range(50):
        q.regrasp_feasible(np.zeros(12))
    assert env.calls == 50 and not q.exhausted


def test_executable_regrasps_stop_when_the_budget_is_spent() -> None:
    """All 3 x 200 candidate pairs would be asked; the budget stops the search at 25."""
    env = _Counting(200)
    firsts = [np.arange(6.0), np.arange(6.0) + 1, np.arange(6.0) + 2]
    q = BudgetedQueries(env, QueryBudget(25))
    assert list(feasible.executable_regrasps(q, firsts)) == []
    assert env.calls == 25 and q.exhausted
    unbounded = _Counting(200)
    assert list(feasible.executable_regrasps(unbounded, firsts)) == []
    assert unbounded.calls == 600


@pytest.mark.sim
def test_a_decision_without_budget_says_so_in_the_episode_record() -> None:
    """Budget 0 on a regrasp task: the handover cannot be checked, so none is sent."""
    import gymnasium as gym

    import dmg_gym  # noqa: F401
    from planners.expert.policy import DmgExpertPolicy
    from training.rollout_episode import run_episode

    env = gym.make("dmg_gym/YumiInHand-v0", object="two-posts", task="regrasp")
    try:
        starved = DmgExpertPolicy(env, budget=QueryBudget(0))
        rec = run_episode(env, starved, 0, 1)
        assert rec.summary["expert_budget_exhausted"]
        assert rec.summary["executed_primitives"]["regrasp"] == 0
        assert bool(rec.infos["expert_budget_exhausted"][-1])
        fed = DmgExpertPolicy(env)
        obs, _ = env.reset(seed=1)
        fed.predict(obs)
        assert fed.decision_info() == {"expert_budget_exhausted": False}
    finally:
        env.close()


@pytest.mark.sim
def test_dry_runs_cannot_spend_the_checks_of_the_decisions_own_regrasp() -> None:
    """Known bug: the in-hand choices' dry runs spent the decision's budget of handover
    checks, so an executable regrasp from the start went unchecked and a feasible task
    was declared infeasible (box, in-hand, reset seed 14)."""
    import gymnasium as gym

    import dmg_gym  # noqa: F401
    from planners.expert.alternatives import avoided_landings
    from planners.expert.policy import INFEASIBLE, DmgExpertPolicy
    from planners.expert.steps import REGRASP

    env = gym.make("dmg_gym/YumiInHand-v0", object="box", task="in-hand")
    ex = DmgExpertPolicy(env)
    obs, _ = env.reset(seed=14)
    ex.reset()
    ep = ex.episodes[0]
    ep.desired = np.asarray(obs["desired_goal"], dtype=np.float64).copy()
    ex._replan(ep, obs["achieved_goal"])
    # independently of the decision: a regrasp from the start is executable
    found = feasible.regrasp_alternative(
        env.unwrapped, ex.ctx, ep.desired, ep.steps[0], avoided_landings(ep), []
    )
    assert next(iter(found), None) is not None
    ex.reset()
    action, status = ex.predict(obs)
    assert int(status) != INFEASIBLE, ex.episode_summary()["reason"]
    assert int(action["type"]) == REGRASP  # no in-hand choice leads to the goal here
    env.close()
