"""Differential IK of the YuMi arms: reaches poses, respects joint and speed limits."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dmg_gym.robot.ik import ArmIK, IKParams, dls, joint_velocity
from dmg_gym.robot.kinematics import arm_fk, arm_joints
from dmg_gym.robot.model import arm_names, load_yumi_model


def _qdot(jac, twist, q, lower, upper, speed: float, params: IKParams) -> np.ndarray:
    """``joint_velocity`` with ``q`` as home, one speed limit for all joints, dt = 2 ms."""
    return joint_velocity(
        jac,
        twist,
        q,
        q_home=q,
        lower=lower,
        upper=upper,
        max_speed=np.full(len(q), speed),
        dt=0.002,
        params=params,
    )


def _arm(model: mujoco.MjModel, side: str) -> ArmIK:
    names = arm_names(side)  # type: ignore[arg-type]
    speeds = [j.max_speed for j in arm_joints(side)]  # type: ignore[arg-type]
    return ArmIK(model, names.tcp_site, names.joints, speeds)


def _at_home(side: str) -> tuple[mujoco.MjData, ArmIK, np.ndarray]:
    """The YuMi at its home keyframe, the arm's IK and its home joint angles."""
    model = load_yumi_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    ik = _arm(model, side)
    return data, ik, ik.q(data)


@pytest.mark.parametrize("side", ["right", "left"])
def test_reaches_poses_of_random_reachable_configurations(side: str) -> None:
    data, ik, home = _at_home(side)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q_goal = np.clip(home + rng.uniform(-0.4, 0.4, 7), ik.lower, ik.upper)
        tcp = arm_fk(side, q_goal).tcp  # independent numpy FK gives the target pose
        res = ik.solve(data, tcp[:3, 3], tcp[:3, :3])
        assert res.converged, res
        reached = arm_fk(side, res.q).tcp
        assert np.linalg.norm(reached[:3, 3] - tcp[:3, 3]) < 1e-4
        assert np.all(res.q >= ik.lower) and np.all(res.q <= ik.upper)


def test_joint_velocity_respects_speed_and_position_limits() -> None:
    rng = np.random.default_rng(2)
    jac = rng.normal(size=(6, 7))
    q = np.zeros(7)
    lower, upper = -np.ones(7), np.ones(7)
    speed = np.full(7, 0.5)
    qdot = joint_velocity(
        jac,
        100 * rng.normal(size=6),
        q,
        q_home=q,
        lower=lower,
        upper=upper,
        max_speed=speed,
        dt=0.002,
    )
    assert np.max(np.abs(qdot)) <= 0.5 + 1e-12
    # a joint at its upper limit may not move further up
    q_at = np.full(7, 1.0)
    qdot = _qdot(jac, jac @ np.ones(7), q_at, lower, upper, 10.0, IKParams(limit_margin=0.0))
    assert np.all(qdot <= 1e-12)


def test_dls_is_least_squares_when_undamped() -> None:
    rng = np.random.default_rng(3)
    jac = rng.normal(size=(6, 7))
    rhs = rng.normal(size=6)
    np.testing.assert_allclose(jac @ dls(jac, rhs, 0.0), rhs, atol=1e-9)


def test_joint_at_its_limit_is_locked_and_the_twist_kept_by_the_others() -> None:
    """7 joints, a 6-D twist: with joint 0 pinned at its limit the other six still make it.

    (Clipping joint 0 alone left the twist short: the taking arm of a handover left its
    approach line by 43 mm with joint 1 at -2.92 rad.)
    """
    rng = np.random.default_rng(0)
    jac = rng.normal(size=(6, 7))
    lower, upper = -np.ones(7), np.ones(7)
    q = np.zeros(7)
    q[0] = lower[0] + 1e-4  # at its limit (inside the 1e-3-ish margin)
    params = IKParams(nullspace_gain=0.0, damping=1e-4, rot_weight=1.0)
    free = np.linalg.lstsq(jac, np.ones(6), rcond=None)[0]
    twist = jac @ free if free[0] < 0 else -(jac @ free)  # needs joint 0 to go down
    qdot = _qdot(jac, twist, q, lower, upper, 1e3, params)
    assert qdot[0] >= 0.0  # joint 0 does not go further past its limit
    np.testing.assert_allclose(jac @ qdot, twist, atol=1e-3 * np.linalg.norm(twist))


