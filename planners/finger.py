"""Angular components (Algorithm 4): collision-free finger angles at each contact area.

Finger model: a capsule of radius ``r = finger_radius_m`` whose axis segment starts at the
fingertip centre ``c = p + r n`` (``p`` the contact, ``n`` the outward unit normal; the rounded
end is the hemispherical fingertip touching ``p``) and runs ``l = finger_length_m`` along the
in-plane direction ``d(phi) = cos(phi) u + sin(phi) v``, where ``(u, v)`` is the tangent basis
of :func:`tangent_basis` (the component frame's y and z axes projected onto the area's
tangent plane). Angle bin ``k`` is ``phi = k * angle_res_rad``.

Collision: some surface sample at distance ``< R = r - tol`` from the axis segment
(``tol = collision_tolerance_m``). Since the samples lie on the surface, nothing farther than
``R`` from the axis is ever a collision. With samples of covering radius ``rho`` (every point
of the surface within ``rho`` of a sample; here the collision samples are the segmentation
samples refined ``m`` times, ``rho = covering_radius_m / m <= collision_spacing``), any
surface that comes closer than ``R - rho`` to the axis, i.e. intrudes deeper than
``tol + rho`` into the finger, is always detected.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from planners.params import DmgParams
from planners.sampling import SurfaceSamples

#: Target spacing of the collision samples as a fraction of the finger radius.
COLLISION_SPACING_PER_RADIUS = 1.0 / 3.0


def tangent_basis(
    normals: npt.NDArray[np.float64], frames: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """In-plane finger axes of each area: the component frame projected on its tangent plane.

    ``u`` is the frame's y axis projected onto the plane orthogonal to ``n`` and normalised
    (the z axis is used, ``u = v x n``, when y is within ~6 deg of ``n``); ``v = n x u``. When
    ``n`` equals the frame's x axis, ``(u, v)`` are exactly the frame's ``(y, z)``.

    Args:
        normals: (A, 3) unit outward normals.
        frames: (A, 3, 3) component frames, rows x, y, z.

    Returns:
        ``u`` (A, 3) and ``v`` (A, 3), unit, orthogonal to ``n`` and to each other.
    """
    y, z = frames[:, 1], frames[:, 2]
    yp = y - (y * normals).sum(1, keepdims=True) * normals
    zp = z - (z * normals).sum(1, keepdims=True) * normals
    yn = np.linalg.norm(yp, axis=1, keepdims=True)
    zn = np.linalg.norm(zp, axis=1, keepdims=True)
    use_y = yn > 0.1
    u_from_z = np.cross(zp / np.maximum(zn, 1e-300), normals)
    u = np.where(use_y, yp / np.maximum(yn, 1e-300), u_from_z)
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(normals, u)
    return u, v


def finger_directions(
    normal: npt.NDArray[np.float64], frame: npt.NDArray[np.float64], n_angles: int
) -> npt.NDArray[np.float64]:
    """(K, 3) unit finger directions ``d(phi_k)`` of one area (normal (3,), frame (3, 3))."""
    u, v = tangent_basis(normal[None, :], frame[None, :, :])
    phi = np.arange(n_angles) * (2.0 * math.pi / n_angles)
    return np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v


def free_angle_masks(
    contacts: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    frames: npt.NDArray[np.float64],
    samples: SurfaceSamples,
    groups: tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]],
    params: DmgParams,
    subdiv: int | None = None,
) -> npt.NDArray[np.bool_]:
    """Free finger angles at every contact (Algorithm 4, exact for the samples).

    Broad phase: the samples are in groups (e.g. the areas); a group is skipped for a contact
    when a bound on its samples' heights above the contact's tangent plane misses
    ``(tol, 2r - tol)`` or it is beyond ``l + R`` of the tip centre. A point can only be within
    ``R = r - tol`` of an axis lying at height ``r`` if its height ``t`` satisfies
    ``|t - r| < R``, i.e. ``tol < t < 2r - tol``, and within ``l + R`` of ``c``; so skipped
    points never collide. Narrow phase: each remaining sample (refined ``subdiv`` times)
    blocks the bins within an analytic half-width of its azimuth (see
    :func:`_blocked_half_width`), marked with the 0/360 wrap-around.

    Args:
        contacts: (A, 3) contact points ``p``, metres.
        normals: (A, 3) unit outward normals ``n``.
        frames: (A, 3, 3) component frame of each area (rows x, y, z).
        samples: The surface samples (the object).
        groups: ``(order, ptr)``: group ``b`` owns samples ``order[ptr[b]:ptr[b+1]]``.
        params: Finger length/radius, tolerance, angle resolution.
        subdiv: Collision refinement ``m`` of every sample; by default each sample is
            refined ``ceil(cover / (r * COLLISION_SPACING_PER_RADIUS))`` times.

    Returns:
        (A, K) bool, True where the finger is free.
    """
    n_areas = len(contacts)
    k_bins = params.n_angles
    r = params.finger_radius_m
    tol = params.collision_tolerance_m
    big_r = r - tol
    length = params.finger_length_m
    target = r * COLLISION_SPACING_PER_RADIUS
    u, v = tangent_basis(normals, frames)
    tips = contacts + r * normals
    free = np.ones((n_areas, k_bins), dtype=bool)
    order, ptr = groups
    gsize = np.diff(ptr)
    nonempty = np.flatnonzero(gsize > 0)
    if len(nonempty) == 0 or n_areas == 0:
        return free
    starts = ptr[:-1][nonempty]
    gsize = gsize[nonempty]
    gpts = samples.points[order]
    gcov = samples.cover[order]
    gsn = samples.normals[order]
    # ---- group bounds valid for the children too: a child is within ``cover`` of its
    # parent, in the plane of the parent's sub-triangle (normal ``n_s``), so it deviates
    # from the parent by at most ``cover * sqrt(1 - (e . n_s)^2)`` along any unit ``e``.
    infl = gcov[:, None] * np.sqrt(np.maximum(1.0 - gsn**2, 0.0))  # per world axis
    lo_box = np.minimum.reduceat(gpts - infl, starts, axis=0)
    hi_box = np.maximum.reduceat(gpts + infl, starts, axis=0)
    centre = np.add.reduceat(gpts, starts, axis=0) / gsize[:, None]
    gnorm = np.add.reduceat(gsn, starts, axis=0)
    gnorm /= np.maximum(np.linalg.norm(gnorm, axis=1, keepdims=True), 1e-300)
    gid = np.repeat(np.arange(len(gsize)), gsize)
    rel = gpts - centre[gid]
    radius = np.maximum.reduceat(np.sqrt((rel**2).sum(1)) + gcov, starts)
    sin_g = np.sqrt(np.maximum(1.0 - (gsn * gnorm[gid]).sum(1) ** 2, 0.0))
    thick = np.maximum.reduceat(np.abs((rel * gnorm[gid]).sum(1)) + gcov * sin_g, starts)
    # ---- broad phase, dense (contacts x groups): height band and reach
    off = (normals * contacts).sum(1)[:, None]
    h_c = normals @ centre.T - off
    cosang = np.clip(normals @ gnorm.T, -1.0, 1.0)
    spread = radius * np.sqrt(1.0 - cosang**2) + thick * np.abs(cosang)
    box_c, box_h = 0.5 * (lo_box + hi_box), 0.5 * (hi_box - lo_box)
    h_box = normals @ box_c.T - off
    s_box = np.abs(normals) @ box_h.T
    h_lo = np.maximum(h_c - spread, h_box - s_box)
    h_hi = np.minimum(h_c + spread, h_box + s_box)
    d2 = (tips**2).sum(1)[:, None] + (centre**2).sum(1)[None, :] - 2.0 * tips @ centre.T
    reach = length + big_r + radius
    cand = (h_lo < 2.0 * r - tol) & (h_hi > tol) & (d2 < reach**2)
    ca, cb = np.nonzero(cand)
    if len(ca) == 0:
        return free
    # ---- expand to parent samples (which lie on the surface too)
    sizes = gsize[cb]
    pa = np.repeat(ca, sizes)
    first = np.repeat(starts[cb] - np.cumsum(sizes) + sizes, sizes)
    pos = first + np.arange(len(pa))
    rel = gpts[pos] - tips[pa]
    rho = gcov[pos]
    wn = (rel * normals[pa]).sum(1)  # height above the axis plane
    rho_h = rho * np.sqrt(np.maximum(1.0 - (gsn[pos] * normals[pa]).sum(1) ** 2, 0.0))
    keep = (np.abs(wn) < big_r + rho_h) & ((rel**2).sum(1) < (length + big_r + rho) ** 2)
    pa, pos, rel, rho, wn, rho_h = pa[keep], pos[keep], rel[keep], rho[keep], wn[keep], rho_h[keep]
    res = 2.0 * math.pi / k_bins
    ua, va = (rel * u[pa]).sum(1), (rel * v[pa]).sum(1)
    # pass 1: the parents themselves, exactly
    _mark(free, *_intervals(pa, ua, va, big_r**2 - wn**2, length, res, k_bins))
    # pass 2: a child blocking phi has height |wn_c| >= |wn| - rho_h and in-plane distance
    # to the axis >= the parent's minus rho; so it blocks only inside the parent's interval
    # for the in-plane radius sqrt(R^2 - (|wn| - rho_h)_+^2) + rho. Refine only parents
    # whose such interval still has a free bin.
    low = np.maximum(np.abs(wn) - rho_h, 0.0)
    r_in = np.sqrt(np.maximum(big_r**2 - low**2, 0.0)) + rho
    ia, lo_m, span = _intervals(pa, ua, va, r_in**2, length, res, k_bins)
    sel = np.flatnonzero(span > 0)
    sel = sel[_has_free(free, ia[sel], lo_m[sel], span[sel])]
    if len(sel) == 0:
        return free
    pa, ps, rho = pa[sel], order[pos[sel]], rho[sel]
    # pass 3: children of those parents, m = ceil(cover / target) times refined
    msub = np.maximum(np.ceil(rho / target - 1e-9), 1).astype(np.int64)
    if subdiv is not None:
        msub[:] = subdiv
    for mval in np.unique(msub):
        pick = msub == mval
        pts = samples.refine(int(mval), ps[pick])
        ca_ = np.repeat(pa[pick], int(mval) ** 2)
        rel = pts - tips[ca_]
        wn = (rel * normals[ca_]).sum(1)
        ok = np.abs(wn) < big_r
        ca_, rel, wn = ca_[ok], rel[ok], wn[ok]
        ua, va = (rel * u[ca_]).sum(1), (rel * v[ca_]).sum(1)
        _mark(free, *_intervals(ca_, ua, va, big_r**2 - wn**2, length, res, k_bins))
    return free


def _intervals(
    pa: npt.NDArray[np.int64],
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    rp2: npt.NDArray[np.float64],
    length: float,
    res: float,
    k_bins: int,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Blocked bin intervals of in-plane points ``(a, b)`` (``rp2 = R'^2``) of contacts ``pa``.

    Returns:
        ``(pa, first, span)`` of the points that block something: bins
        ``first, ..., first + span - 1`` (mod K) are blocked; ``span == K`` blocks all.
    """
    hit = rp2 > 0.0
    pa, a, b, rp2 = pa[hit], a[hit], b[hit], rp2[hit]
    half = _blocked_half_width(a * a + b * b, rp2, length)
    hit = half >= 0.0
    pa, half = pa[hit], half[hit]
    alpha = np.arctan2(b[hit], a[hit])
    lo = np.floor((alpha - half) / res).astype(np.int64) + 1
    hi = np.ceil((alpha + half) / res).astype(np.int64) - 1
    span = np.minimum(hi - lo + 1, k_bins)
    some = span > 0
    return pa[some], np.mod(lo[some], k_bins), span[some]


