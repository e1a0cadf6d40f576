"""ArmTracker: one IK solve per control period, joint targets held in waits and by idle arms."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dmg_gym.robot.arm_control import ArmTracker, TrackingParams
from dmg_gym.robot.ik import joint_velocity, orientation_error
from dmg_gym.robot.model import HOME_KEYFRAME, load_yumi_model
from dmg_gym.robot.motions import DualArmController
from planners.errors import InvalidParameterError

pytestmark = pytest.mark.sim  # builds envs or steps MuJoCo physics


@pytest.fixture
def scene() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = load_yumi_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(HOME_KEYFRAME).id)
    mujoco.mj_forward(model, data)
    return model, data


def _rodrigues(rotvec: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(rotvec))
    k = rotvec / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * (kx @ kx)


@pytest.mark.parametrize("period", [0.0, -0.004, math.nan, math.inf, 0.2])
def test_control_period_must_be_a_positive_finite_time(period: float) -> None:
    with pytest.raises(InvalidParameterError, match="control_period"):
        TrackingParams(control_period=period)


def test_control_period_is_a_whole_number_of_timesteps(scene) -> None:
    model, data = scene
    assert TrackingParams().control_period == pytest.approx(0.004)
    assert TrackingParams().physics_steps(0.002) == 2
    assert TrackingParams(control_period=0.002).physics_steps(0.002) == 1
    assert TrackingParams(control_period=0.01).physics_steps(0.002) == 5
    with pytest.raises(InvalidParameterError, match="whole multiple"):
        ArmTracker(model, data, TrackingParams(control_period=0.003))
    with pytest.raises(InvalidParameterError, match="whole multiple"):
        TrackingParams(control_period=0.001).physics_steps(0.002)


def test_one_step_runs_one_control_period_of_physics(scene) -> None:
    model, data = scene
    tr = ArmTracker(model, data)
    assert (tr.dt, tr.physics_steps) == (pytest.approx(0.004), 2)
    t0 = data.time
    tr.step({"right": np.zeros(6)})
    assert data.time - t0 == pytest.approx(0.004, abs=1e-12)
    ctl = DualArmController(model, data, "world", tracking=TrackingParams(control_period=0.002))
    assert ctl.dt == pytest.approx(0.002) and ctl.tracker.physics_steps == 1


def test_step_sends_the_textbook_joint_targets_and_an_idle_arm_holds(scene) -> None:
    """Feed-forward + feedback twist through the DLS IK, integrated over the period."""
    model, data = scene
    tr = ArmTracker(model, data)
    ik = tr.ik["right"]
    data.qpos[ik.qpos_adr] += 0.01  # measured pose off the desired one: feedback to see
    mujoco.mj_forward(model, data)
    left_cmd = tr.q_cmd["left"].copy()
    v = np.array([0.03, -0.02, 0.01, 0.0, 0.0, 0.0])
    dt, p = 0.004, tr.params
    pos, mat = ik.site_pose(data)
    pos_des = tr.pos_des["right"] + v[:3] * dt
    rot_err = orientation_error(mat, tr.mat_des["right"])
    x = v + np.r_[p.pos_gain * (pos_des - pos), p.rot_gain * rot_err]
    q = ik.q(data)
    qdot = joint_velocity(
        ik.jacobian(data),
        x,
        q,
        q_home=ik.q_home,
        lower=ik.lower,
        upper=ik.upper,
        max_speed=ik.max_speed,
        dt=dt,
        params=ik.params,
    )
    q_cmd = np.clip(tr.q_cmd["right"] + qdot * dt, q - p.max_lead, q + p.max_lead)
    q_cmd = np.clip(q_cmd, ik.lower, ik.upper)
    ctrl = np.clip(q_cmd + tr.lead_time["right"] * qdot, ik.lower, ik.upper)
    tr.step({"right": v})
    np.testing.assert_allclose(tr.pos_des["right"], pos_des, atol=1e-15)
    np.testing.assert_allclose(tr.q_cmd["right"], q_cmd, rtol=0, atol=1e-11)
    np.testing.assert_allclose(data.ctrl[tr.act_ids["right"]], ctrl, rtol=0, atol=1e-11)
    # the absent arm: no IK, its joint targets stay and are sent without a lead
    np.testing.assert_array_equal(tr.q_cmd["left"], left_cmd)
    np.testing.assert_array_equal(data.ctrl[tr.act_ids["left"]], left_cmd)


def test_an_angular_twist_turns_the_desired_pose_by_its_integral(scene) -> None:
    model, data = scene
    tr = ArmTracker(model, data)
    mat0 = tr.mat_des["left"].copy()
    w = np.array([0.1, -0.2, 0.3])
    for _ in range(50):
        tr.step({"left": np.r_[0.0, 0.0, 0.0, w]})
    expected = _rodrigues(w * 50 * tr.dt) @ mat0
    np.testing.assert_allclose(tr.mat_des["left"], expected, atol=1e-12)


def _off(tr: ArmTracker, side: str) -> tuple[float, float]:
    """Position (m) and rotation (rad) of ``side``'s TCP off its desired pose."""
    pos, mat = tr.tcp_pose(side)  # type: ignore[arg-type]
    return float(np.linalg.norm(pos - tr.pos_des[side])), float(
        np.linalg.norm(orientation_error(mat, tr.mat_des[side]))
    )


