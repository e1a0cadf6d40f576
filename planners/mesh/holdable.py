"""Can the YuMi gripper hold an object at all? A mesh-level test, before any DMG is built.

A parallel gripper holds an object across a pair of surface points ``p1``, ``p2`` where:

- the outward normals are antipodal within eq. (10)'s tolerance: ``n1 . n2 < 0`` and
  ``||n1 x n2|| < delta_c``;
- ``p2`` is the last point where the line from ``p1`` along ``-n1`` leaves the object
  and nothing lies outside ``p1`` along ``+n1`` (the closing line crosses the whole object,
  so both open fingers fit outside it: the DMG's "outermost" and "outward clear" pairs);
- the opening ``|p2 - p1|`` is within the gripper's range;
- the object reaches at most :data:`~planners.planning.gripper_model.BASE_FACE_BEHIND_TCP_M`
  behind the fingertips toward the gripper base for some finger direction in the grasp
  plane (the plane across the closing axis): the convex hull's support from the grasp
  centre along that direction.

These are the conditions every grasp candidate of the envs meets (the envs add the DMG's
free finger angles and stricter margins), so an object that fails them cannot be held,
and the reason names the condition that fails and what size or shape would pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import trimesh

from planners.dmg.raycast import RAY_EPS_M, make_intersector
from planners.errors import InvalidParameterError, UnholdableObjectError
from planners.mesh.gripper_limits import (
    BASE_FACE_BEHIND_TCP_M,
    MAX_GRASP_OPENING_M,
    MIN_GRASP_OPENING_M,
)

FloatArray = npt.NDArray[np.float64]

#: Finger directions tried per pair in its grasp plane.
_DIRECTIONS = 24
#: Pairs whose rear reach is computed at once (memory of the pair x direction x hull array).
_CHUNK = 256
#: Hull vertices used for the rear reach at most (a scan's hull can have thousands).
_MAX_HULL_VERTICES = 512


@dataclass(frozen=True)
class HoldLimits:
    """What the gripper can hold (defaults: the YuMi gripper of the envs).

    Attributes:
        min_opening_m: Narrowest opening the fingers close on (a cup's wall), m.
        max_opening_m: Widest opening of a grasp, m.
        delta_c: Tolerance of eq. (10) on ``||n1 x n2||`` (0.4: normals within 23.6 deg
            of opposite).
        rear_reach_m: How far the object may reach behind the fingertips' centre toward
            the gripper base, m.
        samples: Surface points tested (area-weighted).
        seed: Seed of the surface sample.
    """

    min_opening_m: float = MIN_GRASP_OPENING_M
    max_opening_m: float = MAX_GRASP_OPENING_M
    delta_c: float = 0.4
    rear_reach_m: float = BASE_FACE_BEHIND_TCP_M
    samples: int = 6000
    seed: int = 0

    def __post_init__(self) -> None:
        if not 0.0 < self.min_opening_m < self.max_opening_m < 1.0:
            raise InvalidParameterError(
                "HoldLimits needs 0 < min_opening_m < max_opening_m < 1 m, e.g. 0.003 and 0.045"
            )
        if not 0.0 < self.delta_c <= 1.0:
            raise InvalidParameterError("HoldLimits.delta_c must be in (0, 1], e.g. 0.4")
        if not 0.0 < self.rear_reach_m < 1.0:
            raise InvalidParameterError("HoldLimits.rear_reach_m must be in (0, 1) m, e.g. 0.0235")
        if self.samples < 100:
            raise InvalidParameterError("HoldLimits.samples must be >= 100, e.g. 6000")


@dataclass(frozen=True)
class HoldCheck:
    """The answer of :func:`hold_check`.

    Attributes:
        holdable: Some sampled pair meets every condition.
        reason: ``""`` if holdable, else one sentence: what fails and what would pass.
        pairs: Sampled antipodal pairs (normals and closing line, any opening).
        pairs_in_range: Those within the opening range.
        holdable_pairs: Those also within the rear reach.
        max_scale: Largest uniform scale at which some pair meets every condition
            (``inf`` if none limits it, ``0`` without antipodal pairs); >= 1 if holdable.
    """

    holdable: bool
    reason: str
    pairs: int
    pairs_in_range: int
    holdable_pairs: int
    max_scale: float


def _surface_sample(
    mesh: trimesh.Trimesh, count: int, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    """``count`` area-weighted surface points and their faces' outward normals."""
    area = np.asarray(mesh.area_faces, dtype=np.float64)
    face = rng.choice(len(area), size=count, p=area / area.sum())
    uv = rng.random((count, 2))
    flip = uv.sum(axis=1) > 1.0
    uv[flip] = 1.0 - uv[flip]
    tri = np.asarray(mesh.triangles, dtype=np.float64)[face]
    points = tri[:, 0] + uv[:, :1] * (tri[:, 1] - tri[:, 0]) + uv[:, 1:] * (tri[:, 2] - tri[:, 0])
    return points, np.asarray(mesh.face_normals, dtype=np.float64)[face]


def _pairs(
    mesh: trimesh.Trimesh, points: FloatArray, normals: FloatArray, delta_c: float
) -> tuple[FloatArray, FloatArray]:
    """Antipodal pairs: ``(p1 (Q, 3), p2 (Q, 3))`` of the sampled points that have one."""
    intersector = make_intersector(mesh)
    n = len(points)
    inward = -normals
    loc, ray, tri = intersector.intersects_location(
        points + RAY_EPS_M * inward, inward, multiple_hits=True
    )
    ray = np.asarray(ray, dtype=np.int64)
    loc = np.asarray(loc, dtype=np.float64).reshape(-1, 3)
    face_normals = np.asarray(mesh.face_normals, dtype=np.float64)
    fn = face_normals[np.asarray(tri, dtype=np.int64)]
    dist = np.einsum("ij,ij->i", loc - points[ray], inward[ray])
    keep = dist > 0.5 * RAY_EPS_M
    ray, loc, fn, dist = ray[keep], loc[keep], fn[keep], dist[keep]
    # the last crossing of each ray; it must leave the object there
    last = np.full(n, -1, dtype=np.int64)
    order = np.lexsort((dist, ray))
    last[ray[order]] = order  # later (farther) hits overwrite earlier ones
    has = last >= 0
    exits = np.zeros(n, dtype=bool)
    exits[has] = np.einsum("ij,ij->i", fn[last[has]], inward[has]) > 0.0
    outward_hit = np.zeros(n, dtype=bool)
    _, oray, _ = intersector.intersects_location(
        points + RAY_EPS_M * normals, normals, multiple_hits=False
    )
    outward_hit[np.asarray(oray, dtype=np.int64)] = True
    ok = exits & ~outward_hit
    n2 = np.zeros_like(normals)
    n2[ok] = fn[last[ok]]
    cross = np.linalg.norm(np.cross(normals, n2), axis=1)
    dot = np.einsum("ij,ij->i", normals, n2)
    ok &= (cross < delta_c) & (dot < 0.0)
    idx = np.flatnonzero(ok)
    return points[idx], loc[last[idx]]


def _rear_reach(p1: FloatArray, p2: FloatArray, hull: FloatArray) -> FloatArray:
    """(Q,) least reach of the hull behind the grasp centre over finger directions, m."""
    centre = 0.5 * (p1 + p2)
    x = p2 - p1
    x /= np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)
    helper = np.where(np.abs(x[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(x, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(x, u)
    phi = np.linspace(0.0, 2.0 * math.pi, _DIRECTIONS, endpoint=False)
    out = np.empty(len(p1))
    for s in range(0, len(p1), _CHUNK):
        e = s + _CHUNK
        d = (
            np.cos(phi)[None, :, None] * u[s:e, None, :]
            + np.sin(phi)[None, :, None] * v[s:e, None, :]
        )  # (q, D, 3)
        support = np.einsum("qdc,hc->qdh", d, hull).max(axis=2)
        support -= np.einsum("qdc,qc->qd", d, centre[s:e])
        out[s:e] = support.min(axis=1)
    return out


def hold_check(mesh: trimesh.Trimesh, limits: HoldLimits | None = None) -> HoldCheck:
    """Whether the gripper can hold ``mesh`` (see the module docstring), and if not, why.

    Deterministic: the surface sample comes from ``numpy.random.default_rng(limits.seed)``.

    Args:
        mesh: Watertight object mesh, metres.
        limits: The gripper's limits.

    Returns:
        The :class:`HoldCheck`.
    """
    lim = HoldLimits() if limits is None else limits
    rng = np.random.default_rng(lim.seed)
    points, normals = _surface_sample(mesh, lim.samples, rng)
    p1, p2 = _pairs(mesh, points, normals, lim.delta_c)
    extent_mm = float(np.max(mesh.extents)) * 1e3
    tolerance_deg = math.degrees(math.asin(lim.delta_c))
    lo_mm, hi_mm = lim.min_opening_m * 1e3, lim.max_opening_m * 1e3
    reach_mm = lim.rear_reach_m * 1e3
    if len(p1) == 0:
        return HoldCheck(
            False,
            "it has no pair of faces the fingers can close on (outward normals within "
            f"{tolerance_deg:.3g} deg of opposite, with nothing outside them along the closing "
            f"line); a shape with two roughly parallel opposite faces {lo_mm:g}-{hi_mm:g} mm "
            "apart would work (a box, a cylinder, a slab)",
            0,
            0,
            0,
            0.0,
        )
    span = np.linalg.norm(p2 - p1, axis=1)
    hull = np.asarray(mesh.convex_hull.vertices, dtype=np.float64)
    if len(hull) > _MAX_HULL_VERTICES:
        hull = hull[:: math.ceil(len(hull) / _MAX_HULL_VERTICES)]
    reach = _rear_reach(p1, p2, hull)
    in_range = (span >= lim.min_opening_m) & (span <= lim.max_opening_m)
    good = in_range & (reach <= lim.rear_reach_m)
    # scales at which each pair would pass: span and reach grow with the object
    lower = lim.min_opening_m / span
    upper = np.minimum(lim.max_opening_m / span, lim.rear_reach_m / np.maximum(reach, 1e-12))
    feasible = lower <= upper
    if good.any():
        return HoldCheck(
            True, "", len(p1), int(in_range.sum()), int(good.sum()), float(upper[good].max())
        )
    if not feasible.any():
        scale, size = 0.0, "no scale of it would fit"
    elif (upper[feasible] < 1.0).any():
        scale = float(upper[feasible].max())
        size = (
            f"it would fit scaled by {scale:.2g} or less "
            f"(largest extent {extent_mm * scale:.0f} mm or less)"
        )
    else:
        scale = float(lower[feasible].min())
        size = f"it would fit scaled up by {scale:.2g} or more"
    if not in_range.any() and (span > lim.max_opening_m).all():
        reason = (
            f"it is too big: its nearest opposite faces the fingers can close on are "
            f"{span.min() * 1e3:.0f} mm apart and the gripper opens {hi_mm:g} mm; {size}, or "
            "check its units (object_units / --units)"
        )
    elif not in_range.any() and (span < lim.min_opening_m).all():
        reason = (
            f"it is too thin: its opposite faces are at most {span.max() * 1e3:.2g} mm apart "
            f"and the fingers close on {lo_mm:g} mm or more; {size}"
        )
    elif not in_range.any():
        reason = (
            f"none of its opposite faces are {lo_mm:g}-{hi_mm:g} mm apart (the gripper's "
            f"range); {size}"
        )
    else:
        reason = (
            f"it is too big to hold in the fingers: wherever they can close on it "
            f"({lo_mm:g}-{hi_mm:g} mm apart) it reaches at least "
            f"{float(reach[in_range].min()) * 1e3:.0f} mm behind the fingertips into the "
            f"gripper, which has room for {reach_mm:g} mm; {size}, or give it an edge "
            f"{lo_mm:g}-{hi_mm:g} mm thick to hold it by (a handle, a rim, a flange)"
        )
    return HoldCheck(False, reason, len(p1), int(in_range.sum()), 0, scale)


def require_holdable(
    mesh: trimesh.Trimesh, name: str = "object", limits: HoldLimits | None = None
) -> None:
    """Raise if the gripper cannot hold ``mesh`` (:func:`hold_check`).

    Raises:
        UnholdableObjectError: one line naming the object, why it cannot be held and what
            size or shape would work.
    """
    check = hold_check(mesh, limits)
    if not check.holdable:
        raise UnholdableObjectError(f"the YuMi gripper cannot hold {name!r}: {check.reason}")
