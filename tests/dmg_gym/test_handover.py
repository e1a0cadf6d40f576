"""Regrasp by handover: the left gripper takes the object from the right one, nothing falls."""

from __future__ import annotations

import numpy as np
import pytest

from dmg_gym.robot.handover import grasp_state, hand_over
from dmg_gym.sim.held_scene import held_object

#: Taker's grasp centre in each object's frame, m (10 mm below the top, closing along the
#: holder's closing axis, pointing down).
TAKE_IN_OBJECT = {"box": (0.05, 0.02, 0.015), "cylinder": (0.0, 0.0, 0.05)}
TAKE_MAT = np.column_stack([(1.0, 0, 0), (0, -1.0, 0), (0, 0, -1.0)])  # world


@pytest.mark.parametrize("name", list(TAKE_IN_OBJECT))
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
