"""Compiled (numba) kernels of the finger collision test of :mod:`planners.dmg.finger`.

Pure functions on plain float64/int64/bool arrays, no Python objects. Every contact is
computed on its own (its row of the result depends on nothing else), so splitting the
contacts over threads gives the same bits as one serial run.

Compiled on first use and cached on disk by numba (``cache=True``: ``__pycache__`` beside
the module, or ``NUMBA_CACHE_DIR``); the very first compile of all the DMG kernels takes
tens of seconds, a fresh process then loads them in a fraction of a second.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

from planners.dmg.kernels.bins import mark_point, may_block_free, subtree_radii, subtree_radius
from planners.dmg.kernels.groups import broad_phase

_jit = numba.njit(cache=True, nogil=True)


@_jit
def free_bins(
    rows: npt.NDArray[np.int64],
    contacts: npt.NDArray[np.float64],
    frames: npt.NDArray[np.float64],
    pts: npt.NDArray[np.float64],
    cover: npt.NDArray[np.float64],
    nrm: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    ptr: npt.NDArray[np.int64],
    bounds: npt.NDArray[np.float64],
    child: npt.NDArray[np.float64],
    geometry: npt.NDArray[np.float64],
    free: npt.NDArray[np.bool_],
) -> None:
    """Clear (in place) the blocked bins of the contacts ``rows`` (see ``free_angle_masks``).

    Args:
        rows: (M,) contacts to compute (rows of ``free``).
        contacts: (A, 3) contact points, metres.
        frames: (A, 3, 3) rows ``u`` (angle 0), ``v`` (angle 90 deg) and the unit outward
            normal ``n`` of each contact.
        pts: (N, 3) samples in group order, metres.
        cover: (N,) covering radius of each sample's sub-triangle, metres.
        nrm: (N, 3) unit normals of the samples.
        edges: (N, 2, 3) edge vectors of each sample's sub-triangle, metres.
        ptr: (G + 1,) group ``b`` owns rows ``ptr[b]:ptr[b+1]`` (non-empty groups).
        bounds: (15, G) :func:`planners.dmg.kernels.groups.group_bounds` of the groups.
        child: (12,) barycentric centroid ``(u, v)`` and edge scale (+-1/2) of each of the
            4 children of a sub-triangle (3 entries per child).
        geometry: (4,) finger radius ``r``, tolerance ``tol``, length ``l`` and the target
            cover of the refinement, metres.
        free: (A, K) bool, True on entry for the rows computed; blocked bins are cleared.
    """
    n_groups = len(ptr) - 1
    flags = np.empty(n_groups, dtype=np.bool_)
    band = np.empty((3, n_groups))
    spread = subtree_radii(cover, geometry[3])
    # work space reused by every contact: candidates (G,) x 5, two levels of nodes
    work = (np.empty((n_groups, 5)), np.empty((256, 12)), np.empty((256, 12)))
    for i in range(len(rows)):
        a = rows[i]
        broad_phase(contacts[a], frames[a, 2], bounds, geometry, flags, band)
        work = _free_row(
            contacts[a], frames[a], pts, cover, spread, nrm, edges, ptr, bounds, child,
            geometry, flags, band, free[a], work,
        )  # fmt: skip


@_jit
def _free_row(
    contact: npt.NDArray[np.float64],
    frame: npt.NDArray[np.float64],
    pts: npt.NDArray[np.float64],
    cover: npt.NDArray[np.float64],
    spread: npt.NDArray[np.float64],
    nrm: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    ptr: npt.NDArray[np.int64],
    bounds: npt.NDArray[np.float64],
    child: npt.NDArray[np.float64],
    geometry: npt.NDArray[np.float64],
    flags: npt.NDArray[np.bool_],
    band: npt.NDArray[np.float64],
    row: npt.NDArray[np.bool_],
    work: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """One contact of :func:`free_bins`: clear the blocked bins of ``row`` (K,).

    Group level: each candidate group's first sample bounds the bins any of its points
    could block; groups are taken nearest first (they block most), and one that could only
    block bins blocked already is skipped. Its samples (level 0) and, level by level, the
    children of every sub-triangle that could still block a free bin
    (:func:`_refine_level`) mark exactly when made.
    """
    r, tol, length, target = geometry[0], geometry[1], geometry[2], geometry[3]
    k_bins = row.shape[0]
    res = 2.0 * math.pi / k_bins
    words = np.zeros((k_bins + 63) // 64, dtype=np.uint64)
    for k in range(k_bins):
        words[k >> 6] |= np.uint64(1) << np.uint64(k & 63)
    big_r = r - tol
    big_r2 = big_r * big_r
    ua, va, n = frame[0], frame[1], frame[2]
    tx, ty, tz = contact[0] + r * n[0], contact[1] + r * n[1], contact[2] + r * n[2]
    n_groups = len(flags)
    # candidate groups: first sample's (x, y), conservative R'^2, group, squared distance
    reach, cur, nxt = work
    n_cand = 0
    for b in range(n_groups):
        if not flags[b]:
            continue
        s = ptr[b]
        rx, ry, rz = pts[s, 0] - tx, pts[s, 1] - ty, pts[s, 2] - tz
        ga = rx * ua[0] + ry * ua[1] + rz * ua[2]
        gb = rx * va[0] + ry * va[1] + rz * va[2]
        gw = rx * n[0] + ry * n[1] + rz * n[2]
        # every point x of the group: |x - first| <= bounds[14] (so within R of the axis
        # only if the first is within R + bounds[14]), height above the axis plane within
        # [h_lo - r, h_hi - r]
        low = max(max(band[0, b] - r, r - band[1, b]), 0.0)
        r_in = min(
            math.sqrt(max(big_r2 - low * low, 0.0)) + bounds[14, b],
            math.sqrt(max((big_r + bounds[14, b]) ** 2 - gw * gw, 0.0)),
        )
        if r_in > 0.0:
            reach[n_cand, 0], reach[n_cand, 1], reach[n_cand, 2] = ga, gb, r_in * r_in
            reach[n_cand, 3] = b
            reach[n_cand, 4] = band[2, b]
            n_cand += 1
    # level 0, nearest groups first (they block most, so farther ones are often skipped):
    # the samples in the band (x, y, height, e1, e2, rho, sin t, azimuth per row)
    n_cur = 0
    by_distance = np.argsort(reach[:n_cand, 4])
    for i in by_distance:
        if not may_block_free(
            words, reach[i, 0], reach[i, 1], reach[i, 2], length, res, k_bins, math.nan
        ):
            continue
        b = int(reach[i, 3])
        for s in range(ptr[b], ptr[b + 1]):
            rx, ry, rz = pts[s, 0] - tx, pts[s, 1] - ty, pts[s, 2] - tz
            wn = rx * n[0] + ry * n[1] + rz * n[2]
            sp = spread[s]
            if not abs(wn) < big_r + sp:  # (sin t <= 1) cheap reject first
                continue
            cs = nrm[s, 0] * n[0] + nrm[s, 1] * n[1] + nrm[s, 2] * n[2]
            sin_t = math.sqrt(max(1.0 - cs * cs, 0.0))
            far = length + big_r + sp
            if not (abs(wn) < big_r + sp * sin_t and rx * rx + ry * ry + rz * rz < far * far):
                continue
            x = rx * ua[0] + ry * ua[1] + rz * ua[2]
            y = rx * va[0] + ry * va[1] + rz * va[2]
            rho = cover[s]
            refine = rho > target and abs(wn) - sp * sin_t < big_r
            alpha = math.atan2(y, x) if refine else math.nan
            if not mark_point(words, x, y, wn, big_r2, length, res, k_bins, alpha):
                row[:] = False
                return reach, cur, nxt
            if not refine:
                continue
            if n_cur == len(cur):
                cur = _grow(cur)
            cur[n_cur, 0], cur[n_cur, 1], cur[n_cur, 2] = x, y, wn
            for k in range(2):
                ex, ey, ez = edges[s, k, 0], edges[s, k, 1], edges[s, k, 2]
                cur[n_cur, 3 + 3 * k] = ex * ua[0] + ey * ua[1] + ez * ua[2]
                cur[n_cur, 4 + 3 * k] = ex * va[0] + ey * va[1] + ez * va[2]
                cur[n_cur, 5 + 3 * k] = ex * n[0] + ey * n[1] + ez * n[2]
            cur[n_cur, 9], cur[n_cur, 10], cur[n_cur, 11] = rho, sin_t, alpha
            n_cur += 1
    while n_cur > 0:
        if len(nxt) < 4 * n_cur:
            nxt = np.empty((4 * n_cur, 12))
        n_cur = _refine_level(words, cur, n_cur, nxt, child, big_r, length, target, res, k_bins)
        cur, nxt = nxt, cur
    for k in range(k_bins):
        row[k] = (words[k >> 6] >> np.uint64(k & 63)) & np.uint64(1) != 0
    return reach, cur, nxt


@_jit
def _grow(buf: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """A copy of ``buf`` (M, C) with room for twice the rows."""
    out = np.empty((2 * buf.shape[0], buf.shape[1]))
    out[: buf.shape[0]] = buf
    return out


@_jit
def _refine_level(
    words: npt.NDArray[np.uint64],
    cur: npt.NDArray[np.float64],
    n_cur: int,
    nxt: npt.NDArray[np.float64],
    child: npt.NDArray[np.float64],
    big_r: float,
    length: float,
    target: float,
    res: float,
    k_bins: int,
) -> int:
    """Refine the sub-triangles ``cur[:n_cur]`` (rows as level 0) that may block a free bin.

    Every point the refinement will ever make below a sub-triangle of cover ``rho`` lies
    within ``s = subtree_radius(rho, target)`` of its centroid, in a plane at angle ``t`` to
    the tangent plane: it has height ``>= |wn| - s sin t`` and in-plane distance to the
    axis ``>=`` the centroid's minus ``s``; it is also within ``R`` of the axis only if the
    centroid is within ``R + s``. So it can only block inside the interval for the in-plane
    radius ``min(sqrt(R^2 - (|wn| - s sin t)_+^2) + s, sqrt((R + s)^2 - wn^2))``. When that
    has a free bin, the 4 children (half the cover) that reach the band mark exactly; those
    still coarser than ``target`` and in the band make the next level.

    Returns:
        The count of the next level's rows, written to ``nxt`` (room for ``4 n_cur``); 0
        once every bin is blocked.
    """
    big_r2 = big_r * big_r
    n_nxt = 0
    for i in range(n_cur):
        x, y, wn, rho, sin_t = cur[i, 0], cur[i, 1], cur[i, 2], cur[i, 9], cur[i, 10]
        e1x, e1y, e1z, e2x, e2y, e2z = (
            cur[i, 3],
            cur[i, 4],
            cur[i, 5],
            cur[i, 6],
            cur[i, 7],
            cur[i, 8],
        )
        spread = subtree_radius(rho, target)
        low = max(abs(wn) - spread * sin_t, 0.0)
        r_in = min(
            math.sqrt(big_r2 - low * low) + spread,
            math.sqrt(max((big_r + spread) ** 2 - wn * wn, 0.0)),
        )
        if not may_block_free(words, x, y, r_in * r_in, length, res, k_bins, cur[i, 11]):
            continue
        ox = x - (e1x + e2x) / 3.0
        oy = y - (e1y + e2y) / 3.0
        oz = wn - (e1z + e2z) / 3.0
        half_rho = rho / 2
        half_spread = subtree_radius(half_rho, target)
        for k in range(4):
            cu, cv, sc = child[3 * k], child[3 * k + 1], child[3 * k + 2]
            cz = oz + cu * e1z + cv * e2z
            if not abs(cz) < big_r + half_spread * sin_t:
                continue
            cx = ox + cu * e1x + cv * e2x
            cy = oy + cu * e1y + cv * e2y
            refine = half_rho > target and abs(cz) - half_spread * sin_t < big_r
            alpha = math.atan2(cy, cx) if refine else math.nan
            # the middle (reflected) child's centroid is the parent's, marked already
            if sc > 0.0 and not mark_point(words, cx, cy, cz, big_r2, length, res, k_bins, alpha):
                return 0
            if not refine:
                continue
            nxt[n_nxt, 0], nxt[n_nxt, 1], nxt[n_nxt, 2] = cx, cy, cz
            nxt[n_nxt, 3], nxt[n_nxt, 4], nxt[n_nxt, 5] = e1x * sc, e1y * sc, e1z * sc
            nxt[n_nxt, 6], nxt[n_nxt, 7], nxt[n_nxt, 8] = e2x * sc, e2y * sc, e2z * sc
            nxt[n_nxt, 9], nxt[n_nxt, 10], nxt[n_nxt, 11] = half_rho, sin_t, alpha
            n_nxt += 1
    return n_nxt
