"""Training callbacks: stop after a wall-clock budget (the model is then saved as usual)."""

from __future__ import annotations

import time

from stable_baselines3.common.callbacks import BaseCallback


class WallClockLimit(BaseCallback):
    """Ends ``learn`` once ``max_seconds`` of wall time have passed since training started.

    Args:
        max_seconds: Budget, s (> 0).
    """

    def __init__(self, max_seconds: float) -> None:
        super().__init__()
        self.max_seconds = float(max_seconds)
        self.start = 0.0
        self.stopped_at: int | None = None

    def _on_training_start(self) -> None:
        self.start = time.monotonic()

    def _on_step(self) -> bool:
        if time.monotonic() - self.start < self.max_seconds:
            return True
        self.stopped_at = int(self.num_timesteps)
        return False


class ActorBurnIn(BaseCallback):
    """Keeps a residual policy's deterministic output at zero for the first ``steps`` env steps.

    The last layer of the action mean is zeroed before every rollout (after the gradient
    steps), after every env step and at the end of training while fewer than ``steps`` env
    steps ran (:func:`training.train.zero_action_head`), so the actor acts as the scripted
    push (plus exploration noise) while the critic learns its values; afterwards the actor
    follows the critic. Without it the first gradients of an untrained critic move the residual away
    from the scripted push before the critic can tell better from worse.

    Args:
        steps: Burn-in length, env steps over all envs (>= 0).
    """

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = int(steps)

    def _hold(self) -> None:
        if self.num_timesteps < self.steps:
            from training.train import zero_action_head

            zero_action_head(self.model)

    def _on_rollout_start(self) -> None:
        self._hold()  # after the gradient steps, before the next action

    def _on_step(self) -> bool:
        self._hold()
        return True

    def _on_training_end(self) -> None:
        self._hold()  # a run shorter than the burn-in saves the scripted push
