"""Env speed: YumiPush-v0 steps/s vs the raw mj_step bound, HandManipulateBlock-v1, primitives.

YumiPush-v0 runs at its default (flat-layout) physics, 4 ms x 10, and at YumiInHand-v0's
2 ms x 20 (the side layout's default), both a 40 ms env step, with the scripted push's
success on the same seeded goals at each, in both layouts, so the speed of the coarser step
is set against what it does to the pushes. YumiPush-v0 and HandManipulateBlock-v1 are
stepped in alternating blocks of 250 steps (their ratio is then immune to the host's speed
drifting during the run). Prints one JSON object. Run:
``MUJOCO_GL=egl python bench/bench_envs.py [--steps N] [--primitives K]
[--push-episodes E]``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import platform
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import dmg_gym  # noqa: F401

sys.path.insert(0, str(Path(__file__).resolve().parent))
import robotics_compat


class _TimedMujoco:
    """Stand-in for the ``mujoco`` module inside push_env that times ``mj_step`` calls."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.timing = False

    def __getattr__(self, name: str) -> object:
        return getattr(mujoco, name)

    def mj_step(self, m: mujoco.MjModel, d: mujoco.MjData, nstep: int = 1) -> None:
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, nstep=nstep)
        if self.timing:
            self.seconds += time.perf_counter() - t0


#: The two physics settings compared: YumiPush-v0's default and YumiInHand-v0's.
PHYSICS = {
    "4ms_x10": {"timestep_s": 0.004, "frame_skip": 10, "settle_steps": 50},
    "2ms_x20": {"timestep_s": 0.002, "frame_skip": 20, "settle_steps": 100},
}
#: The entry that is YumiPush-v0's default (flat layout).
DEFAULT_PHYSICS = "4ms_x10"


class _PushRun:
    """YumiPush-v0 stepped in blocks: env step time and the raw mj_step time of those steps."""

    def __init__(self, steps: int, kwargs: dict[str, Any]) -> None:
        from dmg_gym.envs.push import env as push_env

        self.module = push_env
        self.timed = _TimedMujoco()
        self.env = gym.make("dmg_gym/YumiPush-v0", **kwargs)
        self.env.action_space.seed(0)
        self.env.reset(seed=0)
        self.actions = [self.env.action_space.sample() for _ in range(steps)]
        self.done, self.resets, self.env_s = 0, 0, 0.0

    def run(self, n: int) -> None:
        env, timed = self.env, self.timed
        self.module.mujoco = timed  # type: ignore[assignment]
        for a in self.actions[self.done : self.done + n]:
            timed.timing = True
            t0 = time.perf_counter()
            _, _, term, trunc, _ = env.step(a)
            self.env_s += time.perf_counter() - t0
            timed.timing = False
            if term or trunc:
                env.reset()
                self.resets += 1
        self.done = min(len(self.actions), self.done + n)
        self.module.mujoco = mujoco  # type: ignore[assignment]

    def report(self) -> dict[str, float]:
        u = self.env.unwrapped
        raw = self.done * u.frame_skip / self.timed.seconds
        bound = raw / u.frame_skip
        rate = self.done / self.env_s
        return {
            "env_steps_per_s": rate,
            "raw_mj_step_per_s": raw,
            "bound_env_steps_per_s": bound,
            "fraction_of_bound": rate / bound,
            "frame_skip": u.frame_skip,
            "timestep_s": float(u.model.opt.timestep),
            "resets_not_timed": self.resets,
        }


def push_rate(steps: int, kwargs: dict[str, Any]) -> dict[str, float]:
    """Env steps/s (step calls only) and the raw mj_step time of the very same steps."""
    run = _PushRun(steps, kwargs)
    run.run(steps)
    return run.report()


def scripted_push_success(episodes: int, kwargs: dict[str, Any]) -> dict[str, Any]:
    """The scripted push on reset seeds 1000.. per layout and task: success at the last step."""
    from dmg_gym.envs.push.scripted import ScriptedPushPolicy

    out: dict[str, Any] = {}
    for layout, task in itertools.product(("flat", "side"), ("translation", "rotation")):
        env = gym.make("dmg_gym/YumiPush-v0", task=task, layout=layout, **kwargs)
        policy = ScriptedPushPolicy(env)
        wins, errors_mm = 0, []
        for seed in range(1000, 1000 + episodes):
            obs, _ = env.reset(seed=seed)
            term = trunc = False
            while not (term or trunc):
                obs, _, term, trunc, info = env.step(policy.predict(obs)[0])
            wins += bool(info["is_success"])
            errors_mm.append(1e3 * float(info["pos_error_m"]))
        env.close()
        out[f"{layout}_{task}"] = {
            "success": wins / episodes,
            "median_final_error_mm": float(np.median(errors_mm)),
        }
    return out


