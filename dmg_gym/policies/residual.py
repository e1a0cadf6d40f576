"""Residual RL on the scripted push: the policy outputs a bounded correction of its action.

The applied ``YumiPush-v0`` action is ``clip(a_s + scale * clip(a_r, -1, 1), -1, 1)``, with
``a_s`` the :class:`~dmg_gym.envs.push.scripted.ScriptedPushPolicy` action of the current
observation and ``a_r`` the learned residual. The learner sees the env's observation plus
``a_s`` (key :data:`BASE_KEY`), so a zero residual is the scripted push and the policy only
has to learn where to deviate from it. HER does not apply: relabelling the goal changes
``a_s`` and so the transition the stored residual caused.

This module is the run-time side (:class:`ResidualPolicy`); the training wrapper is
:class:`training.residual.ResidualPush`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from planners.errors import InvalidParameterError

if TYPE_CHECKING:
    from dmg_gym.envs.push.scripted import ScriptedPushPolicy

FloatArray = npt.NDArray[np.float64]

#: Observation key of the scripted action the residual is added to.
BASE_KEY = "base_action"
#: Largest residual scale (action units; the action space is [-1, 1]).
MAX_SCALE = 2.0


def check_scale(scale: float) -> float:
    """``scale`` as a float in ``(0, MAX_SCALE]``.

    Raises:
        InvalidParameterError: Out of range or not finite.
    """
    s = float(scale)
    if not 0.0 < s <= MAX_SCALE:
        raise InvalidParameterError(f"residual_scale must be in (0, {MAX_SCALE}], got {scale}")
    return s


def combine(base: npt.ArrayLike, residual: npt.ArrayLike, scale: float) -> npt.NDArray[np.float32]:
    """``clip(base + scale * clip(residual, -1, 1), -1, 1)`` as a (7,) float32 action."""
    r = np.clip(np.asarray(residual, dtype=np.float64).reshape(-1), -1.0, 1.0)
    a = np.asarray(base, dtype=np.float64).reshape(-1) + scale * r
    return np.clip(a, -1.0, 1.0).astype(np.float32)


def with_base(obs: dict[str, Any], base: npt.ArrayLike) -> dict[str, Any]:
    """The observation dict with :data:`BASE_KEY` added (a new dict; arrays not copied)."""
    return {**obs, BASE_KEY: np.asarray(base, dtype=np.float32)}


class ResidualPolicy:
    """Evaluation side: a residual model plus the scripted push, as one SB3-style policy.

    Args:
        model: The trained SB3 model (observations with :data:`BASE_KEY`).
        scripted: The scripted push of the env the policy acts in.
        scale: The run's residual scale.
    """

    def __init__(self, model: Any, scripted: ScriptedPushPolicy, scale: float) -> None:
        self.model, self.scripted, self.scale = model, scripted, check_scale(scale)

    def predict(
        self,
        observation: dict[str, Any],
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], Any]:
        """``(action, state)`` of one (unbatched) ``YumiPush-v0`` observation."""
        base = self.scripted.action(observation)
        obs = with_base(observation, base)
        r, state = self.model.predict(obs, state, episode_start, deterministic)
        return combine(base, r, self.scale), state
