"""Compiled (numba) kernels of :mod:`planners.dmg.sampling`: sliver cutting and sample emission.

Pure functions on plain arrays, same arithmetic (operation by operation) as the numpy
formulation they replace, so the samples are the same bits.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

_jit = numba.njit(cache=True, nogil=True)


@_jit
def _d2(p: npt.NDArray[np.float64], q: npt.NDArray[np.float64]) -> float:
    """``|q - p|^2`` of two 3-vectors."""
    return (q[0] - p[0]) ** 2 + (q[1] - p[1]) ** 2 + (q[2] - p[2]) ** 2


@_jit
def _dot_diff(
    p: npt.NDArray[np.float64], a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]
) -> float:
    """``(a - p) . (b - p)``."""
    return (
        (a[0] - p[0]) * (b[0] - p[0])
        + (a[1] - p[1]) * (b[1] - p[1])
        + (a[2] - p[2]) * (b[2] - p[2])
    )


@_jit
def split_slivers(
    tri: npt.NDArray[np.float64], spacing_m: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Cut thin triangles into well-shaped ones, keeping orientation.

    Caps (an angle over 120 deg) are first split at the foot of their altitude; slivers
    (``L**2 > 3 * 2A`` and ``L > 2h``) are then cut into strips by lines parallel to their
    shortest edge, ``k = ceil(long side / max(short edge, 2h))`` strips (``2k - 1``
    triangles). Output order: the untouched triangles, then the pieces (caps: all first
    halves, then all second halves).

    Args:
        tri: (T, 3, 3) triangles, metres.
        spacing_m: Sample spacing ``h``, metres.

    Returns:
        (T', 3, 3) triangles and (T',) int64 index of the input triangle each came from.
    """
    n = len(tri)
    # --- caps: split at the altitude foot of the obtuse vertex
    is_cap = np.zeros(n, dtype=np.bool_)
    feet = np.empty((n, 3))
    first = np.empty(n, dtype=np.int64)
    for t in range(n):
        lens = np.array(
            [_d2(tri[t, 1], tri[t, 2]), _d2(tri[t, 2], tri[t, 0]), _d2(tri[t, 0], tri[t, 1])]
        )
        k = int(np.argmax(lens))
        v0, v1, v2 = tri[t, k], tri[t, (k + 1) % 3], tri[t, (k + 2) % 3]
        cosang = _dot_diff(v0, v1, v2) / math.sqrt(_d2(v0, v1) * _d2(v0, v2))
        if cosang < -0.5:
            is_cap[t] = True
            first[t] = k
            s = _dot_diff(v1, v0, v2) / _d2(v1, v2)
            for j in range(3):
                feet[t, j] = v1[j] + s * (v2[j] - v1[j])
    n_cap = int(is_cap.sum())
    mid = np.empty((n + n_cap, 3, 3))
    owner = np.empty(n + n_cap, dtype=np.int64)
    m = 0
    for t in range(n):
        if not is_cap[t]:
            mid[m], owner[m] = tri[t], t
            m += 1
    for half in range(2):
        for t in range(n):
            if is_cap[t]:
                k = first[t]
                mid[m, 0] = tri[t, k]
                mid[m, 1] = tri[t, (k + 1) % 3] if half == 0 else feet[t]
                mid[m, 2] = feet[t] if half == 0 else tri[t, (k + 2) % 3]
                owner[m] = t
                m += 1
    # --- slivers: strips parallel to the shortest edge
    n_mid = len(mid)
    strips = np.zeros(n_mid, dtype=np.int64)
    apex = np.empty(n_mid, dtype=np.int64)
    total = 0
    for t in range(n_mid):
        a, b, c = mid[t, 0], mid[t, 1], mid[t, 2]
        lens = np.array([_d2(b, c), _d2(c, a), _d2(a, b)])
        e1, e2 = b - a, c - a
        cx = e1[1] * e2[2] - e1[2] * e2[1]
        cy = e1[2] * e2[0] - e1[0] * e2[2]
        cz = e1[0] * e2[1] - e1[1] * e2[0]
        dbl = math.sqrt(cx * cx + cy * cy + cz * cz)
        l2 = lens.max()
        if l2 > 3.0 * dbl and l2 > 4.0 * spacing_m**2:
            k = int(np.argmin(lens))
            apex[t] = k
            pa, pb, pc = mid[t, k], mid[t, (k + 1) % 3], mid[t, (k + 2) % 3]
            short = math.sqrt(_d2(pb, pc))
            long_ = math.sqrt(max(_d2(pa, pb), _d2(pa, pc)))
            ks = math.ceil(long_ / max(short, 2.0 * spacing_m))
            strips[t] = min(max(ks, 1), 100_000)
            total += 2 * strips[t] - 1
    n_thin = int((strips > 0).sum())
    out = np.empty((n_mid - n_thin + total, 3, 3))
    out_owner = np.empty(n_mid - n_thin + total, dtype=np.int64)
    m = 0
    for t in range(n_mid):
        if strips[t] == 0:
            out[m], out_owner[m] = mid[t], owner[t]
            m += 1
    for t in range(n_mid):
        ks = strips[t]
        if ks == 0:
            continue
        k = apex[t]
        a, b, c = mid[t, k], mid[t, (k + 1) % 3], mid[t, (k + 2) % 3]
        kk = float(ks)
        for j in range(2 * ks - 1):
            q = (j + 1) // 2
            t0 = q / kk
            t1 = 1.0 / kk if j == 0 else (q + 1) / kk
            up = j % 2 == 1 or j == 0
            for d in range(3):
                p0 = a[d] + t0 * (b[d] - a[d])
                p1 = a[d] + t1 * (b[d] - a[d])
                q0 = a[d] + t0 * (c[d] - a[d])
                q1 = a[d] + t1 * (c[d] - a[d])
                out[m, 0, d] = p0
                out[m, 1, d] = p1 if up else q1
                out[m, 2, d] = q1 if up else q0
            out_owner[m] = owner[t]
            m += 1
    return out, out_owner


