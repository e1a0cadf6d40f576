"""Angle sequences along node paths: wrap-aware deltas, strategies, blocked short ways."""

from __future__ import annotations

import numpy as np
import pytest

from planners.errors import InvalidParameterError, PlanningError
from planners.planning.angle_sequence import (
    choose_angles,
    closest_free_bin,
    rotation_delta,
    rotation_delta_matrix,
)

K = 72  # 5 degree bins


def free(*ranges: tuple[int, int]) -> np.ndarray:
    m = np.zeros(K, dtype=bool)
    for lo, hi in ranges:
        m[np.arange(lo, hi + 1) % K] = True
    return m


ALL = np.ones(K, dtype=bool)


def test_delta_is_wrapped_across_zero() -> None:
    # 350 deg -> 10 deg is +20 deg, not -340 deg; and back is -20 deg.
    assert rotation_delta(ALL, 70, 2) == 4
    assert rotation_delta(ALL, 2, 70) == -4


def test_delta_half_turn_is_plus_180() -> None:
    # (-180, 180]: a half turn is +180 in both directions.
    assert rotation_delta(ALL, 0, 36) == 36
    assert rotation_delta(ALL, 36, 0) == 36
    d = rotation_delta_matrix(ALL)
    assert d.max() == K // 2 and d.min() == -(K // 2) + 1


def test_delta_inside_a_run_that_wraps() -> None:
    m = free((60, 80))  # 300 deg .. 40 deg through 0
    assert rotation_delta(m, 70, 4) == 6


def test_delta_takes_the_long_way_when_the_short_way_is_blocked() -> None:
    m = free((2, 70))  # 10 .. 350 deg free, 0 deg blocked
    assert rotation_delta(m, 4, 68) == 64  # +320 deg, the only collision-free way
    assert rotation_delta(m, 68, 4) == -64


def test_delta_between_runs_is_impossible() -> None:
    m = free((0, 10), (30, 40))
    assert rotation_delta(m, 5, 35) is None


def test_closest_free_bin_respects_wrap() -> None:
    m = free((1, 5), (60, 65))
    assert closest_free_bin(m, 71) == 1  # 355 deg: 5 deg is 10 deg away, 325 deg is 30 away
    assert closest_free_bin(m, 58) == 60
    assert closest_free_bin(np.zeros(K, bool), 3) is None


def test_single_station_rotates_the_short_way_across_zero() -> None:
    seq = choose_angles(ALL[None], start_bin=1, goal_bin=71)
    assert seq.rotation_bins.tolist() == [-2]
    assert seq.translation_bins.shape == (0,)


def test_fewest_rotations_vs_closest_to_goal() -> None:
    masks = np.stack([ALL, ALL, ALL])
    few = choose_angles(masks, 0, 36, "fewest-rotations")
    close = choose_angles(masks, 0, 36, "closest-to-goal")
    assert few.n_rotations == close.n_rotations == 1
    assert close.translation_bins.tolist() == [36, 36]  # rotate first, stay at the goal angle
    assert int(np.sum(few.rotation_bins)) % K == 36


def test_closest_to_goal_can_cost_more_rotations() -> None:
    # Middle station blocks 55..245 deg; goal 125 deg. Closest-to-goal turns to 50 deg for
    # the blocked station, then again at the end; fewest stays at 0 and turns once.
    masks = np.stack([ALL, free((0, 10), (50, 71)), ALL])
    few = choose_angles(masks, 0, 25, "fewest-rotations")
    close = choose_angles(masks, 0, 25, "closest-to-goal")
    assert few.n_rotations == 1 and few.translation_bins.tolist() == [0, 0]
    assert close.translation_bins.tolist() == [10, 10]
    assert close.n_rotations == 2
    for seq in (few, close):
        assert int(np.sum(seq.rotation_bins)) % K == 25


def test_translation_angles_are_free_at_both_ends() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        m = 6
        masks = np.stack([free((int(a), int(a) + 40)) for a in rng.integers(0, 10, size=m)])
        for strategy in ("fewest-rotations", "closest-to-goal"):
            seq = choose_angles(
                masks, int(masks[0].nonzero()[0][0]), int(masks[-1].nonzero()[0][-1]), strategy
            )
            for i, b in enumerate(seq.translation_bins):
                assert masks[i, b] and masks[i + 1, b]


def test_infeasible_and_unknown_strategy() -> None:
    masks = np.stack([free((0, 10)), free((20, 30))])
    with pytest.raises(PlanningError):
        choose_angles(masks, 0, 25)
    with pytest.raises(InvalidParameterError):
        choose_angles(np.stack([ALL, ALL]), 0, 1, "shortest")


def _delta_by_runs(mask: np.ndarray) -> np.ndarray:
    """Reference rotation deltas from :func:`circular_runs` (independent of the vectorised code)."""
    from planners.dmg.angles import circular_runs

    k = mask.shape[0]
    out = np.full((k, k), np.nan)
    if mask.all():
        for a in range(k):
            for c in range(k):
                d = (c - a) % k
                out[a, c] = d - k if d > k // 2 else d
        return out
    for run in circular_runs(mask):
        for i, a in enumerate(run):
            for j, c in enumerate(run):
                out[a, c] = j - i
    return out


def test_batched_rotation_deltas_match_run_by_run() -> None:
    from planners.planning.angle_sequence import rotation_delta_matrices

    rng = np.random.default_rng(3)
    masks = rng.random((40, 12)) < rng.uniform(0.2, 1.0, size=(40, 1))
    masks[0] = True
    masks[1] = False
    masks[2] = [True] * 3 + [False] * 6 + [True] * 3  # one run across 0
    got = rotation_delta_matrices(masks)
    for m, d in zip(masks, got, strict=True):
        ref = _delta_by_runs(m)
        assert np.array_equal(np.isnan(ref), np.isnan(d))
        assert np.array_equal(np.nan_to_num(ref), np.nan_to_num(d))
