"""Random-action robustness and speed of the envs (JSON): exceptions, non-finite values, steps/s.

Runs ``--steps`` steps of seeded ``action_space.sample()`` actions with resets on each env
(YumiPush-v0 and YumiInHand-v0 side by side) and counts exceptions and non-finite
observations or rewards; the slow test ``test_random_actions_10000_steps_no_exception_no_nan``
of ``tests/dmg_gym/envs/inhand/test_envs_inhand_api.py`` is this loop for YumiInHand-v0.

    MUJOCO_GL=egl python bench/bench_random_actions.py --steps 10000
"""

from __future__ import annotations

import argparse
import json
import time
import traceback
from typing import Any

import gymnasium as gym
import numpy as np

import dmg_gym  # noqa: F401  (registers the ids)

ENVS: dict[str, dict[str, Any]] = {
    "dmg_gym/YumiPush-v0": {},
    "dmg_gym/YumiInHand-v0": {"object": "stairs"},
}


def _finite(obs: Any) -> bool:
    if isinstance(obs, dict):
        return all(_finite(v) for v in obs.values())
    return bool(np.isfinite(np.asarray(obs, dtype=np.float64)).all())


def run(env_id: str, kwargs: dict[str, Any], steps: int, seed: int) -> dict[str, Any]:
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    exceptions: list[str] = []
    non_finite = resets = unstable = 0
    t0 = time.perf_counter()
    for _ in range(steps):
        try:
            obs, reward, term, trunc, info = env.step(env.action_space.sample())
        except Exception as exc:  # counted and reported, the run goes on
            exceptions.append("".join(traceback.format_exception_only(exc)).strip()[:200])
            env.reset()
            resets += 1
            continue
        non_finite += int(not (_finite(obs) and np.isfinite(reward)))
        unstable += int(bool(info.get("sim_unstable", False)))
        if term or trunc:
            env.reset()
            resets += 1
    seconds = time.perf_counter() - t0
    env.close()
    return {
        "kwargs": kwargs,
        "steps": steps,
        "exceptions": len(exceptions),
        "first_exceptions": exceptions[:3],
        "non_finite_steps": non_finite,
        "sim_unstable_steps": unstable,
        "resets": resets,
        "seconds": round(seconds, 1),
        "steps_per_s": round(steps / seconds, 1),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--envs", nargs="+", default=list(ENVS))
    args = ap.parse_args()
    out = {env_id: run(env_id, ENVS[env_id], args.steps, args.seed) for env_id in args.envs}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
