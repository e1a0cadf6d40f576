"""The YuMi's visual meshes (robosuite-models, MIT) as the MJCF's visual class, if installed.

With the optional ``meshes`` extra (``pip install 'dmg-gym[meshes]'``, the
``robosuite-models`` wheel), :func:`add_visual_meshes` puts the robot's real shapes on the
torso, the 14 arm links and both gripper bases of a scene ``MjSpec``: mesh geoms of the
``visual`` default class (``contype = conaffinity = 0``, group 2, density 0) in place of the
primitive visuals of those bodies, which it removes. The collision geoms, the masses and the
dynamics stay exactly as they are (``tests/dmg_gym/sim/test_visual_meshes.py`` compares the
collision geoms and the ``mj_step`` trajectories with and without). The fingers keep their
primitive visuals: the real finger is 54 mm long, the collision finger 40 mm (the paper's
``l_f``) with a hemispherical fingertip, so a finger mesh would show the object held about
25 mm from its contacts, and cutting through grasps the DMG finds free.

The frames agree with robosuite-models' ``robots/yumi/robot.xml`` (its link bodies have our
joint origins, digit for digit) and ``grippers/yumi_right_gripper.xml`` (the gripper base's
fingers sit at (0, -+0.0065, 0.0837), as ours), so each mesh sits at the identity in its
body. The package is found without importing it (its ``__init__`` imports robosuite).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco

from planners.errors import MissingDependencyError

#: The import name and the distribution (``meshes`` extra) of the meshes.
PACKAGE = "robosuite_models"
DISTRIBUTION = "robosuite-models"
#: Folders of the meshes inside the package: the "coarse" sets (450 - 10,700 triangles per
#: part, about 100,000 for the robot) rather than the full ones (1.2 million triangles: under
#: software rendering a 128 x 128 frame took 1.1 s against 0.29 s with the coarse set and
#: 0.21 s with the primitives, and each model build 1.7 s longer).
ROBOT_MESH_DIR = ("assets", "robots", "yumi", "meshes", "coarse")
GRIPPER_MESH_DIR = ("assets", "grippers", "meshes", "yumi_gripper", "coarse")
#: Default class of the added geoms (assets/yumi/yumi.xml).
VISUAL_CLASS = "visual"
#: Body -> (mesh folder, mesh file, material): ``{side}`` is ``left`` and ``right``.
PLACEMENT: tuple[tuple[str, tuple[str, ...], str, str], ...] = (
    ("yumi_base", ROBOT_MESH_DIR, "body.stl", "yumi_white"),
    *((f"{{side}}/link_{i}", ROBOT_MESH_DIR, f"link_{i}.stl", "yumi_white") for i in range(1, 8)),
    ("{side}/gripper_base", GRIPPER_MESH_DIR, "base.stl", "yumi_dark"),
)
SIDES = ("left", "right")


def meshes_package_dir() -> Path | None:
    """The installed ``robosuite_models`` package folder, or ``None`` without the extra."""
    try:
        spec = importlib.util.find_spec(PACKAGE)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    folder = Path(next(iter(spec.submodule_search_locations)))
    probe = folder.joinpath(*ROBOT_MESH_DIR, "body.stl")
    return folder if probe.is_file() else None


def meshes_available() -> bool:
    """Whether the ``meshes`` extra is installed (its mesh files are there)."""
    return meshes_package_dir() is not None


def require_meshes() -> Path:
    """The package folder of the meshes.

    Raises:
        MissingDependencyError: The extra is not installed (says what to install).
    """
    folder = meshes_package_dir()
    if folder is None:
        raise MissingDependencyError(
            f"the YuMi visual meshes need {DISTRIBUTION}; pip install 'dmg-gym[meshes]'"
        )
    return folder


def _bodies() -> list[tuple[str, Path, str]]:
    """(body name, mesh file, material) of every body that gets a mesh."""
    folder = require_meshes()
    out = []
    for body, sub, file, material in PLACEMENT:
        for side in SIDES if "{side}" in body else ("",):
            out.append((body.format(side=side), folder.joinpath(*sub, file), material))
    return out


def add_visual_meshes(spec: mujoco.MjSpec) -> int:
    """Replace the primitive visuals of the torso, links and gripper bases by the meshes.

    Each body listed in :data:`PLACEMENT` loses its geoms of the visual class (contype and
    conaffinity 0 and group 2: the primitives drawn for it) and gets one mesh geom of that
    class at the identity. Other geoms (collision, fingers) are untouched and keep their
    order, so the compiled physics is the same.

    Args:
        spec: A scene spec with the robot of ``assets/yumi/yumi.xml`` (uncompiled).

    Returns:
        The number of mesh geoms added.

    Raises:
        MissingDependencyError: The ``meshes`` extra is not installed.
        ValueError: A body of :data:`PLACEMENT` is not in ``spec``.
    """
    visual = spec.find_default(VISUAL_CLASS)
    if visual is None:
        raise ValueError(f"the spec has no {VISUAL_CLASS!r} default class (assets/yumi/yumi.xml)")
    group = int(visual.geom.group)
    meshes: dict[Path, str] = {}
    added = 0
    for body_name, path, material in _bodies():
        body = spec.body(body_name)
        if body is None:
            raise ValueError(f"the spec has no body {body_name!r} (assets/yumi/yumi.xml)")
        for geom in list(body.geoms):
            if geom.contype == 0 and geom.conaffinity == 0 and int(geom.group) == group:
                spec.delete(geom)
        if path not in meshes:
            mesh = spec.add_mesh()
            mesh.name = f"yumi_visual_{path.parent.parent.name}_{path.stem}"
            mesh.file = str(path)
            mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL  # visual only: no hull
            meshes[path] = mesh.name
        geom = body.add_geom(default=visual)
        geom.type = mujoco.mjtGeom.mjGEOM_MESH
        geom.meshname = meshes[path]
        geom.material = material
        geom.name = f"{body_name}_visual_mesh"
        added += 1
    return added
