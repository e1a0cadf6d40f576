"""MuJoCo Gymnasium environments of the dual-arm YuMi pushing and regrasping with the DMG."""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

__all__ = ["__version__"]

#: Registered env ids -> (entry point, max_episode_steps). Entry points are strings, so
#: importing ``dmg_gym`` does not import MuJoCo.
ENV_IDS: dict[str, tuple[str, int]] = {
    "dmg_gym/YumiPush-v0": ("dmg_gym.envs.push.env:YumiPushEnv", 100),
    "dmg_gym/YumiInHand-v0": ("dmg_gym.envs.inhand.env:YumiInHandEnv", 20),
}

for _id, (_entry, _steps) in ENV_IDS.items():
    if _id not in registry:
        register(id=_id, entry_point=_entry, max_episode_steps=_steps)
