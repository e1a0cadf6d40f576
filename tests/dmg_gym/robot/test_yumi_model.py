"""Tests of the YuMi MJCF against the yumi_description table and basic physics."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dmg_gym.robot import kinematics as kin
from dmg_gym.robot.model import (
    BASE_BODY,
    CAMERAS,
    HOME_KEYFRAME,
    arm_names,
    load_yumi_model,
    yumi_robot_path,
    yumi_scene_path,
)

UNPREFIXED_OK = {"world", BASE_BODY, "table", "floor", *CAMERAS, HOME_KEYFRAME}


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return load_yumi_model(scene=True)


def _rel_pose(
    data: mujoco.MjData, pos: np.ndarray, mat: np.ndarray, model: mujoco.MjModel
) -> np.ndarray:
    """Pose (4x4) of a world frame relative to the YuMi base body."""
    base = model.body(BASE_BODY).id
    rb = data.xmat[base].reshape(3, 3)
    out = np.eye(4)
    out[:3, :3] = rb.T @ mat.reshape(3, 3)
    out[:3, 3] = rb.T @ (pos - data.xpos[base])
    return out


def _angle_deg(ra: np.ndarray, rb: np.ndarray) -> float:
    cos = (np.trace(ra.T @ rb) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def _arm_qpos_adr(model: mujoco.MjModel, side: kin.Side) -> np.ndarray:
    return np.array([model.joint(j).qposadr[0] for j in arm_names(side).joints])


def _opening(model: mujoco.MjModel, data: mujoco.MjData, side: kin.Side) -> float:
    return float(data.ten_length[model.tendon(arm_names(side).opening_tendon).id])


def test_paths_and_compile() -> None:
    assert yumi_scene_path().name == "scene.xml"
    robot = load_yumi_model(scene=False)
    scene = load_yumi_model(scene=True)
    assert yumi_robot_path().is_file()
    assert robot.nq == scene.nq == 18
    assert scene.nu == 16
    assert scene.nkey == 1
    assert scene.vis.global_.offwidth >= 640 and scene.vis.global_.offheight >= 480


def test_rpy_convention_against_scipy_and_mujoco() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        rpy = rng.uniform(-np.pi, np.pi, 3)
        expected = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic x, y, z
        np.testing.assert_allclose(kin.rpy_to_matrix(rpy), expected, atol=1e-12)
        q = kin.rpy_to_quat(rpy)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, q)
        np.testing.assert_allclose(mat.reshape(3, 3), expected, atol=1e-12)
    # MuJoCo's own reading of euler with eulerseq="XYZ" (fixed axes) agrees with ours.
    rpy1 = kin.JOINT_1_ORIGIN["right"][1]
    xml = (
        '<mujoco><compiler angle="radian" eulerseq="XYZ"/><worldbody>'
        f'<body name="b" euler="{rpy1[0]} {rpy1[1]} {rpy1[2]}"><geom size="0.1"/></body>'
        "</worldbody></mujoco>"
    )
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(d.xmat[1].reshape(3, 3), kin.rpy_to_matrix(rpy1), atol=1e-9)


@pytest.mark.parametrize("side", kin.SIDES)
def test_forward_kinematics_matches_table(model: mujoco.MjModel, side: kin.Side) -> None:
    names = arm_names(side)
    joints = kin.arm_joints(side)
    lo = np.array([j.lower for j in joints])
    hi = np.array([j.upper for j in joints])
    adr = _arm_qpos_adr(model, side)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1 if side == "left" else 2)
    worst_mm, worst_deg = 0.0, 0.0
    for _ in range(50):
        q = rng.uniform(lo, hi)
        data.qpos[:] = model.qpos0
        data.qpos[adr] = q
        mujoco.mj_kinematics(model, data)
        ref = kin.arm_fk(side, q)
        frames = [model.body(b).id for b in names.links]
        pairs = [
            (_rel_pose(data, data.xpos[b], data.xmat[b], model), ref.links[i])
            for i, b in enumerate(frames)
        ]
        gb = model.body(names.gripper_body).id
        pairs.append((_rel_pose(data, data.xpos[gb], data.xmat[gb], model), ref.gripper_base))
        site = model.site(names.tcp_site).id
        pairs.append((_rel_pose(data, data.site_xpos[site], data.site_xmat[site], model), ref.tcp))
        for got, want in pairs:
            worst_mm = max(worst_mm, 1e3 * float(np.linalg.norm(got[:3, 3] - want[:3, 3])))
            worst_deg = max(worst_deg, _angle_deg(got[:3, :3], want[:3, :3]))
    assert worst_mm < 1.0
    assert worst_deg < 0.5


def test_tcp_is_the_standard_tool_distance_from_flange(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    for side in kin.SIDES:
        names = arm_names(side)
        flange = data.xpos[model.body(names.links[-1]).id]
        tcp = data.site_xpos[model.site(names.tcp_site).id]
        assert abs(np.linalg.norm(tcp - flange) - 0.1142) < 1e-6
        tips = [data.geom_xpos[model.geom(g).id] for g in names.fingertip_geoms]
        # The TCP lies midway between the fingertip centres.
        np.testing.assert_allclose((tips[0] + tips[1]) / 2.0, tcp, atol=1e-9)


@pytest.mark.parametrize("side", kin.SIDES)
def test_ranges_and_ctrlranges_match_table(model: mujoco.MjModel, side: kin.Side) -> None:
    names = arm_names(side)
    for spec, jname, aname in zip(kin.arm_joints(side), names.joints, names.actuators, strict=True):
        assert jname.endswith(spec.name)
        joint = model.joint(jname)
        assert joint.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        np.testing.assert_allclose(joint.range, [spec.lower, spec.upper], atol=1e-9)
        np.testing.assert_allclose(model.jnt_axis[joint.id], [0, 0, 1])
        act = model.actuator(aname)
        assert act.trnid[0] == joint.id
        np.testing.assert_allclose(act.ctrlrange, [spec.lower, spec.upper], atol=1e-9)
    for fname in names.finger_joints:
        joint = model.joint(fname)
        assert joint.type[0] == mujoco.mjtJoint.mjJNT_SLIDE
        np.testing.assert_allclose(joint.range, [0.0, kin.FINGER_STROKE])
    grip = model.actuator(names.gripper_actuator)
    np.testing.assert_allclose(grip.ctrlrange, [0.0, 2 * kin.FINGER_STROKE])
    np.testing.assert_allclose(grip.forcerange, [-kin.MAX_GRIP_FORCE, kin.MAX_GRIP_FORCE])


def test_names_carry_side_prefixes(model: mujoco.MjModel) -> None:
    objs = {
        mujoco.mjtObj.mjOBJ_BODY: model.nbody,
        mujoco.mjtObj.mjOBJ_JOINT: model.njnt,
        mujoco.mjtObj.mjOBJ_GEOM: model.ngeom,
        mujoco.mjtObj.mjOBJ_SITE: model.nsite,
        mujoco.mjtObj.mjOBJ_ACTUATOR: model.nu,
        mujoco.mjtObj.mjOBJ_TENDON: model.ntendon,
        mujoco.mjtObj.mjOBJ_EQUALITY: model.neq,
        mujoco.mjtObj.mjOBJ_CAMERA: model.ncam,
        mujoco.mjtObj.mjOBJ_LIGHT: model.nlight,
    }
    bad = []
    for obj, n in objs.items():
        for i in range(n):
            name = mujoco.mj_id2name(model, obj, i)
            if not name or name in UNPREFIXED_OK:
                continue
            ok_scene = obj in (mujoco.mjtObj.mjOBJ_CAMERA, mujoco.mjtObj.mjOBJ_LIGHT)
            ok_scene |= name.startswith(("table", "yumi_"))
            if not name.startswith(("left/", "right/")) and not ok_scene:
                bad.append(name)
    assert bad == []
    # Every arm part is named on both sides.
    for side in kin.SIDES:
        names = arm_names(side)
        for body in (*names.links, names.gripper_body, *names.finger_bodies):
            assert model.body(body).id > 0
        for geom in names.fingertip_geoms:
            assert model.geom(geom).id >= 0


def _warnings(data: mujoco.MjData) -> dict[str, int]:
    members = mujoco.mjtWarning.__members__
    out = {
        name: int(data.warning[int(w)].number)
        for name, w in members.items()
        if name != "mjNWARNING"
    }
    assert len(out) == len(data.warning) == int(members["mjNWARNING"])
    return {name: n for name, n in out.items() if n}


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.sim
def test_random_targets_simulate_without_warnings(model: mujoco.MjModel, seed: int) -> None:
    """2 s of random targets (new ones every 0.1 s), with arm-arm and arm-table contacts."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(HOME_KEYFRAME).id)
    rng = np.random.default_rng(seed)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    steps = round(2.0 / model.opt.timestep)
    hold = round(0.1 / model.opt.timestep)
    max_contacts = 0
    for k in range(steps):
        if k % hold == 0:
            data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
        max_contacts = max(max_contacts, int(data.ncon))
    assert _warnings(data) == {}
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert max_contacts > 0  # the run did exercise collisions


