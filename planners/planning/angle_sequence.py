"""Sequences of finger angles along a node path (paper section V-C), by dynamic programming."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.dmg.angles import circular_bin_distance
from planners.errors import InvalidParameterError, PlanningError

#: Names of the angle strategies.
STRATEGIES = ("fewest-rotations", "closest-to-goal")


@dataclass(frozen=True)
class AngleSequence:
    """Angles chosen along a path of ``M + 1`` stations.

    Attributes:
        translation_bins: (M,) int64, the angle bin held during translation ``k``
            (station ``k`` to ``k + 1``).
        rotation_bins: (M + 1,) int64, signed rotation before translation ``k`` (and the final
            one at the last station), in bins; each stays inside the free run it rotates in,
            so it is the wrapped delta in (-K/2, K/2] unless the short way is blocked.
    """

    translation_bins: npt.NDArray[np.int64]
    rotation_bins: npt.NDArray[np.int64]

    @property
    def n_rotations(self) -> int:
        """Number of non-zero rotations."""
        return int(np.count_nonzero(self.rotation_bins))


def _run_labels(
    masks: npt.NDArray[np.bool_],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Circular run id (-1 blocked) and position within its run of every bin, per mask.

    Args:
        masks: (S, K) bool free bins.

    Returns:
        ``run_id`` (S, K) and ``pos`` (S, K) int64. Runs are those of
        :func:`planners.dmg.angles.circular_runs` (a run may cross the 0/360 wrap); ids are
        only compared for equality within a row. A full row is one run starting at bin 0.
    """
    s, k = masks.shape
    cols = np.arange(k)
    start = np.argmin(masks, axis=1)  # a blocked bin (0 when all are free): cut there
    order = (cols[None, :] + start[:, None]) % k
    rolled = np.take_along_axis(masks, order, axis=1)
    prev = np.concatenate([np.zeros((s, 1), dtype=bool), rolled[:, :-1]], axis=1)
    begin = rolled & ~prev
    rid = np.where(rolled, np.cumsum(begin, axis=1) - 1, -1)
    first = np.maximum.accumulate(np.where(begin, cols[None, :], 0), axis=1)
    run_id = np.empty((s, k), dtype=np.int64)
    pos = np.empty((s, k), dtype=np.int64)
    np.put_along_axis(run_id, order, rid, axis=1)
    np.put_along_axis(pos, order, np.where(rolled, cols[None, :] - first, 0), axis=1)
    return run_id, pos


