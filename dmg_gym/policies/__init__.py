"""Trained push policies at run time: the run record a model carries, loading, running.

The inference side of :mod:`training`: :mod:`~dmg_gym.policies.run_config` (the record
``dmg-gym train`` saves with a model), :mod:`~dmg_gym.policies.load` (a model and its
record from a ``model.zip``), :mod:`~dmg_gym.policies.residual` (a residual model plus the
scripted push as one policy) and :mod:`~dmg_gym.policies.learned_push` (a ``YumiPush-v0``
policy run as one in-hand push of another YuMi scene env, ``YumiInHand-v0``'s
``push_policy``). The envs use these without importing :mod:`training`.
"""

from __future__ import annotations
