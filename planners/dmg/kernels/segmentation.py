"""Compiled (numba) kernels of :mod:`planners.dmg.segmentation`: seeds and assignment rounds.

Pure functions on plain arrays; voxel cells are found through
:mod:`planners.dmg.kernels.grid`.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

from planners.dmg.kernels.grid import find, index_keys, pack, table_of

_jit = numba.njit(cache=True, nogil=True)


@_jit
def seed_candidates(
    pts: npt.NDArray[np.float64],
    nrm: npt.NDArray[np.float64],
    cls: npt.NDArray[np.int64],
    r: float,
    neighbours: int,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """Seeds on a voxel grid of size ``r`` and each sample's candidate seeds.

    Seeds: in every occupied cell, one per normal class ``cls``, the sample nearest the cell
    centre (first index on ties), ordered by (cell, class). Candidates of a sample: the
    seeds of the 2 x 2 x 2 cells whose centres surround it, the ``neighbours`` best by the
    initial cost ``|p - p_s|^2 / r^2 - 2 n . n_s`` plus 100 when the normals are over 90 deg
    apart (kept in their (corner, seed) order).

    Returns:
        ``seeds`` (S,) sample indices; ``cand`` (N, neighbours) seed numbers, ``S`` for
        none; ``static`` (N, neighbours) the fixed cost terms (100 facing away, 1e30 none).
    """
    n = len(pts)
    origin = np.empty(3)
    for k in range(3):
        origin[k] = pts[:, k].min() - 1e-6 * r
    key = np.empty(n, dtype=np.int64)
    d2 = np.empty(n)
    cell = np.empty(3, dtype=np.int64)
    for i in range(n):
        dd = 0.0
        for k in range(3):
            f = (pts[i, k] - origin[k]) / r
            cell[k] = math.floor(f)
            dd += (f - (cell[k] + 0.5)) ** 2
        d2[i] = dd
        key[i] = pack(cell[0], cell[1], cell[2]) * 6 + cls[i]
    _, key_id, n_seeds = index_keys(key)
    best = np.full(n_seeds, -1, dtype=np.int64)
    for i in range(n):
        b = best[key_id[i]]
        if b < 0 or d2[i] < d2[b]:
            best[key_id[i]] = i
    seeds = best[np.argsort(key[best], kind="mergesort")]
    # cells with seeds: their run of seeds (seeds of a cell are consecutive)
    cell_keys = np.empty(n_seeds, dtype=np.int64)
    run = np.zeros((n_seeds, 2), dtype=np.int64)
    n_cells = 0
    for s in range(n_seeds):
        ck = key[seeds[s]] // 6
        if n_cells == 0 or cell_keys[n_cells - 1] != ck:
            cell_keys[n_cells] = ck
            run[n_cells, 0] = s
            n_cells += 1
        run[n_cells - 1, 1] = s + 1
    table = table_of(cell_keys[:n_cells])
    # candidates per block (the 2 x 2 x 2 cells around a sample), made at its first sample
    bkey = np.empty(n, dtype=np.int64)
    for i in range(n):
        bkey[i] = pack(
            math.floor((pts[i, 0] - origin[0]) / r - 0.5),
            math.floor((pts[i, 1] - origin[1]) / r - 0.5),
            math.floor((pts[i, 2] - origin[2]) / r - 0.5),
        )
    _, block_of, n_blocks = index_keys(bkey)
    block_seeds = np.empty((n_blocks, 8 * 6), dtype=np.int64)
    block_count = np.full(n_blocks, -1, dtype=np.int64)
    cand = np.full((n, neighbours), n_seeds, dtype=np.int64)
    static = np.full((n, neighbours), 1e30)
    cost = np.empty(8 * 6)
    face = np.empty(8 * 6)
    taken = np.empty(8 * 6, dtype=np.bool_)
    for i in range(n):
        blk = block_of[i]
        if block_count[blk] < 0:
            b0 = math.floor((pts[i, 0] - origin[0]) / r - 0.5)
            b1 = math.floor((pts[i, 1] - origin[1]) / r - 0.5)
            b2 = math.floor((pts[i, 2] - origin[2]) / r - 0.5)
            m = 0
            for corner in range(8):
                j = find(
                    table, pack(b0 + (corner >> 2), b1 + ((corner >> 1) & 1), b2 + (corner & 1))
                )
                if j >= 0:
                    for q in range(run[j, 0], run[j, 1]):
                        block_seeds[blk, m] = q
                        m += 1
            block_count[blk] = m
        m = block_count[blk]
        for c in range(m):
            q = seeds[block_seeds[blk, c]]
            dist2 = (pts[i, 0] - pts[q, 0]) ** 2 + (pts[i, 1] - pts[q, 1]) ** 2
            dist2 += (pts[i, 2] - pts[q, 2]) ** 2
            dot = nrm[i, 0] * nrm[q, 0] + nrm[i, 1] * nrm[q, 1] + nrm[i, 2] * nrm[q, 2]
            face[c] = 100.0 if dot <= 0.0 else 0.0
            cost[c] = dist2 / r**2 - 2.0 * dot + face[c]
        _best(cost, m, neighbours, taken)
        slot = 0
        for c in range(m):
            if taken[c]:
                cand[i, slot], static[i, slot] = block_seeds[blk, c], face[c]
                slot += 1
    return seeds, cand, static


@_jit
def _best(cost: npt.NDArray[np.float64], m: int, k: int, taken: npt.NDArray[np.bool_]) -> None:
    """Mark in ``taken[:m]`` the ``k`` lowest of ``cost[:m]`` (first on ties), all if ``m <= k``."""
    taken[:m] = m <= k
    if m <= k:
        return
    for _ in range(k):
        best = -1
        for t in range(m):
            if not taken[t] and (best < 0 or cost[t] < cost[best]):
                best = t
        taken[best] = True


@_jit
def assign_rounds(
    pts: npt.NDArray[np.float64],
    nrm: npt.NDArray[np.float64],
    w: npt.NDArray[np.float64],
    seeds: npt.NDArray[np.int64],
    cand: npt.NDArray[np.int64],
    static: npt.NDArray[np.float64],
    iterations: int,
    ws: float,
    wn: float,
    min_count: int,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """The assignment rounds of ``segment_surface``.

    Each round assigns every sample to its candidate of least
    ``ws |p - g|^2 + wn |n - m|^2 + static + penalty`` (``g``, ``m``: the seed's centroid and
    unit mean normal; first candidate on ties), then moves each seed to its samples'
    weighted centroid and normalised mean normal; before the last round, seeds with under
    ``min_count`` samples get a penalty of 1e6.

    Returns:
        ``label`` (N,) seed of each sample; ``state`` (S, 7): centroid, mean normal, count.
    """
    n, n_cand = cand.shape
    n_seeds = len(seeds)
    state = np.zeros((n_seeds + 1, 7))
    for s in range(n_seeds):
        state[s, 0:3] = pts[seeds[s]]
        state[s, 3:6] = nrm[seeds[s]]
    penalty = np.zeros(n_seeds + 1)
    label = np.empty(n, dtype=np.int64)
    for it in range(iterations):
        c0 = np.empty(n_seeds + 1)
        for s in range(n_seeds + 1):
            c0[s] = ws * (state[s, 0] ** 2 + state[s, 1] ** 2 + state[s, 2] ** 2) + penalty[s]
        sums = np.zeros((n_seeds + 1, 7))
        for i in range(n):
            best, best_cost = 0, np.inf
            for t in range(n_cand):
                s = cand[i, t]
                cost = (
                    -2.0
                    * ws
                    * (pts[i, 0] * state[s, 0] + pts[i, 1] * state[s, 1] + pts[i, 2] * state[s, 2])
                )
                cost -= (
                    2.0
                    * wn
                    * (nrm[i, 0] * state[s, 3] + nrm[i, 1] * state[s, 4] + nrm[i, 2] * state[s, 5])
                )
                cost += c0[s] + static[i, t]
                if cost < best_cost:
                    best, best_cost = s, cost
            label[i] = best
            for k in range(3):
                sums[best, k] += w[i] * pts[i, k]
                sums[best, 3 + k] += w[i] * nrm[i, k]
            sums[best, 6] += w[i]
        counts = np.bincount(label, minlength=n_seeds + 1)
        for s in range(n_seeds + 1):
            if sums[s, 6] > 0.0:
                for k in range(3):
                    state[s, k] = sums[s, k] / sums[s, 6]
                mm = math.sqrt(sums[s, 3] ** 2 + sums[s, 4] ** 2 + sums[s, 5] ** 2)
                for k in range(3):
                    state[s, 3 + k] = sums[s, 3 + k] / max(mm, 1e-300)
            state[s, 6] = counts[s]
            if it < iterations - 1:
                penalty[s] = 1e6 if (s < n_seeds and counts[s] < min_count) else 0.0
    return label, state[:n_seeds]


@_jit
def area_order(
    pts: npt.NDArray[np.float64],
    w: npt.NDArray[np.float64],
    label: npt.NDArray[np.int64],
    g: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """Samples grouped by area, nearest the area's centroid first, and the RMS radii.

    Returns:
        ``order`` (N,) by (area, squared distance to the centroid, index); ``ptr`` (A + 1,)
        offsets of the areas in it; ``rms2`` (A,) weighted mean squared distance, m^2.
    """
    n, n_areas = len(pts), len(g)
    d2 = np.empty(n)
    ptr = np.zeros(n_areas + 1, dtype=np.int64)
    wsum = np.zeros(n_areas)
    wd2 = np.zeros(n_areas)
    for i in range(n):
        a = label[i]
        d2[i] = (pts[i, 0] - g[a, 0]) ** 2 + (pts[i, 1] - g[a, 1]) ** 2 + (pts[i, 2] - g[a, 2]) ** 2
        ptr[a + 1] += 1
        wsum[a] += w[i]
        wd2[a] += w[i] * d2[i]
    for a in range(n_areas):
        ptr[a + 1] += ptr[a]
    fill = ptr[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[label[i]]] = i
        fill[label[i]] += 1
    for a in range(n_areas):
        seg = order[ptr[a] : ptr[a + 1]]
        order[ptr[a] : ptr[a + 1]] = seg[np.argsort(d2[seg], kind="mergesort")]
    return order, ptr, wd2 / wsum
