"""Supervoxel-style segmentation of surface samples into contact areas (VCCS-like)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from planners.sampling import SurfaceSamples

#: Samples whose normals differ by more than 120 deg (dot < -0.5) never make two areas
#: adjacent: they are the two sides of a thin wall (or a knife edge no finger can slide over).
ADJACENCY_MIN_NORMAL_DOT = -0.5

#: Neighbour radius of the area adjacency, in units of the sample spacing ``h``.
ADJACENCY_RADIUS_H = 1.5


@dataclass(frozen=True, eq=False)
class Segmentation:
    """Contact areas (supervoxels) of a sampled surface.

    Attributes:
        labels: (N,) int64, area of each sample, 0..A-1.
        order: (N,) int64, samples grouped by area (area ``a`` owns
            ``order[ptr[a]:ptr[a+1]]``), nearest-to-centroid first.
        ptr: (A + 1,) int64, group offsets into ``order``.
        centroids: (A, 3) float64, area-weighted centroid of each area's samples, metres.
        contacts: (A, 3) float64, the area's sample nearest its centroid (on the surface).
        normals: (A, 3) float64, unit mean outward normal of each area.
        diameters: (A,) float64, ``2*sqrt(2)`` x RMS distance of the samples to the centroid,
            metres (the diameter of a uniform disc with the same second moment).
        edges: (E, 2) int64, adjacent area pairs ``i < j``, sorted, unique.
    """

    labels: npt.NDArray[np.int64]
    order: npt.NDArray[np.int64]
    ptr: npt.NDArray[np.int64]
    centroids: npt.NDArray[np.float64]
    contacts: npt.NDArray[np.float64]
    normals: npt.NDArray[np.float64]
    diameters: npt.NDArray[np.float64]
    edges: npt.NDArray[np.int64]

    @property
    def n_areas(self) -> int:
        """Number of areas ``A``."""
        return int(self.centroids.shape[0])


def group_sums(
    label: npt.NDArray[np.int64], values: npt.NDArray[np.float64], n_groups: int
) -> npt.NDArray[np.float64]:
    """(G, 3) float64 per-group sums of (N, 3) ``values`` (bincount per column)."""
    out = np.empty((n_groups, values.shape[1]), dtype=np.float64)
    for i in range(values.shape[1]):
        out[:, i] = np.bincount(label, weights=values[:, i], minlength=n_groups)
    return out


def normal_class(normals: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """(N,) int64 in 0..5: the signed axis a normal points along most (+x, -x, +y, ...)."""
    axis = np.abs(normals).argmax(axis=1)
    negative = normals[np.arange(len(normals)), axis] < 0
    return axis * 2 + negative


def segment_surface(
    samples: SurfaceSamples,
    area_res_m: float,
    iterations: int = 5,
    spatial_importance: float = 1.0,
    normal_importance: float = 1.0,
    neighbours: int = 6,
) -> Segmentation:
    """Cluster surface samples into areas of about ``area_res_m`` (supervoxel style).

    Seeds: a voxel grid of size ``r = area_res_m``; in every occupied cell, one seed per
    normal class (:func:`normal_class`), the sample nearest the cell centre, so the two sides
    of a thin wall never share a seed. Then ``iterations`` rounds of: assign every sample to
    the one of its ``neighbours`` nearest seeds minimising
    ``D^2 = w_s (d/r)^2 + w_n |n - n_seed|^2`` (plus a large penalty when the normals are
    more than 90 deg apart), move each seed to its samples' centroid and mean normal, drop
    empty seeds and seeds with under a tenth of the expected ``(r/h)^2`` samples.

    Args:
        samples: The surface samples.
        area_res_m: ``r_area``, metres.
        iterations: Refinement rounds.
        spatial_importance: ``w_s``.
        normal_importance: ``w_n``.
        neighbours: Candidate seeds per sample.

    Returns:
        The areas, numbered in seed order (deterministic).
    """
    pts, nrm, w = samples.points, samples.normals, samples.weights
    n = len(pts)
    r = float(area_res_m)
    origin = pts.min(axis=0) - 1e-6 * r
    frac = (pts - origin) / r
    cell = np.floor(frac).astype(np.int64)
    dims = cell.max(axis=0) + 3  # room for the -1 .. max+1 cells of the candidate blocks

    def lin(c: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
        return np.asarray(((c[..., 0] + 1) * dims[1] + (c[..., 1] + 1)) * dims[2] + c[..., 2] + 1)

    ckey = lin(cell)
    cls = normal_class(nrm)
    d2 = ((frac - (cell + 0.5)) ** 2).sum(axis=1)
    srt = np.lexsort((d2, ckey * 6 + cls))
    ks = (ckey * 6 + cls)[srt]
    seeds = srt[np.flatnonzero(np.concatenate([[True], ks[1:] != ks[:-1]]))]
    n_seeds = len(seeds)
    seed_ckey = ckey[seeds]  # sorted
    # candidates of a sample: the seeds of the 2 x 2 x 2 cells whose centres surround it
    block = np.floor(frac - 0.5).astype(np.int64)
    bkey = lin(block)
    ub, first, inv = np.unique(bkey, return_index=True, return_inverse=True)
    corners = block[first][:, None, :] + _OCTANT[None, :, :]  # (B, 8, 3)
    keys = lin(corners)
    lo = np.searchsorted(seed_ckey, keys, side="left").ravel()
    cnt = np.searchsorted(seed_ckey, keys, side="right").ravel() - lo
    per_block = cnt.reshape(-1, 8).sum(axis=1)
    width = max(int(per_block.max()), 1)
    total = int(cnt.sum())
    rep = np.repeat(np.arange(len(cnt)), cnt)
    within = np.arange(total) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    bid = rep // 8
    slot = np.arange(total) - np.repeat(np.cumsum(per_block) - per_block, per_block)
    cand_b = np.full((len(ub), width), n_seeds, dtype=np.int64)  # n_seeds: padding
    cand_b[bid, slot] = lo[rep] + within
    cand = cand_b[inv.ravel()]  # (N, width)
    # keep each sample's `neighbours` best seeds by the initial cost; seeds facing away
    # (normals over 90 deg apart: the other side of a thin wall) only as a last resort
    safe = np.minimum(cand, n_seeds - 1)
    dd = pts[:, None, :] - np.take(pts[seeds], safe, axis=0)
    dot0 = np.einsum("nj,ncj->nc", nrm, np.take(nrm[seeds], safe, axis=0))
    static = np.where(dot0 <= 0.0, 100.0, 0.0)
    static[cand == n_seeds] = 1e30
    if width > neighbours:
        cost0 = np.einsum("ncj,ncj->nc", dd, dd) / r**2 - 2.0 * dot0 + static
        best = np.argpartition(cost0, neighbours - 1, axis=1)[:, :neighbours]
        cand = np.take_along_axis(cand, best, axis=1)
        static = np.take_along_axis(static, best, axis=1)
    # seed state (rows: seeds, then the padding seed): centroid and unit mean normal
    seed_v = np.zeros((n_seeds + 1, 6))
    seed_v[:n_seeds, :3], seed_v[:n_seeds, 3:] = pts[seeds], nrm[seeds]
    penalty = np.zeros(n_seeds + 1)
    expected = (r / samples.spacing_m) ** 2
    min_count = max(1, int(0.1 * expected))
    ws = spatial_importance / r**2
    # cost - w_s |p|^2/r^2 - 2 w_n = q . (g, m) + w_s |g|^2 / r^2 (expanded squares)
    q = np.concatenate([-2.0 * ws * pts, -2.0 * normal_importance * nrm], axis=1)
    wv = np.concatenate([pts, nrm, np.ones((n, 1))], axis=1) * w[:, None]
    label = seeds[:0]
    for it in range(iterations):
        g = seed_v[:, :3]
        c0 = ws * np.einsum("ij,ij->i", g, g) + penalty
        cost = np.einsum("nj,ncj->nc", q, np.take(seed_v, cand, axis=0))
        cost += np.take(c0, cand)
        cost += static
        label = np.take_along_axis(cand, cost.argmin(axis=1)[:, None], axis=1)[:, 0]
        sums = group_sums(label, wv, n_seeds + 1)
        live = sums[:, 6] > 0
        seed_v[live, :3] = sums[live, :3] / sums[live, 6:7]
        mm = sums[live, 3:6]
        seed_v[live, 3:] = mm / np.maximum(np.sqrt(np.einsum("ij,ij->i", mm, mm)), 1e-300)[:, None]
        # seeds with too few samples stop attracting (they revive only as a last resort)
        if it < iterations - 1:
            counts = np.bincount(label, minlength=n_seeds + 1)
            penalty[:n_seeds] = np.where(counts[:n_seeds] < min_count, 1e6, 0.0)
    g, m = seed_v[:, :3], seed_v[:, 3:]
    counts = np.bincount(label, minlength=n_seeds + 1)[:n_seeds]
    keep = np.flatnonzero(counts > 0)
    new_id = np.full(n_seeds + 1, -1, dtype=np.int64)
    new_id[keep] = np.arange(len(keep))
    return _finish(samples, new_id[label], g[keep], m[keep])


_OCTANT = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=np.int64)


def _finish(
    samples: SurfaceSamples,
    label: npt.NDArray[np.int64],
    g: npt.NDArray[np.float64],
    m: npt.NDArray[np.float64],
) -> Segmentation:
    pts, nrm, w = samples.points, samples.normals, samples.weights
    n_areas = len(g)
    d2 = ((pts - g[label]) ** 2).sum(axis=1)
    order = np.lexsort((d2, label))
    counts = np.bincount(label, minlength=n_areas)
    ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    contacts = pts[order[ptr[:-1]]]
    wsum = np.bincount(label, weights=w, minlength=n_areas)
    rms2 = np.bincount(label, weights=w * d2, minlength=n_areas) / wsum
    diameters = 2.0 * math.sqrt(2.0) * np.sqrt(rms2)
    # adjacency: neighbouring samples of different areas with compatible normals
    tree = cKDTree(pts, balanced_tree=False, compact_nodes=False)
    pairs = tree.query_pairs(ADJACENCY_RADIUS_H * samples.spacing_m, output_type="ndarray")
    if len(pairs):
        la, lb = label[pairs[:, 0]], label[pairs[:, 1]]
        ok = (la != lb) & (
            (nrm[pairs[:, 0]] * nrm[pairs[:, 1]]).sum(axis=1) > ADJACENCY_MIN_NORMAL_DOT
        )
        lo, hi = np.minimum(la[ok], lb[ok]), np.maximum(la[ok], lb[ok])
        ekey = np.unique(lo * n_areas + hi)
        edges = np.stack([ekey // n_areas, ekey % n_areas], axis=1).astype(np.int64)
    else:
        edges = np.zeros((0, 2), dtype=np.int64)
    return Segmentation(
        labels=label.astype(np.int64),
        order=order.astype(np.int64),
        ptr=ptr,
        centroids=g,
        contacts=contacts,
        normals=m,
        diameters=diameters,
        edges=edges,
    )
