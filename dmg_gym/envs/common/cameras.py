"""Camera observations of both envs: the scene camera and the holding gripper's wrist camera.

``obs_mode="state"`` (the default) keeps the state observation alone; ``"rgb"`` adds the
images ``scene_rgb`` and ``wrist_rgb`` (``uint8`` (H, W, 3)) and ``"rgbd"`` also
``scene_depth`` and ``wrist_depth`` (``float32`` (H, W), metres along the camera's optical
axis) as extra keys of the observation ``Dict``, so ``observation``, ``achieved_goal`` and
``desired_goal`` stay for HER. The images are rendered offscreen by one
:class:`mujoco.Renderer` (EGL with ``MUJOCO_GL=egl``), made at the first image and closed
with the env, without shadows or reflections; rendering reads the simulation state and
never writes it. A depth pixel that sees nothing (the sky) reads the far clipping plane,
``model.vis.map.zfar * model.stat.extent`` (45 m in this scene).
"""

from __future__ import annotations

from collections.abc import Mapping
from numbers import Integral
from types import MappingProxyType
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from planners.errors import InvalidParameterError

#: Observation modes: the state alone, plus colour images, plus colour and depth images.
OBS_MODES = ("state", "rgb", "rgbd")
#: The fixed scene camera (``assets/yumi/scene.xml``), aimed at the work area.
SCENE_CAMERA = "grasp"
#: Default image size, pixels.
DEFAULT_CAMERA_SIZE = 128
#: Largest image size, pixels: the offscreen buffer of ``assets/yumi/scene.xml``
#: (``<visual><global offwidth offheight>``).
MAX_CAMERA_WIDTH = 1280
MAX_CAMERA_HEIGHT = 960
#: Image keys added to the observation per mode (scene first, then wrist; read-only).
IMAGE_KEYS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "state": (),
        "rgb": ("scene_rgb", "wrist_rgb"),
        "rgbd": ("scene_rgb", "wrist_rgb", "scene_depth", "wrist_depth"),
    }
)
#: Every image key of any mode.
ALL_IMAGE_KEYS = IMAGE_KEYS["rgbd"]

UInt8Array = npt.NDArray[np.uint8]
Float32Array = npt.NDArray[np.float32]


def check_camera_kwargs(obs_mode: Any, camera_width: Any, camera_height: Any) -> None:
    """Check the env's ``obs_mode``, ``camera_width`` and ``camera_height``.

    Raises:
        InvalidParameterError: (a ``ValueError``) ``obs_mode`` is not one of
            :data:`OBS_MODES`, or a size is not an integer in ``[1, MAX_CAMERA_WIDTH]`` /
            ``[1, MAX_CAMERA_HEIGHT]`` pixels; the message names the argument and the range.
    """
    if not isinstance(obs_mode, str) or obs_mode not in OBS_MODES:
        raise InvalidParameterError(f"obs_mode must be one of {OBS_MODES}, got {obs_mode!r}")
    for name, value, top in (
        ("camera_width", camera_width, MAX_CAMERA_WIDTH),
        ("camera_height", camera_height, MAX_CAMERA_HEIGHT),
    ):
        what = f"{name} must be an integer in [1, {top}] pixels"
        if isinstance(value, bool | np.bool_) or not isinstance(value, Integral):
            raise InvalidParameterError(f"{what}, got {value!r} ({type(value).__name__})")
        if not 1 <= int(value) <= top:
            raise InvalidParameterError(f"{what}, got {value}")


def image_spaces(obs_mode: str, width: int, height: int) -> dict[str, spaces.Box]:
    """The observation spaces of the image keys of ``obs_mode`` (empty for ``"state"``).

    Colour: ``Box(0, 255, (height, width, 3), uint8)``; depth: ``Box(0, inf, (height,
    width), float32)``, metres.
    """
    out: dict[str, spaces.Box] = {}
    for key in IMAGE_KEYS[obs_mode]:
        if key.endswith("_rgb"):
            out[key] = spaces.Box(0, 255, (height, width, 3), dtype=np.uint8)
        else:
            out[key] = spaces.Box(0.0, np.inf, (height, width), dtype=np.float32)
    return out


def with_image_spaces(
    state_space: spaces.Dict, obs_mode: str, width: int, height: int
) -> spaces.Dict:
    """``state_space`` with the image keys of ``obs_mode`` added (the same space for state)."""
    extra = image_spaces(obs_mode, width, height)
    if not extra:
        return state_space
    return spaces.Dict({**state_space.spaces, **extra})


class CameraRig:
    """Renders the image keys of one env: its scene camera and one wrist camera.

    Args:
        model: The env's compiled model (its offscreen buffer must hold the image size).
        obs_mode: One of :data:`OBS_MODES`.
        width: Image width, pixels.
        height: Image height, pixels.
        wrist_camera: Name of the wrist camera (the holding gripper's).
        scene_camera: Name of the fixed scene camera.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        obs_mode: str,
        width: int,
        height: int,
        wrist_camera: str,
        scene_camera: str = SCENE_CAMERA,
    ) -> None:
        check_camera_kwargs(obs_mode, width, height)
        self.model = model
        self.obs_mode = obs_mode
        self.width, self.height = int(width), int(height)
        self.keys = IMAGE_KEYS[obs_mode]
        self.depth = obs_mode == "rgbd"
        #: ``(prefix, camera id)`` of the scene and wrist cameras.
        self.cameras = (
            ("scene", int(model.camera(scene_camera).id)),
            ("wrist", int(model.camera(wrist_camera).id)),
        )
        self._renderer: mujoco.Renderer | None = None

    @property
    def enabled(self) -> bool:
        """Whether the observation has image keys (``obs_mode`` is not ``"state"``)."""
        return bool(self.keys)

    def renderer(self) -> mujoco.Renderer:
        """The offscreen renderer, made at the first call (no shadows, no reflections)."""
        if self._renderer is None:
            r = mujoco.Renderer(self.model, self.height, self.width)
            # Shadow maps and the floor's reflection pass make each image 7-10x dearer on
            # a software (CPU) GL such as Mesa's llvmpipe (docs/results/obs_modes.md).
            r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            self._renderer = r
        return self._renderer

    def images(self, data: mujoco.MjData) -> dict[str, npt.NDArray[Any]]:
        """The image keys of the current state of ``data`` (new arrays; empty for state)."""
        if not self.keys:
            return {}
        r = self.renderer()
        out: dict[str, npt.NDArray[Any]] = {}
        for prefix, cam in self.cameras:
            r.update_scene(data, camera=cam)
            out[f"{prefix}_rgb"] = r.render()
            if self.depth:
                r.enable_depth_rendering()
                try:
                    out[f"{prefix}_depth"] = r.render()
                finally:
                    r.disable_depth_rendering()
        return {k: out[k] for k in self.keys}

    def blank(self) -> dict[str, npt.NDArray[Any]]:
        """Zero images of every image key (the observation of a diverged simulation)."""
        return {
            k: np.zeros(
                (self.height, self.width, 3) if k.endswith("_rgb") else (self.height, self.width),
                dtype=np.uint8 if k.endswith("_rgb") else np.float32,
            )
            for k in self.keys
        }

    def close(self) -> None:
        """Free the renderer's GL context (a later :meth:`images` makes a new one)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
