"""YumiInHand-v0: one DMG primitive per step (translation, rotation, regrasp) toward a grasp."""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import Any, cast

import mujoco
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from dmg_gym.envs.common.base import YumiSceneEnv
from dmg_gym.envs.common.cameras import DEFAULT_CAMERA_SIZE, check_camera_kwargs
from dmg_gym.envs.common.candidates import (
    grasp_candidates,
    wall_grasp_candidates,
    with_handover_grasps,
)
from dmg_gym.envs.common.contacts import HOLD_TIP_PRINCIPAL, HOLD_TIP_SECONDARY, ContactSensor
from dmg_gym.envs.common.object_cache import env_object
from dmg_gym.envs.common.poses import arm_ik, other_side, solve_tcp
from dmg_gym.envs.common.randomization import DomainRandomization, ModelRandomizer
from dmg_gym.envs.inhand.goals import FAMILIES, GRASP_GOAL_DIM, candidate_vector, sample_start_goal
from dmg_gym.envs.inhand.inputs import check_kwargs, parse_action
from dmg_gym.envs.inhand.observation import OBS_DIM, InHandObserver, sparse_reward
from dmg_gym.envs.inhand.primitives import REAR_CLEARANCE_M, PrimitiveExecutor
from dmg_gym.envs.inhand.queries import FeasibilityQueries
from dmg_gym.envs.inhand.result import NO_MOTION, GraspMotion, PrimitiveResult
from dmg_gym.envs.inhand.second_motion import REGRASP_DIM
from dmg_gym.envs.inhand.support import (
    SupportExecutor,
    SupportQueries,
    add_support,
    check_pusher,
    park_other_arm,
)
from dmg_gym.policies.learned_push import LearnedPushPrimitive
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motions import DualArmController
from dmg_gym.sim.held_scene import hold_tcp_pose
from dmg_gym.sim.object_body import ObjectPhysics
from planners.dmg.params import DmgParams
from planners.errors import InvalidParameterError, UnholdableObjectError
from planners.mesh.io import ObjectSpec
from planners.planning.grasp import rotation_from_columns
from planners.planning.gripper_model import MIN_GRASP_OPENING_M

FloatArray = npt.NDArray[np.float64]
TRANSLATE, ROTATE, REGRASP = 0, 1, 2
#: ``info["failure"]`` values: the primitive was refused before any motion (unreachable
#: direction, no push point, no handover poses), it ran but failed (``execution``), the
#: object was dropped, or the simulation diverged; ``unavailable``: a regrasp with
#: ``pusher="support"`` (no second gripper).
FAILURES = (
    "unreachable",
    "no_push_point",
    "no_handover",
    "execution",
    "drop",
    "sim_unstable",
    "unavailable",
)
#: Narrowest grasp opening of objects without a candidate of 10 mm or more (e.g. a cup
#: held only across its 4 mm wall), m.
MIN_THIN_OPENING_M = MIN_GRASP_OPENING_M
#: Narrowest grasp opening of the candidates otherwise, m.
DEFAULT_MIN_OPENING_M = 0.01
#: Start grasps sampled at most per reset until the gripper keeps the object.
RESET_TRIES = 10


