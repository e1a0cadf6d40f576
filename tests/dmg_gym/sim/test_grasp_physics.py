"""Grasp physics on the YuMi scene: a held object keeps its pose; fingertip pushes slide/turn it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dmg_gym.robot.handover import grasp_state
from dmg_gym.robot.model import arm_names
from dmg_gym.robot.motion_types import MotionParams
from dmg_gym.robot.motions import DualArmController
from dmg_gym.robot.primitive_execution import execute_rotation, execute_translation
from dmg_gym.robot.push_points import translation_push_point
from dmg_gym.sim.grasp_setup import place_in_grasp
from dmg_gym.sim.held_scene import held_object
from dmg_gym.sim.object_body import ObjectPhysics
from dmg_gym.sim.scene import build_scene
from planners.errors import InvalidParameterError
from planners.mesh.objects import load_builtin

Grasp = tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]

# (contact a, contact b, approach) in each object's frame (planners.mesh.objects), metres
GRASPS = {
    "box": ((0.03, 0.03, 0.0), (0.03, 0.03, 0.03), (0, -1, 0)),
    "stairs": ((0.005, 0.035, 0.0), (0.005, 0.035, 0.04), (1, 0, 0)),
    "two-posts": ((0.05, 0.01, 0.0), (0.05, 0.01, 0.02), (0, 1, 0)),
    "cylinder": ((0, -0.02, 0.045), (0, 0.02, 0.045), (0, 0, -1)),
    "mug": ((0.0578, -0.007, 0.055), (0.0578, 0.007, 0.055), (-1, 0, 0)),  # handle bar
}
DOWN = np.column_stack([(0, 1.0, 0), (1.0, 0, 0), (0, 0, -1.0)])  # grasp axis horizontal


def _held(
    name: str, mass: float, tcp_mat: np.ndarray, grasp: Grasp | None = None
) -> DualArmController:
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
@pytest.mark.sim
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


# Translations of the DMG in the grasp plane of the side layout (holder y down, z toward
# the pusher): (object, grasp or None for the layout default, t in the holder TCP frame, m)
TRANSLATIONS: list[tuple[str, Grasp | None, tuple[float, float, float]]] = [
    ("box", None, (0.0, -0.02, 0.0)),  # contact up the object: pushed down from above
    ("box", ((0.02, 0.0, 0.003), (0.02, 0.04, 0.003), (0, 0, 1)), (0.0, 0.0, 0.02)),  # to palm
    ("cylinder", None, (0.0, -0.02, 0.0)),
]


@pytest.mark.parametrize(("name", "grasp", "t_in_tcp"), TRANSLATIONS)
@pytest.mark.sim
def test_fingertip_push_slides_the_contact_by_the_commanded_translation(
    name: str, grasp: Grasp | None, t_in_tcp: tuple[float, float, float]
) -> None:
    ctl = held_object(name, grasp)
    res = execute_translation(ctl, "right", load_builtin(name), t_in_tcp)
    assert res.success
    shift = np.array(res.contact_shift_in_tcp)
    err = shift - np.array(t_in_tcp)
    assert np.linalg.norm(err) < 2e-3, f"{name}: contact moved {shift * 1e3} mm, not {t_in_tcp}"
    # the pusher left, the grip is tight again and nothing else holds the object
    state = grasp_state(ctl, "right")
    assert state.held and min(state.tip_forces) > 10.0


@pytest.mark.sim
def test_fingertip_push_touches_with_the_finger_ends_only() -> None:
    ctl = held_object("box")
    mesh = load_builtin("box")
    pos, mat = ctl.object_pose()
    pp = translation_push_point(mesh, ctl.tcp_in_object("right"), (1.0, 0.0, 0.0))
    np.testing.assert_allclose(pp.point[0], 0.06, atol=1e-9)  # top face of the box
    ctl.approach_push("left", pos + mat @ pp.point, (0, 0, -1.0), (1.0, 0, 0))
    m, d = ctl.model, ctl.data
    left = {m.geom(n).id for n in ("left/finger_r_collision", "left/finger_l_collision")}
    touching = set()
    for c in d.contact[: d.ncon]:
        g1, g2 = int(c.geom1), int(c.geom2)
        if ctl.object_id in (m.geom_bodyid[g1], m.geom_bodyid[g2]):
            touching |= {g1, g2}
        # no contact between the two grippers
        names = (m.geom(g1).name, m.geom(g2).name)
        assert not (names[0].startswith("left/") and names[1].startswith("right/")), names
        assert not (names[0].startswith("right/") and names[1].startswith("left/")), names
    assert left <= touching  # both closed fingers' end faces press the top face
    for g in touching:
        if m.geom(g).name.startswith("left/"):
            assert g in left


@pytest.mark.sim
def test_slide_ends_soon_after_the_pusher_leaves_the_object() -> None:
    """A slide whose pusher is off the object stops (unfinished) instead of pushing air.

    The pusher presses the box's top face; a translation of +20 mm along the holder's y
    (down in this layout) would need a push from below, so the pusher backs off the face at
    once and never touches it again: the contact does not move, so the slide must end after
    ``stall_time``, not at its 5 s timeout, with the contact where it was and the grip
    tightened.
    """
    ctl = held_object("box")
    mesh = load_builtin("box")
    pos, mat = ctl.object_pose()
    pp = translation_push_point(mesh, ctl.tcp_in_object("right"), (1.0, 0.0, 0.0))
    ctl.approach_push("left", pos + mat @ pp.point, (0, 0, -1.0), (1.0, 0, 0))
    res = ctl.translate_in_grasp("right", (0.0, 0.02, 0.0), timeout=5.0)
    assert not res.success
    settle = ctl.params.settle_time
    assert res.duration < ctl.params.stall_time + settle + 0.1
    assert np.linalg.norm(res.contact_shift_in_tcp) < 1e-3
    assert min(ctl.tracker.grippers["right"].contact_forces(ctl.data, ctl.object_id)) > 10.0


@pytest.mark.sim
def test_slide_ends_once_its_contact_stalls() -> None:
    """A slide into the holder's palm stops when the contact no longer moves.

    The box, held 3 mm from its end face, is pushed 60 mm toward the palm: it meets the
    gripper base after ~26 mm. With the stall check the push ends at least a second before
    the 5 s timeout it runs into without it (a stall time longer than the timeout), unfinished,
    at the same contact within 1 mm.
    """
    grasp = ((0.02, 0.0, 0.003), (0.02, 0.04, 0.003), (0, 0, 1))
    runs = []
    for params in (MotionParams(), MotionParams(stall_time=100.0)):
        ctl = held_object("box", grasp, params=params)
        runs.append(execute_translation(ctl, "right", load_builtin("box"), (0.0, 0.0, 0.06)))
    stopped, timed_out = runs
    assert not stopped.success and not timed_out.success
    assert 0.015 < stopped.contact_shift_in_tcp[2] < 0.04  # the palm is in the way
    assert stopped.duration < timed_out.duration - 1.0
    shift = np.subtract(stopped.contact_shift_in_tcp, timed_out.contact_shift_in_tcp)
    assert np.linalg.norm(shift) < 1e-3


@pytest.mark.sim
def test_arc_push_turns_the_object_about_a_fixed_contact() -> None:
    ctl = held_object("box")
    r0 = ctl.object_in_gripper("right")[1]
    res = execute_rotation(ctl, "right", load_builtin("box"), np.radians(-30.0), d_p=0.015)
    assert res.success
    assert abs(np.degrees(res.rotation) + 30.0) < 3.0
    # the rotation primitive keeps its contact: small drift during and after the push
    assert res.contact_displacement < 3e-3
    assert np.linalg.norm(res.contact_shift_in_tcp) < 3e-3
    after = ctl._rotation_about_x("right", r0)
    assert abs(np.degrees(after) + 30.0) < 3.0, "the object turned back when the pusher left"
    assert min(ctl.tracker.grippers["right"].contact_forces(ctl.data, ctl.object_id)) > 10.0


@pytest.mark.sim
def test_arc_push_ends_soon_after_it_stops_turning_the_object() -> None:
    """An arc push that turns nothing stops after ``stall_time``, unfinished, not at timeout.

    The pusher never comes in to the box, so its arc sweeps air and the box does not turn
    (a pusher that has lost the object and sweeps on knocks it out of the grasp with its
    base, docs/tuning.md#stall-angle). With a stall time longer than
    the timeout the same push runs to its 6 s timeout.
    """
    runs = []
    for params in (MotionParams(), MotionParams(stall_time=100.0)):
        ctl = held_object("box", params=params)
        runs.append(ctl.push_rotation("right", np.radians(30.0), timeout=6.0))
    stopped, timed_out = runs
    assert not stopped.success and not timed_out.success
    settle = MotionParams().settle_time
    assert stopped.duration < MotionParams().stall_time + settle + 0.1
    assert timed_out.duration > 6.0
    assert abs(np.degrees(stopped.rotation)) < 1.0


def _weight_twist_force(ctl: DualArmController, mass: float) -> float:
    """1.5 x the grip force whose torsional friction balances the weight's twist, N."""
    m, d = ctl.model, ctl.data
    centre, mat = ctl.tracker.tcp_pose("right")
    lever = d.xipos[ctl.object_id] - centre
    torque = abs(float(np.cross(lever, [0.0, 0.0, -9.81 * mass]) @ mat[:, 0]))
    mu = min(m.geom_friction[g, 1] for g in ctl.tracker.grippers["right"].tip_geom_ids)
    return 1.5 * torque / (2.0 * mu)


@pytest.mark.sim
def test_slide_grip_force_carries_the_weight_twist_only_when_needed() -> None:
    # the mug held by its handle, the cup 55 mm beyond the fingertips, grasp axis horizontal
    heavy = held_object("mug", GRASPS["mug"], mass=0.1)
    expected = _weight_twist_force(heavy, 0.1)
    assert 4.0 < expected < heavy.params.hold_force  # the lever matters: above push_force
    assert heavy.slide_grip_force("right") == pytest.approx(expected, rel=1e-9)
    # a 10 g mug twists ten times less: the enlarged grasp stays at push_force
    light = held_object("mug", GRASPS["mug"], mass=0.01)
    assert _weight_twist_force(light, 0.01) < light.params.push_force
    assert light.slide_grip_force("right") == light.params.push_force
    # never above the holding force, whatever the weight
    assert heavy.slide_grip_force("right", safety=100.0) == heavy.params.hold_force
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(InvalidParameterError, match="safety"):
            heavy.slide_grip_force("right", safety=bad)
        with pytest.raises(InvalidParameterError, match="safety"):
            heavy.pivot_grip_force("right", safety=bad)


@pytest.mark.parametrize(
    "bad",
    [
        {"stall_time": float("nan")},
        {"stall_time": 0.0},
        {"stall_progress": 1e-3},
        {"stall_progress": -1e-4},
        {"stall_angle": -1e-3},
        {"stall_angle": 0.01},
        {"push_force": 0.0},
        {"pivot_force": 30.0},
        {"lateral_gain": -1.0},
    ],
)
def test_motion_params_refuse_bad_values(bad: dict[str, float]) -> None:
    with pytest.raises(InvalidParameterError, match="MotionParams"):
        MotionParams(**bad)
