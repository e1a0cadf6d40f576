"""The YuMi scene with one object, built with ``mujoco.MjSpec``."""

from __future__ import annotations

import mujoco
import numpy.typing as npt
import trimesh

from dmg_gym.robot.model import yumi_scene_path
from dmg_gym.sim.convex import DecompositionParams
from dmg_gym.sim.object_body import OBJECT_BODY, ObjectPhysics, add_object
from dmg_gym.sim.visual_meshes import add_visual_meshes, meshes_available


def scene_spec(
    obj: str | trimesh.Trimesh | None = None,
    physics: ObjectPhysics | None = None,
    *,
    pos: npt.ArrayLike = (0.4, 0.0, 0.2),
    quat: npt.ArrayLike = (1.0, 0.0, 0.0, 0.0),
    params: DecompositionParams | None = None,
    visual_meshes: bool | None = None,
) -> mujoco.MjSpec:
    """The spec of ``assets/yumi/scene.xml`` plus, optionally, the object as a free body.

    Args:
        obj: Built-in object name, a mesh in metres, or ``None`` for the robot alone.
        physics: Object mass and friction.
        pos: (3,) initial object-frame position, world, m.
        quat: (4,) initial object-frame orientation (w, x, y, z).
        params: Convex decomposition settings for non-box objects.
        visual_meshes: Draw the robot with its real shapes
            (:func:`dmg_gym.sim.visual_meshes.add_visual_meshes`; visual only, the physics
            is the same): ``None`` when the ``meshes`` extra is installed, ``True`` always
            (raises without it), ``False`` never (the primitive visuals).

    Returns:
        An uncompiled ``MjSpec`` (the object body is named :data:`OBJECT_BODY`).

    Raises:
        MissingDependencyError: ``visual_meshes=True`` without the ``meshes`` extra.
    """
    spec = mujoco.MjSpec.from_file(str(yumi_scene_path()))
    if visual_meshes or (visual_meshes is None and meshes_available()):
        add_visual_meshes(spec)
    if obj is not None:
        add_object(
            spec,
            obj,
            physics,
            pos=pos,
            quat=quat,
            name=OBJECT_BODY,
            params=params or DecompositionParams(),
        )
    return spec


def build_scene(
    obj: str | trimesh.Trimesh | None = None,
    physics: ObjectPhysics | None = None,
    *,
    pos: npt.ArrayLike = (0.4, 0.0, 0.2),
    quat: npt.ArrayLike = (1.0, 0.0, 0.0, 0.0),
    params: DecompositionParams | None = None,
    visual_meshes: bool | None = None,
) -> mujoco.MjModel:
    """Compile :func:`scene_spec`; same arguments. Returns the ``MjModel``."""
    return scene_spec(
        obj, physics, pos=pos, quat=quat, params=params, visual_meshes=visual_meshes
    ).compile()
