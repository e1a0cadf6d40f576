"""Fixed per-feature input scaling of Dict observations (metres to centimetres, N to daN)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor


def yumi_push_scales() -> dict[str, list[float]]:
    """Scales of the ``YumiPush-v0`` observation keys (layout in ``YumiPushEnv``).

    Positions (m) are multiplied by 100, goal vectors by 200 (so the 3 mm tolerance is
    0.6), forces (N) by 0.1; rotation columns, the grip-force fraction and the previous
    action are already O(1).
    """
    obs = np.ones(30)
    obs[0:3] = 100.0  # object position in H, m
    obs[9:12] = 100.0  # pusher TCP position in H, m
    obs[18] = 100.0  # holding opening, m
    obs[20:23] = 0.1  # normal forces, N
    goal = [200.0, 200.0, 200.0, 10.0]  # m, m, m, rad
    return {"observation": obs.tolist(), "achieved_goal": goal, "desired_goal": goal}


PRESETS = {"yumi_push": yumi_push_scales}


class ScaledDictExtractor(BaseFeaturesExtractor):
    """Flattens each key of a Dict observation, multiplies it by fixed scales, concatenates.

    The scales are buffers of the module, so they are saved in the model ``.zip`` and the
    policy takes the env's raw observations (no ``VecNormalize`` statistics to ship).

    Args:
        observation_space: Dict of 1-D Box spaces.
        preset: Name in :data:`PRESETS` of the default scales, or ``None`` for ones.
        scales: Per-key scales (a number or one per feature) overriding the preset.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        preset: str | None = "yumi_push",
        scales: dict[str, Any] | None = None,
    ) -> None:
        keys = sorted(observation_space.spaces)
        dims = {k: int(spaces.flatdim(observation_space.spaces[k])) for k in keys}
        super().__init__(observation_space, features_dim=sum(dims.values()))
        chosen: dict[str, Any] = PRESETS[preset]() if preset is not None else {}
        chosen.update(scales or {})
        self.keys = keys
        for k in keys:
            s = np.broadcast_to(np.asarray(chosen.get(k, 1.0), dtype=np.float32), (dims[k],))
            self.register_buffer(f"scale_{k}", th.as_tensor(s.copy()))

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        """``(B, features_dim)`` scaled features of a batch of observations."""
        parts = [
            th.flatten(observations[k], start_dim=1) * getattr(self, f"scale_{k}")
            for k in self.keys
        ]
        return th.cat(parts, dim=1)
