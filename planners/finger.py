"""Angular components (Algorithm 4): collision-free finger angles at each contact area.

Finger model: a capsule of radius ``r = finger_radius_m`` whose axis segment starts at the
fingertip centre ``c = p + r n`` (``p`` the contact, ``n`` the outward unit normal; the rounded
end is the hemispherical fingertip touching ``p``) and runs ``l = finger_length_m`` along the
in-plane direction ``d(phi) = cos(phi) u + sin(phi) v``, where ``(u, v)`` is the tangent basis
of :func:`tangent_basis` (the component frame's y and z axes projected onto the area's
tangent plane). Angle bin ``k`` is ``phi = k * angle_res_rad``.

Collision: some surface point at distance ``< R = r - tol`` from the axis segment
(``tol = collision_tolerance_m``), tested on sub-triangle centroids of the sampling. Since
the tested points lie on the surface, nothing farther than ``R`` from the axis is ever a
collision. Every sub-triangle that could reach a still-free angle is refined (4 children,
half the cover) until its cover (centroid-to-vertex distance) is at most
``rho = r * COLLISION_SPACING_PER_RADIUS`` (1 mm for r = 3 mm); so any sampled surface that
comes closer than ``R - rho`` to the axis, i.e. intrudes deeper than ``tol + rho`` (1.5 mm)
into the finger, is always detected. (Triangles too small to get a sample at all, see
:func:`planners.sampling.sample_surface`, are not tested.)
"""

from __future__ import annotations

import itertools
import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.params import DmgParams
from planners.sampling import SurfaceSamples, centroid_pattern

#: Target spacing of the collision samples as a fraction of the finger radius.
COLLISION_SPACING_PER_RADIUS = 1.0 / 3.0

