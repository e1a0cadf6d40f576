"""In-hand path search (Algorithm 6): Dijkstra over (principal node, angle bin, secondary node)."""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.dmg.graph import DexterousManipulationGraph
from planners.errors import InvalidParameterError
from planners.planning.grasp import tangent_axes
from planners.planning.secondary import SecondaryTable

#: Extra cost hook: (from principal node, to principal node, angle bin) -> cost >= 0, metres.
EdgeCostHook = Callable[[int, int, int], float]


@dataclass(frozen=True)
class CostModel:
    """Edge costs of the in-hand search (paper section V-B and the execution section VII).

    Costs are in metres of fingertip travel; rotations are converted by a cost per radian.

    Attributes:
        rotation_cost_m_per_rad: Cost of rotating the fingers by one radian.
        pull_penalty: Factor (>= 1) on the length of a "pull" translation, one whose
            direction ``t`` has ``d . t > 0`` for the finger direction ``d`` (fingertip moving
            toward the gripper base: the object leaves the grasp and must be pulled, not
            pushed, by the second gripper). 1 disables it.
        large_rotation_threshold_rad: Rotations that take the fingers farther than this from
            the start angle pay ``large_rotation_cost_m_per_rad`` on top (grippers may collide).
        large_rotation_cost_m_per_rad: That extra cost per radian; 0 disables it.
        secondary_rule: ``"adjacent"`` (default): along a translation the secondary finger
            stays on its node or moves to a DMG neighbour of it. ``"component"``: any valid
            secondary node of the secondary's component (the paper's Algorithm 6).
        extra_cost: Optional hook adding a cost >= 0 to each translation.
        rear_clearance_m: If set, the search keeps to states whose object stays this far
            in front of the gripper base face or less deep behind the TCP: no vertex of
            the object's convex hull more than ``rear_clearance_m`` behind the TCP along the
            finger direction (the gripper's palm; the DMG models the fingers only). The
            start and goal states are kept as they are. ``None``: the paper's DMG.
        blocked_states: ``(pair, bin)`` states the search and the angle choice keep out
            of (the start and goal states are kept as they are): states an executor
            cannot reach, e.g. the angles a turn the env refused would sweep.
    """

    rotation_cost_m_per_rad: float = 0.01
    pull_penalty: float = 1.0
    large_rotation_threshold_rad: float = math.pi / 2
    large_rotation_cost_m_per_rad: float = 0.0
    secondary_rule: str = "adjacent"
    extra_cost: EdgeCostHook | None = None
    rear_clearance_m: float | None = None
    blocked_states: frozenset[tuple[int, int]] = frozenset()

    def __post_init__(self) -> None:
        if self.rear_clearance_m is not None and not (
            math.isfinite(self.rear_clearance_m) and self.rear_clearance_m > 0.0
        ):
            raise InvalidParameterError(
                "rear_clearance_m must be > 0 (e.g. 0.0205) or None for no palm check"
            )
        if not (math.isfinite(self.rotation_cost_m_per_rad) and self.rotation_cost_m_per_rad >= 0):
            raise InvalidParameterError("rotation_cost_m_per_rad must be >= 0, e.g. 0.01")
        if not (math.isfinite(self.pull_penalty) and self.pull_penalty >= 1.0):
            raise InvalidParameterError("pull_penalty must be a factor >= 1 (1 = no penalty)")
        if (
            not self.large_rotation_cost_m_per_rad >= 0
            or not self.large_rotation_threshold_rad >= 0
        ):
            raise InvalidParameterError("large-rotation threshold and cost must be >= 0")
        if self.secondary_rule not in ("adjacent", "component"):
            raise InvalidParameterError(
                f"secondary_rule must be 'adjacent' or 'component', got {self.secondary_rule!r}"
            )


@dataclass(frozen=True)
class GraspState:
    """A discrete grasp on the DMG: a secondary-table pair and an angle bin.

    Attributes:
        pair: Index into the :class:`SecondaryTable` (gives both nodes and the hit).
        node: Principal node.
        secondary_node: Secondary node.
        bin: Finger angle bin in the principal node's component frame.
    """

    pair: int
    node: int
    secondary_node: int
    bin: int