def _wrapped(d: npt.NDArray[np.int64], k: int) -> npt.NDArray[np.int64]:
    w = np.mod(d, k)
    return np.where(w > k // 2, w - k, w)


def _delta_matrices(
    run_id: npt.NDArray[np.int64], pos: npt.NDArray[np.int64], full: npt.NDArray[np.bool_]
) -> npt.NDArray[np.float64]:
    """(S, K, K) signed in-run rotations of ``S`` labelled masks (NaN across runs)."""
    k = run_id.shape[1]
    same = (run_id[:, :, None] == run_id[:, None, :]) & (run_id[:, :, None] >= 0)
    d = np.where(same, (pos[:, None, :] - pos[:, :, None]).astype(np.float64), np.nan)
    if full.any():
        bins = np.arange(k)
        d[full] = _wrapped(bins[None, :] - bins[:, None], k).astype(np.float64)
    return d


def _delta_row(
    run_id: npt.NDArray[np.int64], pos: npt.NDArray[np.int64], full: bool, a: int
) -> npt.NDArray[np.float64]:
    """(K,) signed in-run rotations of one labelled mask from bin ``a`` to every bin."""
    k = run_id.shape[0]
    if full:
        return _wrapped(np.arange(k) - a, k).astype(np.float64)
    same = (run_id == run_id[a]) & (run_id[a] >= 0)
    return np.where(same, (pos - pos[a]).astype(np.float64), np.nan)


def rotation_delta_matrices(masks: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
    """:func:`rotation_delta_matrix` of each of ``S`` masks (S, K) at once: (S, K, K)."""
    masks = np.asarray(masks, dtype=bool)
    run_id, pos = _run_labels(masks)
    return _delta_matrices(run_id, pos, np.asarray(masks.all(axis=1), dtype=bool))


def _rotation_cost(delta: npt.NDArray[np.float64], big: float) -> npt.NDArray[np.float64]:
    """Cost of rotations: ``big`` per non-zero rotation plus its size in bins; inf if blocked."""
    with np.errstate(invalid="ignore"):
        return np.where(np.isnan(delta), np.inf, (delta != 0) * big + np.abs(delta))


def rotation_delta_matrix(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
    """Signed rotation (bins) from every bin to every bin without leaving the free set.

    Args:
        mask: (K,) bool free bins of the configuration the fingers rotate in.

    Returns:
        (K, K) float64, entry ``[a, c]`` the rotation from ``a`` to ``c``: the wrapped delta
        in (-K/2, K/2] when the whole circle is free, else the signed offset inside the
        common circular run; NaN when ``a`` and ``c`` are not in the same run.
    """
    return rotation_delta_matrices(np.asarray(mask, dtype=bool)[None, :])[0]


def rotation_delta(mask: npt.NDArray[np.bool_], from_bin: int, to_bin: int) -> int | None:
    """Signed rotation in bins from ``from_bin`` to ``to_bin`` inside ``mask`` (None if blocked)."""
    v = rotation_delta_matrix(mask)[from_bin, to_bin]
    return None if np.isnan(v) else int(v)


def closest_free_bin(mask: npt.NDArray[np.bool_], target_bin: int) -> int | None:
    """The free bin closest to ``target_bin`` across the 0/360 wrap (ties: lower bin)."""
    free = np.flatnonzero(mask)
    if free.shape[0] == 0:
        return None
    d = circular_bin_distance(free, target_bin, mask.shape[0])
    return int(free[np.argmin(d)])


def choose_angles(
    masks: npt.NDArray[np.bool_],
    start_bin: int,
    goal_bin: int,
    strategy: str = "fewest-rotations",
    translation_penalty_m: npt.NDArray[np.float64] | None = None,
) -> AngleSequence:
    """Choose the angle held during each translation of a path of stations.

    The finger starts at ``start_bin`` at station 0, rotates (possibly by 0) at each station
    inside that station's free set, translates with a fixed angle that is free at both ends,
    and rotates to ``goal_bin`` at the last station.

    Args:
        masks: (M + 1, K) bool, joint free bins (both fingers) of each station.
        start_bin: Start angle bin.
        goal_bin: Goal angle bin.
        strategy: ``"fewest-rotations"``: minimise the number of non-zero rotations, then the
            total rotation. ``"closest-to-goal"``: keep every translation angle as close as
            possible (circular distance) to the goal angle, then fewest and smallest
            rotations.
        translation_penalty_m: Optional (M, K) extra cost (metres, >= 0) of holding bin ``b``
            during translation ``k`` (the search's pull penalty and cost hook). It ranks
            first (at micrometre resolution), so the strategy never re-introduces a motion
            the search's cost model avoided; the strategy breaks its ties.

    Returns:
        The chosen :class:`AngleSequence` (deterministic: ties go to the lowest bin).

    Raises:
        InvalidParameterError: Unknown strategy.
        PlanningError: No feasible angle sequence along these stations.
    """
    if strategy not in STRATEGIES:
        raise InvalidParameterError(f"angle strategy must be one of {STRATEGIES}, got {strategy!r}")
    masks = np.asarray(masks, dtype=bool)
    m1, k = masks.shape
    m = m1 - 1
    big = float(k * (m + 2))  # one rotation outweighs any total of rotation magnitudes
    big2 = big * (m + 2)  # goal distance outweighs any rotation count (closest-to-goal)
    run_id, pos = _run_labels(masks)
    full: npt.NDArray[np.bool_] = np.all(masks, axis=1)

    def delta(i: int, a: int, c: int) -> float:
        if full[i]:
            return float(_wrapped(np.asarray(c - a), k))
        if run_id[i, a] < 0 or run_id[i, a] != run_id[i, c]:
            return math.nan
        return float(pos[i, c] - pos[i, a])

    if m == 0:
        d0 = delta(0, start_bin, goal_bin)
        if np.isnan(d0):
            raise PlanningError("the goal angle cannot be reached by rotating at the start contact")
        return AngleSequence(np.zeros(0, np.int64), np.array([int(d0)], dtype=np.int64))
    # only the middle stations need all K x K rotations; the ends start/finish at one bin
    first_rot = _rotation_cost(_delta_row(run_id[0], pos[0], bool(full[0]), start_bin), big)
    # rotations into goal_bin at the last station: minus those from goal_bin
    last_rot = _rotation_cost(-_delta_row(run_id[m], pos[m], bool(full[m]), goal_bin), big)
    mid_rot = _rotation_cost(_delta_matrices(run_id[1:m], pos[1:m], full[1:m]), big)
    goal_term = np.zeros(k)
    if strategy == "closest-to-goal":
        goal_term = circular_bin_distance(np.arange(k), goal_bin, k).astype(np.float64) * big2
    allowed = [np.where(masks[i] & masks[i + 1], 0.0, np.inf) for i in range(m)]
    if translation_penalty_m is not None:
        big3 = big2 * k * (m + 2)  # one micrometre of penalty outweighs the strategy
        pen = np.rint(np.asarray(translation_penalty_m, dtype=np.float64) * 1e6) * big3
        allowed = [allowed[i] + pen[i] for i in range(m)]
    cost = first_rot + goal_term + allowed[0]
    back: list[npt.NDArray[np.int64]] = []
    for i in range(1, m):
        total = cost[:, None] + mid_rot[i - 1]
        arg = np.argmin(total, axis=0)
        cost = total[arg, np.arange(k)] + goal_term + allowed[i]
        back.append(arg.astype(np.int64))
    final = cost + last_rot
    last = int(np.argmin(final))
    if not np.isfinite(final[last]):
        raise PlanningError("no angle sequence keeps both fingers free along this path")
    bins = [last]
    for arg in reversed(back):
        bins.append(int(arg[bins[-1]]))
    bins.reverse()
    rots = [delta(0, start_bin, bins[0])]
    rots += [delta(i, bins[i - 1], bins[i]) for i in range(1, m)]
    rots.append(delta(m, bins[-1], goal_bin))
    return AngleSequence(np.asarray(bins, dtype=np.int64), np.asarray(rots).astype(np.int64))
