"""Compiled (numba) kernels on voxel grids: a hash table of cells, and the area adjacency.

Cells are found through a small open addressing hash table (:func:`table_of`,
:func:`find`) keyed by the cell's packed integer coordinates (:func:`pack`), so memory stays
proportional to the occupied cells.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

_jit = numba.njit(cache=True, nogil=True)

#: Cell coordinates are packed as ``((i * _B) + j) * _B + k`` after an offset of 1.
_B = 1 << 20


@_jit
def pack(i: int, j: int, k: int) -> int:
    """Packed key of cell ``(i, j, k)`` (each ``-1 <= . < _B - 1``)."""
    return ((i + 1) * _B + (j + 1)) * _B + (k + 1)


@_jit
def _hash(key: int, size: int) -> int:
    """Slot of ``key`` in a table of ``size`` (a power of 2): a 64-bit mix (splitmix64)."""
    x = np.uint64(key)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    x = x ^ (x >> np.uint64(31))
    return int(np.int64(x & np.uint64(size - 1)))


@_jit
def table_of(keys: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Hash table (2, T) of distinct ``keys``: row 0 the key (-1 empty), row 1 its index."""
    size = 16
    while size < 2 * len(keys):
        size *= 2
    table = np.full((2, size), -1, dtype=np.int64)
    for i in range(len(keys)):
        h = _hash(keys[i], size)
        while table[0, h] != -1:
            h = (h + 1) & (size - 1)
        table[0, h], table[1, h] = keys[i], i
    return table


@_jit
def index_keys(
    keys: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], int]:
    """Dense ids of non-negative ``keys`` in first-seen order, without sorting.

    Returns:
        The hash table (as :func:`table_of`, mapping a key to its id), ``ids`` (N,) and the
        number of distinct keys.
    """
    size = 16
    while size < 2 * len(keys):
        size *= 2
    table = np.full((2, size), -1, dtype=np.int64)
    ids = np.empty(len(keys), dtype=np.int64)
    n_ids = 0
    for i in range(len(keys)):
        h = _hash(keys[i], size)
        while table[0, h] != -1 and table[0, h] != keys[i]:
            h = (h + 1) & (size - 1)
        if table[0, h] == -1:
            table[0, h], table[1, h] = keys[i], n_ids
            n_ids += 1
        ids[i] = table[1, h]
    return table, ids, n_ids


@_jit
def find(table: npt.NDArray[np.int64], key: int) -> int:
    """Index of ``key`` in the table's keys, or -1."""
    size = table.shape[1]
    h = _hash(key, size)
    while table[0, h] != -1:
        if table[0, h] == key:
            return table[1, h]
        h = (h + 1) & (size - 1)
    return -1


@_jit
def adjacency_keys(
    pts: npt.NDArray[np.float64],
    nrm: npt.NDArray[np.float64],
    label: npt.NDArray[np.int64],
    radius: float,
    min_dot: float,
    n_areas: int,
) -> npt.NDArray[np.int64]:
    """Distinct keys ``i * A + j`` (``i < j``, unsorted) of adjacent areas ``i``, ``j``.

    Two areas are adjacent when some of their samples are at most ``radius`` apart and
    their normals have a dot product over ``min_dot``. Samples are binned on a grid of
    size ``radius``; each pair is tested once.
    """
    n = len(pts)
    origin = np.empty(3)
    for k in range(3):
        origin[k] = pts[:, k].min()
    ckey = np.empty(n, dtype=np.int64)
    for i in range(n):
        ckey[i] = pack(
            math.floor((pts[i, 0] - origin[0]) / radius),
            math.floor((pts[i, 1] - origin[1]) / radius),
            math.floor((pts[i, 2] - origin[2]) / radius),
        )
    table, cell_of, n_cells = index_keys(ckey)
    # points grouped by cell (counting sort, index order within a cell)
    starts = np.zeros(n_cells + 1, dtype=np.int64)
    for i in range(n):
        starts[cell_of[i] + 1] += 1
    for c in range(n_cells):
        starts[c + 1] += starts[c]
    fill = starts[:-1].copy()
    sp = np.empty((n, 6))  # points and normals in cell order
    sl = np.empty(n, dtype=np.int64)
    lab_lo = np.full(n_cells, n_areas, dtype=np.int64)
    lab_hi = np.full(n_cells, -1, dtype=np.int64)
    for i in range(n):
        c = cell_of[i]
        t = fill[c]
        fill[c] += 1
        sp[t, 0:3], sp[t, 3:6], sl[t] = pts[i], nrm[i], label[i]
        lab_lo[c], lab_hi[c] = min(lab_lo[c], label[i]), max(lab_hi[c], label[i])
    out = np.empty(1024, dtype=np.int64)
    m = 0
    r2 = radius * radius
    for cell in range(n_cells):
        t0 = starts[cell]
        c0 = math.floor((sp[t0, 0] - origin[0]) / radius)
        c1 = math.floor((sp[t0, 1] - origin[1]) / radius)
        c2 = math.floor((sp[t0, 2] - origin[2]) / radius)
        for nb in range(13, 27):  # itself and the 13 neighbours after it: each pair once
            other = find(table, pack(c0 + nb // 9 - 1, c1 + (nb // 3) % 3 - 1, c2 + nb % 3 - 1))
            if other < 0:
                continue
            lo, hi = lab_lo[cell], lab_hi[cell]
            if lo == hi and lab_lo[other] == lo and lab_hi[other] == lo:
                continue  # one area only
            for ta in range(t0, starts[cell + 1]):
                tb0 = ta + 1 if other == cell else starts[other]
                for tb in range(tb0, starts[other + 1]):
                    if sl[tb] == sl[ta]:
                        continue
                    d2 = (sp[ta, 0] - sp[tb, 0]) ** 2 + (sp[ta, 1] - sp[tb, 1]) ** 2
                    d2 += (sp[ta, 2] - sp[tb, 2]) ** 2
                    if d2 > r2:
                        continue
                    dot = sp[ta, 3] * sp[tb, 3] + sp[ta, 4] * sp[tb, 4] + sp[ta, 5] * sp[tb, 5]
                    if not dot > min_dot:
                        continue
                    if m == len(out):
                        out = np.concatenate((out, out))
                    out[m] = min(sl[ta], sl[tb]) * n_areas + max(sl[ta], sl[tb])
                    m += 1
    _, first, n_keys = index_keys(out[:m])
    distinct = np.empty(n_keys, dtype=np.int64)
    for t in range(m):
        distinct[first[t]] = out[t]
    return distinct