class YumiInHandEnv(YumiSceneEnv):
    """Primitive-level grasp reconfiguration of an object held by the first gripper.

    Action ``Dict``: ``type`` ``Discrete(3)`` (0 translation, 1 rotation, 2 regrasp);
    ``translation_m`` ``Box(-1, 1, (3,))``: the plan's translation ``t`` of the principal
    contact on the object, expressed in the holding TCP frame, m (its grasp-plane part
    ``y, z`` is executed, at most 0.05 m long; ``R_object_TCP t`` is the change of
    ``achieved_goal[:3]``); ``rotation_rad`` ``Box(-1, 1, (1,))``: the plan's rotation
    ``gamma = phi_next - phi`` of the finger angle ``phi`` in the principal node's DMG
    component frame (paper V-D), rad, i.e. the change of the angle in ``achieved_goal``
    (the finger turns by ``-gamma`` about the TCP closing axis, which points into the
    object, opposite to the contact's outward normal; larger turns take several
    primitives); ``regrasp`` ``Box(-1, 1, (16,))``: second
    gripper grasp (principal contact (3) m, finger direction (3)) then the first gripper's
    regrasp (contact (3), direction (3)), object frame, then the optional in-hand motion
    in the second gripper (``S2``, paper VI-D) between the first gripper's release and its
    regrasp: a slide (3, m, the second TCP frame; its ``y, z`` part) and a turn (1, rad,
    the ``rotation_rad`` convention), zeros for none (a 12-value regrasp is accepted as
    one without ``S2``). Only the field of ``type`` is used, but every field is checked
    (:func:`~dmg_gym.envs.inhand.inputs.parse_action`): exactly these four keys, ``type``
    an integer 0-2 (a numpy integer or one-element integer array too, no float), each
    ``Box`` field a real array of exactly its shape with finite values; anything else
    raises a ``ValueError`` naming the field and the expected shape. The constructor
    arguments are checked likewise (``frame_skip >= 1``, ``settle_steps >= 0``,
    ``width, height >= 1``, ``holding_side`` left or right, booleans for the switches,
    ``obs_mode`` and the camera sizes as in "Arguments" below)
    and raise :class:`~planners.errors.InvalidParameterError`.

    Observation ``Dict``: ``observation`` (17,) float64: object position (3, m) and rotation
    columns x, y (6) in the holding TCP frame, holding side one-hot (left, right) (2),
    openings of the left and right grippers (2, m), normal forces of the holding principal,
    holding secondary, other principal and other secondary fingertips on the object (4, N);
    ``achieved_goal`` / ``desired_goal`` (8,): principal contact (3, m), secondary contact
    (3, m), finger angle ``(sin, cos)`` in the DMG component frame of the contact.
    Success: principal contact within 5 mm and angle within 10 deg, object held.

    Layout and execution: the first gripper holds the object in the side layout
    of :mod:`dmg_gym.sim.held_scene` (approach axis horizontal toward the other arm, grasp
    plane vertical, base behind the contacts); the primitives run the measured robot-side
    procedures (:func:`~dmg_gym.robot.primitive_execution.execute_translation` /
    ``execute_rotation`` with the other gripper pushing tip first from above or from its
    own side, :mod:`dmg_gym.robot.handover` for regrasps). A translation or rotation that no
    push makes (a pull toward the palm, ``t_z < 0``, an oblique or curved face, no arc push
    point) is made as a drag (:mod:`dmg_gym.envs.inhand.drag`: the other gripper holds
    the object beside the holder's fingers and moves it through the loosened grip; the
    holder never opens; ``drags=False`` turns drags off); ``info["primitive_method"]`` says
    which (``push``, ``arc``, ``drag``, ``regrasp``; empty for a failed one, whose method is
    in ``info["primitive_method_tried"]``). Restrictions of a push: it needs
    ``t_z >= 0`` (no push from the holder's side) and a push point at most 40 mm from the
    grasp centre on a face within 30 deg of the push (else it is made as two pushes, along
    the pushed face's normal and across it), reachable by the pusher's IK clear of the
    holding gripper; an arc push needs a flat patch at its push point; both signs of
    ``t_y`` and of the rotation are reachable because the holder flips its wrist half a
    turn about its approach axis when needed (the TCP frame then has its y axis up; the
    observation stays in the current TCP frame). A regrasp's second grasp must be
    approachable from above or the second arm's side, 30 mm or more from the holder's TCP,
    both at the current object pose and at the pose that puts the first gripper's new
    grasp at the layout's holding pose (the second gripper carries the object there, the
    first grasps it, the second lets go), and both open grippers must be able to come in
    without touching the object. A handover whose second grasp fails leaves the object in
    the first gripper (``failure = "execution"``). The other arm starts and parks outside
    the sphere the held object sweeps when the wrist turns. :meth:`translation_feasible`,
    :meth:`rotation_feasible` and :meth:`regrasp_feasible` tell without simulating (inside ``with
    env.grasp_assumed(grasp):`` they answer for another grasp of the holding gripper, e.g.
    the one a slide is predicted to leave; the state is restored exactly after); an
    infeasible primitive returns ``info["primitive_ok"] = False`` and leaves the grasp.
    Objects without two grasp candidates of 10 mm or more (a thin-walled cup) use
    candidates down to 3 mm. Starts and goals touch the object with the fingertips only
    (``candidates.fingertips_only``: the finger boxes behind the tips clear of it). A
    start grasp the gripper does not keep through the settling at reset is sampled again
    (:data:`RESET_TRIES`).

    ``wall_grasps``: also hold walls across their thickness with one finger in a cavity
    (a cup's rim, one of two posts) where the open gripper can come in
    (:func:`~dmg_gym.envs.common.candidates.grasp_candidates` ``wall_pairs``), down to
    :data:`MIN_THIN_OPENING_M`. Off by default: on the mug the rim grasps all approach
    along the cup's axis, so no handover between two of them passes the taker's checks and
    their push points lie 90 mm away or on the curved wall (see
    docs/tuning.md#wall-grasps).

    ``handover_wall_grasps`` (on by default; no effect with ``wall_grasps``): the second
    gripper of a regrasp may also take such a wall grasp, while starts, goals and the
    first gripper's grasps stay on the others
    (:func:`~dmg_gym.envs.common.candidates.with_handover_grasps`, ``candidates.n_task``; the
    same seeds draw the same tasks). On the mug it takes the rim while the first gripper
    lets go of the handle and comes in again: the 70 mm handle alone rarely leaves room
    for two grippers 30 mm apart. Nothing changes on objects without walls.

    ``drags`` (on by default): translations and rotations no push can make are made as
    drags (:mod:`dmg_gym.envs.inhand.drag`) by the other gripper, at the task grasps it
    can take beside the holder's fingers; ``False`` keeps to pushes.

    ``info``: ``is_success``, ``contact_error_m``, ``angle_error_rad``, ``primitive_ok``,
    ``held``, ``sim_unstable``, ``sim_time_s``, ``failure`` (``""`` when the primitive ran
    and the object is held, else one of :data:`FAILURES`), ``reward_success`` (the reward),
    ``contact_slip_m`` (distance of the principal contact from where the step should have
    left it: moved by the executed slide, kept by a turn or a refused step, at the planned
    first grasp after a regrasp), the true grasp ``grasp_contact_in_object``,
    ``grasp_secondary_contact_in_object``, ``grasp_finger_direction_in_object`` (object
    frame; the env has no camera noise), ``s2_slide_m`` / ``s2_turn_rad``
    (how far the second gripper's grasp moved and turned on the object in this step's
    ``S2``, measured; 0 without), ``goal_node`` (the desired grasp's principal DMG node)
    and ``goal_component`` (its DMG component).

    ``object``: a built-in name (:data:`~planners.mesh.objects.BUILTIN_OBJECTS`), a mesh
    file path or a :class:`trimesh.Trimesh`, in ``object_units`` (m, cm or mm; built-ins
    ignore it); loaded by :func:`~dmg_gym.envs.common.object_cache.env_object`: an open scan
    is closed with a warning, several bodies are one rigid object, and an object the gripper
    cannot hold raises :class:`~planners.errors.UnholdableObjectError` (why, and what size
    or shape would work).

    ``pusher`` (``"arm"`` by default: the second gripper pushes, everything above):
    ``"support"`` executes the translations and rotations with the holding arm alone against
    a fixed support (paper VII-B, ECTS with alpha = 0; :mod:`dmg_gym.envs.inhand.support`):
    a vertical post on the table with a flat 16 mm square pad on top, whose top centre is
    ``support_pos`` (m, world; default ``(0.46, -0.06, 0.06)`` for the right arm, mirrored
    for the left). The second arm is parked beside the torso at reset and never moves; the
    holder carries the object so that the push point rests flush on the pad, makes the
    dual-arm push's relative motion itself with the grip loosened, and returns to the
    layout's holding pose. The feasibility queries answer for the support; regrasps are
    ``"unavailable"`` (``primitive_ok = False``), there are no drags or wrist flips, and only
    in-hand tasks exist (``task`` defaults to ``"in-hand"``; ``"regrasp"`` and ``"any"``
    raise :class:`~planners.errors.InvalidParameterError`, as do ``support_pos`` without
    the support and ``push_policy`` with it).

    Arguments (see docs/envs.md for the full table): ``object``, ``task`` (``None``:
    ``"any"``, ``"in-hand"`` with the support), ``holding_side``, ``frame_skip``,
    ``settle_steps``, ``dmg_params``, ``render_mode``, ``width``, ``height``,
    ``camera_name``, ``push_policy``, ``wall_grasps``, ``handover_wall_grasps``,
    ``object_units``, ``drags``, ``pusher`` (``"arm"`` | ``"support"``), ``support_pos``
    (``(x, y, z)`` m or ``None``).

    Version History: v0, with ``pusher`` / ``support_pos`` added without a bump (the
    default is the previous behaviour).

    ``push_policy``: path of a ``model.zip`` trained on ``YumiPush-v0`` by ``dmg-gym train``;
    its policy then executes the translation and rotation pushes instead of the scripted
    push (:class:`dmg_gym.policies.learned_push.LearnedPushPrimitive`; needs the ``rl`` extra).
    Regrasps stay scripted.

    ## Observation Space

    ``obs_mode="state"`` (default): the ``Dict`` above. ``"rgb"`` adds ``scene_rgb`` and
    ``wrist_rgb``, ``Box(0, 255, (camera_height, camera_width, 3), uint8)``, from the
    fixed scene camera ``grasp`` and the holding (first) gripper's
    ``{holding_side}/wrist_cam``; ``"rgbd"`` also ``scene_depth`` and ``wrist_depth``,
    ``Box(0, inf, (camera_height, camera_width), float32)``: depth along each camera's
    optical axis, m (the sky reads the 45 m far plane). The state keys are unchanged in
    every mode. The images show the state at the end of the primitive (and at reset),
    rendered by an offscreen :class:`mujoco.Renderer` (:mod:`dmg_gym.envs.common.cameras`),
    without shadows; once diverged they are zeros, like the state. :meth:`observation_now`
    and the feasibility queries stay state-only (no rendering).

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
        task: str | None = None,
        holding_side: Side = "right",
        frame_skip: int = 10,
        settle_steps: int = 100,
        dmg_params: DmgParams | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_name: str = "grasp",
        push_policy: str | None = None,
        wall_grasps: bool = False,
        handover_wall_grasps: bool = True,
        object_units: str = "m",
        drags: bool = True,
        pusher: str = "arm",
        support_pos: npt.ArrayLike | None = None,
        obs_mode: str = "state",
        camera_width: int = DEFAULT_CAMERA_SIZE,
        camera_height: int = DEFAULT_CAMERA_SIZE,
    ) -> None:
        check_camera_kwargs(obs_mode, camera_width, camera_height)
        if task is None:
            task = "in-hand" if pusher == "support" else "any"
        if task not in FAMILIES:
            raise InvalidParameterError(f"task must be one of {FAMILIES}, got {task!r}")
        if dmg_params is not None and not isinstance(dmg_params, DmgParams):
            raise InvalidParameterError(
                f"dmg_params must be None or a DmgParams, got {type(dmg_params).__name__}"
            )
        check_kwargs(
            holding_side=holding_side,
            frame_skip=frame_skip,
            settle_steps=settle_steps,
            width=width,
            height=height,
            camera_name=camera_name,
            render_mode=render_mode,
            render_modes=self.metadata["render_modes"],
            push_policy=push_policy,
            flags={
                "wall_grasps": wall_grasps,
                "handover_wall_grasps": handover_wall_grasps,
                "drags": drags,
            },
        )
        #: The fixed support's parameters with ``pusher="support"`` (``None``: the arm).
        self.support = check_pusher(pusher, support_pos, task, holding_side, drags)
        if self.support is not None and push_policy is not None:
            raise InvalidParameterError(
                'push_policy drives the second arm\'s pushes; with pusher="support" the '
                'holding arm pushes against the support: drop push_policy or use pusher="arm"'
            )
        self.pusher = str(pusher)
        self.task = task
        self.first: Side = holding_side
        self.settle_steps = settle_steps
        obj = env_object(object, dmg_params, object_units)
        self.candidates = grasp_candidates(
            obj,
            # walls are thin (a cup's rim is 4 mm): wall grasps go down to the thin opening
            min_opening_m=MIN_THIN_OPENING_M if wall_grasps else DEFAULT_MIN_OPENING_M,
            rear_clearance_m=REAR_CLEARANCE_M,
            wall_pairs=wall_grasps,
        )
        if int(self.candidates.fingertips_only.sum()) < 2:  # thin parts only (a cup's wall)
            self.candidates = grasp_candidates(
                obj,
                min_opening_m=MIN_THIN_OPENING_M,
                rear_clearance_m=REAR_CLEARANCE_M,
                wall_pairs=wall_grasps,
            )
        if int(self.candidates.fingertips_only.sum()) < 2:
            raise UnholdableObjectError(
                f"the YuMi gripper cannot hold {obj.name!r} for in-hand tasks: it has fewer "
                "than two DMG grasps the gripper holds with its fingertips only (its finger "
                "sides would touch the object); use a larger or less cluttered object, or a "
                "finer DMG (dmg_params)"
            )
        if handover_wall_grasps and not wall_grasps:
            walls = wall_grasp_candidates(
                obj, min_opening_m=MIN_THIN_OPENING_M, rear_clearance_m=REAR_CLEARANCE_M
            )
            self.candidates = with_handover_grasps(self.candidates, walls)
        box = spaces.Box(-np.inf, np.inf, (OBS_DIM,), dtype=np.float64)
        goal = spaces.Box(-np.inf, np.inf, (GRASP_GOAL_DIM,), dtype=np.float64)
        self._fields: dict[str, spaces.Space[Any]] = {}
        self.action_space = spaces.Dict(
            {
                "type": spaces.Discrete(3),
                "translation_m": spaces.Box(-1.0, 1.0, (3,), dtype=np.float64),
                "rotation_rad": spaces.Box(-1.0, 1.0, (1,), dtype=np.float64),
                "regrasp": spaces.Box(-1.0, 1.0, (REGRASP_DIM,), dtype=np.float64),
            }
        )
        self._fields = dict(self.action_space.spaces)
        obs_space = spaces.Dict({"observation": box, "achieved_goal": goal, "desired_goal": goal})
        super().__init__(
            obj,
            ObjectPhysics(),
            frame_skip,
            obs_space,
            render_mode,
            width,
            height,
            camera_name,
            obs_mode=obs_mode,
            camera_width=camera_width,
            camera_height=camera_height,
            camera_side=holding_side,
        )
        m, d = self.model, self.data
        self.sensors: dict[Side, ContactSensor] = {
            s: ContactSensor(m, self.object_geoms, s) for s in ("left", "right")
        }
        #: Observation, achieved goal and info (:mod:`dmg_gym.envs.inhand.observation`).
        self.observer = InHandObserver(self, self.sensors, holding_side)
        self.randomizer = ModelRandomizer(
            m, self.object_body, self.object_geoms, np.array(list(self.gripper_act.values()))
        )
        mujoco.mj_resetData(m, d)
        self.set_home()
        self.hold_pose = hold_tcp_pose(holding_side)
        q, ok = solve_tcp(arm_ik(m, holding_side), d, *self.hold_pose)
        if not ok:
            raise InvalidParameterError("the holding TCP pose is out of reach")
        self.q_hold = q
        self.hold_pos0, self.hold_mat0 = self.hold_pose
        self.ctl = DualArmController(m, d)
        self.push_policy = push_policy
        push = None if push_policy is None else LearnedPushPrimitive(push_policy)
        self.executor: PrimitiveExecutor
        if self.support is not None:
            self.executor = SupportExecutor(self.ctl, obj, holding_side, self.support)
        else:
            self.executor = PrimitiveExecutor(self.ctl, obj, holding_side, push, self)
        self.executor.obj_geoms = np.asarray(self.object_geoms, dtype=np.int64)
        if drags and self.support is None:
            tips = self.candidates.fingertips_only
            self.executor.pinch_candidates = (
                self.candidates.poses_in_object[tips],
                self.candidates.openings_m[tips],
            )
        #: The feasibility queries (:mod:`dmg_gym.envs.inhand.queries`).
        self.queries = FeasibilityQueries(self) if self.support is None else SupportQueries(self)
        self._desired = np.zeros(GRASP_GOAL_DIM)
        self.homes: dict[Side, tuple[FloatArray, FloatArray]] = {}

    def reset_model(self) -> dict[str, FloatArray]:  # type: ignore[override]
        """Sample start and goal grasps (task family) and hold the object at the start grasp.

        A start grasp the gripper does not keep through the settling (both fingertips
        pressing) is sampled again, up to :data:`RESET_TRIES` times, from ``np_random``.
        """
        rng = self.np_random
        self.randomizer.reset(DomainRandomization(), rng)
        self.executor.clear_cache()
        self.executor.missed_pinches.clear()
        for _ in range(RESET_TRIES):
            s, g = sample_start_goal(rng, self.env_object, self.candidates, self.task)
            if self._hold_at(s):
                break
        self._desired = candidate_vector(self.env_object, self.candidates, g)
        self.goal_index = g
        self.start_index = s
        self.homes = {side: self.ctl.tracker.tcp_pose(side) for side in ("left", "right")}
        self.executor.homes = self.homes
        return self.with_images(self._get_obs())

    def _hold_at(self, start: int) -> bool:
        """Arms home, the object in the first gripper at candidate ``start``, settled.

        Returns:
            Whether both fingertips of the holding gripper press the object afterwards.
        """
        m, d, h = self.model, self.data, self.first
        mujoco.mj_resetData(m, d)
        self.set_home()
        d.qpos[self.arm_qpos_adr[h]] = self.q_hold
        t_og = self.candidates.poses_in_object[start]
        r_wo = self.hold_mat0 @ t_og[:3, :3].T
        self.set_object_pose(self.hold_pos0 - r_wo @ t_og[:3, 3], r_wo)
        d.qpos[self.finger_qpos_adr[h]] = 0.5 * float(self.candidates.openings_m[start]) + 5e-4
        mujoco.mj_forward(m, d)
        self.ctl.tracker.sync()
        self.executor.home_qpos = np.array(d.qpos)
        if self.support is None:
            self._clear_other_arm()
        else:
            park_other_arm(self)
        self.executor.flipped = False
        self.ctl.grasp(h)
        mujoco.mj_step(m, d, nstep=self.settle_steps)
        self.ctl.tracker.sync()
        forces = self.sensors[h].forces(d)
        return bool(forces[HOLD_TIP_PRINCIPAL] > 0.0 and forces[HOLD_TIP_SECONDARY] > 0.0)

    def _extend_spec(self, spec: mujoco.MjSpec) -> None:
        """Add the fixed support with ``pusher="support"`` (:func:`.support.add_support`)."""
        if self.support is not None:
            add_support(spec, self.support)

    def _clear_other_arm(self) -> None:
        """Start the other arm outside the sphere the held object sweeps (large objects)."""
        side = other_side(self.first)
        pos, mat = self.ctl.tracker.tcp_pose(side)
        parked = self.executor.parked(pos)
        if parked is None:
            return
        q, ok = solve_tcp(arm_ik(self.model, side), self.data, parked, mat)
        if ok:
            self.data.qpos[self.arm_qpos_adr[side]] = q
            mujoco.mj_forward(self.model, self.data)
            self.ctl.tracker.sync()

    def _get_reset_info(self) -> dict[str, Any]:
        """Reset info: the goal's principal DMG node and component."""
        node = int(self.candidates.states[self.goal_index, 1])
        return {
            "goal_node": node,
            "goal_component": int(self.env_object.graph.node_component[node]),
        }

    def step(  # type: ignore[override]
        self, action: dict[str, Any]
    ) -> tuple[dict[str, FloatArray], float, bool, bool, dict[str, Any]]:
        """Execute one primitive (many physics steps) with the scripted controller.

        Raises:
            ValueError: The action is malformed (see
                :func:`~dmg_gym.envs.inhand.inputs.parse_action`).
        """
        kind, fields = parse_action(action)
        for k, v in fields.items():
            sp = cast(spaces.Box, self._fields[k])  # the Box fields
            np.clip(v, sp.low, sp.high, out=v)
        t = fields["translation_m"]
        t *= min(1.0, 0.05 / max(float(np.linalg.norm(t)), 1e-12))
        before = self._get_obs()
        result: PrimitiveResult
        if kind == TRANSLATE:
            result = self.executor.translate(fields["translation_m"])
        elif kind == ROTATE:
            result = self.executor.rotate(-float(fields["rotation_rad"][0]))
        elif self.support is not None:  # no second gripper to hand the object to
            result = self.executor.regrasp(np.eye(4), np.eye(4))
        else:
            args = self.queries.regrasp_args(fields["regrasp"])
            result = (
                PrimitiveResult(False, "no_handover")
                if args is None
                else self.executor.regrasp(*args)
            )
        ok = result.ok
        unstable = self.diverged()
        obs = self._get_obs()
        o = obs["observation"]
        held = o[13] > 0.0 and o[14] > 0.0
        dropped = not held and not unstable
        info = self._info(obs, ok, held, unstable, result.s2_motion)
        expected = before["achieved_goal"][:3].copy()  # a turn or a refused step: no motion
        if ok and kind == TRANSLATE:
            seen = before["observation"]
            r_to = rotation_from_columns(seen[3:6], seen[6:9])  # R_TCP_object
            expected += r_to.T @ np.array([0.0, t[1], t[2]])
        elif ok and kind == REGRASP:
            expected = fields["regrasp"][6:9].copy()
        info["primitive_method"] = result.method if ok else ""
        info["primitive_method_tried"] = result.method
        info["contact_slip_m"] = float(np.linalg.norm(obs["achieved_goal"][:3] - expected))
        if unstable or dropped or not ok:
            info["failure"] = (
                ("sim_unstable" if unstable else "drop" if dropped else "")
                or result.failure
                or "execution"
            )
        obs = self.with_images(obs, blank=unstable)
        return obs, float(info["reward_success"]), dropped, unstable, info

    # --- observation ---------------------------------------------------------------------
    def _get_obs(self) -> dict[str, FloatArray]:
        return self.observer.observe(self._desired)

    def _info(
        self,
        obs: dict[str, FloatArray],
        ok: bool,
        held: bool,
        unstable: bool,
        s2_motion: GraspMotion = NO_MOTION,
    ) -> dict[str, Any]:
        return {**self.observer.info(obs, ok, held, unstable, s2_motion), **self._get_reset_info()}

    def compute_reward(
        self, achieved_goal: npt.ArrayLike, desired_goal: npt.ArrayLike, info: Any
    ) -> FloatArray:
        """Sparse reward of goal batches: 0 within 5 mm and 10 deg, else -1 (``(B,)``)."""
        return sparse_reward(achieved_goal, desired_goal)

    def observation_now(self) -> dict[str, FloatArray]:
        """The state keys of the observation of the current state (copies, no images).

        Inside ``grasp_assumed``: the observation the assumed grasp would give (contact
        forces aside).
        """
        return {k: np.array(v) for k, v in self._get_obs().items()}

    def observation_vector(self) -> FloatArray:
        """(17,) the ``observation`` entry of the current state (a copy)."""
        return self.observation_now()["observation"]

    # --- feasibility queries (no simulation; :class:`FeasibilityQueries`) ----------------
    def grasp_assumed(
        self, grasp: npt.ArrayLike, flipped: bool | None = None
    ) -> AbstractContextManager[bool]:
        """Ask the queries as if the holder held the object at the (6,) ``grasp``.

        See :meth:`FeasibilityQueries.grasp_assumed`: ``with env.grasp_assumed(g) as
        mapped:`` places the object (kinematics only) so that the holding TCP grasps it at
        ``g`` (principal contact m, finger direction, object frame), optionally with the
        holder's wrist in flip state ``flipped``; every ``MjData`` field is restored on exit.
        """
        return self.queries.grasp_assumed(grasp, flipped)

    def grasp_approachable(self, grasp: npt.ArrayLike) -> bool:
        """Whether a gripper can come in to a (6,) grasp (principal contact m, direction).

        See :meth:`FeasibilityQueries.grasp_approachable`.
        """
        return self.queries.grasp_approachable(grasp)

    @property
    def makes_pulls(self) -> bool:
        """Whether this env can execute a pull (a translation with ``t_z < 0``).

        No push makes one (the push point would face the holder's palm): only a drag by the
        second gripper does, so ``False`` with ``drags=False`` and with ``pusher="support"``.
        """
        return self.executor.pinch_candidates is not None

    def translation_feasible(self, t_in_tcp: npt.ArrayLike) -> bool:
        """Whether a translation action (holder TCP frame, m) is executable from here.

        See :meth:`FeasibilityQueries.translation_feasible`.
        """
        return self.queries.translation_feasible(t_in_tcp)

    def rotation_feasible(self, rotation_rad: float) -> bool:
        """Whether a rotation action (``gamma``, rad) has an arc push point from here.

        See :meth:`FeasibilityQueries.rotation_feasible`.
        """
        return self.queries.rotation_feasible(rotation_rad)

    def regrasp_feasible(self, regrasp: npt.ArrayLike) -> bool:
        """Whether a regrasp action (16 values, or 12 without ``S2``) is executable from here.

        See :meth:`FeasibilityQueries.regrasp_feasible`.
        """
        return self.queries.regrasp_feasible(regrasp)

    def takeable_candidates(self, slack: float = 0.05) -> npt.NDArray[np.bool_]:
        """(C,) grasp candidates the second gripper might take from here, vectorized.

        See :meth:`FeasibilityQueries.takeable_candidates`.
        """
        return self.queries.takeable_candidates(slack)
