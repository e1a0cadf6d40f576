"""Training-only env wrapper: a dropped object costs the rest of the episode, not less."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from planners.errors import InvalidParameterError


def drop_reward(reward: float, remaining: int, gamma: float) -> float:
    """The reward of a drop step with ``remaining`` cut-off steps charged, discounted.

    ``reward * (1 - gamma**(1 + remaining)) / (1 - gamma)`` (``reward * (1 + remaining)``
    at ``gamma == 1``): the discounted return of staying in the dropped state until the
    time limit. Used by :class:`DropPenalty` and for recorded demonstrations
    (:func:`training.demos.load_transitions`).
    """
    n = 1 + max(int(remaining), 0)
    g = float(gamma)
    return float(reward) * (n if g == 1.0 else (1.0 - g**n) / (1.0 - g))


class DropPenalty(gym.Wrapper[Any, Any, Any, Any]):
    """Charges the reward of a drop step again for every step the drop cut off, discounted.

    ``YumiPush-v0`` terminates when the object is dropped. With a per-step cost (the sparse
    reward is -1 until success) a short episode then earns *more* than a long failed one,
    so an agent learns to drop objects it cannot finish. This wrapper makes the drop step's
    reward ``r * (1 - gamma**(1 + remaining)) / (1 - gamma)`` with
    ``remaining = max_episode_steps - t``: the discounted return of staying in the dropped
    state until the time limit (at most ``r / (1 - gamma)``, the learner's own value
    scale; the undiscounted sum would swamp the critic). Only the stored transition
    changes (HER relabels drop steps with the env's ``compute_reward``); evaluation does
    not use the wrapper.

    Args:
        env: A ``YumiPush-v0`` env with a ``TimeLimit`` (``gym.make`` adds it).
        gamma: The learner's discount factor, in (0, 1].
    """

    def __init__(self, env: gym.Env[Any, Any], gamma: float = 0.99) -> None:
        super().__init__(env)
        if not 0.0 < gamma <= 1.0:
            raise InvalidParameterError(f"gamma must be in (0, 1], got {gamma}")
        self.gamma = float(gamma)
        limit = env.spec.max_episode_steps if env.spec is not None else None
        if limit is None:
            raise InvalidParameterError("DropPenalty needs an env with max_episode_steps")
        self.max_steps = int(limit)
        self.t = 0

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the env and the step count."""
        self.t = 0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step; on a drop, charge the cut-off steps (``info["drop_repeat"]`` of them)."""
        obs, reward, term, trunc, info = self.env.step(action)
        self.t += 1
        if term and info.get("dropped", False):
            remaining = max(self.max_steps - self.t, 0)
            reward = drop_reward(float(reward), remaining, self.gamma)
            info = {**info, "drop_repeat": remaining}
        return obs, float(reward), term, trunc, info
