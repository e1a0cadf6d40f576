"""Grasp physics on the YuMi scene: a held object keeps its pose; pushes slide/turn it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dmg_gym.robot.model import arm_names
from dmg_gym.robot.motions import FINGER_FACE_OFFSET, DualArmController
from dmg_gym.sim.grasp_setup import place_in_grasp
from dmg_gym.sim.object_body import ObjectPhysics
from dmg_gym.sim.scene import build_scene

# (contact a, contact b, approach) in each object's frame (planners.objects), metres
GRASPS = {
    "box": ((0.03, 0.03, 0.0), (0.03, 0.03, 0.03), (0, -1, 0)),
    "stairs": ((0.005, 0.035, 0.0), (0.005, 0.035, 0.04), (1, 0, 0)),
    "two-posts": ((0.05, 0.01, 0.0), (0.05, 0.01, 0.02), (0, 1, 0)),
    "cylinder": ((0, -0.02, 0.045), (0, 0.02, 0.045), (0, 0, -1)),
    "mug": ((0.0588, -0.0045, 0.0576), (0.0588, 0.0045, 0.0576), (-1, 0, 0)),  # handle
}
DOWN = np.column_stack([(0, 1.0, 0), (1.0, 0, 0), (0, 0, -1.0)])  # grasp axis horizontal
SIDEWAYS = np.column_stack([(0, 0, -1.0), (-1.0, 0, 0), (0, 1.0, 0)])  # grasp axis vertical


def _held(name: str, mass: float, tcp_mat: np.ndarray, grasp=None) -> DualArmController:
    model = build_scene(name, ObjectPhysics(mass=mass))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    ctl = DualArmController(model, data)
    pos = (0.40, -0.05, 0.15) if tcp_mat is DOWN else (0.40, -0.03, 0.15)
    res = ctl.tracker.ik["right"].solve(data, pos, tcp_mat)
    assert res.converged
    ctl.tracker.teleport("right", res.q)
    names = arm_names("right")
    place_in_grasp(model, data, names.tcp_site, names.finger_joints, *(grasp or GRASPS[name]))
    ctl.tracker.sync()
    assert ctl.grasp("right").success
    return ctl


@pytest.mark.parametrize("name", list(GRASPS))
def test_held_object_keeps_its_pose_while_the_arm_moves(name: str) -> None:
    ctl = _held(name, 0.15, DOWN)
    com0 = ctl.object_in_gripper("right")
    tr, data, bid = ctl.tracker, ctl.data, ctl.object_id

    def com_in_tcp() -> np.ndarray:
        tp, tm = tr.tcp_pose("right")
        return tm.T @ (data.xipos[bid] - tp)

    c0, drift, turn = com_in_tcp(), 0.0, 0.0
    n = round(5.0 / tr.dt)
    for i in range(n):  # 5 s on a horizontal circle at 0.1 m/s (ramped up over 0.3 s)
        t = i * tr.dt
        v = min(1.0, t / 0.3) * 0.1 * np.array([np.sin(np.pi * t), np.cos(np.pi * t), 0.0])
        tr.step({"right": np.r_[v, 0, 0, 0]})
        drift = max(drift, float(np.linalg.norm(com_in_tcp() - c0)))
        rel = ctl.object_in_gripper("right")[1] @ com0[1].T
        turn = max(turn, float(np.arccos(np.clip((np.trace(rel) - 1) / 2, -1, 1))))
    assert drift < 1e-3, f"{name}: centre of mass moved {drift * 1e3:.2f} mm in the grasp"
    assert turn < np.radians(1.0), f"{name}: turned {np.degrees(turn):.2f} deg in the grasp"


def test_arc_push_turns_the_object_about_the_grasp_axis() -> None:
    grasp = ((0.015, 0.02, 0.0), (0.015, 0.02, 0.03), (0, -1, 0))
    ctl = _held("box", 0.1, SIDEWAYS, grasp)
    pos, mat = ctl.object_pose()
    u = np.array([0.0, -1.0, 0.0])  # push the far face toward the holder's palm
    push_point = pos + mat @ np.array([0.035, 0.0, 0.015])  # 20 mm lever from the contact
    zp = np.array([0.0, 0.0, -1.0])
    pusher_mat = np.column_stack([np.cross(u, zp), u, zp])
    tcp = push_point - u * FINGER_FACE_OFFSET + np.array([0, 0, 0.003])
    ctl.tracker.grippers["left"].close(ctl.data, 5.0)
    ctl.move_to("left", tcp - u * 0.02 + np.array([0, 0, 0.06]), pusher_mat)
    ctl.move_to("left", tcp - u * 0.02)
    ctl.move_to("left", tcp + u * 0.0005, speed=0.02)
    res = ctl.push_rotation("right", np.radians(30.0))
    assert res.success
    assert abs(np.degrees(res.rotation) - 30.0) < 3.0
    ctl.retreat("left", -u, 0.02)
    ctl.wait(0.3)
    assert min(ctl.tracker.grippers["right"].contact_forces(ctl.data, ctl.object_id)) > 5.0