def _settle(model: mujoco.MjModel, data: mujoco.MjData, seconds: float) -> None:
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)


@pytest.mark.sim
def test_gripper_opening_range(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(HOME_KEYFRAME).id)
    ids = {s: model.actuator(arm_names(s).gripper_actuator).id for s in kin.SIDES}
    for s in kin.SIDES:
        data.ctrl[ids[s]] = 0.0
    _settle(model, data, 1.0)
    for s in kin.SIDES:
        assert abs(_opening(model, data, s)) < 5e-4
    for s in kin.SIDES:
        data.ctrl[ids[s]] = 0.05
    _settle(model, data, 1.0)
    for s in kin.SIDES:
        assert abs(_opening(model, data, s) - 0.05) < 5e-4
        q_r, q_l = (data.qpos[model.joint(j).qposadr[0]] for j in arm_names(s).finger_joints)
        assert abs(q_r - q_l) < 5e-4  # the fingers are coupled


def _fingertip_normal_forces(
    model: mujoco.MjModel, data: mujoco.MjData, side: kin.Side
) -> list[float]:
    tips = [model.geom(g).id for g in arm_names(side).fingertip_geoms]
    out = [0.0, 0.0]
    force = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        for k, tip in enumerate(tips):
            if tip in (c.geom1, c.geom2):
                mujoco.mj_contactForce(model, data, i, force)
                out[k] += float(force[0])
    return out


