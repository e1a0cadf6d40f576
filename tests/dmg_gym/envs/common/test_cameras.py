"""Camera observations (``obs_mode`` state / rgb / rgbd) of YumiPush-v0 and YumiInHand-v0."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from envs_helpers import checked

from dmg_gym.envs.common.cameras import (
    ALL_IMAGE_KEYS,
    IMAGE_KEYS,
    MAX_CAMERA_HEIGHT,
    MAX_CAMERA_WIDTH,
    OBS_MODES,
    SCENE_CAMERA,
    check_camera_kwargs,
    image_spaces,
)
from dmg_gym.robot.model import arm_names, load_yumi_model
from planners.errors import InvalidParameterError

PUSH, INHAND = "dmg_gym/YumiPush-v0", "dmg_gym/YumiInHand-v0"
STATE_KEYS = {"observation", "achieved_goal", "desired_goal"}
#: Small images keep the simulating tests cheap (software GL renders ~10 ms per image).
SMALL = {"camera_width": 24, "camera_height": 16}


def _make(env_id: str, obs_mode: str, **kwargs: Any) -> gym.Env:
    return gym.make(env_id, obs_mode=obs_mode, **{**SMALL, **kwargs})


# --- pure: arguments, spaces and the model's cameras ---------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"obs_mode": "depth"}, r"obs_mode must be one of \('state', 'rgb', 'rgbd'\)"),
        ({"obs_mode": None}, "obs_mode must be one of"),
        ({"camera_width": 0}, r"camera_width must be an integer in \[1, 1280\] pixels, got 0"),
        ({"camera_width": MAX_CAMERA_WIDTH + 1}, r"camera_width .*\[1, 1280\].*got 1281"),
        ({"camera_width": 64.0}, r"camera_width must be an integer .*float"),
        ({"camera_width": True}, r"camera_width must be an integer .*bool"),
        ({"camera_height": -5}, r"camera_height must be an integer in \[1, 960\] pixels"),
        ({"camera_height": MAX_CAMERA_HEIGHT + 1}, r"camera_height .*\[1, 960\].*got 961"),
        ({"camera_height": "128"}, r"camera_height must be an integer .*str"),
    ],
)
@pytest.mark.parametrize("env_id", [PUSH, INHAND])
def test_bad_camera_kwargs_raise_a_value_error_naming_them(
    env_id: str, kwargs: dict[str, Any], match: str
) -> None:
    # refused at the top of the constructor, before the object or the model is loaded
    with pytest.raises(InvalidParameterError, match=match) as info:
        gym.make(env_id, **kwargs)
    assert isinstance(info.value, ValueError)


def test_sizes_at_the_limits_are_accepted() -> None:
    for mode in OBS_MODES:
        check_camera_kwargs(mode, 1, 1)
        check_camera_kwargs(mode, np.int64(MAX_CAMERA_WIDTH), MAX_CAMERA_HEIGHT)


def test_the_limits_are_the_scenes_offscreen_buffer() -> None:
    model = load_yumi_model(scene=True)
    assert model.vis.global_.offwidth == MAX_CAMERA_WIDTH
    assert model.vis.global_.offheight == MAX_CAMERA_HEIGHT


def test_image_spaces() -> None:
    assert image_spaces("state", 8, 6) == {}
    assert tuple(image_spaces("rgb", 8, 6)) == IMAGE_KEYS["rgb"] == ("scene_rgb", "wrist_rgb")
    rgbd = image_spaces("rgbd", 8, 6)
    assert tuple(rgbd) == ALL_IMAGE_KEYS
    for key in ("scene_rgb", "wrist_rgb"):
        box = rgbd[key]
        assert box.shape == (6, 8, 3) and box.dtype == np.uint8
        assert (box.low == 0).all() and (box.high == 255).all()
    for key in ("scene_depth", "wrist_depth"):
        box = rgbd[key]
        assert box.shape == (6, 8) and box.dtype == np.float32
        assert (box.low == 0.0).all() and np.isposinf(box.high).all()


@pytest.mark.parametrize("side", ["left", "right"])
def test_wrist_camera_rides_on_the_gripper_and_aims_beyond_the_tcp(side: str) -> None:
    model = load_yumi_model(scene=True)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    names = arm_names(side)
    cam = model.camera(names.wrist_camera)
    assert names.wrist_camera == f"{side}/wrist_cam"
    assert cam.bodyid[0] == model.body(names.gripper_body).id
    assert model.cam_fovy[cam.id] == pytest.approx(70.0)
    tcp = model.site(names.tcp_site).id
    pos, axis = data.cam_xpos[cam.id], -data.cam_xmat[cam.id].reshape(3, 3)[:, 2]
    approach = data.site_xmat[tcp].reshape(3, 3)[:, 2]
    aim = data.site_xpos[tcp] + 0.0178 * approach  # the point 18 mm beyond the TCP
    to_aim = aim - pos
    assert np.linalg.norm(np.cross(axis, to_aim)) < 1e-6  # on the optical axis
    assert float(axis @ to_aim) == pytest.approx(np.sqrt(2) * 0.05, abs=1e-6)
    assert SCENE_CAMERA in {model.camera(i).name for i in range(model.ncam)}


# --- simulating ---------------------------------------------------------------------------


@pytest.mark.sim
@pytest.mark.parametrize("obs_mode", OBS_MODES)
def test_check_env_push(obs_mode: str) -> None:
    env = _make(PUSH, obs_mode)
    assert checked(env.unwrapped) == []
    env.close()


@pytest.mark.sim
@pytest.mark.parametrize("obs_mode", OBS_MODES)
def test_check_env_inhand(obs_mode: str) -> None:
    env = _make(INHAND, obs_mode)
    assert checked(env.unwrapped) == []
    env.close()


@pytest.mark.sim
@pytest.mark.parametrize("env_id", [PUSH, INHAND])
def test_state_mode_is_todays_observation(env_id: str) -> None:
    env = gym.make(env_id)
    u = env.unwrapped
    assert u.obs_mode == "state" and set(env.observation_space.spaces) == STATE_KEYS
    obs, _ = env.reset(seed=0)
    assert set(obs) == STATE_KEYS
    assert u.cameras._renderer is None  # no GL context in state mode
    env.close()


@pytest.mark.sim
def test_rgbd_push_shapes_dtypes_and_state_keys_as_in_state_mode() -> None:
    """Images of the given size; the state keys equal those of a state env, step by step."""
    envs = {m: _make(PUSH, m) for m in ("state", "rgbd")}
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (3, 7))
    runs: dict[str, list[dict[str, np.ndarray]]] = {}
    for mode, env in envs.items():
        obs, _ = env.reset(seed=3)
        runs[mode] = [obs] + [env.step(a)[0] for a in actions]
    assert set(envs["rgbd"].observation_space.spaces) == STATE_KEYS | set(ALL_IMAGE_KEYS)
    for state, full in zip(runs["state"], runs["rgbd"], strict=True):
        assert envs["rgbd"].observation_space.contains(full)
        for key in STATE_KEYS:
            assert np.array_equal(state[key], full[key]), key
        assert full["scene_rgb"].shape == full["wrist_rgb"].shape == (16, 24, 3)
        assert full["scene_rgb"].dtype == np.uint8
        assert full["scene_depth"].shape == full["wrist_depth"].shape == (16, 24)
        assert full["wrist_depth"].dtype == np.float32
        assert full["scene_rgb"].std() > 0  # an image, not a blank
    # the pusher moves: the wrist view changes over the steps
    assert not np.array_equal(runs["rgbd"][0]["wrist_depth"], runs["rgbd"][-1]["wrist_depth"])
    for env in envs.values():
        env.close()


def _ray_depth(model: mujoco.MjModel, data: mujoco.MjData, cam: int) -> tuple[float, int]:
    """Distance along the optical axis to the first visible geom (groups 0-2), and its id."""
    geomid = np.array([-1], dtype=np.int32)
    axis = -data.cam_xmat[cam].reshape(3, 3)[:, 2]
    groups = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)  # the renderer's default groups
    dist = mujoco.mj_ray(model, data, data.cam_xpos[cam], axis, groups, 1, -1, geomid)
    return float(dist), int(geomid[0])


@pytest.mark.sim
@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [(PUSH, {}), (PUSH, {"holding_side": "left", "layout": "side"}), (INHAND, {})],
)
def test_depth_at_the_image_centre_is_the_ray_distance_along_the_optical_axis(
    env_id: str, kwargs: dict[str, Any]
) -> None:
    # odd sizes: the centre pixel's ray is the optical axis
    env = gym.make(env_id, obs_mode="rgbd", camera_width=33, camera_height=21, **kwargs)
    obs, _ = env.reset(seed=1)
    u = env.unwrapped
    side = u.holding_side if env_id == PUSH else u.first
    for prefix, name in (("scene", SCENE_CAMERA), ("wrist", arm_names(side).wrist_camera)):
        dist, geom = _ray_depth(u.model, u.data, u.model.camera(name).id)
        assert 0.02 < dist < 2.0, prefix
        assert float(obs[f"{prefix}_depth"][10, 16]) == pytest.approx(dist, abs=1e-5), prefix
        if prefix == "wrist":  # the holder's wrist camera looks at the held object
            assert u.model.geom_bodyid[geom] == u.object_body
    env.close()


@pytest.mark.sim
def test_wrist_images_come_from_the_holder() -> None:
    for side in ("left", "right"):
        env = gym.make(PUSH, holding_side=side, obs_mode="rgb", **SMALL)
        u = env.unwrapped
        assert dict(u.cameras.cameras)["wrist"] == u.model.camera(f"{side}/wrist_cam").id
        assert dict(u.cameras.cameras)["scene"] == u.model.camera(SCENE_CAMERA).id
        env.close()


@pytest.mark.sim
def test_renderer_is_made_lazily_once_and_closed_with_the_env() -> None:
    env = _make(PUSH, "rgb")
    rig = env.unwrapped.cameras
    assert rig._renderer is None  # nothing rendered yet
    env.reset(seed=0)
    first = rig._renderer
    assert first is not None
    env.step(np.zeros(7))
    assert rig._renderer is first
    env.close()
    assert rig._renderer is None
    env.close()  # twice is fine


@pytest.mark.sim
def test_push_divergence_returns_the_last_stable_images() -> None:
    env = _make(PUSH, "rgbd")
    env.reset(seed=0)
    obs, *_ = env.step(np.zeros(7))
    kept = {k: obs[k].copy() for k in ALL_IMAGE_KEYS}
    for k in ALL_IMAGE_KEYS:
        obs[k][...] = 7  # the caller's arrays: the env keeps its own
    env.unwrapped.data.qvel[:] = 1e9
    stale, _, _, trunc, info = env.step(np.zeros(7))
    assert trunc and info["sim_unstable"]
    for k in ALL_IMAGE_KEYS:
        assert np.array_equal(stale[k], kept[k]), k
    env.close()


def _translation(t_y: float, t_z: float) -> dict[str, np.ndarray | int]:
    return {
        "type": 0,
        "translation_m": np.array([0.0, t_y, t_z]),
        "rotation_rad": np.zeros(1),
        "regrasp": np.zeros(16),
    }


@pytest.mark.sim
def test_rgb_inhand_state_keys_as_in_state_mode_over_a_primitive() -> None:
    envs = {m: _make(INHAND, m, task="in-hand") for m in ("state", "rgb")}
    runs = {}
    for mode, env in envs.items():
        obs, _ = env.reset(seed=0)
        step, _, _, _, info = env.step(_translation(0.0, 0.005))
        runs[mode] = (obs, step, info["primitive_ok"])
    assert runs["state"][2] and runs["rgb"][2]  # the primitive ran (a drag here)
    for state, full in zip(runs["state"][:2], runs["rgb"][:2], strict=True):
        assert set(full) == STATE_KEYS | set(IMAGE_KEYS["rgb"])
        assert envs["rgb"].observation_space.contains(full)
        for key in STATE_KEYS:
            assert np.array_equal(state[key], full[key]), key
    # the observation after the primitive is rendered anew
    assert not np.array_equal(runs["rgb"][0]["scene_rgb"], runs["rgb"][1]["scene_rgb"])
    for env in envs.values():
        env.close()


@pytest.mark.sim
def test_inhand_divergence_gives_blank_images(monkeypatch: pytest.MonkeyPatch) -> None:
    env = _make(INHAND, "rgbd")
    env.reset(seed=0)
    u = env.unwrapped
    monkeypatch.setattr(u, "diverged", lambda *_a, **_k: True)
    obs, _, _, trunc, info = env.step(_translation(0.0, 0.0))
    assert trunc and info["sim_unstable"]
    assert env.observation_space.contains(obs)
    for key in ALL_IMAGE_KEYS:
        assert not obs[key].any(), key
    env.close()


@pytest.mark.parametrize("env_id", [PUSH, INHAND])
def test_images_without_a_display_or_egl_raise_a_clear_error(
    env_id: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dmg_gym.envs.common.base import NoDisplayError

    for var in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(var, raising=False)
    with pytest.raises(NoDisplayError, match=r"obs_mode='rgb'.*DISPLAY.*MUJOCO_GL=egl"):
        gym.make(env_id, obs_mode="rgb")
