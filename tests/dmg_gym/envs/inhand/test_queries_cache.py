"""The regrasp query's grasp cache: the same answers as without it, never shared arrays."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytestmark = pytest.mark.sim


def test_cached_regrasp_args_equal_fresh_ones_and_are_copies() -> None:
    import gymnasium as gym

    import dmg_gym  # noqa: F401

    env = gym.make("dmg_gym/YumiInHand-v0", object="two-posts", task="regrasp")
    try:
        env.reset(seed=1)
        u = env.unwrapped
        grasps = u.candidates.grasps6()
        action = np.concatenate([grasps[0], grasps[len(grasps) // 2]])
        first = u.queries.regrasp_args(action)
        assert first is not None and len(u.queries._approaches) == 2
        first[0][:] = 0.0  # a caller changing its arrays does not change the cache
        again = u.queries.regrasp_args(action)
        u.queries._approaches.clear()
        fresh = u.queries.regrasp_args(action)
        assert again is not None and fresh is not None
        for a, b in zip(again, fresh, strict=True):
            if dataclasses.is_dataclass(a):
                np.testing.assert_equal(vars(a), vars(b))
            else:
                np.testing.assert_equal(a, b)
        assert not np.allclose(again[0], 0.0)
        bad = action.copy()
        bad[:3] = 10.0  # far outside the object: maps to no grasp
        assert u.queries.regrasp_args(bad) is None
        assert u.queries.regrasp_args(bad) is None  # the miss is cached too
    finally:
        env.close()
