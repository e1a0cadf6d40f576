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
:func:`planners.dmg.sampling.sample_surface`, are not tested.)
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import numpy.typing as npt

from planners.dmg.kernels import finger as _kf
from planners.dmg.kernels.bins import subtree_radii
from planners.dmg.kernels.groups import group_bounds
from planners.dmg.params import DmgParams
from planners.dmg.sampling import SurfaceSamples, centroid_pattern

#: Target spacing of the collision samples as a fraction of the finger radius.
COLLISION_SPACING_PER_RADIUS = 1.0 / 3.0

#: Contacts are split over up to this many threads (the kernel releases the GIL) from this many.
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
    the bins within an analytic half-width of its azimuth
    (:func:`planners.dmg.kernels.bins.blocked_half_width`), marked with the 0/360 wrap-around;
    a sample whose sub-triangle could still block a free bin is replaced by its 4 half-size
    children (adaptive refinement) until its cover is at most
    ``r * COLLISION_SPACING_PER_RADIUS``. Which points are refined first only changes the
    work, not the result: a bin is blocked iff some point of the refinement tree (pruned
    only where no point below can block a free bin) blocks it. Compiled kernels
    (:mod:`planners.dmg.kernels.finger`), one contact at a time, over 2 threads for large
    inputs; each contact's row depends on nothing else, so the result is the same bits for
    any split.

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
    free = np.ones((n_areas, k_bins), dtype=bool)
    order, ptr = np.asarray(groups[0], dtype=np.int64), np.asarray(groups[1], dtype=np.int64)
    sizes = np.diff(ptr)
    if n_areas == 0 or not (sizes > 0).any():
        return free
    # samples of the non-empty groups in group order, with their sub-triangles' edges
    order = order[ptr[0] : ptr[-1]]
    ptr = np.concatenate([[0], np.cumsum(sizes[sizes > 0])]).astype(np.int64)
    pts = np.ascontiguousarray(samples.points[order])
    cover = np.ascontiguousarray(samples.cover[order])
    nrm = np.ascontiguousarray(samples.normals[order])
    tri = samples.sub_triangle[order]
    scale = samples.sub_scale[order][:, None]
    edges = np.stack(
        [np.take(samples.tri_edge1, tri, axis=0), np.take(samples.tri_edge2, tri, axis=0)], 1
    )
    edges *= scale[:, :, None]
    target = params.finger_radius_m * COLLISION_SPACING_PER_RADIUS
    spread = subtree_radii(cover, target)
    bounds = group_bounds(pts, spread, nrm, ptr)
    u, v = tangent_basis(normals, frames)
    local = np.ascontiguousarray(np.stack([u, v, normals], axis=1), dtype=np.float64)
    contacts = np.ascontiguousarray(contacts, dtype=np.float64)
    uv, up = centroid_pattern(2)
    geometry = np.array(
        [
            params.finger_radius_m,
            params.collision_tolerance_m,
            params.finger_length_m,
            target,
        ]
    )
    child = np.concatenate([uv, np.where(up, 0.5, -0.5)[:, None]], axis=1).ravel()
    args = (contacts, local, pts, cover, nrm, edges, ptr, bounds, child, geometry, free)
    # contacts are independent: interleaved over the cores for large inputs (a row's result
    # does not depend on the split, so the output is the same bits)
    workers = min(_MAX_WORKERS, os.cpu_count() or 1)
    if workers < 2 or n_areas < _PARALLEL_MIN_CONTACTS:
        _kf.free_bins(np.arange(n_areas, dtype=np.int64), *args)
        return free
    with ThreadPoolExecutor(workers) as pool:
        jobs = [
            pool.submit(_kf.free_bins, np.arange(w, n_areas, workers, dtype=np.int64), *args)
            for w in range(workers)
        ]
        for job in jobs:
            job.result()
    return free