#: Contacts are split over up to this many threads (numpy releases the GIL) from this many.
_MAX_WORKERS = 2
_PARALLEL_MIN_CONTACTS = 160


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
) -> npt.NDArray[np.bool_]:
    """Free finger angles at every contact (Algorithm 4, exact for the samples).

    Broad phase: the samples are in groups (e.g. the areas); a group is skipped for a contact
    when a bound on its samples' heights above the contact's tangent plane misses
    ``(tol, 2r - tol)`` or it is beyond ``l + R`` of the tip centre. A point can only be within
    ``R = r - tol`` of an axis lying at height ``r`` if its height ``t`` satisfies
    ``|t - r| < R``, i.e. ``tol < t < 2r - tol``, and within ``l + R`` of ``c``; so skipped
    points never collide. Narrow phase: each remaining sample (a point on the surface) blocks
    the bins within an analytic half-width of its azimuth (:func:`_blocked_half_width`),
    marked with the 0/360 wrap-around; a sample whose sub-triangle could still block a free
    bin is replaced by its 4 half-size children (adaptive refinement) until its cover is at
    most ``r * COLLISION_SPACING_PER_RADIUS``.

    Args:
        contacts: (A, 3) contact points ``p``, metres.
        normals: (A, 3) unit outward normals ``n``.
        frames: (A, 3, 3) component frame of each area (rows x, y, z).
        samples: The surface samples (the object).
        groups: ``(order, ptr)``: group ``b`` owns samples ``order[ptr[b]:ptr[b+1]]``.
        params: Finger length/radius, tolerance, angle resolution.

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
    order, ptr = groups
    gsize = np.diff(ptr)
    nonempty = np.flatnonzero(gsize > 0)
    if len(nonempty) == 0 or n_areas == 0:
        return np.ones((n_areas, k_bins), dtype=bool)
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
    contacts_all, normals_all, tips_all, u_all, v_all = contacts, normals, tips, u, v

    def run(sl: slice) -> npt.NDArray[np.bool_]:
        contacts, normals, tips = contacts_all[sl], normals_all[sl], tips_all[sl]
        u, v = u_all[sl], v_all[sl]
        free = np.ones((len(contacts), k_bins), dtype=bool)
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
        res = 2.0 * math.pi / k_bins
        big_r2 = big_r**2
        # ---- group level: each group's first sample (a surface point) blocks exactly; a
        # group whose points could only block bins that are blocked already is skipped
        rep = gpts[starts]
        rel = np.take(rep, cb, axis=0) - np.take(tips, ca, axis=0)
        ga = _rowdot(rel, np.take(u, ca, axis=0))
        gb = _rowdot(rel, np.take(v, ca, axis=0))
        gw = _rowdot(rel, np.take(normals, ca, axis=0))
        _mark(free, *_intervals(ca, ga, gb, big_r2 - gw**2, length, res, k_bins))
        # every point x of group b: |x - rep| <= rep_radius, height above the axis plane
        # within [h_lo - r, h_hi - r]
        rep_radius = np.maximum.reduceat(
            np.sqrt(_rowdot(gpts - rep[gid], gpts - rep[gid])) + gcov, starts
        )
        low = np.maximum(np.maximum(h_lo[ca, cb] - r, r - h_hi[ca, cb]), 0.0)
        r_in = np.sqrt(np.maximum(big_r2 - low**2, 0.0)) + rep_radius[cb]
        ia, lo_m, span = _intervals(np.arange(len(ca)), ga, gb, r_in**2, length, res, k_bins)

        def expand(
            ca: npt.NDArray[np.int64], cb: npt.NDArray[np.int64]
        ) -> tuple[npt.NDArray[Any], ...]:
            """Parent samples of (contact, group) pairs in the band, in local frames."""
            sizes = gsize[cb]
            pa = np.repeat(ca, sizes)
            first = np.repeat(starts[cb] - np.cumsum(sizes) + sizes, sizes)
            pos = first + np.arange(len(pa))
            rel = np.take(gpts, pos, axis=0) - np.take(tips, pa, axis=0)
            na = np.take(normals, pa, axis=0)
            rho = np.take(gcov, pos)
            wn = _rowdot(rel, na)  # height above the axis plane
            sin_t = np.sqrt(np.maximum(1.0 - _rowdot(np.take(gsn, pos, axis=0), na) ** 2, 0.0))
            keep = (np.abs(wn) < big_r + rho * sin_t) & (
                _rowdot(rel, rel) < (length + big_r + rho) ** 2
            )
            idx = np.flatnonzero(keep)
            pa, rel, rho, wn, sin_t, na = pa[idx], rel[idx], rho[idx], wn[idx], sin_t[idx], na[idx]
            ps = np.take(order, pos[idx])
            # in each contact's local frame (u, v, n) about its tip centre
            ua, va = np.take(u, pa, axis=0), np.take(v, pa, axis=0)
            tri = samples.sub_triangle[ps]
            scale = samples.sub_scale[ps][:, None]
            e1 = np.take(samples.tri_edge1, tri, axis=0) * scale
            e2 = np.take(samples.tri_edge2, tri, axis=0) * scale
            loc = np.stack([_rowdot(rel, ua), _rowdot(rel, va), wn], axis=1)  # (M, 3)
            e1 = np.stack([_rowdot(e1, ua), _rowdot(e1, va), _rowdot(e1, na)], axis=1)
            e2 = np.stack([_rowdot(e2, ua), _rowdot(e2, va), _rowdot(e2, na)], axis=1)
            # these points lie on the surface: exact collisions
            rho2 = loc[:, 0] ** 2 + loc[:, 1] ** 2
            alpha = np.arctan2(loc[:, 1], loc[:, 0])
            half = _blocked_half_width(rho2, big_r2 - wn**2, length)
            _mark(free, *_bins(pa, alpha, half, res, k_bins))
            return pa, loc, e1, e2, rho, sin_t, rho2, alpha

        # near groups first: their exact marks often make the farther groups' possible
        # bins all blocked, and those are then skipped
        live = _has_free(free, ca[ia], lo_m, span)
        close = d2[ca[ia], cb[ia]] < (0.5 * (length + big_r)) ** 2
        first_pass = ia[live & close]
        parts = [expand(ca[first_pass], cb[first_pass])]
        later = np.flatnonzero(live & ~close)
        later = later[_has_free(free, ca[ia[later]], lo_m[later], span[later])]
        parts.append(expand(ca[ia[later]], cb[ia[later]]))
        pa, loc, e1, e2, rho, sin_t, rho2, alpha = (
            np.concatenate(z) for z in zip(*parts, strict=True)
        )
        uv, up = centroid_pattern(2)
        sign4 = np.where(up, 0.5, -0.5)
        while True:
            wn = loc[:, 2]
            # A point of this one's sub-triangle (within rho, in a plane at angle t to the
            # tangent plane) has height >= |wn| - rho sin t and in-plane distance to the axis
            # >= this one's minus rho: it can only block inside the interval for the in-plane
            # radius sqrt(R^2 - (|wn| - rho sin t)_+^2) + rho. Refine (4 children, half the
            # cover) while that interval still has a free bin and rho > target.
            low = np.maximum(np.abs(wn) - rho * sin_t, 0.0)
            cnd = np.flatnonzero((rho > target) & (low < big_r))
            if len(cnd) == 0:
                break
            r_in = np.sqrt(big_r2 - low[cnd] ** 2) + rho[cnd]
            half = _blocked_half_width(rho2[cnd], r_in**2, length)
            ia, lo_m, span = _bins(cnd, alpha[cnd], half, res, k_bins)
            sel = ia[_has_free(free, pa[ia], lo_m, span)]
            if len(sel) == 0:
                break
            e1s, e2s = e1[sel], e2[sel]
            origin = loc[sel] - (e1s + e2s) / 3.0
            loc = (
                origin[:, None, :]
                + uv[None, :, 0, None] * e1s[:, None, :]
                + uv[None, :, 1, None] * e2s[:, None, :]
            ).reshape(-1, 3)
            sign_col = np.tile(sign4, len(sel))[:, None]
            e1 = np.repeat(e1s, 4, axis=0)
            e1 *= sign_col
            e2 = np.repeat(e2s, 4, axis=0)
            e2 *= sign_col
            pa, rho, sin_t = (
                np.repeat(pa[sel], 4),
                np.repeat(rho[sel] / 2, 4),
                np.repeat(sin_t[sel], 4),
            )
            near = np.abs(loc[:, 2]) < big_r + rho * sin_t
            if not near.all():
                k = np.flatnonzero(near)
                pa, rho, sin_t, loc, e1, e2 = pa[k], rho[k], sin_t[k], loc[k], e1[k], e2[k]
            wn = loc[:, 2]
            rho2 = loc[:, 0] ** 2 + loc[:, 1] ** 2
            alpha = np.arctan2(loc[:, 1], loc[:, 0])
            half = _blocked_half_width(rho2, big_r2 - wn**2, length)
            _mark(free, *_bins(pa, alpha, half, res, k_bins))
        return free

    # contacts are independent: split them over the cores for large inputs (each chunk's
    # result is the same as in one run, so the output does not depend on the split)
    workers = min(_MAX_WORKERS, os.cpu_count() or 1)
    if workers < 2 or n_areas < _PARALLEL_MIN_CONTACTS:
        return run(slice(0, n_areas))
    bounds = np.linspace(0, n_areas, workers + 1).astype(int)
    with ThreadPoolExecutor(workers) as pool:
        parts = list(pool.map(run, [slice(lo, hi) for lo, hi in itertools.pairwise(bounds)]))
    return np.concatenate(parts, axis=0)


def _rowdot(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Row-wise dot products of (M, 3) arrays."""
    return np.einsum("ij,ij->i", a, b)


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
    half = _blocked_half_width(a * a + b * b, rp2, length)
    return _bins(pa, np.arctan2(b, a), half, res, k_bins)


def _bins(
    pa: npt.NDArray[np.int64],
    alpha: npt.NDArray[np.float64],
    half: npt.NDArray[np.float64],
    res: float,
    k_bins: int,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """``(pa, first, span)`` of the bins strictly within ``half`` of ``alpha`` (none if < 0)."""
    lo = np.floor((alpha - half) / res).astype(np.int64) + 1
    hi = np.ceil((alpha + half) / res).astype(np.int64) - 1
    span = np.minimum(hi - lo + 1, k_bins)
    some = np.flatnonzero(span > 0)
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
    rho = np.sqrt(rho2)
    side = rho2 <= length**2 + rp2
    # cos(delta) on the side (rho sin(delta) = R') or at the end cap (law of cosines)
    cosd = np.where(
        side,
        np.sqrt(np.maximum(rho2 - rp2, 0.0)) / np.maximum(rho, 1e-300),
        (rho2 + length**2 - rp2) / (2.0 * length * np.maximum(rho, 1e-300)),
    )
    out = np.where(cosd < 1.0, np.arccos(np.clip(cosd, -1.0, 1.0)), -1.0)
    return np.where(rho2 < rp2, 2.0 * math.pi, out)