@_jit
def emit_samples(
    tri: npt.NDArray[np.float64],
    e1: npt.NDArray[np.float64],
    e2: npt.NDArray[np.float64],
    n_sub: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Sub-triangle centroids of every triangle cut ``n_sub[t]`` times per edge.

    Triangles are taken by increasing ``n_sub`` (stable), each giving its ``n_sub**2``
    centroids in :func:`planners.dmg.sampling.centroid_pattern` order; ``n_sub == 0`` gives none.

    Returns:
        ``points`` (N, 3), ``scale`` (N,) ``+-1/n`` (up/down sub-triangle) and ``tri_id``
        (N,) int64.
    """
    order = np.argsort(n_sub, kind="mergesort")
    total = 0
    for t in range(len(n_sub)):
        total += n_sub[t] * n_sub[t]
    pts = np.empty((total, 3))
    scale = np.empty(total)
    tid = np.empty(total, dtype=np.int64)
    s = 0
    for t in order:
        m = n_sub[t]
        for cell in range(m * m):
            i, j = cell // m, cell % m
            up = (i + j) < m
            fu = (i + 1.0 / 3.0) / m if up else (m - i - 1.0 / 3.0) / m
            fv = (j + 1.0 / 3.0) / m if up else (m - j - 1.0 / 3.0) / m
            for d in range(3):
                pts[s, d] = tri[t, 0, d] + fu * e1[t, d] + fv * e2[t, d]
            scale[s] = (1.0 if up else -1.0) / m
            tid[s] = t
            s += 1
    return pts, scale, tid


@_jit
def subdivide(
    tri: npt.NDArray[np.float64], spacing_m: float
) -> tuple[
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.int64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
]:
    """Subdivision count, sample weight and cover of every triangle.

    ``n_t = round(sqrt(A_t) / h)`` (half to even) for ``A_t >= h^2``; smaller triangles get
    0 or 1 by error diffusion along the triangle order (``floor(cumsum(A/h^2) + 0.5)``
    steps), a kept one standing for the area of the tiny triangles since the last kept
    (and those before the first).

    Returns:
        ``e1``, ``e2`` (T, 3) edge vectors from vertex 0, ``n`` (T,) int64, ``weight`` (T,)
        m^2 of each of its samples, ``cover`` (T,) largest centroid-to-vertex distance of
        its sub-triangles (metres).
    """
    n_tri = len(tri)
    e1 = np.empty((n_tri, 3))
    e2 = np.empty((n_tri, 3))
    area = np.empty(n_tri)
    expected = np.empty(n_tri)
    n = np.zeros(n_tri, dtype=np.int64)
    for t in range(n_tri):
        for d in range(3):
            e1[t, d] = tri[t, 1, d] - tri[t, 0, d]
            e2[t, d] = tri[t, 2, d] - tri[t, 0, d]
        cx = e1[t, 1] * e2[t, 2] - e1[t, 2] * e2[t, 1]
        cy = e1[t, 2] * e2[t, 0] - e1[t, 0] * e2[t, 2]
        cz = e1[t, 0] * e2[t, 1] - e1[t, 1] * e2[t, 0]
        area[t] = 0.5 * math.sqrt(cx * cx + cy * cy + cz * cz)
        expected[t] = area[t] / spacing_m**2
        if not expected[t] < 1.0:
            n[t] = int(np.rint(math.sqrt(expected[t])))
    weight = np.empty(n_tri)
    for t in range(n_tri):
        weight[t] = area[t] / max(n[t], 1) ** 2
    # tiny triangles: error diffusion
    acc_sum = 0.0
    prev = 0
    last_kept = -1
    pending = 0.0  # area of the tiny triangles since the last kept one
    last_tiny = -1
    kept = np.zeros(n_tri, dtype=np.bool_)
    for t in range(n_tri):
        if n[t] != 0:
            continue
        last_tiny = t
        acc_sum += expected[t]
        acc = math.floor(acc_sum + 0.5)
        weight[t] = 0.0
        if acc - prev > 0:
            if last_kept >= 0:
                weight[last_kept] = pending
                pending = 0.0
            last_kept = t
            kept[t] = True
        pending += area[t]
        prev = acc
    if last_tiny >= 0:
        if last_kept < 0:  # none kept: the last tiny one stands for them all
            last_kept = last_tiny
            kept[last_tiny] = True
        weight[last_kept] = pending
    for t in range(n_tri):
        if kept[t]:
            n[t] = 1
    cover = np.empty(n_tri)
    for t in range(n_tri):
        best = 0.0
        for k in range(3):
            d2 = 0.0
            for d in range(3):
                c = (tri[t, 0, d] + tri[t, 1, d] + tri[t, 2, d]) / 3.0
                d2 += (tri[t, k, d] - c) ** 2
            best = max(best, d2)
        cover[t] = math.sqrt(best) / max(n[t], 1)
    return e1, e2, n, weight, cover
