"""Sequences of finger angles along a node path (paper section V-C), by dynamic programming."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.angles import circular_bin_distance, circular_runs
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


def _runs(mask: npt.NDArray[np.bool_]) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], bool]:
    """Run id (-1 blocked) and position within the run of each bin, and 'all free'."""
    k = mask.shape[0]
    run_id = np.full(k, -1, dtype=np.int64)
    pos = np.zeros(k, dtype=np.int64)
    for i, run in enumerate(circular_runs(mask)):
        run_id[run] = i
        pos[run] = np.arange(run.shape[0])
    return run_id, pos, bool(mask.all())


def rotation_delta_matrix(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
    """Signed rotation (bins) from every bin to every bin without leaving the free set.

    Args:
        mask: (K,) bool free bins of the configuration the fingers rotate in.

    Returns:
        (K, K) float64, entry ``[a, c]`` the rotation from ``a`` to ``c``: the wrapped delta
        in (-K/2, K/2] when the whole circle is free, else the signed offset inside the
        common circular run; NaN when ``a`` and ``c`` are not in the same run.
    """
    k = mask.shape[0]
    run_id, pos, full = _runs(np.asarray(mask, dtype=bool))
    if full:
        d = np.mod(np.arange(k)[None, :] - np.arange(k)[:, None], k)
        return np.where(d > k // 2, d - k, d).astype(np.float64)
    same = (run_id[:, None] == run_id[None, :]) & (run_id[:, None] >= 0)
    delta = (pos[None, :] - pos[:, None]).astype(np.float64)
    return np.where(same, delta, np.nan)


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
    deltas = [rotation_delta_matrix(masks[i]) for i in range(m1)]

    def rot_cost(delta: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        c = (delta != 0) * big + np.abs(delta)
        return np.where(np.isnan(delta), np.inf, c)

    if m == 0:
        d0 = deltas[0][start_bin, goal_bin]
        if np.isnan(d0):
            raise PlanningError("the goal angle cannot be reached by rotating at the start contact")
        return AngleSequence(np.zeros(0, np.int64), np.array([int(d0)], dtype=np.int64))
    goal_term = np.zeros(k)
    if strategy == "closest-to-goal":
        goal_term = circular_bin_distance(np.arange(k), goal_bin, k).astype(np.float64) * big2
    allowed = [np.where(masks[i] & masks[i + 1], 0.0, np.inf) for i in range(m)]
    if translation_penalty_m is not None:
        big3 = big2 * k * (m + 2)  # one micrometre of penalty outweighs the strategy
        pen = np.rint(np.asarray(translation_penalty_m, dtype=np.float64) * 1e6) * big3
        allowed = [allowed[i] + pen[i] for i in range(m)]
    cost = rot_cost(deltas[0][start_bin]) + goal_term + allowed[0]
    back: list[npt.NDArray[np.int64]] = []
    for i in range(1, m):
        total = cost[:, None] + rot_cost(deltas[i])
        arg = np.argmin(total, axis=0)
        cost = total[arg, np.arange(k)] + goal_term + allowed[i]
        back.append(arg.astype(np.int64))
    final = cost + rot_cost(deltas[m][:, goal_bin])
    last = int(np.argmin(final))
    if not np.isfinite(final[last]):
        raise PlanningError("no angle sequence keeps both fingers free along this path")
    bins = [last]
    for arg in reversed(back):
        bins.append(int(arg[bins[-1]]))
    bins.reverse()
    rots = [deltas[0][start_bin, bins[0]]]
    rots += [deltas[i][bins[i - 1], bins[i]] for i in range(1, m)]
    rots.append(deltas[m][bins[-1], goal_bin])
    return AngleSequence(np.asarray(bins, dtype=np.int64), np.asarray(rots).astype(np.int64))