@pytest.mark.parametrize("side", ["right", "left"])
def test_velocity_into_gives_joint_velocity_values_near_and_far_from_limits(side: str) -> None:
    """The preallocated solve (7 x 7 normal equations) against the textbook 6 x 6 DLS."""
    model = load_yumi_model()
    data = mujoco.MjData(model)
    ik = _arm(model, side)
    rng = np.random.default_rng(4)
    out = np.zeros(7)
    locked = 0
    for trial in range(300):
        q = rng.uniform(ik.lower, ik.upper)
        if trial % 2:  # one joint at (or a little past) a limit: the locking path
            k = int(rng.integers(7))
            q[k] = (ik.lower[k] if trial % 4 == 1 else ik.upper[k]) + rng.uniform(-0.03, 0.03)
        data.qpos[ik.qpos_adr] = q
        mujoco.mj_forward(model, data)
        ik.q_home = rng.uniform(ik.lower, ik.upper)
        twist = rng.normal(size=6) * [0.01, 0.3, 3.0][trial % 3]
        dt = [0.002, 0.004, 0.05][trial % 3]
        nullspace = trial % 5 != 0
        got = ik.velocity_into(data, twist, dt, out, nullspace=nullspace)
        assert got is out
        want = joint_velocity(
            ik.jacobian(data),
            twist,
            ik.q(data),
            q_home=ik.q_home,
            lower=ik.lower,
            upper=ik.upper,
            max_speed=ik.max_speed,
            dt=dt,
            params=ik.params if nullspace else IKParams(nullspace_gain=0.0),
        )
        np.testing.assert_allclose(out, want, rtol=1e-9, atol=1e-11)
        if nullspace:  # velocity() is the same solve, into a new array
            np.testing.assert_allclose(ik.velocity(data, twist, dt), want, rtol=1e-9, atol=1e-11)
        m = ik.params.limit_margin
        at_lo = np.isclose(want, np.minimum((ik.lower + m - q) / dt, 0.0), rtol=1e-12, atol=0)
        at_hi = np.isclose(want, np.maximum((ik.upper - m - q) / dt, 0.0), rtol=1e-12, atol=0)
        locked += bool(np.any((at_lo | at_hi) & (want != 0.0)) or np.any(want == 0.0))
    assert locked > 20  # the trials exercised the joint-limit locking


def test_velocity_into_follows_a_change_of_params() -> None:
    model = load_yumi_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    ik = _arm(model, "right")
    twist = np.array([0.02, 0.0, -0.01, 0.0, 0.2, 0.0])
    ik.velocity(data, twist, 0.004)
    ik.params = IKParams(damping=0.1, rot_weight=1.0, speed_scale=0.5)
    want = joint_velocity(
        ik.jacobian(data),
        twist,
        ik.q(data),
        q_home=ik.q_home,
        lower=ik.lower,
        upper=ik.upper,
        max_speed=ik.max_speed,
        dt=0.004,
        params=ik.params,
    )
    np.testing.assert_allclose(ik.velocity(data, twist, 0.004), want, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("side", ["right", "left"])
def test_a_solve_stuck_out_of_reach_stops_early_and_reachable_ones_are_unchanged(
    side: str,
) -> None:
    from dmg_gym.robot.ik import STALL_MIN_ITERS

    data, ik, home = _at_home(side)
    rng = np.random.default_rng(3)
    for _ in range(4):  # reachable: the same answer with the stall test and without
        q_goal = np.clip(home + rng.uniform(-0.6, 0.6, 7), ik.lower, ik.upper)
        tcp = arm_fk(side, q_goal).tcp
        a = ik.solve(data, tcp[:3, 3], tcp[:3, :3])
        b = ik.solve(data, tcp[:3, 3], tcp[:3, :3], stall_iters=None)
        assert a.converged and b.converged
        assert a.iterations == b.iterations and np.array_equal(a.q, b.q)
    # 1.5 m in front of the robot is beyond either arm: stuck, it stops once the test starts
    far = np.array([1.5, 0.0, 0.3])
    stuck = ik.solve(data, far, np.eye(3), max_iter=300)
    full = ik.solve(data, far, np.eye(3), max_iter=300, stall_iters=None)
    assert not stuck.converged and not full.converged
    assert STALL_MIN_ITERS <= stuck.iterations < full.iterations == 300
    assert stuck.pos_error == pytest.approx(full.pos_error, rel=0.05)


@pytest.mark.parametrize("bad", [0, -3, True])
def test_a_bad_stall_window_is_refused_with_its_name(bad) -> None:
    from planners.errors import InvalidParameterError

    data, ik, _ = _at_home("right")
    with pytest.raises(InvalidParameterError, match="stall_iters"):
        ik.solve(data, np.array([0.4, -0.2, 0.3]), np.eye(3), stall_iters=bad)
