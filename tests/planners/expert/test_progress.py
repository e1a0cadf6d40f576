"""The expert's progress rule: the goal error falls, or the plan from here gets shorter."""

from __future__ import annotations

import math

from planners.expert.policy import MAX_STALLED_STEPS, record_progress
from planners.expert.state import EpisodeState


def test_a_route_that_first_moves_away_but_shortens_its_plan_makes_progress() -> None:
    ep = EpisodeState()
    # the error rises by 2 mm a step while the plan loses a step each time
    for k in range(8):
        assert record_progress(ep, 0.010 + 0.002 * k, 0.0, 8 - k), k
    assert ep.stalled == 0 and ep.best_steps == 1


def test_primitives_that_neither_reduce_the_error_nor_shorten_the_plan_stall() -> None:
    ep = EpisodeState()
    assert record_progress(ep, 0.010, math.radians(5.0), 3)
    for k in range(MAX_STALLED_STEPS):  # undoing each other: same error, same plan length
        assert record_progress(ep, 0.010 + 0.0002 * (k % 2), math.radians(5.0), 3), k
    assert not record_progress(ep, 0.010, math.radians(5.0), 3)
    # 0.5 of error (0.5 mm or 0.5 deg) is not progress; more is
    ep = EpisodeState()
    record_progress(ep, 0.010, 0.0, 3)
    record_progress(ep, 0.0096, 0.0, 3)
    assert ep.stalled == 1
    record_progress(ep, 0.0092, 0.0, 3)  # 0.4 below the best (9.6): not yet
    assert ep.stalled == 2
    record_progress(ep, 0.0086, 0.0, 3)
    assert ep.stalled == 0