def _mark(
    free: npt.NDArray[np.bool_],
    pa: npt.NDArray[np.int64],
    first: npt.NDArray[np.int64],
    span: npt.NDArray[np.int64],
) -> None:
    """Clear (in place) the bins ``first .. first+span-1`` (mod K) of rows ``pa``."""
    if len(pa) == 0:
        return
    n_rows, k_bins = free.shape
    width = 2 * k_bins + 1
    base = pa * width
    diff = np.bincount(base + first, minlength=n_rows * width) - np.bincount(
        base + first + span, minlength=n_rows * width
    )
    cover = np.cumsum(diff.reshape(n_rows, width), axis=1)
    free &= (cover[:, :k_bins] + cover[:, k_bins : 2 * k_bins]) == 0


def _has_free(
    free: npt.NDArray[np.bool_],
    pa: npt.NDArray[np.int64],
    first: npt.NDArray[np.int64],
    span: npt.NDArray[np.int64],
) -> npt.NDArray[np.bool_]:
    """Whether rows ``pa`` have a free bin in ``first .. first+span-1`` (mod K)."""
    k_bins = free.shape[1]
    csum = np.zeros((free.shape[0], 2 * k_bins + 1), dtype=np.int64)
    np.cumsum(np.concatenate([free, free], axis=1), axis=1, out=csum[:, 1:])
    return np.asarray(csum[pa, first + span] - csum[pa, first] > 0)


