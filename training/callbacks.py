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
