"""Primitive accuracy of YumiInHand-v0 over many seeded states per object (JSON).

For each object, resets with seeds ``seed, seed + 1, ...`` and, at each state where the env
reports the primitive feasible, runs one of: a 20 mm translation (first feasible direction
of seven in the grasp plane), a +-30 deg rotation, a regrasp (far second grasp first, the
episode's goal as the first gripper's new grasp), that regrasp with a 10 mm slide of the
object in the second gripper (S2). It reports per object and primitive the number of
trials, how many met the accuracy target (20 +- 2 mm, 30 +- 3 deg, held at the planned
grasp within 5 mm; S2: also its slide 10 +- 2 mm), drops, and the measured values.

    MUJOCO_GL=egl python bench/bench_inhand_accuracy.py --trials 10 --max-seeds 200
    MUJOCO_GL=egl python bench/bench_inhand_accuracy.py --primitives translation
    MUJOCO_GL=egl python bench/bench_inhand_accuracy.py --pusher support \
        --objects box cylinder stairs --trials 10

``--pusher support``: the fixed support pushes (the holding arm moves against it, ECTS with
alpha = 0, ``task="in-hand"``); only the translation and rotations exist there (the
default primitives then), and the report adds how far the parked second arm's joints
moved over each trial (``other_arm_max_dq_rad``).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import dmg_gym  # noqa: F401  (registers the ids)
from planners.expert.feasible import candidate_grasp6

OBJECTS = ("box", "stairs", "two-posts", "cylinder", "mug")
PRIMITIVES = (
    "translation",
    "rotation+",
    "rotation-",
    "regrasp",
    "regrasp_s2",
    "drag_translation",
    "drag_rotation+",
    "drag_rotation-",
)
DIRECTIONS = [np.array([0.0, np.sin(a), np.cos(a)]) for a in np.radians(np.arange(-90, 91, 30))]


def _action(kind: int, t: Any = (0.0, 0.0, 0.0), gamma: float = 0.0, regrasp: Any = None) -> dict:
    return {
        "type": kind,
        "translation_m": np.asarray(t, dtype=np.float64),
        "rotation_rad": np.array([gamma]),
        "regrasp": np.zeros(12) if regrasp is None else np.asarray(regrasp, dtype=np.float64),
    }


def _angle(goal: np.ndarray) -> float:
    return float(np.arctan2(goal[6], goal[7]))


def _translation(u: Any) -> dict[str, Any] | None:
    for d in DIRECTIONS:
        if u.translation_feasible(0.02 * d):
            return _action(0, 0.02 * d)
    return None


def _rotation(sign: float) -> Callable[[Any], dict[str, Any] | None]:
    def make(u: Any) -> dict[str, Any] | None:
        g = sign * np.radians(30.0)
        return _action(1, gamma=g) if u.rotation_feasible(g) else None

    return make


#: Directions of the drags' translations: the whole grasp plane, pulls (``t_z < 0``) too.
DRAG_DIRECTIONS = [np.array([0.0, np.sin(a), np.cos(a)]) for a in np.radians(np.arange(0, 360, 45))]


def _drag_translation(u: Any) -> dict[str, Any] | None:
    """A 20 mm translation that no push makes but a drag does."""
    opening = float(u.observation_vector()[11 if u.first == "left" else 12])
    for d in DRAG_DIRECTIONS:
        t = 0.02 * d
        if u.executor.translation_legs(t, opening) is None and u.translation_feasible(t):
            return _action(0, t)
    return None


def _drag_rotation(sign: float) -> Callable[[Any], dict[str, Any] | None]:
    def make(u: Any) -> dict[str, Any] | None:
        g = sign * np.radians(30.0)
        if u.executor.rotation_lever(g) is None and u.rotation_feasible(g):
            return _action(1, gamma=g)
        return None

    return make


def _regrasp(u: Any) -> dict[str, Any] | None:
    poses = u.candidates.poses_in_object
    cur = u.executor.grasp_pose(u.first)[:3, 3]
    order = np.argsort(-np.linalg.norm(poses[:, :3, 3] - cur, axis=1))
    for s in order[:200:5]:
        if not u.candidates.fingertips_only[s]:
            continue
        a = np.concatenate([candidate_grasp6(u, int(s)), candidate_grasp6(u, u.goal_index)])
        if u.regrasp_feasible(a):
            return _action(2, regrasp=a)
    return None


#: S2 slides tried with the regrasp of :func:`_regrasp` (second TCP frame, m).
S2_SLIDES = [0.01 * d for d in DIRECTIONS]


def _regrasp_s2(u: Any) -> dict[str, Any] | None:
    """The regrasp of :func:`_regrasp` with a 10 mm slide in the second gripper (S2)."""
    base = _regrasp(u)
    if base is None:
        return None
    for t in S2_SLIDES:
        a = np.concatenate([base["regrasp"][:12], t, [0.0]])
        if u.regrasp_feasible(a):
            return _action(2, regrasp=a)
    return None


def _measure(kind: str, before: dict, after: dict, info: dict) -> tuple[float, bool]:
    if kind.endswith("translation"):
        moved = float(np.linalg.norm(after["achieved_goal"][:3] - before["achieved_goal"][:3]))
        return 1e3 * moved, abs(moved - 0.02) <= 0.002
    if "rotation" in kind:
        d = _angle(after["achieved_goal"]) - _angle(before["achieved_goal"])
        turned = float(np.degrees(np.angle(np.exp(1j * d))))
        target = 30.0 if kind.endswith("+") else -30.0
        return turned, abs(turned - target) <= 3.0
    err = 1e3 * float(info["contact_error_m"])
    if kind == "regrasp_s2":  # held at the planned grasp and the S2 slide 10 +- 2 mm
        return err, err < 5.0 and abs(float(info["s2_slide_m"]) - 0.01) <= 0.002
    return err, err < 5.0


#: Primitives that exist with ``--pusher support``.
SUPPORT_PRIMITIVES = ("translation", "rotation+", "rotation-")


def run(
    obj: str,
    kind: str,
    make: Callable,
    trials: int,
    seed: int,
    max_seeds: int,
    pusher: str = "arm",
) -> dict:
    kwargs: dict[str, Any] = {} if pusher == "arm" else {"pusher": pusher}
    env = gym.make("dmg_gym/YumiInHand-v0", object=obj, **kwargs)
    u: Any = env.unwrapped
    other = "left" if u.first == "right" else "right"
    values: list[float] = []
    ok, drops = 0, 0
    seeds: list[int] = []
    off: list[float] = []
    methods: list[str] = []
    other_dq: list[float] = []
    t0 = time.perf_counter()
    for s in range(seed, seed + max_seeds):
        if len(values) >= trials:
            break
        before, _ = env.reset(seed=s)
        action = make(u)
        if action is None:
            continue
        planned = u.executor.grasp_pose(u.first)[:3, :3] @ action["translation_m"]
        q_other = u.data.qpos[u.arm_qpos_adr[other]].copy()
        after, _, term, _, info = env.step(action)
        other_dq.append(float(np.abs(u.data.qpos[u.arm_qpos_adr[other]] - q_other).max()))
        if kind.endswith("translation"):  # distance of the achieved from the planned vector
            moved = after["achieved_goal"][:3] - before["achieved_goal"][:3]
            off.append(round(1e3 * float(np.linalg.norm(moved - planned)), 2))
        value, good = _measure(kind, before, after, info)
        good = good and bool(info["held"]) and not term
        values.append(round(value, 2))
        methods.append(str(info.get("primitive_method", "")))
        seeds.append(s)
        ok += int(good)
        drops += int(not info["held"])
    env.close()
    return {
        "trials": len(values),
        "within_tolerance": ok,
        "drops": drops,
        "values": values,
        "seeds": seeds,
        "methods": methods,
        **({"off_planned_vector_mm": off} if off else {}),
        **({"other_arm_max_dq_rad": max(other_dq, default=0.0)} if pusher != "arm" else {}),
        "seconds": round(time.perf_counter() - t0, 1),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", default=list(OBJECTS))
    ap.add_argument("--trials", type=int, default=10, help="feasible states per primitive")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-seeds", type=int, default=200, help="seeds searched per primitive")
    ap.add_argument(
        "--primitives",
        nargs="+",
        default=None,
        choices=list(PRIMITIVES),
        help="primitives to measure (default: all; with --pusher support its three)",
    )
    ap.add_argument(
        "--pusher",
        default="arm",
        choices=("arm", "support"),
        help="who pushes: the second arm (default) or the fixed support",
    )
    args = ap.parse_args()
    if args.primitives is None:
        args.primitives = list(PRIMITIVES if args.pusher == "arm" else SUPPORT_PRIMITIVES)
    kinds: dict[str, Callable] = {
        "translation": _translation,
        "rotation+": _rotation(1.0),
        "rotation-": _rotation(-1.0),
        "regrasp": _regrasp,
        "regrasp_s2": _regrasp_s2,
        "drag_translation": _drag_translation,
        "drag_rotation+": _drag_rotation(1.0),
        "drag_rotation-": _drag_rotation(-1.0),
    }
    kinds = {k: kinds[k] for k in args.primitives}
    out: dict[str, Any] = {"trials": args.trials, "seed": args.seed, "results": {}}
    if args.pusher != "arm":
        out["pusher"] = args.pusher
    for obj in args.objects:
        out["results"][obj] = {
            k: run(obj, k, make, args.trials, args.seed, args.max_seeds, args.pusher)
            for k, make in kinds.items()
        }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