@pytest.mark.sim
def test_grip_force_is_the_actuator_force_limit() -> None:
    """Squeezing a fixed 40 mm block presses each fingertip with the force limit."""
    spec = mujoco.MjSpec.from_file(str(yumi_scene_path()))
    model0 = spec.compile()
    data0 = mujoco.MjData(model0)
    mujoco.mj_resetDataKeyframe(model0, data0, 0)
    mujoco.mj_kinematics(model0, data0)
    site = model0.site(arm_names("right").tcp_site).id
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, data0.site_xmat[site])
    spec.worldbody.add_geom(
        name="block",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.02, 0.015, 0.015],
        pos=data0.site_xpos[site].copy(),
        quat=quat,
    )
    model = spec.compile()
    data = mujoco.MjData(model)
    grip = model.actuator(arm_names("right").gripper_actuator).id
    for limit in (20.0, 5.0):
        mujoco.mj_resetDataKeyframe(model, data, 0)
        model.actuator_forcerange[grip] = [-limit, limit]
        data.ctrl[grip] = 0.0
        _settle(model, data, 1.0)
        opening = _opening(model, data, "right")
        assert abs(opening - 0.04) < 3e-3  # soft fingertips sink in a little
        forces = _fingertip_normal_forces(model, data, "right")
        np.testing.assert_allclose(forces, [limit, limit], rtol=0.02)


@pytest.mark.sim
def test_gravity_hold_at_home(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(HOME_KEYFRAME).id)
    np.testing.assert_allclose(data.ctrl, model.key(HOME_KEYFRAME).ctrl)
    mujoco.mj_forward(model, data)
    sites = [model.site(arm_names(s).tcp_site).id for s in kin.SIDES]
    start = data.site_xpos[sites].copy()
    _settle(model, data, 1.0)
    moved = np.linalg.norm(data.site_xpos[sites] - start, axis=1)
    assert np.all(moved < 1e-3)


def test_home_keyframe_ctrl_matches_qpos(model: mujoco.MjModel) -> None:
    key = model.key(HOME_KEYFRAME)
    for side in kin.SIDES:
        names = arm_names(side)
        for jname, aname in zip(names.joints, names.actuators, strict=True):
            q = key.qpos[model.joint(jname).qposadr[0]]
            assert key.ctrl[model.actuator(aname).id] == pytest.approx(q)
        opening = sum(key.qpos[model.joint(j).qposadr[0]] for j in names.finger_joints)
        assert key.ctrl[model.actuator(names.gripper_actuator).id] == pytest.approx(opening)


@pytest.mark.parametrize("camera", CAMERAS)
def test_cameras_frame_the_work_area(model: mujoco.MjModel, camera: str) -> None:
    """Both TCPs and a point on the table between them project inside a 640 x 480 image."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(HOME_KEYFRAME).id)
    mujoco.mj_forward(model, data)
    cam = model.camera(camera).id
    width, height = 640, 480
    focal = (height / 2) / np.tan(np.radians(model.cam_fovy[cam]) / 2)
    points = [data.site_xpos[model.site(arm_names(s).tcp_site).id] for s in kin.SIDES]
    points.append(np.array([0.40, 0.0, 0.015]))
    for p in points:
        p_cam = data.cam_xmat[cam].reshape(3, 3).T @ (p - data.cam_xpos[cam])
        assert p_cam[2] < 0.0  # in front of the camera (it looks along its -z)
        u, v = focal * p_cam[0] / -p_cam[2], focal * p_cam[1] / -p_cam[2]
        assert abs(u) < 0.45 * width and abs(v) < 0.45 * height
