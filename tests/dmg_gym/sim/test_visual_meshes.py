"""The YuMi's visual meshes (``meshes`` extra): visual only, placed as robosuite-models does.

Without the extra the scene is today's (primitive visuals, no error). With it, the collision
geoms, the masses and ``mj_step`` trajectories are exactly those without, and the meshes'
silhouettes match robosuite-models' own ``robots/yumi/robot.xml`` at random joint angles.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import dmg_gym.sim.visual_meshes as vm
from dmg_gym.robot.model import yumi_robot_path, yumi_scene_path
from dmg_gym.sim.scene import build_scene, scene_spec
from planners.errors import MissingDependencyError

needs_meshes = pytest.mark.skipif(
    not vm.meshes_available(),
    reason="the meshes extra (robosuite-models) is not installed: pip install 'dmg-gym[meshes]'",
)
#: Geom fields that make the physics: all must agree for every colliding geom.
_COLLISION_FIELDS = (
    "type",
    "contype",
    "conaffinity",
    "condim",
    "priority",
    "size",
    "pos",
    "quat",
    "friction",
    "solref",
    "solimp",
    "solmix",
    "margin",
    "gap",
    "dataid",
    "rbound",
    "aabb",
)


@pytest.fixture
def no_meshes(monkeypatch: pytest.MonkeyPatch) -> None:
    """As on a machine without the extra: the package is not found."""
    real = vm.importlib.util.find_spec

    def find_spec(name: str, *args: object) -> object:
        return None if name == vm.PACKAGE else real(name, *args)

    monkeypatch.setattr(vm.importlib.util, "find_spec", find_spec)


def _colliding(model: mujoco.MjModel) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(model, obj, i) or f"#{i}"


def test_without_the_extra_the_scene_loads_as_today(no_meshes: None) -> None:
    assert not vm.meshes_available()
    today = mujoco.MjModel.from_xml_path(str(yumi_scene_path()))
    model = build_scene(None)
    assert model.nmesh == today.nmesh == 0 and model.ngeom == today.ngeom
    np.testing.assert_array_equal(model.geom_type, today.geom_type)
    np.testing.assert_array_equal(model.geom_group, today.geom_group)
    np.testing.assert_array_equal(model.geom_size, today.geom_size)
    np.testing.assert_array_equal(model.body_mass, today.body_mass)
    with pytest.raises(MissingDependencyError, match=r"pip install 'dmg-gym\[meshes\]'"):
        scene_spec(None, visual_meshes=True)


def test_import_dmg_gym_does_not_import_robosuite_models() -> None:
    import subprocess
    import sys

    code = (
        "import sys, dmg_gym, dmg_gym.sim; "
        "assert 'robosuite_models' not in sys.modules and 'robosuite' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@needs_meshes
def test_meshes_replace_the_primitive_visuals_of_the_torso_links_and_gripper_bases() -> None:
    model = build_scene(None, visual_meshes=True)
    mesh_geoms = [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    bodies = {_name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]) for g in mesh_geoms}
    expected = {"yumi_base"} | {
        f"{s}/{b}" for s in vm.SIDES for b in [*(f"link_{i}" for i in range(1, 8)), "gripper_base"]
    }
    assert bodies == expected and len(mesh_geoms) == len(expected) == 17
    for g in mesh_geoms:  # the visual class: no contacts, group 2, no mass
        assert model.geom_contype[g] == model.geom_conaffinity[g] == 0
        assert model.geom_group[g] == 2 and model.geom_rgba[g, 3] > 0
        body = model.geom_bodyid[g]
        others = [
            h
            for h in range(
                model.body_geomadr[body], model.body_geomadr[body] + model.body_geomnum[body]
            )
            if h != g
        ]
        assert all(model.geom_group[h] != 2 for h in others)  # its primitive visuals are gone
    for side in vm.SIDES:  # the fingers keep theirs (box and fingertip)
        for finger in ("finger_r", "finger_l"):
            body = model.body(f"{side}/{finger}").id
            groups = model.geom_group[model.geom_bodyid == body]
            assert (groups == 2).sum() == 2


@needs_meshes
def test_collision_geoms_and_masses_are_identical_with_and_without_meshes() -> None:
    plain = build_scene("stairs", visual_meshes=False)
    model = build_scene("stairs", visual_meshes=True)
    a, b = _colliding(plain), _colliding(model)
    geom = mujoco.mjtObj.mjOBJ_GEOM
    assert [_name(plain, geom, g) for g in a] == [_name(model, geom, g) for g in b]
    for field in _COLLISION_FIELDS:
        np.testing.assert_array_equal(
            getattr(plain, f"geom_{field}")[a], getattr(model, f"geom_{field}")[b], err_msg=field
        )
    np.testing.assert_array_equal(plain.geom_bodyid[a], model.geom_bodyid[b])
    for field in ("mass", "inertia", "ipos", "iquat", "subtreemass", "pos", "quat"):
        np.testing.assert_array_equal(
            getattr(plain, f"body_{field}"), getattr(model, f"body_{field}"), err_msg=field
        )
    assert (plain.nq, plain.nv, plain.nu, plain.njnt, plain.nbody) == (
        model.nq,
        model.nv,
        model.nu,
        model.njnt,
        model.nbody,
    )


@needs_meshes
@pytest.mark.sim
def test_mj_step_trajectories_are_identical_with_and_without_meshes() -> None:
    # The arms swing to random targets through the table and each other while the stairs
    # fall onto the table: many contacts of every kind.
    rng = np.random.default_rng(0)
    models = [build_scene("stairs", visual_meshes=m, pos=(0.4, 0.05, 0.1)) for m in (False, True)]
    datas = [mujoco.MjData(m) for m in models]
    lo, hi = models[0].actuator_ctrlrange.T
    for m, d in zip(models, datas, strict=True):
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    for _ in range(6):
        ctrl = rng.uniform(lo, hi)
        for m, d in zip(models, datas, strict=True):
            d.ctrl[:] = ctrl
            mujoco.mj_step(m, d, nstep=150)
        assert datas[0].ncon == datas[1].ncon
    assert datas[0].ncon > 0
    np.testing.assert_array_equal(datas[0].qpos, datas[1].qpos)
    np.testing.assert_array_equal(datas[0].qvel, datas[1].qvel)


@needs_meshes
def test_the_meshes_sit_where_robosuite_models_puts_them() -> None:
    # Silhouettes of the arms and torso, ours against the package's own robot.xml (same
    # coarse meshes) at zero and random joint angles; grippers and fingers hidden (its
    # robot.xml has none).
    rs_spec = mujoco.MjSpec.from_file(
        str(vm.require_meshes() / "assets" / "robots" / "yumi" / "robot.xml")
    )
    for g in rs_spec.geoms:
        if g.name.endswith("_visual"):
            g.meshname = "coarse_" + g.meshname
    theirs = rs_spec.compile()
    ours_spec = mujoco.MjSpec.from_file(str(yumi_robot_path()))
    vm.add_visual_meshes(ours_spec)
    for side in vm.SIDES:
        for body in ("gripper_base", "finger_r", "finger_l"):
            for g in ours_spec.body(f"{side}/{body}").geoms:
                g.group = 5
    ours = ours_spec.compile()
    rng = np.random.default_rng(1)
    r_theirs, r_ours = mujoco.Renderer(theirs, 240, 320), mujoco.Renderer(ours, 240, 320)
    try:
        for trial in range(3):
            d_theirs, d_ours = mujoco.MjData(theirs), mujoco.MjData(ours)
            for side, s in (("right", "r"), ("left", "l")):
                for j in (1, 2, 7, 3, 4, 5, 6):
                    joint = theirs.joint(f"yumi_joint_{j}_{s}")
                    q = rng.uniform(*joint.range) if trial else 0.0
                    d_theirs.qpos[joint.qposadr] = q
                    d_ours.qpos[ours.joint(f"{side}/joint_{j}").qposadr] = q
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.lookat[:], cam.distance = (0.1, 0.0, 0.3), 1.6
            cam.azimuth, cam.elevation = 150.0 + 60.0 * trial, -20.0
            masks = []
            for r, m, d, group in ((r_theirs, theirs, d_theirs, 1), (r_ours, ours, d_ours, 2)):
                mujoco.mj_forward(m, d)
                opt = mujoco.MjvOption()
                opt.geomgroup[:] = 0
                opt.geomgroup[group] = 1
                r.enable_segmentation_rendering()
                r.update_scene(d, camera=cam, scene_option=opt)
                masks.append(r.render()[..., 0] >= 0)
            a, b = masks
            assert a.sum() > 2000
            assert (a & b).sum() / (a | b).sum() > 0.995, trial
    finally:
        r_theirs.close()
        r_ours.close()
