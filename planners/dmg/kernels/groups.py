"""Compiled (numba) kernels: bounds of sample groups and the finger test's broad phase."""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

_jit = numba.njit(cache=True, nogil=True)


@_jit
def group_bounds(
    pts: npt.NDArray[np.float64],
    cover: npt.NDArray[np.float64],
    nrm: npt.NDArray[np.float64],
    ptr: npt.NDArray[np.int64],
) -> npt.NDArray[np.float64]:
    """Bounds of each group's samples and of every point of their sub-triangles.

    Every point the refinement makes from a sample lies within ``cover`` of it (see
    :func:`planners.dmg.kernels.bins.subtree_radius`), in the plane of normal ``n_s``, so it
    deviates from the sample by at most ``cover * sqrt(1 - (e . n_s)^2)`` along a unit
    ``e``.

    Args:
        pts: (N, 3) samples in group order, metres.
        cover: (N,) radius about each sample holding the points refined from it, metres.
        nrm: (N, 3) unit normals of the samples.
        ptr: (G + 1,) group ``b`` owns rows ``ptr[b]:ptr[b+1]`` (non-empty groups).

    Returns:
        (15, G) float64 rows: centre (0:3, mean of the samples), unit mean normal (3:6),
        radius about the centre (6), thickness along the mean normal (7), box centre
        (8:11) and box half-size (11:14) per world axis, radius about the first sample (14).
    """
    n_groups = len(ptr) - 1
    out = np.zeros((15, n_groups))
    c = np.empty(3)  # work space for one group: centre, mean normal, box
    m = np.empty(3)
    lo = np.empty(3)
    hi = np.empty(3)
    for b in range(n_groups):
        s0, s1 = ptr[b], ptr[b + 1]
        c[:] = 0.0
        m[:] = 0.0
        lo[:] = np.inf
        hi[:] = -np.inf
        for s in range(s0, s1):
            for k in range(3):
                c[k] += pts[s, k]
                m[k] += nrm[s, k]
                infl = cover[s] * math.sqrt(max(1.0 - nrm[s, k] ** 2, 0.0))
                lo[k] = min(lo[k], pts[s, k] - infl)
                hi[k] = max(hi[k], pts[s, k] + infl)
        mn = max(math.sqrt(m[0] ** 2 + m[1] ** 2 + m[2] ** 2), 1e-300)
        for k in range(3):
            c[k] /= s1 - s0
            m[k] /= mn
        radius = 0.0
        thick = 0.0
        rep_radius = 0.0
        for s in range(s0, s1):
            dx, dy, dz = pts[s, 0] - c[0], pts[s, 1] - c[1], pts[s, 2] - c[2]
            ex, ey, ez = pts[s, 0] - pts[s0, 0], pts[s, 1] - pts[s0, 1], pts[s, 2] - pts[s0, 2]
            dn = dx * m[0] + dy * m[1] + dz * m[2]
            cs = nrm[s, 0] * m[0] + nrm[s, 1] * m[1] + nrm[s, 2] * m[2]
            sin_g = math.sqrt(max(1.0 - cs * cs, 0.0))
            radius = max(radius, math.sqrt(dx * dx + dy * dy + dz * dz) + cover[s])
            thick = max(thick, abs(dn) + cover[s] * sin_g)
            rep_radius = max(rep_radius, math.sqrt(ex * ex + ey * ey + ez * ez) + cover[s])
        for k in range(3):
            out[k, b] = c[k]
            out[3 + k, b] = m[k]
            out[8 + k, b] = 0.5 * (lo[k] + hi[k])
            out[11 + k, b] = 0.5 * (hi[k] - lo[k])
        out[6, b], out[7, b], out[14, b] = radius, thick, rep_radius
    return out


@_jit
def broad_phase(
    contact: npt.NDArray[np.float64],
    n: npt.NDArray[np.float64],
    bounds: npt.NDArray[np.float64],
    geometry: npt.NDArray[np.float64],
    flags: npt.NDArray[np.bool_],
    band: npt.NDArray[np.float64],
) -> None:
    """Groups that may collide with a contact's finger (``flags``, (G,) bool, out).

    A point can only be within ``R = r - tol`` of an axis at height ``r`` if its height ``t``
    above the tangent plane satisfies ``tol < t < 2r - tol``, and within ``l + R`` of the tip
    centre. ``band`` (3, G) gets the bounds ``h_lo``, ``h_hi`` of the group's heights and the
    squared distance of its centre to the tip centre.
    """
    r, tol, length = geometry[0], geometry[1], geometry[2]
    big_r = r - tol
    off = n[0] * contact[0] + n[1] * contact[1] + n[2] * contact[2]
    tx, ty, tz = contact[0] + r * n[0], contact[1] + r * n[1], contact[2] + r * n[2]
    ax, ay, az = abs(n[0]), abs(n[1]), abs(n[2])
    for b in range(bounds.shape[1]):
        h_c = n[0] * bounds[0, b] + n[1] * bounds[1, b] + n[2] * bounds[2, b] - off
        cosang = n[0] * bounds[3, b] + n[1] * bounds[4, b] + n[2] * bounds[5, b]
        cosang = min(max(cosang, -1.0), 1.0)
        spread = bounds[6, b] * math.sqrt(1.0 - cosang * cosang) + bounds[7, b] * abs(cosang)
        h_box = n[0] * bounds[8, b] + n[1] * bounds[9, b] + n[2] * bounds[10, b] - off
        s_box = ax * bounds[11, b] + ay * bounds[12, b] + az * bounds[13, b]
        h_lo = max(h_c - spread, h_box - s_box)
        h_hi = min(h_c + spread, h_box + s_box)
        d2 = (tx - bounds[0, b]) ** 2 + (ty - bounds[1, b]) ** 2 + (tz - bounds[2, b]) ** 2
        reach = length + big_r + bounds[6, b]
        band[0, b], band[1, b], band[2, b] = h_lo, h_hi, d2
        flags[b] = (h_lo < 2.0 * r - tol) & (h_hi > tol) & (d2 < reach * reach)
