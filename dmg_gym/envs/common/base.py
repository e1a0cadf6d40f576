"""Shared MujocoEnv subclass: the YuMi scene with one object, built with MjSpec in memory."""

from __future__ import annotations

import math
import os
import sys
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.error import DependencyNotInstalled
from gymnasium.spaces import Dict, Space

from dmg_gym.envs.common.cameras import (
    DEFAULT_CAMERA_SIZE,
    CameraRig,
    check_camera_kwargs,
    with_image_spaces,
)
from dmg_gym.envs.common.object_cache import EnvObject
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.model import HOME_KEYFRAME, arm_names, yumi_scene_path
from dmg_gym.sim.object_body import OBJECT_BODY, ObjectPhysics
from dmg_gym.sim.scene import scene_spec
from planners.errors import DmgError, InvalidParameterError

FloatArray = npt.NDArray[np.float64]

RENDER_MODES = ["human", "rgb_array", "depth_array"]
#: MuJoCo warnings that mean the integration diverged.
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
_BADQVEL = int(mujoco.mjtWarning.mjWARN_BADQVEL)
_BADQPOS = int(mujoco.mjtWarning.mjWARN_BADQPOS)


#: Largest physics timestep an env accepts, s (the grasps' contacts need small steps).
MAX_TIMESTEP_S = 0.01


def check_timestep(timestep_s: float) -> float:
    """``timestep_s`` as a float if in (0, :data:`MAX_TIMESTEP_S`] s, else a domain error."""
    ts = float(timestep_s)
    if not 0.0 < ts <= MAX_TIMESTEP_S:  # also refuses NaN
        raise InvalidParameterError(
            f"timestep_s must be in (0, {MAX_TIMESTEP_S}] s, got {timestep_s!r}"
        )
    return ts


class NoDisplayError(DmgError, DependencyNotInstalled):
    """``render_mode="human"`` was asked for but there is no display to open a window on."""


def check_display(render_mode: str | None) -> None:
    """Raise :class:`NoDisplayError` for ``"human"`` rendering without an X/Wayland display.

    GLFW aborts the whole process when it cannot open a window, so this runs before the
    viewer is created (Linux and other X11 systems; macOS and Windows need no variable).
    """
    if render_mode != "human" or sys.platform in ("darwin", "win32"):
        return
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise NoDisplayError(
            'render_mode="human" needs a display, but neither DISPLAY nor WAYLAND_DISPLAY '
            "is set; set DISPLAY (e.g. run under X or xvfb-run) or use "
            'render_mode="rgb_array" with MUJOCO_GL=egl for off-screen frames'
        )


def check_offscreen_gl(obs_mode: str) -> None:
    """Raise :class:`NoDisplayError` for image observations that GLFW cannot render.

    MuJoCo's default GL backend (``MUJOCO_GL`` unset or ``glfw``) needs a display even for
    offscreen rendering; without one ``mujoco.Renderer`` fails at the first image with an
    obscure ``FatalError``. EGL and OSMesa need none.
    """
    if obs_mode == "state" or sys.platform in ("darwin", "win32"):
        return
    backend = os.environ.get("MUJOCO_GL", "").strip().lower() or "glfw"
    if backend == "glfw" and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise NoDisplayError(
            f"obs_mode={obs_mode!r} renders camera images with MuJoCo's GL backend 'glfw' "
            "(MUJOCO_GL unset), which needs a display, but neither DISPLAY nor "
            "WAYLAND_DISPLAY is set; set MUJOCO_GL=egl (or osmesa) before starting Python"
        )


