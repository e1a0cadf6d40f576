"""Straight-line shortcuts of translation chains, when the straight slide is valid."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from planners.planning.context import PlannerContext
from planners.planning.primitives import Primitive, Rotation, Translation

#: A straight segment must stay this close to the surface, metres.
ON_SURFACE_TOL_M = 2e-4
#: Stations whose normals' cosine is below 1 - this are not on one plane.
COPLANAR_TOL = 1e-6


def _samples(ctx: PlannerContext, a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> int:
    length = float(np.linalg.norm(b - a))
    return max(2, math.ceil(length / (0.25 * ctx.graph.params.area_res_m)) + 1)


def first_straight_slide(
    ctx: PlannerContext,
    a: npt.NDArray[np.float64],
    ends: npt.NDArray[np.float64],
    normal: npt.NDArray[np.float64],
    bin_: int,
    comp1: int,
    comp2: int,
) -> int | None:
    """Index of the first end the principal fingertip can slide to straight from ``a``.

    Samples every quarter area resolution of each segment ``a``-``end`` must lie on the
    surface (within ``ON_SURFACE_TOL_M`` along ``normal``, see
    :meth:`planners.dmg.raycast.SurfaceRays.drop_onto_surface`), in areas having a node of
    component ``comp1`` whose joint mask with a secondary node of component ``comp2`` frees
    ``bin_`` (:attr:`PlannerContext.slide_bins`). All segments are tested in one ray batch.

    Args:
        ctx: Planner context.
        a: (3,) start contact, metres.
        ends: (E, 3) candidate end contacts, in order of preference.
        normal: (3,) outward normal of the plane of the slide.
        bin_: Angle bin held during the slide.
        comp1: Principal component.
        comp2: Secondary component.

    Returns:
        The index into ``ends`` of the first valid slide, or None.
    """
    counts = [_samples(ctx, a, e) for e in ends]
    if not counts:
        return None
    s = np.concatenate(
        [
            a[None, :] + np.linspace(0.0, 1.0, n)[:, None] * (e - a)[None, :]
            for n, e in zip(counts, ends, strict=True)
        ]
    )
    ok, q, fn = ctx.rays.drop_onto_surface(s, normal, ON_SURFACE_TOL_M)
    areas = np.full(s.shape[0], -1, dtype=np.int64)
    if ok.any():
        areas[ok] = ctx.rays.areas_of_points(q[ok], fn[ok])
    bins = ctx.slide_bins
    good_area: dict[int, bool] = {}
    for c, lo in enumerate(np.cumsum([0, *counts[:-1]]).tolist()):
        seg = areas[lo : lo + counts[c]].tolist()
        valid = True
        for area in seg:
            if area < 0:
                valid = False
                break
            g = good_area.get(area)
            if g is None:
                g = bool((bins.get((area, comp1, comp2), 0) >> bin_) & 1)
                good_area[area] = g
            if not g:
                valid = False
                break
        if valid:
            return c
    return None


def straight_slide_ok(
    ctx: PlannerContext,
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    bin_: int,
    comp1: int,
    comp2: int,
    normal: npt.NDArray[np.float64] | None = None,
) -> bool:
    """Whether the principal fingertip can slide straight from ``a`` to ``b`` at ``bin_``.

    See :func:`first_straight_slide`; ``normal`` defaults to that of the area at ``a``.
    """
    if normal is None:
        _, _, fn = ctx.rays.closest_surface_point(a[None])
        normal = fn[0]
    return first_straight_slide(ctx, a, b[None], normal, bin_, comp1, comp2) is not None


def straighten(
    ctx: PlannerContext,
    primitives: list[Primitive],
    contacts: npt.NDArray[np.float64],
    bins: list[int],
    comp1: int,
    comp2: int,
    nodes: list[int],
) -> list[Primitive]:
    """Replace chains of translations (no rotation between) by straight ones where valid.

    A chain from station ``i`` may end at station ``j > i + 1`` when the stations passed on
    the way (``i + 1 .. j - 1``) have the normal of station ``i`` (a straight slide stays on
    one plane) and the straight slide is valid (:func:`first_straight_slide`, samples
    dropped along station ``i``'s normal); the farthest valid ``j`` wins.

    Args:
        ctx: Planner context.
        primitives: The unsimplified sequence ``gamma_0, t_0, ..., gamma_M``.
        contacts: (M + 1, 3) station contacts (true start and goal at the ends).
        bins: (M,) angle bin held during each translation.
        comp1: Principal component.
        comp2: Secondary component.
        nodes: (M + 1,) principal node of each station.

    Returns:
        The sequence with merged translations; the total displacement is unchanged.
    """
    m = len(bins)
    zero_rot = [abs(p.angle_rad) <= 1e-12 for p in primitives[0::2] if isinstance(p, Rotation)]
    normals = ctx.node_normals[nodes]
    cos = (normals @ normals.T).tolist()
    out: list[Primitive] = [primitives[0]]
    i = 0
    while i < m:
        j = i + 1  # farthest station reachable straight from station i
        end = i + 1
        while end < m and zero_rot[end] and bins[end] == bins[i]:
            end += 1
        # cheap necessary condition: the stations passed on the way lie on station i's plane
        row = cos[i]
        last = i  # stations i + 1 .. last have station i's normal
        while last + 1 < end and row[last + 1] > 1.0 - COPLANAR_TOL:
            last += 1
        cands = list(range(min(end, last + 1), i + 1, -1))
        if cands:
            k = first_straight_slide(
                ctx, contacts[i], contacts[cands], normals[i], bins[i], comp1, comp2
            )
            if k is not None:
                j = cands[k]
        out.append(Translation(contacts[j] - contacts[i]))
        out.append(primitives[2 * j])
        i = j
    return out
