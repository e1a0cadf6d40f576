"""Expert rollout generation and stable-baselines3 training of push policies."""

from __future__ import annotations