def _blocked_half_width(
    rho2: npt.NDArray[np.float64], rp2: npt.NDArray[np.float64], length: float
) -> npt.NDArray[np.float64]:
    """Half-width (radians) of the blocked azimuths of points, or -1 when none is blocked.

    In the axis plane, a point at distance ``rho`` from the tip centre and azimuth ``alpha``
    is within ``R'`` (``R'^2 = R^2 - height^2``) of the segment from the tip centre along
    ``phi`` of length ``l`` iff ``|phi - alpha| < delta`` with (the distance grows with
    ``|phi - alpha|``):

    - ``rho < R'``: every angle (``delta = pi``, returned as ``2*pi``);
    - ``rho^2 <= l^2 + R'^2``: the nearest point is on the side, ``rho sin(delta) = R'``;
    - ``rho < l + R'``: the nearest point is the end cap,
      ``cos(delta) = (rho^2 + l^2 - R'^2) / (2 rho l)``;
    - otherwise nothing.
    """
    out = np.full(rho2.shape, -1.0)
    inside = rho2 < rp2
    out[inside] = 2.0 * math.pi
    side = ~inside & (rho2 <= length**2 + rp2)
    out[side] = np.arcsin(np.sqrt(rp2[side] / rho2[side]))
    rho = np.sqrt(rho2)
    cap = ~inside & ~side & (rho < length + np.sqrt(np.maximum(rp2, 0.0)))
    c = (rho2[cap] + length**2 - rp2[cap]) / (2.0 * rho[cap] * length)
    out[cap] = np.arccos(np.clip(c, -1.0, 1.0))
    return out
