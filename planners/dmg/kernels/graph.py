"""Compiled (numba) kernels of :mod:`planners.dmg.build`: connected components, node splitting."""

from __future__ import annotations

import numba
import numpy as np
import numpy.typing as npt

_jit = numba.njit(cache=True, nogil=True)


@_jit
def components(
    n: int, u: npt.NDArray[np.int64], v: npt.NDArray[np.int64]
) -> tuple[int, npt.NDArray[np.int64]]:
    """Connected components of the undirected graph on ``n`` nodes with edges ``(u, v)``.

    Returns:
        The number of components and (n,) int64 labels, numbered by smallest node (the
        component of node 0 is 0, the next smallest node not in it starts 1, ...).
    """
    parent = np.arange(n)
    for e in range(len(u)):
        a, b = u[e], v[e]
        while parent[a] != a:  # find with path halving
            parent[a] = parent[parent[a]]
            a = parent[a]
        while parent[b] != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        if a != b:
            parent[max(a, b)] = min(a, b)
    labels = np.empty(n, dtype=np.int64)
    n_comp = 0
    for i in range(n):
        root = i
        while parent[root] != root:
            root = parent[root]
        parent[i] = root
        if root == i:  # the smallest node of its component (roots are the minima)
            labels[i] = n_comp
            n_comp += 1
        else:
            labels[i] = labels[root]
    return n_comp, labels


@_jit
def split_runs(masks: npt.NDArray[np.bool_]) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
    """Every row's circular runs of True (bin ``K-1`` next to bin 0), in order of first bin.

    A run crossing 0 is one run, listed by its first bin after the wrap (as
    :func:`planners.dmg.angles.circular_runs`): it starts after the row's last False.

    Returns:
        ``row`` (R,) int64 of each run and ``bins`` (R, K) bool.
    """
    n_rows, k = masks.shape
    n_runs = 0
    for a in range(n_rows):
        for j in range(k):
            if masks[a, j] and not masks[a, j - 1]:
                n_runs += 1
        if masks[a].all():
            n_runs += 1
    row = np.empty(n_runs, dtype=np.int64)
    bins = np.zeros((n_runs, k), dtype=np.bool_)
    t = 0
    for a in range(n_rows):
        if masks[a].all():
            row[t] = a
            bins[t, :] = True
            t += 1
            continue
        n_starts = 0
        for j in range(k):
            if masks[a, j] and not masks[a, j - 1]:
                row[t + n_starts] = a
                n_starts += 1
        # run of each bin: starts seen so far; bins before the first start belong to the
        # run that wraps around, the row's last
        seen = -1
        for j in range(k):
            if masks[a, j]:
                if not masks[a, j - 1]:
                    seen += 1
                bins[t + (seen if seen >= 0 else n_starts - 1), j] = True
        t += n_starts
    return row, bins
