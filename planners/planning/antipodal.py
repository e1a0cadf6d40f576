"""Antipodal grasp candidates (eq. 10), grasp-line distances and the d_n score (eq. 11)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.dmg.angles import circular_bin_distance
from planners.errors import InvalidParameterError
from planners.planning.context import PlannerContext


@dataclass(frozen=True)
class RegraspParams:
    """Parameters of regrasp planning (paper section VI).

    Attributes:
        max_opening_m: Gripper opening ``d_max``: antipodal points farther apart are refused.
        delta_c: Tolerance of eq. (10) on ``||n1 x n2||``.
        zeta: Weight ``zeta`` of ``d_diff`` in eq. (11).
        min_line_distance_m: A second grasp closer than this to either grasp line of the
            first gripper scores 0 (as the original implementation).
        first_side: (3,) direction (object frame) toward the first gripper's side of the
            robot; its grasps prefer fingers pointing there (``d . side > 0``).
        second_side: (3,) direction toward the second gripper's side.
        clearance_m: Extra margin of the gripper/gripper collision test.
        max_inhand_tries: How many candidate regrasps get an in-hand search at most.
    """

    max_opening_m: float = 0.050
    delta_c: float = 0.4
    zeta: float = 1.2
    min_line_distance_m: float = 0.020
    first_side: tuple[float, float, float] = (0.0, -1.0, 0.0)
    second_side: tuple[float, float, float] = (0.0, 1.0, 0.0)
    clearance_m: float = 0.0
    max_inhand_tries: int = 40

    def __post_init__(self) -> None:
        if not 0 < self.max_opening_m < 1.0:
            raise InvalidParameterError("max_opening_m must be in (0, 1) m, e.g. 0.05")
        if not 0 < self.delta_c <= 1.0:
            raise InvalidParameterError("delta_c must be in (0, 1], e.g. 0.4")
        if self.zeta < 0 or self.min_line_distance_m < 0 or self.clearance_m < 0:
            raise InvalidParameterError("zeta, min_line_distance_m and clearance_m must be >= 0")


def antipodal_pairs(ctx: PlannerContext, params: RegraspParams) -> npt.NDArray[np.bool_]:
    """(P,) bool: pairs that a gripper can close on directly (section VI-B).

    The secondary point is the most external intersection, the opening is at most
    ``d_max``, nothing lies along ``+n`` from the principal contact (outward ray), and the
    area normals satisfy eq. (10): ``||n1 x n2|| < delta_c`` and ``n1 . n2 < 0``.
    """
    g, t = ctx.graph, ctx.table
    n1 = g.node_normals_in_object[t.principal]
    n2 = g.node_normals_in_object[t.secondary]
    cross = np.linalg.norm(np.cross(n1, n2), axis=1)
    dot = np.einsum("ij,ij->i", n1, n2)
    clear = t.outward_clear[g.node_area[t.principal]]
    return np.asarray(
        t.outermost
        & (t.opening_m <= params.max_opening_m)
        & clear
        & (cross < params.delta_c)
        & (dot < 0),
        dtype=bool,
    )


def segment_distance(
    points: npt.ArrayLike, a: npt.ArrayLike, b: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """Distance (metres) of points (H, 3) to the segment ``a``-``b`` (a grasp line)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    a = np.asarray(a, dtype=np.float64)
    ab = np.asarray(b, dtype=np.float64) - a
    denom = max(float(ab @ ab), 1e-18)
    s = np.clip((p - a) @ ab / denom, 0.0, 1.0)
    return np.asarray(np.linalg.norm(p - (a + s[:, None] * ab), axis=1), dtype=np.float64)


def dn_score(
    p1: npt.ArrayLike,
    p2: npt.ArrayLike,
    lines: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]],
    params: RegraspParams,
) -> npt.NDArray[np.float64]:
    """Eq. (11) for candidate grasps with contacts ``p1``, ``p2`` (each (H, 3)).

    The distance of a candidate to a grasp line is that of its nearer contact. With two
    lines, ``d_n = max(0, d_sum - zeta d_diff)``; with one line (the fallback of VI-D), its
    distance. Candidates nearer than ``min_line_distance_m`` to any line score 0.
    """
    d = [np.minimum(segment_distance(p1, a, b), segment_distance(p2, a, b)) for a, b in lines]
    if len(d) == 1:
        score = d[0]
    else:
        score = np.maximum(0.0, d[0] + d[1] - params.zeta * np.abs(d[0] - d[1]))
    too_near = np.any(np.stack(d) < params.min_line_distance_m, axis=0)
    return np.asarray(np.where(too_near, 0.0, score), dtype=np.float64)


def ranked_bins(
    ctx: PlannerContext,
    pair: int,
    side: npt.ArrayLike,
    target_bin: int | None = None,
    require_side: bool = False,
) -> list[int]:
    """Free bins of a pair, best first, for a gripper on ``side``.

    Bins whose finger direction points toward the side (``d . side > 0``) come first; among
    them, those circularly closest to ``target_bin`` (if given), else those pointing most
    toward the side. Ties go to the lower bin. With ``require_side``, bins pointing away
    from the side (``d . side < 0``) are left out.
    """
    t = ctx.table
    bins = np.flatnonzero(t.joint[pair])
    if bins.shape[0] == 0:
        return []
    node = int(t.principal[pair])
    phi = bins * ctx.graph.params.angle_res_rad
    u, v = ctx.tangent_uv
    d = np.cos(phi)[:, None] * u[node] + np.sin(phi)[:, None] * v[node]  # finger_directions
    s = np.asarray(side, dtype=np.float64)
    toward = d @ (s / max(float(np.linalg.norm(s)), 1e-12))
    # fingers across the side (d . side = 0 up to rounding) point neither way: without this,
    # float noise of the direction decides whether they rank first
    toward = np.where(np.abs(toward) < 1e-9, 0.0, toward)
    k = ctx.graph.params.n_angles
    second = (
        circular_bin_distance(bins, target_bin, k).astype(np.float64)
        if target_bin is not None
        else -toward
    )
    order = np.lexsort((bins, second, toward <= 0))
    if require_side:
        order = order[toward[order] >= -1e-6]
    return [int(b) for b in bins[order]]
