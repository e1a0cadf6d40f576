"""What the DMG expert knows about one episode: its plan, progress and status code."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from planners.expert.refusals import Refusal
from planners.expert.steps import Step
from planners.planning.grasp_map import MappedGrasp
from planners.planning.plan_types import Plan

#: Status codes of an episode (the policy's ``state``, one per env).
RUNNING, REACHED, INFEASIBLE, GAVE_UP = 0, 1, 2, 3
STATUS_NAMES = {
    RUNNING: "running",
    REACHED: "reached",
    INFEASIBLE: "infeasible",
    GAVE_UP: "gave-up",
}


@dataclass
class EpisodeState:
    """What the expert knows about one episode (mutable, owned by the policy)."""

    desired: npt.NDArray[np.float64] = field(default_factory=lambda: np.full(8, np.nan))
    steps: list[Step] = field(default_factory=list)
    last: Step | None = None
    before: npt.NDArray[np.float64] | None = None
    status: int = RUNNING
    first_kind: str = ""
    first_plan: Plan | None = None
    plans: int = 0
    reason: str = ""
    executed: int = 0
    refused: str = ""
    best: float = math.inf
    #: The observed grasp did not map to the DMG (the episode gave up there).
    unmapped: bool = False
    #: Fewest steps a plan of the episode had left (the plan's own measure of progress).
    best_steps: int = 2**31
    stalled: int = 0
    failed_regrasps: list[npt.NDArray[np.float64]] = field(default_factory=list)
    visited: list[npt.NDArray[np.float64]] = field(default_factory=list)
    start: MappedGrasp | None = None
    goal: MappedGrasp | None = None
    #: The last turn offered by :func:`~planners.expert.turn_take.turn_for_handover`.
    turn_for_handover: list[Step] | None = None
    #: The step sent was that turn: the next action is the regrasp it made possible.
    handover_next: bool = False
    #: In-hand steps the env refused in this episode; the next plans avoid them
    #: (:func:`~planners.expert.refusals.avoiding`).
    refusals: list[Refusal] = field(default_factory=list)
    #: ``len(refusals)`` when ``best_steps`` was last reset.
    progress_refusals: int = 0
    #: Times that count was restarted (at most ``MAX_PROGRESS_RESETS``).
    progress_resets: int = 0
    #: The regrasp sent because the in-hand primitives made no progress (once an episode).
    stall_regrasp: Step | None = None
    #: Why each regrasp sent was chosen (the plan's regrasp, or no in-hand step accepted).
    regrasp_reasons: list[str] = field(default_factory=list)
    #: The last decision ran out of its feasibility checks (``expert_budget_exhausted``).
    last_budget_exhausted: bool = False
    #: Decisions of the episode that ran out of their feasibility checks.
    budget_exhausted_decisions: int = 0
