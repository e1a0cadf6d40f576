"""Regrasp by handover: the left gripper takes the object from the right one, nothing falls."""

from __future__ import annotations

import numpy as np
import pytest

from dmg_gym.robot.handover import (
    approach_and_grasp,
    close_gently,
    grasp_state,
    hand_over,
    place_object,
)
from dmg_gym.robot.motion_types import MotionParams
from dmg_gym.sim.held_scene import held_object
from planners.errors import InvalidParameterError

#: Taker's grasp centre in each object's frame, m (10 mm below the top, closing along the
#: holder's closing axis, pointing down).
TAKE_IN_OBJECT = {"box": (0.05, 0.02, 0.015), "cylinder": (0.0, 0.0, 0.05)}
TAKE_MAT = np.column_stack([(1.0, 0, 0), (0, -1.0, 0), (0, 0, -1.0)])  # world


@pytest.mark.parametrize("name", list(TAKE_IN_OBJECT))
@pytest.mark.sim
def test_handover_leaves_the_object_in_the_second_gripper(name: str) -> None:
    ctl = held_object(name)
    pos0, mat0 = ctl.object_pose()
    take = pos0 + mat0 @ np.array(TAKE_IN_OBJECT[name])
    res = hand_over(ctl, "right", take, TAKE_MAT)
    assert res.success
    state = grasp_state(ctl, "left")
    assert min(state.tip_forces) > 10.0, state  # both left fingertips press the object
    assert not state.touches_other_arm and not state.touches_world, state
    assert max(ctl.tracker.grippers["right"].contact_forces(ctl.data, ctl.object_id)) == 0.0
    # the object did not drop or swing during the transfer
    pos1 = ctl.object_pose()[0]
    assert np.linalg.norm(pos1 - pos0) < 3e-3
    # and it stays put in the new grasp for 1 s
    p0, r0 = ctl.object_in_gripper("left")
    ctl.wait(1.0)
    p1, r1 = ctl.object_in_gripper("left")
    assert np.linalg.norm(p1 - p0) < 0.5e-3
    angle = np.arccos(np.clip((np.trace(r1 @ r0.T) - 1.0) / 2.0, -1.0, 1.0))
    assert np.degrees(angle) < 0.5
    assert grasp_state(ctl, "left").held


def _rot_z(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.sim
def test_place_object_brings_the_held_object_to_the_target_pose() -> None:
    ctl = held_object("box")
    pos0, mat0 = ctl.object_pose()
    target_pos = pos0 + np.array([0.0, 0.02, 0.01])  # 22.4 mm away
    target_mat = _rot_z(np.radians(5.0)) @ mat0  # and turned 5 deg about the world z
    res = place_object(ctl, "right", target_pos, target_mat, tol_m=5e-4, tol_rad=0.009)
    assert res.success
    pos1, mat1 = ctl.object_pose()
    assert np.linalg.norm(pos1 - target_pos) <= 5e-4
    turn = np.arccos(np.clip((np.trace(mat1 @ target_mat.T) - 1.0) / 2.0, -1.0, 1.0))
    assert turn <= 0.009
    assert grasp_state(ctl, "right").held  # carried, not pushed out of the grip


@pytest.mark.sim
def test_place_object_at_the_current_pose_does_not_move() -> None:
    ctl = held_object("box")
    pos0, mat0 = ctl.object_pose()
    res = place_object(ctl, "right", pos0, mat0)
    assert res.success and res.duration == 0.0


@pytest.mark.parametrize(
    "kwargs", [{"moves": 0}, {"tol_m": 0.0}, {"tol_rad": -1.0}, {"tol_m": float("nan")}]
)
@pytest.mark.sim
def test_place_object_refuses_bad_parameters(kwargs: dict[str, float]) -> None:
    ctl = held_object("box")
    pos0, mat0 = ctl.object_pose()
    with pytest.raises(InvalidParameterError, match="place_object"):
        place_object(ctl, "right", pos0, mat0, **kwargs)  # type: ignore[arg-type]


def _peak_tip_force_while_closing(gentle: bool) -> tuple[float, bool]:
    """Left gripper comes in to the box held by the right one: peak tip force, both press."""
    ctl = held_object("box")
    pos0, mat0 = ctl.object_pose()
    take = pos0 + mat0 @ np.array(TAKE_IN_OBJECT["box"])
    peak = [0.0]
    wait = ctl.wait

    def watched(duration: float):  # the largest tip force at every 2 ms of the closing
        out = None
        for _ in range(max(1, round(duration / 0.002))):
            out = wait(0.002)
            forces = ctl.tracker.grippers["left"].contact_forces(ctl.data, ctl.object_id)
            peak[0] = max(peak[0], *forces)
        return out

    ctl.wait = watched  # type: ignore[method-assign]
    res = approach_and_grasp(ctl, "left", take, TAKE_MAT, approach_distance=0.05, gentle=gentle)
    return peak[0], res.success and min(grasp_state(ctl, "left").tip_forces) > 10.0


@pytest.mark.sim
def test_gentle_close_meets_the_object_without_an_impact() -> None:
    force = MotionParams().hold_force
    peak, held = _peak_tip_force_while_closing(gentle=True)
    assert held
    assert peak < 1.2 * force, peak  # the force builds up to the grip force (15.0 N)
    instant, held_instant = _peak_tip_force_while_closing(gentle=False)
    assert held_instant
    assert instant > 1.5 * force  # an instant close hits it (box: 34 N, mug handle: 530 N)


@pytest.mark.parametrize("speed", [0.0, -0.05, 2.0, float("nan")])
def test_close_speed_out_of_range_is_refused(speed: float) -> None:
    with pytest.raises(InvalidParameterError, match="close_speed"):
        MotionParams(close_speed=speed)


@pytest.mark.parametrize(
    ("pos", "mat"),
    [
        ([np.nan, 0.0, 0.2], np.eye(3)),  # non-finite
        ([0.4, 0.0, np.inf], np.eye(3)),
        ([0.4, 0.0], np.eye(3)),  # short
        ([0.4, 0.0, 0.2], np.eye(2)),  # wrong rotation shape
        ([], np.eye(3)),  # empty
    ],
)
@pytest.mark.sim
def test_place_object_refuses_a_bad_target_before_moving(pos: list[float], mat: np.ndarray) -> None:
    ctl = held_object("box")
    before = ctl.data.time
    with pytest.raises(InvalidParameterError, match="place_object"):
        place_object(ctl, "right", pos, mat)
    assert ctl.data.time == before  # nothing simulated


@pytest.mark.parametrize("force", [25.0, -1.0])
@pytest.mark.sim
def test_gentle_close_refuses_a_grip_force_out_of_range(force: float) -> None:
    ctl = held_object("box")
    with pytest.raises(InvalidParameterError, match="grip force"):
        close_gently(ctl, "left", force)
