"""Dual-arm regrasp planning (Algorithm 7): first-gripper regrasp, second grasp, releases."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from planners.planning.antipodal import RegraspParams, antipodal_pairs, dn_score, ranked_bins
from planners.planning.clearance import state_boxes
from planners.planning.context import PlannerContext
from planners.planning.grasp_map import MappedGrasp, state_mapped
from planners.planning.gripper_model import (
    GripperGeometry,
    boxes_collide,
    grasp_boxes,
    grippers_collide,
)
from planners.planning.inhand_path import mapped_waypoint, plan_in_hand
from planners.planning.inhand_search import CostModel, GraspState
from planners.planning.plan_types import InHandSequence

#: Second-gripper candidates examined at most (best d_n first).
MAX_SECOND_CANDIDATES = 80


@dataclass(frozen=True)
class RegraspSolution:
    """The four grasps and three in-hand sequences of a regrasp (paper's Algorithm 7)."""

    release_first: MappedGrasp
    grasp_second: MappedGrasp
    release_second: MappedGrasp
    grasp_first: MappedGrasp
    s0: InHandSequence
    s2: InHandSequence
    s1: InHandSequence


def _state(ctx: PlannerContext, pair: int, b: int) -> MappedGrasp:
    t = ctx.table
    return state_mapped(ctx, GraspState(pair, int(t.principal[pair]), int(t.secondary[pair]), b))


def _bfs_nodes(ctx: PlannerContext, start: int) -> Iterator[int]:
    """Nodes of ``start``'s component in BFS order from it (neighbours in id order)."""
    g = ctx.graph
    seen, queue = {start}, deque([start])
    while queue:
        n = queue.popleft()
        yield n
        for m in g.neighbors(n).tolist():
            if m not in seen:
                seen.add(m)
                queue.append(m)


def _releasable(ctx: PlannerContext, pair: int) -> bool:
    """Whether a gripper can open at a pair: nothing beyond either fingertip on the line."""
    t = ctx.table
    return bool(t.outermost[pair] and t.outward_clear[ctx.graph.node_area[t.principal[pair]]])


class RegraspPlanner:
    """Algorithm 7 for one query; see :func:`plan_regrasp`."""

    def __init__(
        self,
        ctx: PlannerContext,
        strategy: str,
        cost: CostModel | None,
        params: RegraspParams,
        geom: GripperGeometry,
    ) -> None:
        self.ctx, self.strategy, self.cost, self.params, self.geom = (
            ctx,
            strategy,
            cost,
            params,
            geom,
        )
        self.antipodal = antipodal_pairs(ctx, params)
        self.tries = 0
        self._second_bins: dict[int, list[int]] = {}

    def collide(self, a: MappedGrasp, b: MappedGrasp) -> bool:
        """Gripper/gripper collision of two grasps."""
        return grippers_collide(a.grasp, b.grasp, self.geom, self.params.clearance_m)

    def inhand(self, a: MappedGrasp, b: MappedGrasp) -> InHandSequence | None:
        """In-hand sequence between two grasps (empty if they are the same state)."""
        if a.state == b.state and np.allclose(a.grasp.contact_in_object, b.grasp.contact_in_object):
            return InHandSequence((mapped_waypoint(self.ctx, a),), ())
        self.tries += 1
        seq, _ = plan_in_hand(self.ctx, a, b, self.strategy, self.cost)
        return seq

    def component_candidates(
        self, around: MappedGrasp, side: tuple[float, float, float], need_release: bool
    ) -> Iterator[MappedGrasp]:
        """Grasps in the components of ``around``, nearest first (BFS from its node)."""
        t, comp = self.ctx.table, self.ctx.graph.node_component
        c2 = comp[around.state.secondary_node]
        for n in _bfs_nodes(self.ctx, around.state.node):
            for p in t.pairs_of(n).tolist():
                if comp[t.secondary[p]] != c2 or not self.antipodal[p]:
                    continue
                if need_release and not _releasable(self.ctx, p):
                    continue
                bins = ranked_bins(self.ctx, p, side, around.state.bin)
                if bins:
                    yield _state(self.ctx, p, bins[0])

    def first_regrasps(self, goal: MappedGrasp) -> Iterator[tuple[MappedGrasp, InHandSequence]]:
        """First-gripper regrasps with their in-hand sequence S1 to the goal (VI-C)."""
        if self.antipodal[goal.state.pair]:
            yield goal, InHandSequence((mapped_waypoint(self.ctx, goal),), ())
        for cand in self.component_candidates(goal, self.params.first_side, need_release=False):
            if cand.state.pair == goal.state.pair or self.tries >= self.params.max_inhand_tries:
                continue
            s1 = self.inhand(cand, goal)
            if s1 is not None:
                yield cand, s1

    def first_releases(self, start: MappedGrasp) -> Iterator[tuple[MappedGrasp, InHandSequence]]:
        """Release configurations of the first gripper with their sequence S0 (VI-E)."""
        if _releasable(self.ctx, start.state.pair):
            yield start, InHandSequence((mapped_waypoint(self.ctx, start),), ())
        for cand in self.component_candidates(start, self.params.first_side, need_release=True):
            if cand.state.pair == start.state.pair or self.tries >= self.params.max_inhand_tries:
                continue
            s0 = self.inhand(start, cand)
            if s0 is not None:
                yield cand, s0

    def second_bins(self, pair: int) -> list[int]:
        """The (at most 4) bins tried for a second-gripper grasp at ``pair`` (cached)."""
        bins = self._second_bins.get(pair)
        if bins is None:
            bins = ranked_bins(self.ctx, pair, self.params.second_side, require_side=True)[:4]
            self._second_bins[pair] = bins
        return bins

    def second_grasp(self, avoid: list[MappedGrasp]) -> MappedGrasp | None:
        """Best second-gripper grasp by d_n (eq. 11) that collides with none of ``avoid``.

        Candidates are the ``MAX_SECOND_CANDIDATES`` best pairs with ``d_n > 0``, each with
        its first four bins on the second gripper's side; all their gripper boxes are tested
        against ``avoid`` in one batch and the first clear candidate (in that order) wins.
        """
        t = self.ctx.table
        pairs = np.flatnonzero(self.antipodal)
        if pairs.shape[0] == 0:
            return None
        lines = [(a.grasp.contact_in_object, a.grasp.secondary_contact_in_object) for a in avoid]
        p1 = self.ctx.graph.node_contacts_in_object[t.principal[pairs]]
        score = dn_score(p1, t.hit_in_object[pairs], lines, self.params)
        order = np.lexsort((pairs, -score))
        cand_pairs: list[int] = []
        cand_bins: list[int] = []
        for i in order[:MAX_SECOND_CANDIDATES].tolist():
            if score[i] <= 0:
                break
            p = int(pairs[i])
            for b in self.second_bins(p):
                cand_pairs.append(p)
                cand_bins.append(b)
        if not cand_pairs:
            return None
        boxes = state_boxes(self.ctx, cand_pairs, cand_bins, self.geom)
        hit = np.zeros(len(cand_pairs), dtype=bool)
        for a in avoid:
            hit |= boxes_collide(boxes, grasp_boxes(a.grasp, self.geom), self.params.clearance_m)
        free = np.flatnonzero(~hit)
        if free.shape[0] == 0:
            return None
        i = int(free[0])
        return _state(self.ctx, cand_pairs[i], cand_bins[i])

    def second_release(
        self, g2: MappedGrasp, g1: MappedGrasp
    ) -> tuple[MappedGrasp, InHandSequence] | None:
        """Fallback VI-D: slide the second gripper away from ``g1`` before the handover."""
        for cand in self.component_candidates(g2, self.params.second_side, need_release=True):
            if self.tries >= self.params.max_inhand_tries:
                return None
            if self.collide(cand, g1):
                continue
            s2 = self.inhand(g2, cand)
            if s2 is not None:
                return cand, s2
        return None

    def solve(self, start: MappedGrasp, goal: MappedGrasp) -> RegraspSolution | str:
        """Run Algorithm 7; a solution, or the reason why there is none."""
        firsts = list(_take(self.first_regrasps(goal), 3))
        if not firsts:
            return "no antipodal regrasp on the goal's components reaches the goal in hand"
        releases = list(_take(self.first_releases(start), 2))
        if not releases:
            return "the first gripper cannot open at the start grasp or slide to where it can"
        empty = InHandSequence()
        for r1, s0 in releases:
            for g1, s1 in firsts:
                g2 = self.second_grasp([r1, g1])
                if g2 is not None:
                    return RegraspSolution(r1, g2, g2, g1, s0, empty, s1)
        # Fallback (VI-D): second grasp far from the current grasp only, then move either the
        # first gripper's regrasp or the second gripper's release away from each other.
        for r1, s0 in releases:
            g2 = self.second_grasp([r1])
            if g2 is None:
                continue
            for g1, s1 in firsts:
                if not self.collide(g1, g2):
                    return RegraspSolution(r1, g2, g2, g1, s0, empty, s1)
            for g1, s1 in firsts:
                rel = self.second_release(g2, g1)
                if rel is not None:
                    return RegraspSolution(r1, g2, rel[0], g1, s0, rel[1], s1)
        return "no second-gripper grasp is clear of the first gripper at both handovers"


def _take(
    it: Iterator[tuple[MappedGrasp, InHandSequence]], n: int
) -> Iterator[tuple[MappedGrasp, InHandSequence]]:
    for i, x in enumerate(it):
        if i >= n:
            return
        yield x


def plan_regrasp(
    ctx: PlannerContext,
    start: MappedGrasp,
    goal: MappedGrasp,
    strategy: str = "fewest-rotations",
    cost: CostModel | None = None,
    params: RegraspParams | None = None,
    geom: GripperGeometry | None = None,
) -> RegraspSolution | str:
    """Plan a dual-arm regrasp from ``start`` to ``goal`` (paper Algorithm 7).

    The first gripper regrasps directly at the goal when it can close there, else at the
    antipodal grasp of the goal's components nearest to the goal (BFS) from which an in-hand
    path ``S1`` reaches it. The second gripper takes the antipodal grasp of highest ``d_n``
    (eq. 11) whose gripper is clear of the first gripper at its release and at its regrasp;
    the fallback of VI-D scores by the current grasp only and then moves the first regrasp or
    the second release. The first gripper releases at the start unless it cannot open there
    (then ``S0`` slides it to a grasp where it can).

    Returns:
        The solution, or a string saying why there is none.
    """
    geom = geom or GripperGeometry(
        finger_length_m=ctx.graph.params.finger_length_m,
        finger_thickness_m=2 * ctx.graph.params.finger_radius_m,
    )
    planner = RegraspPlanner(ctx, strategy, cost, params or RegraspParams(), geom)
    return planner.solve(start, goal)
