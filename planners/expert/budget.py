"""A per-decision budget of the env's handover checks, which bounds an expert decision's time.

A handover check (``regrasp_feasible``: candidate grasps, the taker's path by IK, the
carry) costs milliseconds, and a decision that finds no executable regrasp may ask
thousands of them (every second grasp for every first grasp, in every lookahead dry run).
:class:`BudgetedQueries` stands in for the env during one decision: it passes every
attribute through and counts ``regrasp_feasible`` calls; past the budget it answers
``False`` without asking the env (the regrasp counts as refused) and records that the
budget ran out, so that the decision's result says so (``expert_budget_exhausted``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy.typing as npt

from planners.errors import InvalidParameterError

#: Handover checks one decision may ask by default (each a few ms: about 3 s at most).
DEFAULT_MAX_REGRASP_CHECKS = 400


@dataclass(frozen=True)
class QueryBudget:
    """How many feasibility checks of the costly kind one expert decision may ask.

    Attributes:
        max_regrasp_checks: ``regrasp_feasible`` calls per decision, and as many again
            for its lookahead dry runs together; ``None`` for no bound.
    """

    max_regrasp_checks: int | None = DEFAULT_MAX_REGRASP_CHECKS

    def __post_init__(self) -> None:
        m = self.max_regrasp_checks
        if m is not None and (isinstance(m, bool) or not isinstance(m, int) or m < 0):
            raise InvalidParameterError(
                f"max_regrasp_checks must be an int >= 0 or None (no bound), got {m!r}"
            )


class BudgetedQueries:
    """The env, as one decision sees it: ``regrasp_feasible`` counted and bounded.

    Every other attribute (the other queries, ``grasp_assumed``, ``executor``, ...) is the
    env's own. Create one per decision.

    Attributes:
        env: The env asked.
        budget: The bound.
        regrasp_checks: ``regrasp_feasible`` calls passed on to the env so far.
        exhausted: Whether a call was refused for the budget.
    """

    def __init__(self, env: Any, budget: QueryBudget) -> None:
        self.env = env
        self.budget = budget
        self.regrasp_checks = 0
        self.exhausted = False

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)

    @property
    def budget_left(self) -> bool:
        """Whether another ``regrasp_feasible`` call would be passed on to the env."""
        m = self.budget.max_regrasp_checks
        return m is None or self.regrasp_checks < m

    def regrasp_feasible(self, regrasp: npt.ArrayLike) -> bool:
        """The env's answer while the budget lasts, then ``False`` (and :attr:`exhausted`)."""
        if not self.budget_left:
            self.exhausted = True
            return False
        self.regrasp_checks += 1
        return bool(self.env.regrasp_feasible(regrasp))
