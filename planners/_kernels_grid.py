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
    """Keys ``i * A + j`` (``i < j``, repeats kept) of adjacent areas ``i``, ``j``.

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
    srt = np.argsort(ckey, kind="mergesort")
    starts = np.empty(n + 1, dtype=np.int64)
    ukeys = np.empty(n, dtype=np.int64)
    n_cells = 0
    for t in range(n):
        if t == 0 or ckey[srt[t]] != ckey[srt[t - 1]]:
            ukeys[n_cells] = ckey[srt[t]]
            starts[n_cells] = t
            n_cells += 1
    starts[n_cells] = n
    table = table_of(ukeys[:n_cells])
    out = np.empty(1024, dtype=np.int64)
    m = 0
    r2 = radius * radius
    for cell in range(n_cells):
        i0 = srt[starts[cell]]
        c0 = math.floor((pts[i0, 0] - origin[0]) / radius)
        c1 = math.floor((pts[i0, 1] - origin[1]) / radius)
        c2 = math.floor((pts[i0, 2] - origin[2]) / radius)
        for nb in range(27):
            other = find(table, pack(c0 + nb // 9 - 1, c1 + (nb // 3) % 3 - 1, c2 + nb % 3 - 1))
            if other < cell:  # each pair of cells once (and none when empty)
                continue
            for ta in range(starts[cell], starts[cell + 1]):
                i = srt[ta]
                tb0 = ta + 1 if other == cell else starts[other]
                for tb in range(tb0, starts[other + 1]):
                    j = srt[tb]
                    if label[j] == label[i]:
                        continue
                    d2 = (pts[i, 0] - pts[j, 0]) ** 2 + (pts[i, 1] - pts[j, 1]) ** 2
                    d2 += (pts[i, 2] - pts[j, 2]) ** 2
                    if d2 > r2:
                        continue
                    dot = nrm[i, 0] * nrm[j, 0] + nrm[i, 1] * nrm[j, 1] + nrm[i, 2] * nrm[j, 2]
                    if not dot > min_dot:
                        continue
                    if m == len(out):
                        out = np.concatenate((out, out))
                    out[m] = min(label[i], label[j]) * n_areas + max(label[i], label[j])
                    m += 1
    return out[:m]