class YumiSceneEnv(MujocoEnv):
    """The YuMi on its table holding one free object; subclasses define spaces and tasks.

    The model is compiled from ``assets/yumi/scene.xml`` plus the object through
    ``mujoco.MjSpec`` (:func:`dmg_gym.sim.scene.scene_spec`) in ``_initialize_simulation``,
    so no XML is written. ``render_fps`` is ``round(1 / dt)`` of this instance.

    Args:
        obj: The env object (mesh, DMG).
        physics: Object mass and friction.
        frame_skip: Physics steps per env step.
        observation_space: The subclass's observation space.
        render_mode: One of :data:`RENDER_MODES` or ``None``.
        width: Render width, pixels.
        height: Render height, pixels.
        camera_name: Scene camera used for rendering (``grasp`` or ``overview``).
        timestep_s: Physics timestep, s; ``None`` keeps the scene's (0.002 s).
        obs_mode: ``"state"``, ``"rgb"`` or ``"rgbd"``: the image keys added to the
            (``Dict``) ``observation_space`` (:mod:`dmg_gym.envs.common.cameras`).
        camera_width: Width of the observation images, pixels.
        camera_height: Height of the observation images, pixels.
        camera_side: The gripper whose wrist camera gives the ``wrist_*`` images.
    """

    metadata: dict[str, Any] = {"render_modes": RENDER_MODES, "render_fps": 25}  # noqa: RUF012

    def __init__(
        self,
        obj: EnvObject,
        physics: ObjectPhysics,
        frame_skip: int,
        observation_space: Space[Any],
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_name: str = "grasp",
        timestep_s: float | None = None,
        obs_mode: str = "state",
        camera_width: int = DEFAULT_CAMERA_SIZE,
        camera_height: int = DEFAULT_CAMERA_SIZE,
        camera_side: Side = "right",
    ) -> None:
        check_display(render_mode)
        check_camera_kwargs(obs_mode, camera_width, camera_height)
        check_offscreen_gl(obs_mode)
        if obs_mode != "state":
            if not isinstance(observation_space, Dict):
                raise InvalidParameterError(
                    f"obs_mode={obs_mode!r} needs a Dict observation space, "
                    f"got {type(observation_space).__name__}"
                )
            observation_space = with_image_spaces(
                observation_space, obs_mode, camera_width, camera_height
            )
        self.obs_mode = obs_mode
        self._timestep_s = None if timestep_s is None else check_timestep(timestep_s)
        self.env_object = obj
        self._physics = physics
        self._frame_skip_init = int(frame_skip)
        #: ``(data, warning counts, qpos, qvel)``: views :meth:`diverged` reads every step.
        self._state_views: tuple[mujoco.MjData, Any, FloatArray, FloatArray] | None = None
        super().__init__(
            str(yumi_scene_path()),
            frame_skip,
            observation_space,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
        )
        m = self.model
        self.object_body = int(m.body(OBJECT_BODY).id)
        jnt = int(m.body_jntadr[self.object_body])
        self.object_qpos_adr = int(m.jnt_qposadr[jnt])
        self.object_dof_adr = int(m.jnt_dofadr[jnt])
        self.object_geoms = np.flatnonzero(
            (m.geom_bodyid == self.object_body) & (m.geom_contype != 0)
        ).astype(np.int64)
        key = m.key(HOME_KEYFRAME)
        self.home_qpos = np.array(key.qpos[:18])
        self.home_ctrl = np.array(key.ctrl)
        self.arm_qpos_adr = {
            s: np.array([m.joint(j).qposadr[0] for j in arm_names(s).joints])
            for s in ("left", "right")
        }
        self.finger_qpos_adr = {
            s: np.array([m.joint(j).qposadr[0] for j in arm_names(s).finger_joints])
            for s in ("left", "right")
        }
        self.gripper_act = {
            s: int(m.actuator(arm_names(s).gripper_actuator).id) for s in ("left", "right")
        }
        self.tcp_site = {s: int(m.site(arm_names(s).tcp_site).id) for s in ("left", "right")}
        self.opening_tendon = {
            s: int(m.tendon(arm_names(s).opening_tendon).id) for s in ("left", "right")
        }
        self.fingertip_geoms = {
            s: tuple(int(m.geom(g).id) for g in arm_names(s).fingertip_geoms)
            for s in ("left", "right")
        }
        self.fingertip_radius = float(m.geom_size[self.fingertip_geoms["right"][0], 0])
        #: The observation images (:class:`~dmg_gym.envs.common.cameras.CameraRig`).
        self.cameras = CameraRig(
            m, obs_mode, camera_width, camera_height, arm_names(camera_side).wrist_camera
        )

    def with_images(self, obs: dict[str, Any], *, blank: bool = False) -> dict[str, Any]:
        """``obs`` with the image keys of ``obs_mode`` rendered from the current state.

        ``blank``: zero images instead (the observation of a diverged simulation). In
        ``"state"`` mode ``obs`` is returned as it is.
        """
        if not self.cameras.enabled:
            return obs
        obs.update(self.cameras.blank() if blank else self.cameras.images(self.data))
        return obs

    def close(self) -> None:
        """Close the image renderer, then the render viewer (safe to call twice)."""
        cameras = getattr(self, "cameras", None)
        if cameras is not None:
            cameras.close()
        super().close()

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        spec = scene_spec(self.env_object.sim_source, self._physics)
        self._extend_spec(spec)
        model = spec.compile()
        if self._timestep_s is not None:
            model.opt.timestep = self._timestep_s
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        dt = model.opt.timestep * self._frame_skip_init
        self.metadata = {**type(self).metadata, "render_fps": int(np.round(1.0 / dt))}
        return model, mujoco.MjData(model)

    def _extend_spec(self, spec: mujoco.MjSpec) -> None:
        """Add to the scene's spec before it is compiled (a subclass hook; nothing here)."""

    def _set_action_space(self) -> Space[Any]:  # the subclass sets its own action space
        return self.action_space if hasattr(self, "action_space") else None  # type: ignore[return-value]

    def set_home(self) -> None:
        """Arms and fingers at the ``home`` keyframe, zero velocities, home servo targets."""
        self.data.qpos[:18] = self.home_qpos
        self.data.qvel[:] = 0.0
        self.data.ctrl[:] = self.home_ctrl

    def set_object_pose(self, pos: FloatArray, mat: FloatArray) -> None:
        """Place the object frame at ``pos`` (3,) m with rotation ``mat`` (3, 3), at rest."""
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(mat).reshape(-1))
        a = self.object_qpos_adr
        self.data.qpos[a : a + 3] = pos
        self.data.qpos[a + 3 : a + 7] = quat
        self.data.qvel[self.object_dof_adr : self.object_dof_adr + 6] = 0.0

    def diverged(self, max_qvel: float = 1e3) -> bool:
        """Whether the simulation blew up since the last reset.

        True on a MuJoCo divergence warning (bad qacc/qvel/qpos: MuJoCo then auto-resets
        the data), non-finite state, or a joint speed over ``max_qvel`` (rad/s or m/s).
        """
        d = self.data
        views = self._state_views
        if views is None or views[0] is not d:  # views of this MjData's own buffers
            views = self._state_views = (d, d.warning.number, d.qpos, d.qvel)
        _, warn_numbers, qpos, qvel_now = views
        warnings = warn_numbers.tolist()  # Python ints: cheaper than a numpy reduction
        if warnings[_BADQACC] or warnings[_BADQVEL] or warnings[_BADQPOS]:
            return True
        # on Python floats (fewer numpy calls): a NaN/inf makes the sum non-finite (so a NaN
        # qvel, which max/min of a list could skip, is caught), then the speed bound
        qvel = qvel_now.tolist()
        return not (
            math.isfinite(sum(qpos.tolist()))
            and math.isfinite(sum(qvel))
            and max(qvel) < max_qvel
            and -min(qvel) < max_qvel
        )

    def pose_in(
        self, frame_pos: FloatArray, frame_mat: FloatArray, pos: FloatArray, mat: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Pose ``(pos, mat)`` (world) expressed in the frame ``(frame_pos, frame_mat)``."""
        return frame_mat.T @ (pos - frame_pos), frame_mat.T @ mat
