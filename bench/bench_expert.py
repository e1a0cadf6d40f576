"""The DMG expert's success table: seeded tasks per object and task family (JSON + markdown).

    MUJOCO_GL=egl python bench/bench_expert.py --episodes 50 --workers 2 [--markdown FILE]

Runs :func:`training.rollouts.collect` (what ``dmg-gym rollouts`` runs; no dataset written)
for every (object, task family) cell with reset seeds ``seed .. seed + episodes - 1`` and
prints one JSON report: per cell the rollout summary (solved, infeasible, solved/feasible,
mean final errors over the feasible episodes that ended held, failures by class with their
episode indices) and totals. ``--markdown`` also writes the table of ``docs/results/expert.md``.

``--pusher arm,support`` runs every cell with each pusher on the same seeds, side by side
(the fixed support of ``pusher="support"`` makes in-hand tasks only; its rows read
``object (support)``):

    MUJOCO_GL=egl python bench/bench_expert.py --objects box,cylinder,stairs,two-posts \
        --tasks in-hand --episodes 20 --pusher arm,support --workers 1
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

from training.rollouts import RolloutConfig, collect, summarize

COLUMNS = (
    "| object | task | episodes | solved | infeasible | solved/feasible | solved/all | "
    "pushes only | with regrasp | translations / rotations / regrasps (drags) | "
    "mean final contact err (mm) | mean final angle err (deg) | slip | drop | timeout | "
    "budget exhausted | wall s |"
)


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.0f} %"


def _num(x: Any) -> str:
    return "—" if x is None else f"{float(x):.1f}"


def cell(
    obj: str,
    task: str,
    episodes: int,
    seed: int,
    workers: int,
    lookahead: bool = True,
    pusher: str = "arm",
) -> dict[str, Any]:
    """The rollout summary of one cell."""
    cfg = RolloutConfig(
        "dmg_gym/YumiInHand-v0", obj, task, episodes, seed, lookahead=lookahead, pusher=pusher
    )
    t0 = time.perf_counter()
    recs = collect(cfg, workers=workers)
    out = {"object": obj, "task": task, **summarize(recs, time.perf_counter() - t0)}
    if pusher != "arm":
        out["pusher"] = pusher
    return out


def markdown(cells: list[dict[str, Any]]) -> str:
    """The table rows of ``docs/results/expert.md``."""
    rows = [COLUMNS, "|" + "---|" * COLUMNS.count(" | ") + "---|"]
    for c in cells:
        f = c["failures"]
        ep = c["executed_primitives"]
        n = max(int(c["episodes"]), 1)
        name = c["object"] if c.get("pusher", "arm") == "arm" else f"{c['object']} ({c['pusher']})"
        rows.append(
            f"| {name} | {c['task']} | {c['episodes']} | {c['solved']} | "
            f"{c['infeasible']} | {_pct(c['feasible_success_rate'])} "
            f"({c['solved_feasible']}/{c['episodes'] - c['infeasible']}) | "
            f"{_pct(c['success_rate'])} | "
            f"{c['solved_pushes_only']} ({_pct(c['solved_pushes_only'] / n)}) | "
            f"{c['solved_with_regrasp']} | "
            f"{ep['translation']} / {ep['rotation']} / {ep['regrasp']} "
            f"({c['primitive_methods'].get('drag', 0)}) | "
            f"{_num(c['mean_final_contact_error_mm'])} | "
            f"{_num(c['mean_final_angle_error_deg'])} | {f['execution_slip']} | {f['drop']} | "
            f"{f['timeout']} | {c.get('expert_budget_exhausted', 0)} | {c['seconds']:.0f} |"
        )
    return "\n".join(rows) + "\n"


def own_totals(cells: list[dict[str, Any]], task: str) -> dict[str, Any] | None:
    """Totals of one task family over the own set's cells (objects ``own:...``)."""
    own = [c for c in cells if c["object"].startswith("own:") and c["task"] == task]
    if not own:
        return None
    keys = ("episodes", "solved", "infeasible", "solved_feasible", "solved_pushes_only")
    out: dict[str, Any] = {"objects": len(own), **{k: sum(int(c[k]) for c in own) for k in keys}}
    feasible = out["episodes"] - out["infeasible"]
    out["solved_of_feasible"] = out["solved_feasible"] / feasible if feasible else None
    out["feasible_of_all"] = feasible / out["episodes"] if out["episodes"] else None
    out["pushes_only_of_all"] = (
        out["solved_pushes_only"] / out["episodes"] if out["episodes"] else None
    )
    out["executed_primitives"] = {
        k: sum(int(c["executed_primitives"][k]) for c in own)
        for k in ("translation", "rotation", "regrasp")
    }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--objects",
        default="stairs,two-posts,mug",
        help="comma-separated objects; 'own' expands to the project's procedural set",
    )
    ap.add_argument("--tasks", default="in-hand,regrasp")
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--markdown", type=Path, default=None)
    ap.add_argument("--no-lookahead", action="store_true", help="the expert without its dry runs")
    ap.add_argument(
        "--own-episodes",
        type=int,
        default=2,
        help="episodes per object of the own set ('own' in --objects)",
    )
    ap.add_argument(
        "--pusher",
        default="arm",
        help="comma-separated pushers per cell: arm (the second arm), support (the fixed "
        "support; in-hand tasks only)",
    )
    a = ap.parse_args()
    runs: list[tuple[str, int]] = []
    for o in a.objects.split(","):
        if o == "own":
            from planners.mesh.procedural import OWN_PREFIX, own_objects

            runs += [(OWN_PREFIX + n, a.own_episodes) for n in own_objects()]
        elif o:
            runs.append((o, a.episodes))
    pushers = [p for p in a.pusher.split(",") if p]
    cells = [
        cell(o, t, n, a.seed, a.workers, not a.no_lookahead, p)
        for o, n in runs
        for t in a.tasks.split(",")
        for p in pushers
        if p == "arm" or t == "in-hand"
    ]
    solved = sum(int(c["solved"]) for c in cells)
    solved_feasible = sum(int(c["solved_feasible"]) for c in cells)
    feasible = sum(int(c["episodes"]) - int(c["infeasible"]) for c in cells)
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
    ).stdout.strip()
    report = {
        "bench": "expert",
        "commit": commit,
        "episodes_per_cell": a.episodes,
        "seed": a.seed,
        "lookahead": not a.no_lookahead,
        "pushers": pushers,
        "solved": solved,
        "episodes": sum(int(c["episodes"]) for c in cells),
        "feasible": feasible,
        "solved_feasible": solved_feasible,
        "solved_of_feasible": solved_feasible / feasible if feasible else None,
        "expert_budget_exhausted": sum(int(c.get("expert_budget_exhausted", 0)) for c in cells),
        "cells": cells,
        "own_set": {t: own_totals(cells, t) for t in a.tasks.split(",")},
    }
    if a.markdown is not None:
        a.markdown.write_text(markdown(cells))
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
