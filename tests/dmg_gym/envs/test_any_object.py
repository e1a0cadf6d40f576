"""Any object, in any units, through ``gym.make``: a mesh in mm, an open scan, several bodies,
a ``trimesh.Trimesh``, and an object too big for the gripper (one clear error)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import trimesh

import dmg_gym  # noqa: F401  (registers the envs)
from dmg_gym.envs.common.object_cache import env_object
from planners.errors import UnholdableObjectError
from planners.expert.policy import REACHED, RUNNING, DmgExpertPolicy
from planners.mesh.io import MeshRepairWarning, mesh_report
from planners.mesh.objects import load_builtin

pytestmark = pytest.mark.sim  # builds envs or steps MuJoCo physics

INHAND = "dmg_gym/YumiInHand-v0"
PUSH = "dmg_gym/YumiPush-v0"
#: Observation indices of the holding principal and secondary fingertip normal forces.
HOLD_FORCES = slice(13, 15)


def _mm(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    out = mesh.copy()
    out.apply_scale(1000.0)
    return out


@pytest.fixture(scope="module")
def meshes(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Mesh files in mm: the box, the stairs without their bottom, two cubes, a crate."""
    root = tmp_path_factory.mktemp("objects")
    box = _mm(load_builtin("box"))
    stairs = _mm(load_builtin("stairs"))
    bottom = (stairs.face_normals[:, 2] < -0.9) & (stairs.triangles_center[:, 2] < 1e-6)
    open_stairs = trimesh.Trimesh(stairs.vertices, stairs.faces[~bottom], process=False)
    cube = trimesh.creation.box(extents=[30.0, 30.0, 30.0])
    other = cube.copy()
    other.apply_translation([45.0, 0.0, 0.0])  # 15 mm gap
    paths = {
        "box": root / "box_mm.stl",
        "open": root / "open_stairs_mm.stl",
        "bodies": root / "two_cubes_mm.stl",
        "crate": root / "crate_mm.stl",
    }
    box.export(str(paths["box"]))
    open_stairs.export(str(paths["open"]))
    trimesh.util.concatenate([cube, other]).export(str(paths["bodies"]))
    trimesh.creation.box(extents=[120.0, 120.0, 120.0]).export(str(paths["crate"]))
    return paths


def _held_after_reset(env: gym.Env, seed: int) -> bool:
    obs, _ = env.reset(seed=seed)
    return bool(np.all(obs["observation"][HOLD_FORCES] > 0.0))


def test_mesh_in_mm_through_gym_make_and_the_expert(meshes: dict[str, Path]) -> None:
    env = gym.make(INHAND, object=str(meshes["box"]), object_units="mm", task="in-hand")
    obj = env.unwrapped.env_object
    box = load_builtin("box")
    np.testing.assert_allclose(obj.mesh.bounds, box.bounds, atol=1e-12)  # metres inside
    assert obj.name == "box_mm" and obj.mesh.volume == pytest.approx(box.volume)
    expert = DmgExpertPolicy(env)
    obs, _ = env.reset(seed=0)
    expert.reset()
    info: dict = {}
    for _ in range(20):
        action, status = expert.predict(obs)
        if int(status) != RUNNING:
            break
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            break
    assert int(expert.predict(obs)[1]) == REACHED, expert.episode_summary()
    assert info["is_success"] and info["held"] and info["contact_error_m"] <= 0.003
    env.close()
    push = gym.make(PUSH, object=meshes["box"], object_units="mm")  # a Path works too
    assert push.unwrapped.env_object is obj  # one cache for both envs
    obs, _ = push.reset(seed=0)
    assert np.isfinite(obs["observation"]).all()
    push.close()


def test_open_scan_is_closed_with_a_warning_not_replaced_by_its_hull(
    meshes: dict[str, Path],
) -> None:
    with pytest.warns(MeshRepairWarning, match=r"is open \(not watertight\): closed 1 hole"):
        env = gym.make(INHAND, object=str(meshes["open"]), object_units="mm")
    mesh = env.unwrapped.env_object.mesh
    stairs = load_builtin("stairs")
    assert mesh.is_watertight
    # the stairs' volume (36,000 mm^3), not its convex hull's
    assert mesh.volume == pytest.approx(stairs.volume, rel=1e-9)
    assert stairs.convex_hull.volume > 1.5 * stairs.volume
    assert _held_after_reset(env, 0)
    env.close()


def test_several_bodies_are_one_rigid_object(meshes: dict[str, Path]) -> None:
    with pytest.warns(MeshRepairWarning, match="2 separate bodies; all are kept"):
        env = gym.make(INHAND, object=str(meshes["bodies"]), object_units="mm")
    obj = env.unwrapped.env_object
    assert mesh_report(obj.mesh)["bodies"] == 2
    assert obj.mesh.volume == pytest.approx(2 * 27e-6)
    np.testing.assert_allclose(obj.mesh.extents, [0.075, 0.03, 0.03], atol=1e-12)
    assert _held_after_reset(env, 0)
    env.close()


def test_trimesh_object_is_cached_by_its_content() -> None:
    cube = trimesh.creation.box(extents=[40.0, 30.0, 20.0])
    env = gym.make(INHAND, object=cube, object_units="mm")
    obj = env.unwrapped.env_object
    np.testing.assert_allclose(obj.mesh.extents, [0.04, 0.03, 0.02], atol=1e-12)
    assert _held_after_reset(env, 1)
    assert env_object(cube.copy(), units="mm") is obj  # an equal mesh: the same object
    other = trimesh.creation.box(extents=[40.0, 30.0, 25.0])
    assert env_object(other, units="mm").mesh.extents[2] == pytest.approx(0.025)
    with pytest.raises(UnholdableObjectError, match="200 mm apart"):  # the same mesh in cm
        env_object(cube, units="cm")
    env.close()


@pytest.mark.parametrize("env_id", [INHAND, PUSH])
def test_object_too_big_for_the_gripper_is_refused_in_one_line(
    meshes: dict[str, Path], env_id: str
) -> None:
    with pytest.raises(UnholdableObjectError) as info:
        gym.make(env_id, object=str(meshes["crate"]), object_units="mm")
    message = str(info.value)
    assert "\n" not in message
    assert "cannot hold 'crate_mm'" in message and "too big" in message
    assert "120 mm apart" in message and "opens 45 mm" in message
    assert "scaled by 0.38 or less" in message


def test_own_object_by_name() -> None:
    env = gym.make(INHAND, object="own:t-extrusion-1", task="in-hand")
    obj = env.unwrapped.env_object
    assert obj.name == "own:t-extrusion-1" and obj.mesh.is_watertight
    assert _held_after_reset(env, 0)
    env.close()
