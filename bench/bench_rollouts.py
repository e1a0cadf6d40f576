"""Expert rollout throughput: episodes per minute per core on YumiInHand-v0 (one JSON report).

Usage: python bench/bench_rollouts.py [--objects stairs,two-posts,mug] [--tasks in-hand,regrasp]
       [--episodes N] [--seed S] [--workers W]

Runs the DMG expert with :func:`training.rollouts.collect` (no dataset written) and reports,
per cell: wall time, summed per-episode time, episodes/minute/core (episodes per minute of
one worker's time, env creation excluded), mean steps, success counts and failures.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

from training.rollouts import RolloutConfig, collect, summarize


def bench_cell(obj: str, task: str, episodes: int, seed: int, workers: int) -> dict[str, object]:
    cfg = RolloutConfig("dmg_gym/YumiInHand-v0", obj, task, episodes, seed)
    t0 = time.perf_counter()
    recs = collect(cfg, workers=workers)
    wall = time.perf_counter() - t0
    rep = summarize(recs, wall)
    return {
        "object": obj,
        "task": task,
        "episodes": episodes,
        "workers": workers,
        "wall_s": wall,
        "episode_seconds_total": rep["episode_seconds_total"],
        "episodes_per_minute_per_core": rep["episodes_per_minute_per_core"],
        "episodes_per_minute_wall": 60.0 * episodes / wall,
        "mean_steps": rep["mean_steps"],
        "solved": rep["solved"],
        "infeasible": rep["infeasible"],
        "failures": rep["failures"],
        "env_failures": rep["env_failures"],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--objects", default="stairs,two-posts,mug")
    p.add_argument("--tasks", default="in-hand,regrasp")
    p.add_argument("--episodes", type=int, default=6)
    p.add_argument("--seed", type=int, default=1000)
    p.add_argument("--workers", type=int, default=1)
    a = p.parse_args()
    cells = [
        bench_cell(o, t, a.episodes, a.seed, a.workers)
        for o in a.objects.split(",")
        for t in a.tasks.split(",")
    ]
    total_eps = sum(int(c["episodes"]) for c in cells)  # type: ignore[call-overload]
    total_s = sum(float(c["episode_seconds_total"]) for c in cells)  # type: ignore[arg-type]
    report = {
        "bench": "rollouts",
        "cpu_count": os.cpu_count(),
        "load_average": os.getloadavg(),
        "cells": cells,
        "episodes_per_minute_per_core": 60.0 * total_eps / total_s if total_s else None,
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
