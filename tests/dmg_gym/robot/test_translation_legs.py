"""YumiInHand-v0 makes an oblique translation as two pushes, along the face and across it."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import dmg_gym  # noqa: F401
import dmg_gym.envs.inhand.feasibility as feasibility
from dmg_gym.envs.common.push_geometry import last_exit

pytestmark = pytest.mark.sim


def test_a_push_20_deg_oblique_to_its_face_is_split_into_normal_and_across() -> None:
    """Stairs seed 110: the 20 mm slide at 30 deg in the grasp plane meets its face 20 deg
    off the normal. One push there ends 5.5 mm off the planned vector, the two 1.9 mm
    (``bench_inhand_accuracy.py --primitives translation``, off_planned_vector_mm)."""
    env = gym.make("dmg_gym/YumiInHand-v0", object="stairs")
    u: Any = env.unwrapped
    u.reset(seed=110)
    ex = u.executor
    t = 0.02 * np.array([0.0, np.sin(np.radians(60.0)), np.cos(np.radians(60.0))])
    width = u.ctl.tracker.grippers[u.first].width(u.data)
    pose = ex.grasp_pose(u.first)
    t_hat = pose[:3, :3] @ (t / np.linalg.norm(t))
    hit = last_exit(ex.obj, pose[:3, 3], t_hat)
    assert hit is not None
    assert np.degrees(np.arccos(hit[1] @ t_hat)) == pytest.approx(20.1, abs=1.0)
    legs = ex.translation_legs(t, width)
    assert legs is not None and len(legs) == 2
    np.testing.assert_allclose(legs[0] + legs[1], t, atol=1e-12)
    normal = pose[:3, :3].T @ hit[1]
    normal[0] = 0.0
    normal /= np.linalg.norm(normal)
    assert abs(float(legs[0] @ normal)) == pytest.approx(np.linalg.norm(legs[0]), rel=1e-9)
    assert abs(float(legs[1] @ normal)) < 1e-12  # across the face
    # one push within the allowed obliquity is what a laxer split angle makes of it
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(feasibility, "SPLIT_OBLIQUITY_RAD", np.radians(25.0))
        ex.clear_cache()  # the cached answers are the old constant's
        single = ex.translation_legs(t, width)
    assert single is not None and len(single) == 1
    np.testing.assert_allclose(single[0], t)
    env.close()
