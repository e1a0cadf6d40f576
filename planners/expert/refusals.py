"""In-hand primitives the env refused in an episode, as DMG states and slides plans avoid."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from planners.dmg.angles import angle_to_bin
from planners.expert.steps import ROTATE, TRANSLATE, Step
from planners.planning.context import PlannerContext
from planners.planning.grasp_map import MappedGrasp
from planners.planning.inhand_search import CostModel, EdgeCostHook

FloatArray = npt.NDArray[np.float64]

#: A primitive the env refused at a contact counts as refused this near it: what refuses
#: it (no push point, the pusher's reach, the holder's base) changes little over a few
#: millimetres, and a plan that moves one DMG node over to try again is refused again.
REFUSAL_RADIUS_M = 0.004
#: A slide counts as the refused one when its direction is within this angle of it.
SLIDE_CONE_RAD = math.radians(45.0)
#: ... and it holds an angle within this many bins of the refused one.
SLIDE_BIN_SPREAD = 1
#: Cost (m) the search adds to such a slide: larger than any in-hand route.
REFUSED_SLIDE_COST_M = 1.0


@dataclass(frozen=True, eq=False)
class Refusal:
    """An in-hand step the env refused, where it refused it.

    Attributes:
        kind: :data:`~planners.expert.steps.TRANSLATE` or
            :data:`~planners.expert.steps.ROTATE`.
        contact_in_object: (3,) principal contact at the refusal, object frame, m.
        angle_rad: Finger angle there (the principal node's component frame), rad.
        bin: Its angle bin.
        node: The principal DMG node there.
        translation_in_object: (3,) the refused slide, object frame, m (translations).
        rotation_rad: The refused turn, rad (rotations).
    """

    kind: int
    contact_in_object: FloatArray
    angle_rad: float
    bin: int
    node: int
    translation_in_object: FloatArray
    rotation_rad: float = 0.0


def refusal(start: MappedGrasp, step: Step) -> Refusal | None:
    """The refusal of ``step`` (a slide or a turn) sent from ``start``; ``None`` for a regrasp."""
    if step.kind not in (TRANSLATE, ROTATE):
        return None
    return Refusal(
        step.kind,
        np.asarray(start.grasp.contact_in_object, dtype=np.float64).copy(),
        float(start.angle_rad),
        int(start.state.bin),
        int(start.state.node),
        np.asarray(step.translation_in_object, dtype=np.float64).copy(),
        float(step.rotation_rad),
    )


def same_refusal(a: Refusal, b: Refusal) -> bool:
    """Whether ``b`` is ``a`` again: same kind and bin, same node or near, same way.

    The same way: a turn of the same sign, a slide within :data:`SLIDE_CONE_RAD`.
    """
    if a.kind != b.kind or a.bin != b.bin:
        return False
    apart = float(np.linalg.norm(a.contact_in_object - b.contact_in_object))
    if a.node != b.node and apart > REFUSAL_RADIUS_M:
        return False
    if a.kind == ROTATE:
        return math.copysign(1.0, a.rotation_rad) == math.copysign(1.0, b.rotation_rad)
    return _cos(a.translation_in_object, b.translation_in_object) >= math.cos(SLIDE_CONE_RAD)


def _cos(u: FloatArray, v: FloatArray) -> float:
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    return float(u @ v) / (nu * nv) if nu > 1e-12 and nv > 1e-12 else -1.0


def _near_nodes(ctx: PlannerContext, r: Refusal) -> npt.NDArray[np.int64]:
    """The refusal's node and the DMG nodes within :data:`REFUSAL_RADIUS_M` of its contact."""
    d = np.linalg.norm(ctx.graph.node_contacts_in_object - r.contact_in_object, axis=1)
    near = np.flatnonzero(d <= REFUSAL_RADIUS_M)
    return np.union1d(near, [r.node]).astype(np.int64)


def turn_blocked_states(ctx: PlannerContext, r: Refusal) -> set[tuple[int, int]]:
    """``(pair, bin)`` states a refused turn sweeps into, at pairs whose node is near it.

    The bins from the refusal's angle on toward and up to the turn's end (its own bin
    excluded), at every secondary-table pair whose principal node is the refusal's or lies
    within :data:`REFUSAL_RADIUS_M` of the refused contact.
    """
    k = ctx.graph.params.n_angles
    res = 2.0 * math.pi / k
    n = max(1, math.ceil(abs(r.rotation_rad) / res))
    angles = r.angle_rad + np.linspace(0.0, r.rotation_rad, 2 * n + 1)[1:]
    bins = {int(b) for b in np.atleast_1d(angle_to_bin(angles, k))} - {r.bin}
    nodes = _near_nodes(ctx, r)
    pairs = np.flatnonzero(np.isin(ctx.table.principal, nodes))
    return {(int(p), b) for p in pairs for b in bins}


class RefusedSlides:
    """Search cost hook: slides like a refused one cost :data:`REFUSED_SLIDE_COST_M`.

    Like: from the refusal's DMG node or one within :data:`REFUSAL_RADIUS_M` of it, at an
    angle within :data:`SLIDE_BIN_SPREAD` bins of the refused one, toward a node that
    lies, seen from the refused contact, within :data:`SLIDE_CONE_RAD` of the refused
    slide's direction. Adds to ``inner`` (a cost
    model's own hook), if any.
    """

    def __init__(
        self,
        ctx: PlannerContext,
        refusals: Sequence[Refusal],
        inner: EdgeCostHook | None = None,
    ) -> None:
        self.contacts = ctx.graph.node_contacts_in_object
        self.k = ctx.graph.params.n_angles
        self.inner = inner
        self.cos_min = math.cos(SLIDE_CONE_RAD)
        #: node -> list of (bin, unit direction, contact) refused there
        self.by_node: dict[int, list[tuple[int, FloatArray, FloatArray]]] = {}
        for r in refusals:
            if r.kind != TRANSLATE:
                continue
            t = r.translation_in_object
            norm = float(np.linalg.norm(t))
            if norm < 1e-9:
                continue
            for n in _near_nodes(ctx, r).tolist():
                self.by_node.setdefault(n, []).append((r.bin, t / norm, r.contact_in_object))

    def __call__(self, n1: int, n2: int, b: int) -> float:
        """Extra cost (m) of the slide from node ``n1`` to ``n2`` at angle bin ``b``."""
        extra = 0.0 if self.inner is None else float(self.inner(n1, n2, b))
        refused = self.by_node.get(n1)
        if not refused:
            return extra
        for rb, u, at in refused:
            d = (b - rb) % self.k
            if min(d, self.k - d) > SLIDE_BIN_SPREAD:
                continue
            v = self.contacts[n2] - at  # the slide as made from the refused contact
            norm = float(np.linalg.norm(v))
            if norm > 1e-12 and float(u @ v) / norm >= self.cos_min:
                return extra + REFUSED_SLIDE_COST_M
        return extra


def avoiding(ctx: PlannerContext, cost: CostModel, refusals: Sequence[Refusal]) -> CostModel:
    """``cost`` with the refused primitives kept out of the search and the angle choice.

    Turns: the states they sweep into are blocked (:func:`turn_blocked_states`). Slides:
    :class:`RefusedSlides` makes them cost more than any route.
    """
    if not refusals:
        return cost
    blocked = set(cost.blocked_states)
    for r in refusals:
        if r.kind == ROTATE:
            blocked |= turn_blocked_states(ctx, r)
    hook = cost.extra_cost
    if any(r.kind == TRANSLATE for r in refusals):
        hook = RefusedSlides(ctx, refusals, cost.extra_cost)
    return replace(cost, blocked_states=frozenset(blocked), extra_cost=hook)
