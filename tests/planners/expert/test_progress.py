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


def test_after_a_refusal_the_longer_route_round_it_counts_from_its_own_length() -> None:
    import numpy as np

    from planners.expert.refusals import Refusal

    ep = EpisodeState()
    assert record_progress(ep, 0.010, 0.0, 3)  # a 3-step plan
    # the env refuses its step; the route round it has 9 steps and first moves away
    ep.refusals.append(Refusal(1, np.zeros(3), 0.0, 0, 0, np.zeros(3), 0.5))
    for k in range(7):
        assert record_progress(ep, 0.011 + 0.001 * k, 0.0, 9 - k), k
    assert ep.stalled == 0
    # without the refusal, the same steps stall: none is shorter than the 3-step plan
    ep = EpisodeState()
    record_progress(ep, 0.010, 0.0, 3)
    assert not all(record_progress(ep, 0.011 + 0.001 * k, 0.0, 9 - k) for k in range(7))


def test_refusals_restart_the_plan_length_count_a_bounded_number_of_times() -> None:
    import numpy as np

    from planners.expert.policy import MAX_PROGRESS_RESETS
    from planners.expert.refusals import Refusal

    ep = EpisodeState()
    record_progress(ep, 0.010, 0.0, 3)
    # a loop whose every lap adds a refusal: the count restarts only so often, then stalls
    stalled = False
    for _ in range(40):
        ep.refusals.append(Refusal(1, np.zeros(3), 0.0, 0, 0, np.zeros(3), 0.5))
        if not record_progress(ep, 0.010, 0.0, 5):
            stalled = True
            break
    assert stalled and ep.progress_resets == MAX_PROGRESS_RESETS
