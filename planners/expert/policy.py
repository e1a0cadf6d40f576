"""DMG expert for YumiInHand-v0: plan from the observed grasp, one primitive per step, replan."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from planners.errors import PlanningError
from planners.expert.alternatives import (
    MAX_REROUTES,
    handover_now,
    step_allowed,
    step_alternatives,
)
from planners.expert.budget import BudgetedQueries, QueryBudget
from planners.expert.env_protocol import InHandEnvLike
from planners.expert.feasible import expert_cost, step_feasible
from planners.expert.graph_cache import load_or_build_graph
from planners.expert.lookahead import GOAL, VIA_REGRASP, episode_copy, step_outcome
from planners.expert.refusals import avoiding, refusal
from planners.expert.state import (
    GAVE_UP,
    INFEASIBLE,
    REACHED,
    RUNNING,
    STATUS_NAMES,
    EpisodeState,
)
from planners.expert.steps import REGRASP, Step, noop_action, plan_steps
from planners.planning.context import PlannerContext
from planners.planning.goal_grasp import map_vector, vector_errors
from planners.planning.grasp_map import InfeasibleGrasp, MappedGrasp
from planners.planning.inhand_search import CostModel
from planners.planning.plan import plan
from planners.planning.plan_types import Plan

__all__ = [
    "GAVE_UP",
    "INFEASIBLE",
    "REACHED",
    "RUNNING",
    "STATUS_NAMES",
    "DmgExpertPolicy",
    "EpisodeState",
]

#: Distance of the contact from a regrasp's planned one beyond which it counts as failed, m.
FAILED_REGRASP_M = 0.005
#: Primitives in a row that may leave the goal error (mm + deg) no better by 0.5 and the
#: plan from the new grasp no shorter before the expert gives up (a regrasp and slides
#: that undo each other).
MAX_STALLED_STEPS = 4
#: Times per episode a new refusal restarts the count of the fewest plan steps (each
#: refusal lengthens the plans; more restarts would let refusals feed a loop).
MAX_PROGRESS_RESETS = 3


def record_progress(ep: EpisodeState, pos_m: float, ang_rad: float, plan_steps: int) -> bool:
    """Update ``ep``'s progress count; ``False`` once it stalled too long.

    A primitive made progress when the goal error fell by more than 0.5 (1 mm weighs as
    much as 1 degree) below the best so far, or the plan from the new grasp has fewer
    steps than every plan before (a route round an obstacle first moves away from the
    goal; the fewest steps count afresh from a new refused step, ``ep.refusals``, as the
    plans round it are longer: at most :data:`MAX_PROGRESS_RESETS` times an episode).
    More than :data:`MAX_STALLED_STEPS` primitives in a row without either stall the
    episode. Both bests only fall but at those restarts, so a loop of primitives
    stalls.

    Args:
        ep: The episode (its ``best``, ``best_steps`` and ``stalled`` are updated).
        pos_m: Principal-contact error, m.
        ang_rad: Finger-angle error, rad.
        plan_steps: Steps of the plan from here.
    """
    if len(ep.refusals) != ep.progress_refusals and ep.progress_resets < MAX_PROGRESS_RESETS:
        # a new refusal: the plans round it are longer
        ep.progress_refusals, ep.best_steps = len(ep.refusals), 2**31
        ep.progress_resets += 1
    score = 1e3 * pos_m + math.degrees(ang_rad)
    closer = score < ep.best - 0.5 or plan_steps < ep.best_steps
    ep.stalled = 0 if closer else ep.stalled + 1
    ep.best, ep.best_steps = min(ep.best, score), min(ep.best_steps, plan_steps)
    return ep.stalled <= MAX_STALLED_STEPS


def _unmoved(before: Any, after: Any) -> bool:
    """Whether a step left the grasp where it was (< 0.2 mm and < 0.2 deg)."""
    pos, ang = vector_errors(before, after)
    return pos < 2e-4 and ang < math.radians(0.2)


class StackedActions(dict[str, Any]):
    """A batch of actions as one dict of stacked arrays, also indexable by env row.

    ``batch["translation_m"]`` is the (B, 3) array Gymnasium's vector envs take;
    ``batch[i]`` is row ``i`` as one env's action dict, the way stable-baselines3's
    ``DummyVecEnv`` hands a batch to its envs (``actions[env_idx]``).
    """

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, int | np.integer) and not isinstance(key, bool):
            return {k: v[key] for k, v in self.items()}
        return super().__getitem__(key)


def stack_actions(actions: list[dict[str, Any]]) -> StackedActions:
    """One :class:`StackedActions` from B action dicts (a vector env's batch).

    ``type`` becomes a (B,) int64 array, every other field a (B, n) float64 array.
    """
    out = StackedActions(
        type=np.array([int(np.asarray(a["type"]).reshape(-1)[0]) for a in actions], np.int64)
    )
    for key in ("translation_m", "rotation_rad", "regrasp"):
        out[key] = np.stack([np.asarray(a[key], dtype=np.float64) for a in actions])
    return out


class DmgExpertPolicy:
    """The DMG planner as a stable-baselines3-style policy for ``dmg_gym/YumiInHand-v0``.

    It plans from the observed grasp (``achieved_goal``) to ``desired_goal`` and issues the
    plan's first primitive; after every executed primitive it replans from the newly
    observed grasp (the final correction of the paper's Fig. 12f included), at most
    ``max_plans`` plans per episode. The plan's primitives are the env's actions
    (``rotation_rad`` = the plan's ``gamma``, ``translation_m`` = the plan's ``t`` in the
    holding TCP frame). Pull translations cost :data:`~planners.expert.feasible.
    PULL_PENALTY` times more (the env cannot execute them), and before a step is sent the
    env's ``translation_feasible`` / ``rotation_feasible`` / ``regrasp_feasible`` are asked;
    a refused step is replaced by an alternative (the other way round, a shorter slide, an
    executable regrasp, the plan's next turns first) or, if none is accepted, the episode
    stops (:attr:`EpisodeState.refused`).

    Giving up: on an infeasible plan, a drop, a refused step, a primitive that did not move
    the grasp, or no plan budget left, the episode's status (the returned ``state``) becomes
    :data:`INFEASIBLE` or :data:`GAVE_UP` and every later action is the no-op
    (:func:`planners.expert.steps.noop_action`, a zero translation that the env executes
    without any motion). The rollout loop (:mod:`training.rollouts`) ends the episode when
    the status is not :data:`RUNNING`; SB3's ``evaluate_policy`` runs the no-ops.

    Batches (a vector env's observations, leading axis B): row ``i`` is an episode of its
    own, and its feasibility checks are asked of the ``i``-th env when ``env`` is a
    sequence of envs or a ``SyncVectorEnv`` (``venv.envs``); with a single env, that env
    answers for every row (right only for a batch of one).

    Args:
        env: A YumiInHand-v0 env (``env.unwrapped.env_object`` gives mesh, graph, params;
            its feasibility checks are used when present), or a sequence of them / a
            ``SyncVectorEnv`` of them, all of the same object (the first gives the graph).
        angles: Planner angle strategy.
        contact_tol_m: Goal tolerance on the principal contact, m.
        angle_tol_rad: Goal tolerance on the finger angle, rad.
        max_plans: Plans allowed per episode (the first included).
        lookahead: Judge each step by a dry run of the expert's next decisions from where
            it leads (:func:`~planners.expert.lookahead.step_outcome`): a step that
            ends in a refused one is passed over for the next alternative, and an episode
            none of whose first steps leads to the goal is declared infeasible before any
            motion.
        budget: The feasibility checks one decision may ask
            (:class:`~planners.expert.budget.QueryBudget`, default: at most
            :data:`~planners.expert.budget.DEFAULT_MAX_REGRASP_CHECKS` handover checks); a
            decision that runs out treats the regrasps it could not check as refused and
            says so (:meth:`decision_info`, ``expert_budget_exhausted``).
    """

    def __init__(
        self,
        env: gym.Env[Any, Any] | Sequence[gym.Env[Any, Any]] | gym.vector.SyncVectorEnv,
        angles: str = "fewest-rotations",
        contact_tol_m: float = 0.003,
        angle_tol_rad: float = math.radians(5.0),
        max_plans: int = 20,
        lookahead: bool = True,
        budget: QueryBudget | None = None,
    ) -> None:
        self.budget = QueryBudget() if budget is None else budget
        many: Any = getattr(env, "envs", env)  # a SyncVectorEnv's sub-envs
        several = isinstance(many, Sequence) and not isinstance(many, str)
        if several:
            if not many:
                raise PlanningError("DmgExpertPolicy needs at least one env")
            inners = [cast(InHandEnvLike, e.unwrapped) for e in many]
        else:
            inners = [cast(InHandEnvLike, many.unwrapped)]
        inner = inners[0]
        obj = inner.env_object
        #: The queries of each batch row's env when several envs were given, else ``None``.
        self.row_envs: list[InHandEnvLike | None] | None = (
            [e if hasattr(e, "rotation_feasible") else None for e in inners] if several else None
        )
        #: The env's queries (``None``: an env without them, every step counts as feasible).
        self.env: InHandEnvLike | None = inner if hasattr(inner, "rotation_feasible") else None
        self.cost = expert_cost(bool(getattr(self.env, "makes_pulls", True)))
        graph, self.graph_path = load_or_build_graph(
            obj.mesh, obj.graph.params, obj.name, prebuilt=obj.graph
        )
        self.ctx = obj.ctx if graph is obj.graph else PlannerContext(graph, obj.mesh)
        self.angles = angles
        self.contact_tol_m = contact_tol_m
        self.angle_tol_rad = angle_tol_rad
        self.max_plans = max_plans
        self._dry_runs_exhausted = False  # the current decision's dry runs ran out of checks
        self.lookahead = lookahead
        self.episodes: list[EpisodeState] = []

    @property
    def cache_path(self) -> Path:
        """The DMG cache file used."""
        return self.graph_path

    def reset(self, n_envs: int = 1) -> None:
        """Forget every episode (call at the start of new episodes)."""
        self.episodes = [EpisodeState() for _ in range(n_envs)]

    def predict(
        self,
        observation: dict[str, Any],
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[dict[str, Any], np.int64 | npt.NDArray[np.int64]]:
        """SB3 ``predict``: the next action(s) and the per-env status codes.

        Args:
            observation: An env observation dict, or a VecEnv batch (leading axis B).
            state: Ignored (the expert keeps its own per-env state).
            episode_start: (B,) bools marking new episodes; a change of ``desired_goal``
                also starts a new episode.
            deterministic: Ignored (the expert is deterministic).

        Returns:
            ``(action, status)``. For one observation: the env's action dict and the
            status code as a scalar ``numpy.int64`` (:data:`RUNNING`, :data:`REACHED`,
            ...; ``int(status)`` works). For a batch: one dict of stacked arrays (``type``
            (B,) int64, ``translation_m`` (B, 3), ``rotation_rad`` (B, 1), ``regrasp``
            (B, 16)), as Gymnasium's vector envs take them (a :class:`StackedActions`,
            whose ``[i]`` is row ``i``'s dict, as SB3's ``DummyVecEnv`` asks), and the
            (B,) int64 status codes.
        """
        ach = np.asarray(observation["achieved_goal"], dtype=np.float64)
        batched = ach.ndim == 2
        obs = {
            k: np.asarray(v, dtype=np.float64).reshape(-1, v.shape[-1])
            for k, v in (
                (k, np.asarray(observation[k]))
                for k in ("observation", "achieved_goal", "desired_goal")
            )
        }
        n = obs["achieved_goal"].shape[0]
        if len(self.episodes) != n:
            self.reset(n)
        if self.row_envs is not None and len(self.row_envs) != n:
            raise PlanningError(
                f"a batch of {n} observations for an expert of {len(self.row_envs)} envs; "
                "give the expert the vector env (or its envs) the observations come from"
            )
        starts = np.zeros(n, bool) if episode_start is None else np.asarray(episode_start)
        actions = []
        for i in range(n):
            if bool(np.reshape(starts, -1)[i]) or not np.array_equal(
                self.episodes[i].desired, obs["desired_goal"][i]
            ):
                self.episodes[i] = EpisodeState(desired=obs["desired_goal"][i].copy())
            # during the decision, ``self.env`` is the env behind its budget of checks
            env = self.env if self.row_envs is None else self.row_envs[i]
            queries = None if env is None else BudgetedQueries(env, self.budget)
            self.env = cast(InHandEnvLike | None, queries)
            self._dry_runs_exhausted = False
            try:
                actions.append(
                    self._act(self.episodes[i], obs["observation"][i], obs["achieved_goal"][i])
                )
            finally:
                self.env = env
            ep = self.episodes[i]
            ep.last_budget_exhausted = self._dry_runs_exhausted or (
                queries is not None and queries.exhausted
            )
            ep.budget_exhausted_decisions += int(ep.last_budget_exhausted)
        status = np.array([e.status for e in self.episodes], dtype=np.int64)
        if not batched:
            return actions[0], status[0]
        return stack_actions(actions), status

    def _act(
        self, ep: EpisodeState, o: Any, achieved: Any, lookahead: bool = True
    ) -> dict[str, Any]:
        if ep.status != RUNNING:
            return noop_action()
        if ep.plans and (o[13] <= 0.0 or o[14] <= 0.0):
            return self._stop(ep, GAVE_UP, "the object is not held")
        if ep.before is not None and _unmoved(ep.before, achieved):
            return self._stop(ep, GAVE_UP, "a primitive failed without moving the grasp")
        if ep.last is not None and ep.last.kind == REGRASP:
            missed = float(np.linalg.norm(np.asarray(achieved)[:3] - ep.last.expected_contact))
            if missed > FAILED_REGRASP_M:  # do not send this second grasp again
                ep.failed_regrasps.append(ep.last.regrasp[:6].copy())
            else:  # an alternative regrasp does not lead back here
                ep.visited.append(ep.last.regrasp[6:12].copy())
        pos, ang = vector_errors(achieved, ep.desired)
        if ep.plans and pos <= self.contact_tol_m and ang <= self.angle_tol_rad:
            return self._stop(ep, REACHED, "goal reached")
        self._replan(ep, achieved)
        if ep.status != RUNNING:
            return noop_action()
        if not record_progress(ep, float(pos), float(ang), len(ep.steps)):
            # in hand it stalls: a regrasp to the goal, once, if one is executable
            found = [] if ep.stall_regrasp is not None else handover_now(self.env, self.ctx, ep)
            if not found:
                return self._stop(ep, GAVE_UP, f"no progress in {MAX_STALLED_STEPS} primitives")
            ep.stalled, ep.stall_regrasp = 0, found[0]
            ep.steps = found + ep.steps
        if not ep.steps:
            return self._stop(ep, GAVE_UP, "the new plan has no step that reduces the error")
        if ep.handover_next:  # the last step was a turn for a handover: hand over now
            ep.handover_next = False
            ep.steps = handover_now(self.env, self.ctx, ep) + ep.steps
        step = ep.steps.pop(0)
        chosen = self._choose(ep, step, o, achieved, lookahead)
        if chosen is None:
            ep.refused = ["translation", "rotation", "regrasp"][step.kind]
            return self._stop(
                ep, GAVE_UP, f"the env refuses the plan's next {ep.refused} (no alternative)"
            )
        if isinstance(chosen, str):
            return self._stop(ep, INFEASIBLE, chosen)
        sent, rest, ep.handover_next = chosen
        if sent.kind == REGRASP:
            ep.regrasp_reasons.append(
                f"no progress in {MAX_STALLED_STEPS} in-hand primitives"
                if sent is ep.stall_regrasp
                else f"the plan's regrasp ({ep.first_kind} plan)"
                if step.kind == REGRASP
                else "no executable in-hand step: the env refuses the plan's "
                f"{['translation', 'rotation', 'regrasp'][step.kind]} and its in-hand "
                "alternatives"
            )
        step = sent
        ep.steps = rest + ep.steps
        action = step.action(o)
        ep.last = step
        ep.executed += 1
        ep.before = np.array(achieved, dtype=np.float64)
        return action

    def _choose(
        self, ep: EpisodeState, step: Step, o: Any, achieved: Any, lookahead: bool
    ) -> tuple[Step, list[Step], bool] | str | None:
        """The step to send as (or instead of) ``step``, or why there is none.

        Returns ``(step, steps after it, handover next)``; ``None`` if the env refuses it
        and every alternative; a reason (str) if the episode is infeasible: nothing was
        executed yet, and every executable choice leads, by the lookahead, to a refused
        step.

        The plan's step comes first, then :func:`step_alternatives` (in-hand ones before
        regrasps), each sent only if :func:`step_allowed` and :func:`step_feasible`; a
        plan's step the env refuses is kept in ``ep.refusals`` (the next plans avoid it).
        With ``lookahead`` (and :attr:`lookahead`) a step is sent only if the expert's own
        next decisions from where it leads reach the goal
        (:func:`~planners.expert.lookahead.step_outcome`), in hand where the plan is
        in-hand: a step of an in-hand plan whose decisions reach the goal only by a
        regrasp is sent if no in-hand choice reaches it in hand, before any regrasp (a
        later decision may find an in-hand way round). If none leads to the goal after
        the first step, the first executable one is sent (the prediction may be wrong,
        and the object has moved already).
        """
        # the env the dry runs ask, on a budget of their own: the decision's own regrasp
        # alternatives are checked on the decision's budget however long they ran
        dry = None
        if lookahead and self.lookahead and hasattr(self.env, "grasp_assumed"):
            inner = self.env.env if isinstance(self.env, BudgetedQueries) else self.env
            dry = BudgetedQueries(inner, self.budget)
        first: tuple[Step, list[Step], bool] | None = None
        via_regrasp: tuple[Step, list[Step], bool] | None = None
        # an in-hand plan's step should reach the goal in hand; a regrasp plan's may regrasp
        regrasp_planned = step.kind == REGRASP or any(s.kind == REGRASP for s in ep.steps)

        def options() -> Iterator[tuple[Step, list[Step], bool]]:
            yield step, [], False
            alts = step_alternatives(
                self.env,
                self.ctx,
                ep,
                step,
                o,
                self.angles,
                self.cost,
                MAX_REROUTES if lookahead else 0,  # dry runs' plans avoid refusals already
            )
            for alt in alts:
                yield alt[0], alt[1:], alt is ep.turn_for_handover

        for cand in options():
            ok = step_allowed(ep, cand[0]) and step_feasible(self.env, cand[0], cand[0].action(o))
            if not ok:
                if cand[0] is step and ep.start is not None:
                    r = refusal(ep.start, step)  # the next plans avoid it
                    if r is not None:
                        ep.refusals.append(r)
                continue
            if dry is None:
                return cand
            if cand[0].kind == REGRASP and via_regrasp is not None:
                return via_regrasp  # in hand as far as it goes: a later decision may reroute
            first = first or cand
            trial = episode_copy(ep)
            trial.steps, trial.handover_next = cand[1] + ep.steps, cand[2]
            top, self.env = self.env, cast(InHandEnvLike, dry)
            try:
                outcome = step_outcome(self.env, self._decide, trial, cand[0], achieved, o)
            finally:
                self.env = top
                self._dry_runs_exhausted |= dry.exhausted  # reported with the decision's
            if outcome == GOAL or (
                outcome == VIA_REGRASP and (regrasp_planned or cand[0].kind == REGRASP)
            ):
                return cand
            if outcome == VIA_REGRASP and via_regrasp is None:
                via_regrasp = cand
        if via_regrasp is not None:
            return via_regrasp
        if first is None or ep.executed > 0:
            return first
        return (
            "no executable plan: every step the env accepts from the start leads to a "
            "refused one (lookahead)"
        )

    def _decide(self, ep: EpisodeState, o: Any, achieved: Any) -> dict[str, Any]:
        """The expert's decision without lookahead (the lookahead's dry runs)."""
        return self._act(ep, o, achieved, lookahead=False)

    def _stop(self, ep: EpisodeState, status: int, reason: str) -> dict[str, Any]:
        ep.status, ep.reason, ep.steps = status, reason, []
        return noop_action()

    def _replan(self, ep: EpisodeState, achieved: Any) -> None:
        if ep.plans >= self.max_plans:
            self._stop(ep, GAVE_UP, f"no plan budget left after {ep.plans} plans")
            return
        first = ep.plans == 0
        ep.plans += 1
        try:
            goal = map_vector(self.ctx, ep.desired, spread_bins=0)
        except (InfeasibleGrasp, PlanningError) as exc:
            self._stop(ep, INFEASIBLE, f"goal grasp: {exc}")
            return
        try:
            start = map_vector(self.ctx, achieved)
        except (InfeasibleGrasp, PlanningError) as exc:
            ep.unmapped = True
            self._stop(ep, INFEASIBLE if first else GAVE_UP, f"observed grasp: {exc}")
            return
        # plan() resolves a MappedGrasp as it is (exact grasp and state); the steps the
        # env refused are avoided where an in-hand plan remains without them
        result = self._plan(start, goal, avoiding(self.ctx, self.cost, ep.refusals))
        if ep.refusals and result.kind != "in-hand":
            unavoided = self._plan(start, goal, self.cost)
            if unavoided.kind == "in-hand":
                result = unavoided
        if first:
            ep.first_kind, ep.first_plan = result.kind, result
        if result.kind == "infeasible":
            self._stop(ep, INFEASIBLE if first else GAVE_UP, result.reason)
            return
        ep.start, ep.goal = start, goal
        ep.steps = plan_steps(
            self.ctx, result, start.grasp.contact_in_object, start.state.node, start.angle_rad
        )
        ep.last = None

    def _plan(self, start: MappedGrasp, goal: MappedGrasp, cost: CostModel) -> Plan:
        return plan(
            self.ctx.graph,
            None,
            cast(Any, start),
            cast(Any, goal),
            self.angles,
            cost=cost,
            context=self.ctx,
        )

    def decision_info(self, i: int = 0) -> dict[str, Any]:
        """What the last ``predict`` decided for episode ``i`` beyond its action.

        ``expert_budget_exhausted``: the decision ran out of its feasibility checks
        (:attr:`budget`), so regrasps it could not check counted as refused.
        """
        return {"expert_budget_exhausted": bool(self.episodes[i].last_budget_exhausted)}

    def episode_summary(self, i: int = 0) -> dict[str, Any]:
        """JSON-able summary of episode ``i``: status, first plan kind, plans, reason."""
        ep = self.episodes[i]
        return {
            "status": STATUS_NAMES[ep.status],
            "first_plan": ep.first_kind,
            "plans": ep.plans,
            "reason": ep.reason,
            "executed": ep.executed,
            "refused": ep.refused,
            "regrasp_reasons": list(ep.regrasp_reasons),
            "budget_exhausted_decisions": ep.budget_exhausted_decisions,
        }
