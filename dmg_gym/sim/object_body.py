"""Add a built-in object or a mesh to an ``MjSpec`` as a free body with mass and friction."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt
import trimesh

from dmg_gym.sim.convex import DecompositionParams, convex_pieces
from planners.errors import InvalidParameterError, MeshError
from planners.mesh.objects import builtin_boxes, load_builtin

#: Name of the object's body, free joint and visual geom prefix in the scene.
OBJECT_BODY = "object"

_DEFAULT_DECOMPOSITION = DecompositionParams()


@dataclass(frozen=True)
class ObjectPhysics:
    """Mass and surface of a simulated object.

    Attributes:
        mass: Object mass, kg (the built-in objects are simulated at 0.05 - 0.15 kg).
        friction: MuJoCo geom friction (sliding, torsional in m, rolling in m). The
            fingertips have contact priority, so against a fingertip theirs applies.
        condim: Contact dimensionality of the object geoms (3, 4 or 6).
        rgba: Colour of the visual geom.
    """

    mass: float = 0.1
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    condim: int = 4
    rgba: tuple[float, float, float, float] = (0.2, 0.6, 0.3, 1.0)

    def __post_init__(self) -> None:
        if not 0.0 < self.mass <= 5.0:
            raise InvalidParameterError(f"object mass must be in (0, 5] kg, got {self.mass}")
        if any(f < 0.0 for f in self.friction) or self.friction[0] <= 0.0:
            raise InvalidParameterError(
                f"friction must be (sliding > 0, torsional >= 0, rolling >= 0), got {self.friction}"
            )
        if self.condim not in (1, 3, 4, 6):
            raise InvalidParameterError(f"condim must be 1, 3, 4 or 6, got {self.condim}")


@dataclass(frozen=True)
class ObjectGeometry:
    """Collision geometry of an object in its object frame (metres).

    Attributes:
        mesh: The watertight surface (for inertia, rendering and planners).
        boxes: ``(min_xyz, max_xyz)`` pairs if the object is an exact union of boxes.
        hulls: Convex pieces ``(vertices, faces)`` otherwise.
    """

    mesh: trimesh.Trimesh
    boxes: tuple[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]], ...] | None
    hulls: tuple[tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]], ...] | None


def object_geometry(
    obj: str | trimesh.Trimesh, params: DecompositionParams = _DEFAULT_DECOMPOSITION
) -> ObjectGeometry:
    """Collision geometry of a built-in object (by name) or of a mesh.

    Box unions (``builtin_boxes``) become exact boxes; anything else its convex
    decomposition (:func:`dmg_gym.sim.convex.convex_pieces`, cached).

    Args:
        obj: Built-in object name or a mesh in metres.
        params: Decomposition settings for non-box objects.

    Returns:
        The :class:`ObjectGeometry`.
    """
    if isinstance(obj, str):
        mesh = load_builtin(obj)
        boxes = builtin_boxes(obj)
        if boxes is not None:
            return ObjectGeometry(mesh, tuple(boxes), None)
    else:
        mesh = obj
    if not mesh.is_watertight or mesh.volume <= 0.0:
        raise MeshError(
            "the object mesh must be watertight with positive volume for its inertia; "
            "repair it (e.g. trimesh.repair.fill_holes) or use its convex hull"
        )
    return ObjectGeometry(mesh, None, tuple(convex_pieces(mesh, params)))


def add_object(
    spec: mujoco.MjSpec,
    obj: str | trimesh.Trimesh,
    physics: ObjectPhysics | None = None,
    *,
    pos: npt.ArrayLike = (0.4, 0.0, 0.2),
    quat: npt.ArrayLike = (1.0, 0.0, 0.0, 0.0),
    name: str = OBJECT_BODY,
    params: DecompositionParams = _DEFAULT_DECOMPOSITION,
) -> mujoco.MjsBody:
    """Add the object as a free body of ``spec``'s world.

    The body frame is the object frame of the mesh (for built-ins, the frame of
    ``planners.mesh.objects``), so points ``*_in_object`` of the planners are body-frame points.
    Inertia: the solid mesh's, scaled to ``physics.mass`` (set explicitly on the body).
    Geoms: ``{name}/collision_{i}`` (boxes or convex meshes, contype = conaffinity = 1,
    group 3) and ``{name}/visual`` (the mesh, group 2, no collision).

    Args:
        spec: Scene spec to modify in place.
        obj: Built-in object name or a watertight mesh, metres.
        physics: Mass and friction (default :class:`ObjectPhysics`).
        pos: (3,) initial position of the object frame, world, m.
        quat: (4,) initial orientation (w, x, y, z) of the object frame.
        name: Body (and free joint) name.
        params: Decomposition settings for non-box objects.

    Returns:
        The new body.
    """
    physics = physics or ObjectPhysics()
    geom = object_geometry(obj, params)
    mesh = geom.mesh
    body = spec.worldbody.add_body(
        name=name, pos=np.asarray(pos, float), quat=np.asarray(quat, float)
    )
    body.add_freejoint(name=name)
    props = mesh.mass_properties
    scale = physics.mass / float(props.mass) if props.mass > 0 else 0.0
    inertia = np.asarray(props.inertia, dtype=np.float64) * scale  # about the COM
    body.explicitinertial = True
    body.mass = physics.mass
    body.ipos = np.asarray(props.center_mass, dtype=np.float64)
    body.fullinertia = [
        inertia[0, 0],
        inertia[1, 1],
        inertia[2, 2],
        inertia[0, 1],
        inertia[0, 2],
        inertia[1, 2],
    ]
    common = {
        "contype": 1,
        "conaffinity": 1,
        "group": 3,
        "condim": physics.condim,
        "friction": np.asarray(physics.friction, dtype=np.float64),
        "density": 0.0,
        "rgba": np.array([0.8, 0.3, 0.3, 0.4]),
    }
    if geom.boxes is not None:
        for i, (lo, hi) in enumerate(geom.boxes):
            body.add_geom(
                name=f"{name}/collision_{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=(hi - lo) / 2.0,
                pos=(hi + lo) / 2.0,
                **common,
            )
    else:
        assert geom.hulls is not None
        for i, (verts, faces) in enumerate(geom.hulls):
            mesh_name = f"{name}/hull_{i}"
            spec.add_mesh(name=mesh_name, uservert=verts.reshape(-1), userface=faces.reshape(-1))
            body.add_geom(
                name=f"{name}/collision_{i}",
                type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=mesh_name,
                **common,
            )
    visual = f"{name}/visual_mesh"
    spec.add_mesh(
        name=visual,
        uservert=np.asarray(mesh.vertices, np.float64).reshape(-1),
        userface=np.asarray(mesh.faces, np.int64).reshape(-1),
    )
    body.add_geom(
        name=f"{name}/visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=visual,
        contype=0,
        conaffinity=0,
        group=2,
        density=0.0,
        rgba=np.asarray(physics.rgba, dtype=np.float64),
    )
    return body
