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
from planners.segmentation import group_sums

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


def collision_subdivision(samples: SurfaceSamples, params: DmgParams) -> int:
    """Refinement factor ``m`` of the collision samples (see the module docstring)."""
    target = params.finger_radius_m * COLLISION_SPACING_PER_RADIUS
    return max(1, math.ceil(samples.covering_radius_m / target - 1e-9))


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
        subdiv: Collision refinement ``m``; default :func:`collision_subdivision`.

    Returns:
        (A, K) bool, True where the finger is free.
    """
    n_areas = len(contacts)
    k_bins = params.n_angles
    r = params.finger_radius_m
    tol = params.collision_tolerance_m
    big_r = r - tol
    length = params.finger_length_m
    m = collision_subdivision(samples, params) if subdiv is None else subdiv
    rho_c = samples.covering_radius_m if m > 1 else 0.0
    u, v = tangent_basis(normals, frames)
    tips = contacts + r * normals
    order, ptr = groups
    gsize = np.diff(ptr)
    gpts = samples.points[order]
    n_groups = len(gsize)
    gid = np.repeat(np.arange(n_groups), gsize)
    # ---- group bounds: centre, mean normal, radius, thickness (from the parents)
    cnt = np.maximum(gsize, 1)
    centre = group_sums(gid, gpts, n_groups) / cnt[:, None]
    gnorm = group_sums(gid, samples.normals[order], n_groups)
    gnorm /= np.maximum(np.linalg.norm(gnorm, axis=1, keepdims=True), 1e-300)
    rel = gpts - centre[gid]
    radius = np.zeros(n_groups)
    thick = np.zeros(n_groups)
    if len(gid):
        np.maximum.at(radius, gid, np.linalg.norm(rel, axis=1))
        np.maximum.at(thick, gid, np.abs((rel * gnorm[gid]).sum(1)))
    # ---- broad phase, dense (contacts x groups)
    h_c = normals @ centre.T - (normals * contacts).sum(1)[:, None]  # heights of centres
    cosang = np.clip(normals @ gnorm.T, -1.0, 1.0)
    spread = radius[None, :] * np.sqrt(1.0 - cosang**2) + thick[None, :] * np.abs(cosang)
    spread += rho_c
    d2 = (tips**2).sum(1)[:, None] + (centre**2).sum(1)[None, :] - 2.0 * tips @ centre.T
    reach = length + big_r + radius[None, :] + rho_c
    cand = (
        (h_c - spread < 2.0 * r - tol)
        & (h_c + spread > tol)
        & (d2 < reach**2)
        & (gsize[None, :] > 0)
    )
    ca, cb = np.nonzero(cand)
    free = np.ones((n_areas, k_bins), dtype=bool)
    if len(ca) == 0:
        return free
    # ---- expand to parent samples, filter with the parent-level band
    sizes = gsize[cb]
    pa = np.repeat(ca, sizes)
    first = np.repeat(ptr[cb] - np.cumsum(sizes) + sizes, sizes)
    ps = order[first + np.arange(len(pa))]
    rel = samples.points[ps] - tips[pa]
    hgt = (rel * normals[pa]).sum(1) + r
    keep = (hgt > tol - rho_c) & (hgt < 2.0 * r - tol + rho_c)
    keep &= (rel**2).sum(1) < (length + big_r + rho_c) ** 2
    pa, ps = pa[keep], ps[keep]
    if m > 1:
        pts = samples.refine(m, ps)
        pa = np.repeat(pa, m * m)
    else:
        pts = samples.points[ps]
    # ---- narrow phase
    rel = pts - tips[pa]
    wn = (rel * normals[pa]).sum(1)  # height above the axis plane
    rp2 = big_r**2 - wn**2
    ok = rp2 > 0.0
    rel, pa, rp2 = rel[ok], pa[ok], rp2[ok]
    a = (rel * u[pa]).sum(1)
    b = (rel * v[pa]).sum(1)
    half = _blocked_half_width(a * a + b * b, rp2, length)
    hit = half >= 0.0
    if not hit.any():
        return free
    alpha = np.arctan2(b[hit], a[hit])
    half, pa = half[hit], pa[hit]
    res = 2.0 * math.pi / k_bins
    lo = np.floor((alpha - half) / res).astype(np.int64) + 1
    hi = np.ceil((alpha + half) / res).astype(np.int64) - 1
    span = hi - lo + 1
    all_blocked = span >= k_bins
    free[pa[all_blocked]] = False
    some = (span > 0) & ~all_blocked
    lo_m = np.mod(lo[some], k_bins)
    hi_m = lo_m + span[some]  # exclusive end, < 2K
    width = 2 * k_bins + 1
    base = pa[some] * width
    diff = np.bincount(base + lo_m, minlength=n_areas * width) - np.bincount(
        base + hi_m, minlength=n_areas * width
    )
    cover = np.cumsum(diff.reshape(n_areas, width), axis=1)
    blocked = (cover[:, :k_bins] + cover[:, k_bins : 2 * k_bins]) > 0
    return free & ~blocked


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
