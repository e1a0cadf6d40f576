"""ArmTwistController: the per-step damped least-squares IK of YumiPush-v0's arms."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from dmg_gym.robot.twist_control import ArmTwistController

pytestmark = pytest.mark.sim

DT = 0.04


@pytest.fixture(scope="module")
def scene() -> tuple[mujoco.MjModel, mujoco.MjData]:
    env = gym.make("dmg_gym/YumiPush-v0")
    env.reset(seed=3)
    u = env.unwrapped
    yield u.model, u.data
    env.close()


def _textbook_qdot(
    ctl: ArmTwistController, data: mujoco.MjData, twist: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``J^+ x + (I - J^+ J) z``, ``J^+ = J^T (J J^T + l^2 I)^-1``, weighted rows; and J."""
    jacp, jacr = np.zeros((3, ctl.model.nv)), np.zeros((3, ctl.model.nv))
    mujoco.mj_jacSite(ctl.model, data, jacp, jacr, ctl.site_id)
    jac = np.vstack([jacp, jacr])[:, ctl.dof_adr]
    w = np.diag(ctl.weights)
    jw = w @ jac
    pinv = jw.T @ np.linalg.inv(jw @ jw.T + 0.02**2 * np.eye(6))
    z = 0.5 * (ctl.q_home - data.qpos[ctl.qpos_adr])
    return pinv @ (w @ twist) + (np.eye(7) - pinv @ jw) @ z, jac


def test_slow_twist_moves_the_targets_by_the_damped_pseudoinverse(scene) -> None:
    model, scene_data = scene
    data = mujoco.MjData(model)
    data.qpos[:] = scene_data.qpos
    mujoco.mj_forward(model, data)
    ctl = ArmTwistController(model, "left", max_lead=10.0)  # no lead clip here
    ctl.reset(data)
    data.qpos[ctl.qpos_adr] -= 0.05  # away from the reset joints: a nullspace pull to see
    mujoco.mj_forward(model, data)
    twist = np.array([0.01, -0.02, 0.005, 0.1, 0.0, -0.05])
    expected, jac = _textbook_qdot(ctl, data, twist)
    before = ctl.q_cmd.copy()
    ctl.apply(data, twist, DT)
    qdot = (ctl.q_cmd - before) / DT
    assert np.allclose(qdot, expected, rtol=1e-9, atol=1e-12)
    assert np.array_equal(data.ctrl[ctl.act_ids], ctl.q_cmd)
    # and it realises the commanded twist (up to the damping and the nullspace leak)
    assert np.allclose(jac @ qdot, twist, atol=5e-3)


def test_fast_twist_is_scaled_to_the_joint_speed_limits(scene) -> None:
    model, data = scene
    ctl = ArmTwistController(model, "left", max_lead=10.0)  # no lead clip: see the scaling
    ctl.reset(data)
    twist = np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    expected, _ = _textbook_qdot(ctl, data, twist)
    before = ctl.q_cmd.copy()
    ctl.apply(data, twist, 1e-3)  # short step: the targets stay inside the joint ranges
    qdot = (ctl.q_cmd - before) / 1e-3
    assert np.isclose(np.max(np.abs(qdot) * ctl.inv_speed), 1.0)
    # the direction is the unscaled solution's
    assert np.allclose(qdot, expected / np.max(np.abs(expected) * ctl.inv_speed), rtol=1e-7)


def test_targets_never_lead_the_joints_by_more_than_max_lead(scene) -> None:
    model, data = scene
    ctl = ArmTwistController(model, "left")  # max_lead 0.05 rad, limit_margin 0.02 rad
    ctl.reset(data)
    q = data.qpos[ctl.qpos_adr].copy()
    for _ in range(20):  # the joints do not move (no mj_step): the targets run ahead
        ctl.apply(data, np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.5]), DT)
    lead = ctl.q_cmd - q
    assert np.max(np.abs(lead)) == pytest.approx(0.05)
    lo, hi = model.jnt_range[[model.jnt_qposadr.tolist().index(a) for a in ctl.qpos_adr]].T
    assert np.all(ctl.q_cmd >= lo + 0.02 - 1e-12) and np.all(ctl.q_cmd <= hi - 0.02 + 1e-12)
