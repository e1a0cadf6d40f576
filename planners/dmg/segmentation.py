"""Supervoxel-style segmentation of surface samples into contact areas (VCCS-like)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.dmg.kernels import segmentation as _ks
from planners.dmg.kernels.grid import adjacency_keys
from planners.dmg.sampling import SurfaceSamples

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
    empty seeds and seeds with under a tenth of the expected ``(r/h)^2`` samples. Ties go
    to the first candidate, in (cell corner, seed) order. Compiled kernels
    (:mod:`planners.dmg.kernels.segmentation`, :mod:`planners.dmg.kernels.grid`).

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
    r = float(area_res_m)
    seeds, cand, static = _ks.seed_candidates(pts, nrm, normal_class(nrm), r, neighbours)
    expected = (r / samples.spacing_m) ** 2
    min_count = max(1, int(0.1 * expected))
    ws = spatial_importance / r**2
    label, state = _ks.assign_rounds(
        pts, nrm, w, seeds, cand, static, iterations, ws, normal_importance, min_count
    )
    keep = np.flatnonzero(state[:, 6] > 0)
    new_id = np.full(len(seeds) + 1, -1, dtype=np.int64)
    new_id[keep] = np.arange(len(keep))
    return _finish(samples, new_id[label], state[keep, :3], state[keep, 3:6])


def _finish(
    samples: SurfaceSamples,
    label: npt.NDArray[np.int64],
    g: npt.NDArray[np.float64],
    m: npt.NDArray[np.float64],
) -> Segmentation:
    pts, nrm, w = samples.points, samples.normals, samples.weights
    n_areas = len(g)
    order, ptr, rms2 = _ks.area_order(pts, w, label, g)
    contacts = pts[order[ptr[:-1]]]
    diameters = 2.0 * math.sqrt(2.0) * np.sqrt(rms2)
    # adjacency: neighbouring samples of different areas with compatible normals
    keys = adjacency_keys(
        pts, nrm, label, ADJACENCY_RADIUS_H * samples.spacing_m, ADJACENCY_MIN_NORMAL_DOT, n_areas
    )
    ekey = np.unique(keys)  # (few: the keys come deduplicated)
    edges = np.stack([ekey // n_areas, ekey % n_areas], axis=1).astype(np.int64)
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