def test_hold_keeps_the_desired_poses_and_skips_the_ik_on_them(scene) -> None:
    model, data = scene
    tr = ArmTracker(model, data)
    p = tr.params
    t0 = data.time
    tr.hold(501)  # just synced: the arms sag under gravity until the IK takes it up
    assert data.time - t0 == pytest.approx(501 * model.opt.timestep, abs=1e-12)
    for side in tr.q_cmd:
        pos_off, rot_off = _off(tr, side)
        assert pos_off <= p.hold_tol_m and rot_off <= p.hold_tol_rad, side
    # at rest on its pose an arm keeps its joint targets: no IK, ctrl = q_cmd
    q_cmd = {s: tr.q_cmd[s].copy() for s in tr.q_cmd}
    pos_des = {s: tr.pos_des[s].copy() for s in tr.q_cmd}
    tr.hold(7)
    for side in tr.q_cmd:
        np.testing.assert_array_equal(tr.q_cmd[side], q_cmd[side])
        np.testing.assert_array_equal(data.ctrl[tr.act_ids[side]], q_cmd[side])
        np.testing.assert_array_equal(tr.pos_des[side], pos_des[side])


def _count_solves(tr: ArmTracker) -> list[int]:
    calls = [0]
    for ik in tr.ik.values():
        inner = ik.velocity_into

        def counted(*args: object, _inner=inner, **kwargs: object) -> np.ndarray:
            calls[0] += 1
            return _inner(*args, **kwargs)

        ik.velocity_into = counted  # type: ignore[method-assign]
    return calls


def test_without_a_hold_tolerance_every_period_solves_the_ik(scene) -> None:
    model, data = scene
    keyframe = np.array(data.qpos)
    solves = {}
    for tol in (0.0, 1e-4):
        data.qpos[:] = keyframe
        data.qvel[:] = 0.0
        tr = ArmTracker(model, data, TrackingParams(hold_tol_m=tol, hold_tol_rad=10 * tol))
        calls = _count_solves(tr)
        tr.hold(501)  # 250 full periods and one of a single timestep
        solves[tol] = calls[0]
    assert solves[0.0] == 2 * 251
    assert solves[1e-4] < solves[0.0] / 2


def test_an_idle_arm_stays_at_its_pose_while_the_other_moves(scene) -> None:
    model, data = scene
    tr = ArmTracker(model, data)
    tr.hold(250)
    for _ in range(250):  # 1 s at 5 cm/s
        tr.step({"right": np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0])})
    pos_off, rot_off = _off(tr, "left")
    assert pos_off <= tr.params.hold_tol_m and rot_off <= tr.params.hold_tol_rad


@pytest.mark.parametrize(
    "kwargs", [{"hold_tol_m": -1e-4}, {"hold_tol_rad": math.nan}, {"hold_tol_m": 0.05}]
)
def test_hold_tolerances_are_small_non_negative(kwargs: dict[str, float]) -> None:
    with pytest.raises(InvalidParameterError, match="hold_tol"):
        TrackingParams(**kwargs)


def test_a_wait_lasts_its_duration_to_the_timestep_not_the_control_period(scene) -> None:
    model, data = scene
    ctl = DualArmController(model, data, object_body="world")
    t0 = data.time
    res = ctl.wait(0.01)  # 2.5 control periods of 4 ms
    assert res.duration == pytest.approx(0.01) and data.time - t0 == pytest.approx(0.01)


@pytest.mark.parametrize("period", [0.002, 0.004, 0.008])
def test_a_move_reaches_its_target_at_any_control_period(scene, period: float) -> None:
    model, data = scene
    ctl = DualArmController(
        model, data, object_body="world", tracking=TrackingParams(control_period=period)
    )
    tr = ctl.tracker
    start, mat = tr.tcp_pose("left")
    target = start + np.array([0.04, 0.03, -0.05])
    turned = _rodrigues(np.array([0.0, 0.0, 0.3])) @ mat
    res = ctl.move_to("left", target, turned)
    pos, now = tr.tcp_pose("left")
    assert res.duration == pytest.approx(math.sqrt(0.0050) / 0.1 + 0.1 + 0.05, abs=2 * period)
    assert np.linalg.norm(pos - target) < 1e-3
    assert np.linalg.norm(orientation_error(now, turned)) < np.radians(0.5)
