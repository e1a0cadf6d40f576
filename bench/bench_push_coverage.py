"""Which in-hand pushes the env can execute at seeded start grasps, without simulating.

    MUJOCO_GL=egl python bench/bench_push_coverage.py [--objects stairs,box] [--grasps 8]

For every object, ``--grasps`` seeded resets of ``YumiInHand-v0`` (in-hand task family,
reset seeds ``seed .. seed + grasps - 1``) give start grasps; at each, the env's own
feasibility queries are asked for 10 mm contact slides in 8 directions of the grasp plane
(holder TCP frame: ``(0, cos k 45 deg, sin k 45 deg)``) and turns of +-30 deg. Prints one
JSON report: per object the share of the 10 primitives that are executable
(``executable``), the same among the slides that keep the grasp on its faces
(``executable_grasp_kept``: a slide that leaves its face, or a turn that sweeps the object
into the holder's base, is geometrically impossible for any push), and the
refusal reasons of the slides (:meth:`~dmg_gym.envs.inhand.feasibility.PushFeasibility.
push_refusal` of the single push along the slide).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import time
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np

import dmg_gym  # noqa: F401  (registers the envs)
from dmg_gym.envs.common.pusher_volumes import base_clear_over_turn
from dmg_gym.envs.inhand.feasibility import slide_keeps_grasp

SLIDE_M = 0.010
TURN_RAD = float(np.radians(30.0))
DIRECTIONS = 8


def slides() -> list[np.ndarray]:
    """The (3,) holder-TCP slides of the count."""
    a = 2.0 * np.pi * np.arange(DIRECTIONS) / DIRECTIONS
    return [SLIDE_M * np.array([0.0, np.cos(x), np.sin(x)]) for x in a]


def count_object(obj: str, grasps: int, seed: int) -> dict[str, Any]:
    """The count of one object."""
    env = gym.make("dmg_gym/YumiInHand-v0", object=obj, task="in-hand")
    u = env.unwrapped
    ok = total = kept = ok_kept = 0
    reasons: collections.Counter[str] = collections.Counter()
    turns_ok = turns_kept = slides_kept = slides_kept_ok = 0
    t0 = time.perf_counter()
    for k in range(grasps):
        env.reset(seed=seed + k)
        ex = u.executor
        o = u.observation_vector()
        opening = float(o[11 if u.first == "left" else 12])
        pose = ex.grasp_pose(ex.holder)
        for t in slides():
            feasible = bool(u.translation_feasible(t))
            keeps = slide_keeps_grasp(ex.obj, pose, t, opening)
            total += 1
            ok += feasible
            kept += keeps
            ok_kept += feasible and keeps
            slides_kept += keeps
            slides_kept_ok += feasible and keeps
            if not feasible:
                reasons[ex.push_refusal(t, opening, pose) or "legs"] += 1
        for g in (TURN_RAD, -TURN_RAD):
            feasible = bool(u.rotation_feasible(g))
            clear = base_clear_over_turn(ex.obj.surface_points, pose, g)
            total += 1
            kept += clear
            ok += feasible
            ok_kept += feasible and clear
            turns_ok += feasible
            turns_kept += clear
    env.close()
    return {
        "object": obj,
        "grasps": grasps,
        "primitives": total,
        "executable": ok / total,
        "executable_grasp_kept": ok_kept / max(kept, 1),
        "slides_grasp_kept": slides_kept / (DIRECTIONS * grasps),
        "slides_executable_of_kept": slides_kept_ok / max(slides_kept, 1),
        "turns_executable": turns_ok / (2 * grasps),
        "turns_clear_of_base": turns_kept / (2 * grasps),
        "slide_refusals": dict(reasons.most_common()),
        "wall_s": round(time.perf_counter() - t0, 2),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--objects", default="stairs,two-posts,box,cylinder,mug")
    p.add_argument("--grasps", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    rows = [count_object(o, a.grasps, a.seed) for o in a.objects.split(",") if o]
    print(json.dumps({"bench": "push_coverage", "slide_m": SLIDE_M, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