@dataclass(frozen=True)
class InHandPath:
    """A solution of the in-hand search: consecutive states differ by one primitive step.

    Attributes:
        states: The visited states, first = start, last = goal; consecutive states are a
            rotation by one bin (same pair) or a translation to a neighbouring principal node
            (same bin).
        cost: Total cost, metres.
    """

    states: tuple[GraspState, ...]
    cost: float


@dataclass(frozen=True)
class InHandResult:
    """Outcome of one in-hand query: a path, or None and the reason why not."""

    path: InHandPath | None
    reason: str
    expanded: int = 0


class InHandSearch:
    """Precomputed search structure for one graph + secondary table (read-only).

    Per pair, the joint mask as a Python int bit set and the translation successors
    ``(pair', length, a, b)`` where ``cos(phi) a + sin(phi) b > 0`` tells a pull. Built once
    and shared by all queries; nothing is written into the graph or the table.
    """

    def __init__(
        self,
        graph: DexterousManipulationGraph,
        table: SecondaryTable,
        hull_in_object: npt.NDArray[np.float64] | None = None,
    ) -> None:
        self.graph = graph
        #: (M, 3) vertices of the object's convex hull (for ``CostModel.rear_clearance_m``).
        self.hull = None if hull_in_object is None else np.asarray(hull_in_object, np.float64)
        self._palm: dict[float, npt.NDArray[np.bool_]] = {}
        self.table = table
        k = graph.params.n_angles
        self.k = k
        self.res = graph.params.angle_res_rad
        self.bits = [
            int.from_bytes(np.packbits(m, bitorder="little").tobytes(), "little")
            for m in table.joint
        ]
        self.cos = [math.cos(b * self.res) for b in range(k)]
        self.sin = [math.sin(b * self.res) for b in range(k)]
        self._succ: dict[str, list[list[tuple[int, float, float, float]]]] = {}
        self.principal: list[int] = table.principal.tolist()
        self.node_contacts = np.ascontiguousarray(graph.node_contacts_in_object)

    def palm_bits(self, clearance_m: float) -> list[int]:
        """:meth:`palm_mask` per pair as Python int bit sets (the search's masks)."""
        return [
            int.from_bytes(np.packbits(row, bitorder="little").tobytes(), "little")
            for row in self.palm_mask(clearance_m)
        ]

    def palm_mask(self, clearance_m: float) -> npt.NDArray[np.bool_]:
        """(P, K) bool: per pair, the bins whose object stays clear of the palm (cached).

        A bin is clear when no hull vertex lies more than ``clearance_m`` behind the TCP
        (midpoint of the contacts) along the finger direction, the bin's direction made
        orthogonal to the closing axis (the gripper frame of
        :func:`~planners.planning.gripper_model.gripper_boxes_batch`).

        Raises:
            InvalidParameterError: The search was built without the object's hull.
        """
        key = float(clearance_m)
        if key in self._palm:
            return self._palm[key]
        if self.hull is None:
            raise InvalidParameterError(
                "a palm clearance needs the object's hull: build the search through "
                "PlannerContext (ctx.search)"
            )
        g, t = self.graph, self.table
        nodes = t.principal
        p1 = g.node_contacts_in_object[nodes]
        x = t.hit_in_object - p1
        x /= np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)
        centre = 0.5 * (p1 + t.hit_in_object)
        u, v = tangent_axes(g, nodes)
        phi = np.arange(self.k) * self.res
        f = np.cos(phi)[None, :, None] * u[:, None, :] + np.sin(phi)[None, :, None] * v[:, None, :]
        f -= np.einsum("pkj,pj->pk", f, x)[..., None] * x[:, None, :]
        f /= np.maximum(np.linalg.norm(f, axis=2, keepdims=True), 1e-12)
        out = np.zeros((t.n_pairs, self.k), dtype=bool)
        for lo in range(0, t.n_pairs, 512):  # (chunk, K, M) depths
            hi = min(lo + 512, t.n_pairs)
            depth = np.einsum("pkj,mj->pkm", f[lo:hi], self.hull).max(axis=2)
            depth -= np.einsum("pkj,pj->pk", f[lo:hi], centre[lo:hi])
            out[lo:hi] = depth <= key
        self._palm[key] = out
        return out

    def successors(self, rule: str) -> list[list[tuple[int, float, float, float]]]:
        """Translation successors of every pair under a secondary rule (cached)."""
        if rule not in self._succ:
            self._succ[rule] = self._build_successors(rule)
        return self._succ[rule]

    def _build_successors(self, rule: str) -> list[list[tuple[int, float, float, float]]]:
        g, t = self.graph, self.table
        contacts = g.node_contacts_in_object
        comp = g.node_component
        u_all, v_all = tangent_axes(g, np.arange(g.n_nodes))
        out: list[list[tuple[int, float, float, float]]] = []
        for p in range(t.n_pairs):
            n1, n2 = int(t.principal[p]), int(t.secondary[p])
            near2 = set(g.neighbors(n2).tolist()) | {n2}
            row: list[tuple[int, float, float, float]] = []
            for m1 in g.neighbors(n1).tolist():
                vec = contacts[m1] - contacts[n1]
                length = float(np.linalg.norm(vec))
                a = float(u_all[n1] @ vec)  # d(phi) . vec = cos(phi) a + sin(phi) b
                b = float(v_all[n1] @ vec)
                for q in range(int(t.indptr[m1]), int(t.indptr[m1 + 1])):
                    m2 = int(t.secondary[q])
                    ok = m2 in near2 if rule == "adjacent" else comp[m2] == comp[n2]
                    if ok:
                        row.append((q, length, a, b))
            out.append(row)
        return out

    def search(
        self, start: GraspState, goal: GraspState, cost: CostModel | None = None
    ) -> InHandResult:
        """Cheapest in-hand path from ``start`` to ``goal`` (A* = Dijkstra with a potential).

        The potential (Euclidean distance to the goal contact + rotation cost of the
        remaining circular angle difference) is consistent, so the result is a Dijkstra
        optimum; ties are broken by the integer state key, so results are deterministic.
        """
        cost = cost or CostModel()
        g, k = self.graph, self.k
        comp = g.node_component
        if (
            comp[start.node] != comp[goal.node]
            or comp[start.secondary_node] != comp[goal.secondary_node]
        ):
            return InHandResult(None, "start and goal lie in different DMG components (eq. 6)")
        for name, st in (("start", start), ("goal", goal)):
            if not (self.bits[st.pair] >> st.bin) & 1:
                return InHandResult(None, f"the {name} angle is not free for both fingers")
        succ = self.successors(cost.secondary_rule)
        bits = self.bits
        if cost.rear_clearance_m is not None or cost.blocked_states:
            bits = list(self.bits)
            if cost.rear_clearance_m is not None:
                palm = self.palm_bits(cost.rear_clearance_m)
                bits = [b & m for b, m in zip(bits, palm, strict=True)]
            for p_b, b_b in cost.blocked_states:
                if not (0 <= p_b < len(bits) and 0 <= b_b < k):
                    raise InvalidParameterError(
                        f"blocked state {(p_b, b_b)} is not a (pair, bin) of this DMG: pairs "
                        f"0..{len(bits) - 1}, bins 0..{k - 1}"
                    )
                bits[p_b] &= ~(1 << b_b)
            for st in (start, goal):  # their own states are the env's: kept
                bits[st.pair] |= 1 << st.bin
        rot = cost.rotation_cost_m_per_rad * self.res
        big_bins = cost.large_rotation_threshold_rad / self.res
        big = cost.large_rotation_cost_m_per_rad * self.res
        hook = cost.extra_cost
        pull = cost.pull_penalty
        plain = hook is None and pull == 1.0
        contacts = self.node_contacts
        hnode = np.linalg.norm(contacts - contacts[goal.node], axis=1).tolist()
        principal = self.principal
        cosl, sinl = self.cos, self.sin
        half = k // 2

        def cdist(a: int, b: int) -> int:
            d = (b - a) % k
            return k - d if d > half else d

        # potential of the remaining rotation, and the rotation offset from the start
        hrot = [rot * cdist(b, goal.bin) for b in range(k)]
        dstart = [cdist(start.bin, b) for b in range(k)]
        s0 = start.pair * k + start.bin
        goal_key = goal.pair * k + goal.bin
        best: dict[int, float] = {s0: 0.0}
        prev: dict[int, int] = {}
        heap: list[tuple[float, float, int]] = [
            (hnode[principal[start.pair]] + hrot[start.bin], 0.0, s0)
        ]
        closed: set[int] = set()
        push, pop, inf = heapq.heappush, heapq.heappop, math.inf
        while heap:
            _, gs, s = pop(heap)
            if s in closed:
                continue
            closed.add(s)
            if s == goal_key:
                return InHandResult(self._path(prev, s, gs), "ok", len(closed))
            p, b = divmod(s, k)
            pb = bits[p]
            hp = hnode[principal[p]]
            base = p * k
            for nb in (b + 1 if b + 1 < k else 0, b - 1 if b else k - 1):
                if (pb >> nb) & 1:
                    c = gs + rot
                    if big and dstart[nb] > big_bins and dstart[nb] > dstart[b]:
                        c += big
                    key = base + nb
                    if c < best.get(key, inf):
                        best[key] = c
                        prev[key] = s
                        push(heap, (c + (hp + hrot[nb]), c, key))
            hb = hrot[b]
            if plain:
                for q, length, _a, _b in succ[p]:
                    if (bits[q] >> b) & 1:
                        c = gs + length
                        key = q * k + b
                        if c < best.get(key, inf):
                            best[key] = c
                            prev[key] = s
                            push(heap, (c + (hnode[principal[q]] + hb), c, key))
                continue
            n1 = principal[p]
            cb, sb = cosl[b], sinl[b]
            for q, length, a, bb in succ[p]:
                if not (bits[q] >> b) & 1:
                    continue
                c = length * pull if (cb * a + sb * bb) > 0 else length
                if hook is not None:
                    c += max(0.0, float(hook(n1, principal[q], b)))
                c += gs
                key = q * k + b
                if c < best.get(key, inf):
                    best[key] = c
                    prev[key] = s
                    push(heap, (c + (hnode[principal[q]] + hb), c, key))
        return InHandResult(
            None, "no in-hand path: every route is blocked for one of the fingers", len(closed)
        )

    def translation_penalties(self, pairs: list[int], cost: CostModel) -> np.ndarray | None:
        """(M, K) extra cost of each bin on each translation between consecutive ``pairs``.

        The part of the edge cost that depends on the angle: ``(pull_penalty - 1) * length``
        for pulls plus the hook. None when the cost model has neither.
        """
        if cost.pull_penalty == 1.0 and cost.extra_cost is None:
            return None
        g, t, k = self.graph, self.table, self.k
        phi = np.arange(k) * self.res
        out = np.zeros((len(pairs) - 1, k))
        for i, (p, q) in enumerate(itertools.pairwise(pairs)):
            n1, m1 = int(t.principal[p]), int(t.principal[q])
            vec = g.node_contacts_in_object[m1] - g.node_contacts_in_object[n1]
            u, v = tangent_axes(g, [n1])
            a, b = float(u[0] @ vec), float(v[0] @ vec)
            pull = (np.cos(phi) * a + np.sin(phi) * b) > 0
            out[i] = pull * (cost.pull_penalty - 1.0) * float(np.linalg.norm(vec))
            if cost.extra_cost is not None:
                out[i] += [max(0.0, float(cost.extra_cost(n1, m1, bb))) for bb in range(k)]
        return out

    def _path(self, prev: dict[int, int], end: int, total: float) -> InHandPath:
        keys = [end]
        while keys[-1] in prev:
            keys.append(prev[keys[-1]])
        t, k = self.table, self.k
        states = tuple(
            GraspState(p, int(t.principal[p]), int(t.secondary[p]), b)
            for p, b in (divmod(key, k) for key in reversed(keys))
        )
        return InHandPath(states, float(total))
