"""Residual RL on the scripted push: the training wrapper :class:`ResidualPush`.

The scheme (the applied action is the scripted push's plus a bounded residual) and the
run-time side (:class:`ResidualPolicy` and the helpers re-exported here) are in
:mod:`dmg_gym.policies.residual`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dmg_gym.envs.push.scripted import ScriptedPushPolicy
from dmg_gym.policies.residual import (
    BASE_KEY,
    MAX_SCALE,
    ResidualPolicy,
    check_scale,
    combine,
    with_base,
)
from planners.errors import InvalidParameterError

__all__ = [
    "BASE_KEY",
    "MAX_SCALE",
    "ResidualPolicy",
    "ResidualPush",
    "check_scale",
    "combine",
    "with_base",
]


class ResidualPush(gym.Wrapper[Any, Any, Any, Any]):
    """Training wrapper: actions are residuals on the scripted push of a ``YumiPush-v0`` env.

    Args:
        env: A (wrapped) ``YumiPush-v0`` env.
        scale: Residual scale in action units, in ``(0, 2]``.
    """

    def __init__(self, env: gym.Env[Any, Any], scale: float) -> None:
        super().__init__(env)
        self.scale = check_scale(scale)
        self.scripted = ScriptedPushPolicy(env)
        space = env.observation_space
        if not isinstance(space, spaces.Dict):
            raise InvalidParameterError("ResidualPush needs a Dict observation space")
        self.observation_space = spaces.Dict(
            {**space.spaces, BASE_KEY: spaces.Box(-1.0, 1.0, (7,), dtype=np.float32)}
        )
        self._base = np.zeros(7, dtype=np.float32)

    def _augment(self, obs: dict[str, Any]) -> dict[str, Any]:
        self._base = self.scripted.action(obs)
        return with_base(obs, self._base)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the env; the observation carries the scripted action."""
        obs, info = self.env.reset(**kwargs)
        return self._augment(obs), info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Apply scripted action + ``scale`` x residual ``action``; ``info["applied_action"]``."""
        applied = combine(self._base, action, self.scale)
        obs, reward, term, trunc, info = self.env.step(applied)
        return self._augment(obs), float(reward), term, trunc, {**info, "applied_action": applied}