class _HandRun:
    """HandManipulateBlock-v1 stepped in blocks (``None`` env if it does not install)."""

    def __init__(self) -> None:
        self.env: Any = None
        self.status: dict[str, Any] = {}
        try:
            import gymnasium_robotics

            self.patched = robotics_compat.patch()  # its joint helpers fail on MuJoCo 4's enums
            gym.register_envs(gymnasium_robotics)
            self.env = gym.make("HandManipulateBlock-v1")
        except Exception as exc:
            import traceback

            where = traceback.extract_tb(exc.__traceback__)[-1]
            reason = f"{type(exc).__name__} {exc} at {Path(where.filename).name}:{where.lineno}: "
            self.status = {"status": "unavailable", "reason": (reason + str(where.line))[:300]}
            return
        self.env.action_space.seed(0)
        self.env.reset(seed=0)
        self.done, self.seconds = 0, 0.0

    def run(self, n: int) -> None:
        if self.env is None:
            return
        env = self.env
        t0 = time.perf_counter()
        for _ in range(n):
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if term or trunc:
                env.reset()
        self.seconds += time.perf_counter() - t0
        self.done += n

    def report(self) -> dict[str, object]:
        if self.env is None:
            return self.status
        return {
            "status": "ok",
            "env_steps_per_s": self.done / self.seconds,
            "dt_s": float(self.env.unwrapped.dt),
            "mujoco_utils_patched": self.patched,
        }


def side_by_side(steps: int, block: int = 250) -> tuple[dict[str, float], dict[str, object]]:
    """YumiPush-v0 (default physics) and HandManipulateBlock-v1, in alternating blocks.

    Interleaving ``block`` steps of each keeps a drift of the host's speed during the run
    out of their ratio: measured one after the other, the ratio varies by tens of per cent
    from run to run (docs/results/simulation.md).
    """
    push, hand = _PushRun(steps, PHYSICS[DEFAULT_PHYSICS]), _HandRun()
    while push.done < steps:
        push.run(block)
        hand.run(block)
    return push.report(), hand.report()


def primitive_seconds(k: int) -> dict[str, Any]:
    env = gym.make("dmg_gym/YumiInHand-v0")
    u = env.unwrapped
    out: dict[str, Any] = {}
    directions = [np.array([0.0, np.sin(a), np.cos(a)]) for a in np.radians(range(-90, 91, 30))]
    for name, kind in (("translation", 0), ("rotation", 1)):
        times, seed = [], 0
        while len(times) < k and seed < 200:  # executed primitives only (not refusals)
            env.reset(seed=seed)
            seed += 1
            t = next((0.02 * d for d in directions if u.translation_feasible(0.02 * d)), None)
            if (kind == 0 and t is None) or (kind == 1 and not u.rotation_feasible(0.3)):
                continue
            a = {
                "type": kind,
                "translation_m": np.zeros(3) if t is None else t,
                "rotation_rad": np.array([0.3]),
                "regrasp": np.zeros(12),
            }
            t0 = time.perf_counter()
            env.step(a)
            times.append(time.perf_counter() - t0)
        out[f"{name}_s_per_primitive"] = float(np.median(times)) if times else None
        out[f"{name}_primitives_timed"] = len(times)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--primitives", type=int, default=3)
    p.add_argument("--push-episodes", type=int, default=20)
    args = p.parse_args()
    from dmg_gym.envs.push.env import push_physics

    default = PHYSICS[DEFAULT_PHYSICS]
    assert push_physics("flat") == (default["timestep_s"], default["frame_skip"])
    push, hand = side_by_side(args.steps)  # what gym.make("dmg_gym/YumiPush-v0") steps
    rates = {DEFAULT_PHYSICS: push}
    rates.update({n: push_rate(args.steps, kw) for n, kw in PHYSICS.items() if n not in rates})
    report = {
        "machine": platform.processor() or platform.machine(),
        "mujoco": mujoco.__version__,
        "gymnasium": gym.__version__,
        "YumiPush-v0": push,
        "HandManipulateBlock-v1": hand,
        "YumiPush_over_HandManipulateBlock": (
            push["env_steps_per_s"] / float(hand["env_steps_per_s"])  # type: ignore[arg-type]
            if hand["status"] == "ok"
            else None
        ),
        "YumiPush-v0_physics": {
            name: {
                "rate": rates[name],
                "scripted_push": scripted_push_success(args.push_episodes, kw),
            }
            for name, kw in PHYSICS.items()
        },
        "YumiInHand-v0": primitive_seconds(args.primitives),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
