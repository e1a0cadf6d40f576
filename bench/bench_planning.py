"""Planning speed: in-hand query median/p99 and regrasp median on two-posts and the mug.

Usage: python bench/bench_planning.py [--queries N] [--seed S]   (prints one JSON report)
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from planners.dmg.build import build_dmg
from planners.dmg.params import DmgParams
from planners.mesh.objects import load_builtin
from planners.planning.context import PlannerContext
from planners.planning.plan import NodeAngle, plan


def bench_object(name: str, n: int, seed: int) -> dict[str, object]:
    mesh = load_builtin(name)
    graph = build_dmg(mesh, DmgParams(area_res_m=0.010), name)
    t0 = time.perf_counter()
    ctx = PlannerContext(graph, mesh).warm_up()
    ctx_s = time.perf_counter() - t0
    t = ctx.table
    rng = np.random.default_rng(seed)
    res = graph.params.angle_res_rad
    inhand, regrasp, kinds = [], [], {"in-hand": 0, "regrasp": 0, "infeasible": 0}
    valid = [i for i in range(graph.n_nodes) if len(t.pairs_of(i))]
    tries = 0
    while (len(inhand) < n or len(regrasp) < max(5, n // 10)) and tries < 20 * n:
        tries += 1
        a = int(rng.choice(valid))
        same = len(inhand) < n
        pool = [b for b in valid if (graph.node_component[b] == graph.node_component[a]) == same]
        if not pool:
            continue
        b = int(rng.choice(pool))
        ba = int(rng.choice(np.flatnonzero(t.joint[t.pairs_of(a)].any(0))))
        bb = int(rng.choice(np.flatnonzero(t.joint[t.pairs_of(b)].any(0))))
        p = plan(graph, mesh, NodeAngle(a, ba * res), NodeAngle(b, bb * res), context=ctx)
        kinds[p.kind] += 1
        if p.kind == "in-hand":
            inhand.append(p.planning_time_s)
        elif p.kind == "regrasp":
            regrasp.append(p.planning_time_s)

    def ms(x: list[float], q: float) -> float | None:
        return float(np.percentile(x, q) * 1e3) if x else None

    return {
        "nodes": graph.n_nodes,
        "pairs": t.n_pairs,
        "context_s": ctx_s,
        "context_parts_s": ctx.timings_s,
        "in_hand_queries": len(inhand),
        "in_hand_median_ms": ms(inhand, 50),
        "in_hand_p99_ms": ms(inhand, 99),
        "regrasp_queries": len(regrasp),
        "regrasp_median_ms": ms(regrasp, 50),
        "regrasp_p99_ms": ms(regrasp, 99),
        "outcomes": kinds,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--queries", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    report = {
        "bench": "planning",
        "area_res_mm": 10,
        "angle_res_deg": 5,
        "targets_ms": {"in_hand_median": 2.0, "regrasp_median": 50.0},
        "objects": {name: bench_object(name, a.queries, a.seed) for name in ("two-posts", "mug")},
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
