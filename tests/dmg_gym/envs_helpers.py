"""Shared helpers of the env tests: seeded rollouts, digests, warning capture."""

from __future__ import annotations

import hashlib
import os
import warnings
from typing import Any

import gymnasium as gym
import numpy as np

import dmg_gym  # noqa: F401  (registers the ids)

#: The only check_env warnings allowed: its notes on unbounded observation boxes.
ALLOWED_WARNINGS = ("observation space minimum value is -infinity", "maximum value is infinity")


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def flat(obs: Any) -> np.ndarray:
    if isinstance(obs, dict):
        return np.concatenate([flat(obs[k]) for k in sorted(obs)])
    return np.asarray(obs, dtype=np.float64).reshape(-1)


def rollout(env_id: str, seed: int, steps: int, **kwargs: Any) -> np.ndarray:
    """(steps + 1, n) observations of a rollout with seeded random actions and resets."""
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    out = [flat(obs)]
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(env.action_space.sample())
        out.append(flat(obs))
        if term or trunc:
            obs, _ = env.reset()
    env.close()
    return np.stack(out)


def rollout_digest_in_subprocess(env_id: str, seed: int, steps: int, **kwargs: Any) -> str:
    """:func:`digest` of the same :func:`rollout` run in a fresh Python process."""
    import subprocess
    import sys
    from pathlib import Path

    code = (
        "import sys; sys.path.insert(0, 'tests/dmg_gym'); from envs_helpers import rollout, digest;"
        f"print(digest(rollout({env_id!r}, seed={seed}, steps={steps}, **{kwargs!r})))"
    )
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def digest(array: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(array, dtype=np.float64).tobytes()).hexdigest()


def checked(env: gym.Env[Any, Any]) -> list[str]:
    """Run check_env on ``env`` (render checks only with a display); unexpected warnings."""
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=not has_display())
    return [
        str(w.message) for w in caught if not any(a in str(w.message) for a in ALLOWED_WARNINGS)
    ]
