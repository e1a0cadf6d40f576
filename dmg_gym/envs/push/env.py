"""YumiPush-v0: push an object held by one YuMi gripper with the other to a desired in-hand pose."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from dmg_gym.envs.common.base import check_timestep
from dmg_gym.envs.common.cameras import DEFAULT_CAMERA_SIZE, check_camera_kwargs
from dmg_gym.envs.common.candidates import grasp_candidates
from dmg_gym.envs.common.contacts import ContactSensor
from dmg_gym.envs.common.object_cache import env_object
from dmg_gym.envs.common.poses import (
    arm_ik,
    holding_tcp_pose,
    other_side,
    pusher_tcp_pose,
    solve_tcp,
)
from dmg_gym.envs.common.randomization import DomainRandomization, ModelRandomizer
from dmg_gym.envs.push.observation import OBS_DIM, PushObservation
from dmg_gym.envs.push.rewards import GOAL_DIM, GoalMetric
from dmg_gym.envs.push.task import ROTATION, TASKS, PushTask, PushTaskParams, sample_task
from dmg_gym.robot.ects import ects_split
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.twist_control import ArmTwistController
from dmg_gym.sim.held_scene import hold_tcp_pose
from dmg_gym.sim.object_body import ObjectPhysics
from planners.dmg.params import DmgParams
from planners.errors import InvalidParameterError, TaskSamplingError, UnholdableObjectError
from planners.mesh.io import ObjectSpec

FloatArray = npt.NDArray[np.float64]

__all__ = ["LAYOUTS", "LAYOUT_TIMESTEP_S", "OBS_DIM", "STEP_S", "YumiPushEnv", "push_physics"]

#: Task samples tried per reset: enough that a long training run never exhausts them
#: (see docs/tuning.md#max-tries).
_MAX_TRIES = 512
#: Holding layouts: ``"flat"`` (closing axis down, grasp plane horizontal) and ``"side"``
#: (YumiInHand-v0's: :func:`dmg_gym.sim.held_scene.hold_tcp_pose`, grasp plane vertical).
LAYOUTS = ("flat", "side")
#: Side layout: lowest world z of a push normal (the pusher works from above / its side).
_SIDE_MIN_NORMAL_Z = -0.2
_DOWN = np.array([0.0, 0.0, -1.0])


#: Env step duration, s (YumiInHand-v0's 2 ms x 20).
STEP_S = 0.04
#: Grip settling at reset, s (``settle_steps`` defaults to this over the timestep).
SETTLE_S = 0.2
#: Default physics timestep per layout, s.
LAYOUT_TIMESTEP_S = {"flat": 0.004, "side": 0.002}


def push_physics(
    layout: str, timestep_s: float | None = None, frame_skip: int | None = None
) -> tuple[float, int]:
    """Physics timestep (s) and steps per env step of a YumiPush-v0 env.

    ``None`` picks the layout's default timestep (:data:`LAYOUT_TIMESTEP_S`) and the
    ``frame_skip`` that makes the env step :data:`STEP_S` long.
    """
    ts = LAYOUT_TIMESTEP_S[layout] if timestep_s is None else check_timestep(timestep_s)
    fs = max(1, round(STEP_S / ts)) if frame_skip is None else int(frame_skip)
    if fs < 1:
        raise InvalidParameterError(f"frame_skip must be >= 1, got {frame_skip!r}")
    return ts, fs


class YumiPushEnv(PushObservation):
    """Goal-conditioned in-hand pushing with the dual-arm YuMi (MuJoCo, Gymnasium v5 style).

    The holding gripper (``holding_side``) grips the object at a grasp drawn from its DMG;
    the other gripper, closed, starts ``start_gap_m`` from the push point of the sampled goal
    (paper Fig. 10). The goal is an in-hand displacement of the principal fingertip contact:
    a translation in the grasp plane (``task="translation"``) or a rotation about the grasp
    axis (``"rotation"``), or either (``"mixed"``).

    Action ``Box(-1, 1, (7,), float32)``: ``a[0:3] * max_linear_speed`` (m/s) and
    ``a[3:6] * max_angular_speed`` (rad/s) are the relative twist ``x_r`` of the pushing TCP
    with respect to the holding one, in the holding TCP frame ``H``; ECTS with ``alpha``
    splits it between the arms (1: only the pusher moves); ``a[6]`` maps linearly to the
    holding grip force in ``grip_force_range`` (N). NaN/inf raises ``ValueError``; the rest
    is clipped.

    Physics (:func:`push_physics`): one env step is 40 ms. The flat layout steps 4 ms x 10,
    where the scripted push succeeds as often as at 2 ms for half the ``mj_step`` calls; the
    side layout, which mirrors YumiInHand-v0 for policies that transfer to it, keeps that
    env's 2 ms x 20, where its scripted push succeeds more often than at 4 ms (see
    docs/tuning.md#layout-timestep).
    ``bench/bench_envs.py`` measures both. ``timestep_s`` / ``frame_skip`` override.

    Observation ``Dict``: ``observation`` (30,) float64 in ``H``: object position (0:3, m)
    and rotation matrix columns x, y (3:9) as seen by the (optionally noisy) camera, pusher
    TCP position (9:12, m) and rotation columns x, y (12:18), holding opening (18, m), grip
    force limit / 20 N (19), normal forces on the object of the principal and secondary
    holding fingertips and of the pusher (20:23, N), previous action (23:30).
    ``achieved_goal`` / ``desired_goal`` (4,) float64, see :mod:`dmg_gym.envs.push.rewards`.

    ``object``: a built-in name, a mesh file path or a :class:`trimesh.Trimesh`, in
    ``object_units`` (m, cm or mm), loaded as in YumiInHand-v0
    (:func:`~dmg_gym.envs.common.object_cache.env_object`).

    ## Observation Space

    ``obs_mode="state"`` (default): the ``Dict`` above. ``"rgb"`` adds ``scene_rgb`` and
    ``wrist_rgb``, ``Box(0, 255, (camera_height, camera_width, 3), uint8)``, from the
    fixed scene camera ``grasp`` and the holding gripper's ``{holding_side}/wrist_cam``;
    ``"rgbd"`` also ``scene_depth`` and ``wrist_depth``, ``Box(0, inf, (camera_height,
    camera_width), float32)``: depth along each camera's optical axis, m (the sky reads the
    45 m far plane). The state keys are unchanged in every mode (HER relabels them). The
    images are rendered after each step (and at reset) by an offscreen
    :class:`mujoco.Renderer` (:mod:`dmg_gym.envs.common.cameras`), without shadows; on
    divergence the last stable step's images are returned with its state.

    ## Arguments

    The camera arguments (the others: ``docs/envs.md``):

    | argument | default | meaning |
    |---|---|---|
    | ``obs_mode`` | ``"state"`` | ``"state"``, ``"rgb"`` or ``"rgbd"`` |
    | ``camera_width`` | ``128`` | image width, pixels, 1 .. 1280 |
    | ``camera_height`` | ``128`` | image height, pixels, 1 .. 960 |

    A bad value raises :class:`~planners.errors.InvalidParameterError` (a ``ValueError``)
    naming the argument and its range.

    ## Version History

    - v0: the environment as documented here; ``obs_mode`` ``"rgb"`` / ``"rgbd"`` added
      within v0 (the default ``"state"`` observation is unchanged).
    """

    def __init__(
        self,
        object: ObjectSpec = "box",
        task: str = "translation",
        holding_side: Side = "right",
        alpha: float = 1.0,
        reward_type: str = "dense",
        frame_skip: int | None = None,
        max_linear_speed: float = 0.05,
        max_angular_speed: float = 0.5,
        grip_force_range: tuple[float, float] = (2.0, 20.0),
        task_params: PushTaskParams | None = None,
        success_pos_tol_m: float = 0.003,
        success_rot_tol_deg: float = 3.0,
        start_gap_m: float = 0.002,
        settle_steps: int | None = None,
        friction_scale_range: tuple[float, float] | None = None,
        mass_range_kg: tuple[float, float] | None = None,
        camera_pos_noise_m: float = 0.0,
        camera_rot_noise_rad: float = 0.0,
        object_mass_kg: float = 0.1,
        dmg_params: DmgParams | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_name: str = "grasp",
        layout: str = "flat",
        timestep_s: float | None = None,
        object_units: str = "m",
        obs_mode: str = "state",
        camera_width: int = DEFAULT_CAMERA_SIZE,
        camera_height: int = DEFAULT_CAMERA_SIZE,
    ) -> None:
        check_camera_kwargs(obs_mode, camera_width, camera_height)
        if layout not in LAYOUTS:
            raise InvalidParameterError(f"layout must be one of {LAYOUTS}, got {layout!r}")
        self.layout = layout
        if task not in TASKS:
            raise InvalidParameterError(f"task must be one of {TASKS}, got {task!r}")
        if reward_type not in ("dense", "sparse"):
            raise InvalidParameterError(
                f"reward_type must be 'dense' or 'sparse', got {reward_type!r}"
            )
        if holding_side not in ("left", "right"):
            raise InvalidParameterError(
                f"holding_side must be 'left' or 'right', got {holding_side!r}"
            )
        lo, hi = (float(f) for f in grip_force_range)
        if not 0.0 < lo < hi <= 20.0:
            raise InvalidParameterError("grip_force_range must be 0 < low < high <= 20 N")
        if not (max_linear_speed > 0 and max_angular_speed > 0):
            raise InvalidParameterError("max_linear_speed and max_angular_speed must be positive")
        self.task = task
        self.alpha = float(alpha)
        ects_split(np.zeros(6), np.zeros(6), self.alpha)  # validates alpha
        self.holding_side: Side = holding_side
        self.pushing_side: Side = other_side(holding_side)
        self.task_params = task_params or PushTaskParams()
        self.metric = GoalMetric(
            success_pos_tol_m,
            float(np.radians(success_rot_tol_deg)),
            sparse=reward_type == "sparse",
        )
        self.randomization = DomainRandomization(
            friction_scale_range, mass_range_kg, camera_pos_noise_m, camera_rot_noise_rad
        )
        self.speed_scale = np.array([max_linear_speed] * 3 + [max_angular_speed] * 3)
        self.force_lo, self.force_span = lo, hi - lo
        self.start_gap_m = float(start_gap_m)
        timestep_s, frame_skip = push_physics(layout, timestep_s, frame_skip)
        #: Physics steps of the grip settling at reset (:data:`SETTLE_S` by default).
        self.settle_steps = (
            round(SETTLE_S / timestep_s) if settle_steps is None else int(settle_steps)
        )
        obj = env_object(object, dmg_params, object_units)
        self.candidates = grasp_candidates(obj, rear_clearance_m=self.task_params.rear_clearance_m)
        if len(self.candidates.openings_m) == 0:
            raise UnholdableObjectError(
                f"the YuMi gripper cannot hold {obj.name!r} for pushing: it has no DMG grasp "
                "that is antipodal, 10-45 mm wide and clear of the gripper base; use a "
                "smaller object"
            )
        self.action_space = spaces.Box(-1.0, 1.0, (7,), dtype=np.float32)
        box = spaces.Box(-np.inf, np.inf, (OBS_DIM,), dtype=np.float64)
        goal = spaces.Box(-np.inf, np.inf, (GOAL_DIM,), dtype=np.float64)
        obs_space = spaces.Dict({"observation": box, "achieved_goal": goal, "desired_goal": goal})
        super().__init__(
            obj,
            ObjectPhysics(mass=object_mass_kg),
            frame_skip,
            obs_space,
            render_mode,
            width,
            height,
            camera_name,
            timestep_s,
            obs_mode=obs_mode,
            camera_width=camera_width,
            camera_height=camera_height,
            camera_side=holding_side,
        )
        self._setup()

    # ------------------------------------------------------------------ setup
    def _setup(self) -> None:
        m, d = self.model, self.data
        h, p = self.holding_side, self.pushing_side
        self.hold_ctl = ArmTwistController(m, h)
        self.push_ctl = ArmTwistController(m, p)
        self.push_ik = arm_ik(m, p)
        self.sensor = ContactSensor(m, self.object_geoms, h)
        tips = np.array([*self.fingertip_geoms["left"], *self.fingertip_geoms["right"]])
        self.randomizer = ModelRandomizer(
            m,
            self.object_body,
            np.concatenate([self.object_geoms, tips]),
            np.array([self.gripper_act[h], self.gripper_act[p]]),
        )
        mujoco.mj_resetData(m, d)
        self.set_home()
        #: Holding joint angles and TCP pose per wrist flip (only ``False`` in the flat layout).
        self.holds: dict[bool, tuple[FloatArray, FloatArray, FloatArray]] = {}
        ik = arm_ik(m, h)
        for flipped in (False, True) if self.layout == "side" else (False,):
            pos, mat = hold_tcp_pose(h, flipped) if self.layout == "side" else holding_tcp_pose(h)
            q, ok = solve_tcp(ik, d, pos, mat)
            if not ok:
                raise InvalidParameterError(
                    "the holding TCP pose is out of reach of the holding arm"
                )
            d.qpos[self.arm_qpos_adr[h]] = q
            mujoco.mj_kinematics(m, d)
            self.holds[flipped] = (
                q,
                np.array(d.site_xpos[self.tcp_site[h]]),
                np.array(d.site_xmat[self.tcp_site[h]]).reshape(3, 3),
            )
        self.q_hold, self.hold_pos0, self.hold_mat0 = self.holds[False]
        #: Wrist flip of the current episode (side layout).
        self.flipped = False
        self.task_sample: PushTask | None = None
        self._desired = np.zeros(GOAL_DIM)
        self._last_action = np.zeros(7)
        #: Observation and achieved goal (Python floats) of the last stable step.
        self._last_obs: tuple[list[float], list[float]] | None = None
        #: The images of the last stable step (``obs_mode`` rgb/rgbd; the env's own arrays).
        self._last_images: dict[str, npt.NDArray[Any]] = {}
        self._c0_in_object = np.zeros(3)
        self._c0_list = [0.0, 0.0, 0.0]
        self._r_ho0 = np.eye(3)
        self._r_ho0_list = self._r_ho0.reshape(-1).tolist()
        self._achieved_prev = [0.0] * GOAL_DIM
        self._dr_sample: dict[str, float] = {}
        self._unstable = False
        self._no_grip_steps = 0
        self.cache_ids()
        self._hold_act_pair = self.model.actuator_forcerange[self._hold_grip_act]
        self._dt = self.dt
        self._zero6 = np.zeros(6)
        self._speed_list: list[float] = self.speed_scale.tolist()

    # ------------------------------------------------------------------ reset
    def reset_model(self) -> dict[str, FloatArray]:  # type: ignore[override]
        """Sample a grasp and goal from ``np_random``, place arms and object, let the grip settle.

        Everything that carries state is rewritten: model parameters (grip force, sampled
        friction and mass), qpos/qvel/ctrl (``mj_resetData`` ran before: act, mocap,
        warm-start and warnings are cleared), the twist controllers' joint targets, the goal
        reference and the previous action.
        """
        m, d, rng = self.model, self.data, self.np_random
        self._dr_sample = self.randomizer.reset(self.randomization, rng)
        for _ in range(_MAX_TRIES):
            task = sample_task(rng, self.env_object, self.candidates, self.task, self.task_params)
            if task is None:
                continue
            if self._place(task):
                break
        else:
            raise TaskSamplingError(
                f"could not sample a feasible {self.task!r} push task for this object in "
                f"{_MAX_TRIES} tries; widen the task ranges (task_params) or use another object"
            )
        self.task_sample = task
        self._desired = task.desired_goal.copy()
        mujoco.mj_step(m, d, nstep=self.settle_steps)
        mujoco.mj_forward(m, d)
        self.hold_ctl.reset(d)
        self.push_ctl.reset(d)
        self._set_grip(self._default_grip())
        self.set_goal_reference()
        self._dt = self.dt
        self._last_action[:] = 0.0
        self._unstable = False
        self._no_grip_steps = 0
        obs = self._get_obs()
        self._achieved_prev = obs["achieved_goal"].tolist()
        self._last_obs = self._obs_lists
        return self._keep_images(self.with_images(obs))

    def _default_grip(self) -> float:
        return self.force_lo + 0.5 * self.force_span

    def _place(self, task: PushTask) -> bool:
        """Put the arms, fingers and object in the start state of ``task``; False if unreachable."""
        m, d = self.model, self.data
        h, p = self.holding_side, self.pushing_side
        self.flipped = self._flip_of(task) if self.layout == "side" else False
        q_hold, hold_pos, hold_mat = self.holds[self.flipped]
        self.set_home()
        d.qpos[self.arm_qpos_adr[h]] = q_hold
        t_og = self.candidates.poses_in_object[task.grasp]
        r_wo = hold_mat @ t_og[:3, :3].T
        p_wo = hold_pos - r_wo @ t_og[:3, 3]
        self.set_object_pose(p_wo, r_wo)
        half = 0.5 * float(self.candidates.openings_m[task.grasp])
        d.qpos[self.finger_qpos_adr[h]] = half
        point = p_wo + r_wo @ task.push_point_in_object
        normal = r_wo @ task.push_normal_in_object
        if self.layout == "side" and float(normal[2]) < _SIDE_MIN_NORMAL_Z:
            return False  # the pusher would come from below
        pos, mat = pusher_tcp_pose(point, normal, hold_mat[:, 0], self.start_gap_m)
        q, ok = solve_tcp(self.push_ik, d, pos, mat)
        if not ok:
            return False
        d.qpos[self.arm_qpos_adr[p]] = q
        d.qpos[self.finger_qpos_adr[p]] = 0.0
        d.ctrl[self.push_ctl.act_ids] = q
        d.ctrl[self.hold_ctl.act_ids] = q_hold
        d.ctrl[self.gripper_act[h]] = 0.0
        d.ctrl[self.gripper_act[p]] = 0.0
        self._set_grip(self._default_grip())
        mujoco.mj_forward(m, d)
        return True

    def _flip_of(self, task: PushTask) -> bool:
        """Side layout: the wrist flip the in-hand executor would choose from unflipped.

        A translation ``t`` (the object moves by ``-t``) must not lift the object; a
        rotation by ``gamma`` (the object turns by ``-gamma``) is pushed on the top face.
        """
        t, gamma = task.desired_goal[:3], float(task.desired_goal[3])
        for flipped in (False, True):
            mat = self.holds[flipped][2]
            if task.kind == ROTATION:
                torque = float(np.cross(mat[:, 2], _DOWN) @ mat[:, 0])
                if torque * -gamma > 0.0:
                    return flipped
            elif float(-t @ (mat.T @ _DOWN)) >= -1e-9:
                return flipped
        return False

    def _set_grip(self, force: float) -> None:
        row = self._hold_act_pair  # view of actuator_forcerange[hold gripper]
        row[0] = -force
        row[1] = force

    # ------------------------------------------------------------------ step
    def step(  # type: ignore[override]
        self, action: npt.ArrayLike
    ) -> tuple[dict[str, FloatArray], float, bool, bool, dict[str, Any]]:
        """Validate and clip the action, map it through ECTS and IK, step ``frame_skip`` times.

        Raises:
            ValueError: The action has the wrong shape or contains NaN/inf (the simulation is
                not touched).
        """
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (7,):
            raise ValueError(f"YumiPush-v0 actions have shape (7,), got {np.shape(action)}")
        vals = a.tolist()
        # the sum is non-finite iff an entry is NaN/inf (or on overflow, then checked)
        if not math.isfinite(sum(vals)) and not np.isfinite(a).all():
            raise ValueError(
                f"action contains NaN or infinite values: {vals}; pass finite numbers in [-1, 1]"
            )
        # clip and rotate on Python floats (never writes the caller's array)
        vals = [min(max(v, -1.0), 1.0) for v in vals]
        self._last_action[:] = vals
        d = self.data
        r = self._state().hold_mat.tolist()  # holding TCP rotation, row-major
        s = self._speed_list
        v0, v1, v2 = vals[0] * s[0], vals[1] * s[1], vals[2] * s[2]
        w0, w1, w2 = vals[3] * s[3], vals[4] * s[4], vals[5] * s[5]
        x_rel = np.array(
            [
                r[0] * v0 + r[1] * v1 + r[2] * v2,
                r[3] * v0 + r[4] * v1 + r[5] * v2,
                r[6] * v0 + r[7] * v1 + r[8] * v2,
                r[0] * w0 + r[1] * w1 + r[2] * w2,
                r[3] * w0 + r[4] * w1 + r[5] * w2,
                r[6] * w0 + r[7] * w1 + r[8] * w2,
            ]
        )
        dt = self._dt
        if self.alpha == 1.0:
            self.hold_ctl.hold(d)
            self.push_ctl.apply(d, x_rel, dt)
        else:
            x1, x2 = ects_split(self._zero6, x_rel, self.alpha)
            self.hold_ctl.apply(d, x1, dt)
            self.push_ctl.apply(d, x2, dt)
        self._set_grip(self.force_lo + 0.5 * (vals[6] + 1.0) * self.force_span)
        mujoco.mj_step(self.model, d, nstep=self.frame_skip)
        return self._finish_step()

    def _finish_step(self) -> tuple[dict[str, FloatArray], float, bool, bool, dict[str, Any]]:
        unstable = self._unstable or self.diverged()
        if unstable:
            self._unstable = True
            assert self._last_obs is not None
            last, achieved = self._last_obs
            obs = {
                "observation": np.array(last),
                "achieved_goal": np.array(achieved),
                "desired_goal": self._desired.copy(),
                **{k: v.copy() for k, v in self._last_images.items()},
            }
            self._tip_rows_now = None  # recompute from the current (diverged) state
            info = self._info(obs, unstable=True, dropped=False)
            return obs, self._reward_of(info), False, True, info
        obs = self._get_obs()
        o = self._obs_lists[0]  # obs["observation"] as Python floats
        ox, oy, oz = o[0], o[1], o[2]
        held = o[20] > 0.0 or o[21] > 0.0
        self._no_grip_steps = 0 if held else self._no_grip_steps + 1
        far = math.sqrt(ox * ox + oy * oy + oz * oz) > 0.15
        dropped = self._no_grip_steps >= 3 or far
        info = self._info(obs, unstable=False, dropped=dropped)
        reward = self._reward_of(info)
        self._last_obs = self._obs_lists
        obs = self._keep_images(self.with_images(obs))
        if self.render_mode == "human":
            self.render()
        return obs, reward, dropped, False, info

    def _keep_images(self, obs: dict[str, Any]) -> dict[str, Any]:
        """Keep copies of ``obs``'s images as the last stable step's (returns ``obs``)."""
        if self.cameras.enabled:
            self._last_images = {k: np.array(obs[k]) for k in self.cameras.keys}
        return obs
