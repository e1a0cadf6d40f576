"""Circular angle sets on the discrete grid A_360: runs, wrap-around, deltas."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def circular_runs(mask: npt.NDArray[np.bool_]) -> list[npt.NDArray[np.int64]]:
    """Split a circular boolean mask into runs of consecutive True bins.

    Bin ``K-1`` and bin ``0`` are neighbours (the 0/360 degree wrap-around), so a run that
    crosses 0 is returned as one run, in circular order (e.g. ``[70, 71, 0, 1]`` for K=72).

    Args:
        mask: (K,) bool, True where the angle is free.

    Returns:
        The runs, each an int64 array of bin indices, ordered by their first bin when the
        circle is cut at the first False bin. A mask that is all True gives one run
        ``[0, 1, ..., K-1]``; an all-False mask gives no run.
    """
    mask = np.asarray(mask, dtype=bool)
    k = mask.shape[0]
    if not mask.any():
        return []
    if mask.all():
        return [np.arange(k, dtype=np.int64)]
    start = int(np.argmin(mask))  # a False bin: cut the circle there
    order = (np.arange(k) + start) % k
    rolled = mask[order]
    edges = np.diff(np.concatenate([[0], rolled.astype(np.int8), [0]]))
    begins = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    runs = [order[b:e].astype(np.int64) for b, e in zip(begins, ends, strict=True)]
    runs.sort(key=lambda r: int(r[0]))
    return runs


def mask_to_intervals(mask: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Circular runs of a mask as (first_bin, last_bin) pairs; first > last when wrapping."""
    return [(int(r[0]), int(r[-1])) for r in circular_runs(mask)]


def wrap_to_pi(angle: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Wrap angles (radians) to the half-open interval (-pi, pi]."""
    a = np.asarray(angle, dtype=np.float64)
    wrapped = np.mod(a + np.pi, 2.0 * np.pi) - np.pi  # [-pi, pi)
    return np.where(wrapped == -np.pi, np.pi, wrapped)


def wrap_to_2pi(angle: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Wrap angles (radians) to [0, 2*pi)."""
    a = np.mod(np.asarray(angle, dtype=np.float64), 2.0 * np.pi)
    return np.where(a >= 2.0 * np.pi, 0.0, a)


def angle_to_bin(angle_rad: npt.ArrayLike, n_bins: int) -> npt.NDArray[np.int64]:
    """Nearest bin of A_360 (``phi^r`` of the paper), with 360 deg folded onto 0 deg."""
    res = 2.0 * np.pi / n_bins
    return np.asarray(np.rint(wrap_to_2pi(angle_rad) / res), dtype=np.int64) % n_bins


def bin_delta(from_bin: npt.ArrayLike, to_bin: npt.ArrayLike, n_bins: int) -> npt.NDArray[np.int64]:
    """Signed bin difference wrapped to (-K/2, K/2] (rotation deltas in (-180, 180] deg)."""
    d = np.mod(np.asarray(to_bin) - np.asarray(from_bin), n_bins)
    return np.where(d > n_bins // 2, d - n_bins, d).astype(np.int64)


def circular_bin_distance(a: npt.ArrayLike, b: npt.ArrayLike, n_bins: int) -> npt.NDArray[np.int64]:
    """Unsigned circular distance between bins, 0..K/2."""
    return np.abs(bin_delta(a, b, n_bins))
