"""Lazy imports of the optional RL stack (:mod:`dmg_gym.policies.deps`, re-exported)."""

from __future__ import annotations

from dmg_gym.policies.deps import algo_class, require

__all__ = ["algo_class", "require"]
