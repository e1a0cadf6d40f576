"""Straight-line shortcuts of translation chains, when the straight slide is valid."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from planners.context import PlannerContext
from planners.primitives import Primitive, Rotation, Translation

#: A straight segment must stay this close to the surface, metres.
ON_SURFACE_TOL_M = 2e-4


def straight_slide_ok(
    ctx: PlannerContext,
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    bin_: int,
    comp1: int,
    comp2: int,
) -> bool:
    """Whether the principal fingertip can slide straight from ``a`` to ``b`` at ``bin_``.

    Samples every quarter area resolution must lie on the surface, in areas having a node of
    component ``comp1`` whose joint mask (with a secondary node of ``comp2``) frees ``bin_``.
    """
    g, t = ctx.graph, ctx.table
    length = float(np.linalg.norm(b - a))
    n = max(2, math.ceil(length / (0.25 * g.params.area_res_m)) + 1)
    s = a[None, :] + np.linspace(0.0, 1.0, n)[:, None] * (b - a)[None, :]
    q, dist, fn = ctx.rays.closest_surface_point(s)
    if float(dist.max()) > ON_SURFACE_TOL_M:
        return False
    areas = ctx.rays.areas_of_points(q, fn)
    if (areas < 0).any():
        return False
    for area in np.unique(areas).tolist():
        ok = False
        for node in g.nodes_of_area(area).tolist():
            if g.node_component[node] != comp1:
                continue
            pairs = t.pairs_of(node)
            good = t.joint[pairs, bin_] & (g.node_component[t.secondary[pairs]] == comp2)
            if good.any():
                ok = True
                break
        if not ok:
            return False
    return True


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
    out: list[Primitive] = [primitives[0]]
    i = 0
    while i < m:
        j = i + 1  # farthest station reachable straight from station i
        end = i + 1
        while end < m and zero_rot[end] and bins[end] == bins[i]:
            end += 1
        normals = ctx.graph.node_normals_in_object
        for cand in range(end, i + 1, -1):
            # cheap necessary condition: a straight slide stays on one plane
            if not np.all(normals[nodes[i + 1 : cand]] @ normals[nodes[i]] > 1.0 - 1e-6):
                continue
            if straight_slide_ok(ctx, contacts[i], contacts[cand], bins[i], comp1, comp2):
                j = cand
                break
        out.append(Translation(contacts[j] - contacts[i]))
        out.append(primitives[2 * j])
        i = j
    return out
