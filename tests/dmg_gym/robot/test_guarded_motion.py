"""Guarded motions: an arm blocked on its way stops instead of pushing on."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.sim


def _ctl_and_pusher():
    import gymnasium as gym

    import dmg_gym  # noqa: F401

    env = gym.make("dmg_gym/YumiInHand-v0", object="box", task="in-hand")
    env.reset(seed=0)
    ex = env.unwrapped.executor
    return env, ex.ctl, ex.pusher


def test_a_motion_into_the_table_stops_when_the_arm_falls_behind() -> None:
    """The table top is z = 0: a TCP sent 5 cm into it cannot get there."""
    env, ctl, side = _ctl_and_pusher()
    try:
        pos, _ = ctl.tracker.tcp_pose(side)
        above = np.array([pos[0], pos[1], 0.06])
        assert ctl.move_to(side, above).success
        into = np.array([pos[0], pos[1], -0.05])
        res = ctl.move_to(side, into, max_lag_m=0.01)
        assert not res.success
        tcp = ctl.tracker.tcp_pose(side)[0]
        assert tcp[2] > 0.0  # stopped on the table, not in it
        assert ctl.tracker.tracking_error(side) < 0.012  # its desired pose is where it is
        ctl.wait(0.2)
        assert ctl.tracker.tracking_error(side) < 0.005  # and it stays there
    finally:
        env.close()


def test_a_free_guarded_motion_arrives_as_an_unguarded_one() -> None:
    env, ctl, side = _ctl_and_pusher()
    try:
        pos, _ = ctl.tracker.tcp_pose(side)
        goal = pos + np.array([0.0, 0.0, 0.05])
        res = ctl.move_to(side, goal, max_lag_m=0.01)
        assert res.success
        assert np.linalg.norm(ctl.tracker.tcp_pose(side)[0] - goal) < 0.002
    finally:
        env.close()


@pytest.mark.parametrize("bad", [0.0, -0.01, float("nan"), float("inf")])
def test_a_bad_lag_bound_is_refused_before_any_motion(bad: float) -> None:
    from planners.errors import InvalidParameterError

    env, ctl, side = _ctl_and_pusher()
    try:
        before = ctl.data.qpos.copy()
        pos, _ = ctl.tracker.tcp_pose(side)
        with pytest.raises(InvalidParameterError, match="max_lag_m"):
            ctl.move_to(side, pos + 0.01, max_lag_m=bad)
        np.testing.assert_array_equal(ctl.data.qpos, before)
    finally:
        env.close()


def test_a_bad_closing_tolerance_is_refused() -> None:
    from dmg_gym.robot.handover import approach_and_grasp
    from planners.errors import InvalidParameterError

    env, ctl, side = _ctl_and_pusher()
    try:
        pos, mat = ctl.tracker.tcp_pose(side)
        with pytest.raises(InvalidParameterError, match="max_position_error_m"):
            approach_and_grasp(ctl, side, pos, mat, max_position_error_m=-1.0)
    finally:
        env.close()
