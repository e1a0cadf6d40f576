"""Lazy imports of the optional RL stack (torch, stable-baselines3) with an install hint."""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

from planners.errors import MissingDependencyError

_HINT = "pip install 'dmg-gym[rl]'"


def require(module: str) -> ModuleType:
    """Import ``module`` of the RL stack or raise :class:`MissingDependencyError`.

    Args:
        module: Dotted module name, e.g. ``"stable_baselines3"``.

    Returns:
        The imported module.

    Raises:
        MissingDependencyError: The module (or torch under it) is not installed.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependencyError(
            f"{module} is needed for RL training and evaluation ({exc}); {_HINT}"
        ) from exc


def algo_class(algo: str) -> Any:
    """The stable-baselines3 class of ``algo`` (``"sac"`` or ``"ppo"``)."""
    sb3 = require("stable_baselines3")
    return {"sac": sb3.SAC, "ppo": sb3.PPO}[algo]
