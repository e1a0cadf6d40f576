"""The learned push primitive, re-exported from :mod:`dmg_gym.policies.learned_push`.

The envs run it without importing :mod:`training`; this module keeps the old import path.
"""

from __future__ import annotations

from dmg_gym.policies.learned_push import (
    OFFSET_FRACTIONS,
    STANDOFF_M,
    LearnedPushPrimitive,
    PushOutcome,
    PushSettings,
)

__all__ = ["OFFSET_FRACTIONS", "STANDOFF_M", "LearnedPushPrimitive", "PushOutcome", "PushSettings"]
