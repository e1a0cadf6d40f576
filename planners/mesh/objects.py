"""Built-in objects (the paper's stairs and two-posts, a procedural mug, a box, a cylinder)."""

from __future__ import annotations

import functools
import math

import numpy as np
import numpy.typing as npt
import trimesh

from planners.errors import UnknownObjectError

Box = tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]

#: Boxes (x-range, y-range, z-range) in millimetres of the box-union objects of
#: ``shared/reference/objects.md``; the object frame is the frame of these coordinates.
_Range = tuple[float, float]
_BOXES_MM: dict[str, tuple[tuple[_Range, _Range, _Range], ...]] = {
    "stairs": (
        ((0, 30), (0, 50), (30, 40)),  # top plate
        ((0, 10), (20, 50), (0, 30)),  # wall
        ((0, 50), (20, 50), (0, 10)),  # bottom plate
    ),
    "two-posts": (
        ((0, 100), (0, 80), (0, 20)),  # base slab
        ((0, 20), (30, 50), (20, 50)),  # post 1
        ((50, 70), (30, 50), (20, 50)),  # post 2
    ),
    "box": (((0, 60), (0, 40), (0, 30)),),
}

_DESCRIPTIONS: dict[str, str] = {
    "stairs": "paper Table I row 1: union of 3 boxes, 50 x 50 x 40 mm, 36,000 mm^3",
    "two-posts": "paper Table I row 2: base slab with two posts, 100 x 80 x 50 mm, 184,000 mm^3",
    "mug": "procedural mug of the YCB mug's size (107.2 x 87.8 x 104.8 mm), 4 mm wall, D-shaped "
    "handle loop 14 mm wide with planar sides",
    "box": "plain box 60 x 40 x 30 mm, corner at the origin",
    "cylinder": "cylinder of diameter 40 mm and height 60 mm, axis z, base at z = 0",
}

#: Names of the built-in objects, in a stable order.
BUILTIN_OBJECTS: tuple[str, ...] = ("stairs", "two-posts", "mug", "box", "cylinder")

# Mug geometry, millimetres. The bounding box matches the YCB mug (025_mug):
# x 107.2 (cup diameter + handle), y 87.8 (cup diameter), z 104.8 (height).
_MUG_OUTER_RADIUS_MM = 43.9
_MUG_HEIGHT_MM = 104.8
_MUG_WALL_MM = 4.0
_MUG_BOTTOM_MM = 5.0
# Handle: a D-shaped loop in the xz plane with a rectangular cross-section, its outer bar
# the mug's +x extreme. Its two side faces (normals +-y) are planar: the gripper holds it
# across them (_MUG_HANDLE_WIDTH_MM apart) and slides along the straight outer bar.
_MUG_HANDLE_OUTER_X_MM = 107.2 - 43.9  # 19.4 mm beyond the cup wall
_MUG_HANDLE_WIDTH_MM = 14.0  # along y: the grasp opening across the side faces
_MUG_HANDLE_BAR_MM = 11.0  # radial thickness of the outer bar
_MUG_HANDLE_ARM_MM = 10.0  # vertical thickness of the top and bottom arms
_MUG_HANDLE_BOTTOM_MM = 20.0  # z of the handle's underside
_MUG_HANDLE_TOP_MM = 90.0  # z of the handle's top face
_MUG_HANDLE_CORNER_MM = 6.0  # radius of the loop's two outer corners
_MUG_HOLE_CORNER_MM = 3.0  # radius of the hole's two corners at the bar
_SECTIONS = 64  # segments around each circle


def is_builtin(name: str) -> bool:
    """Whether ``name`` is a built-in object name."""
    return name in BUILTIN_OBJECTS


def _check_name(name: str) -> None:
    if not is_builtin(name):
        raise UnknownObjectError(
            f"unknown built-in object {name!r}; use one of {', '.join(BUILTIN_OBJECTS)} "
            "or the path of a mesh file"
        )


def describe_builtin(name: str) -> str:
    """One-line description of a built-in object.

    Raises:
        UnknownObjectError: ``name`` is not a built-in object.
    """
    _check_name(name)
    return _DESCRIPTIONS[name]


def builtin_boxes(name: str) -> list[Box] | None:
    """The axis-aligned boxes whose union is a built-in object, for exact box geoms.

    Args:
        name: A built-in object name.

    Returns:
        A list of ``(min_xyz, max_xyz)`` pairs, each a (3,) float64 array in metres in the
        object frame, or ``None`` if the object is not a union of boxes (mug, cylinder).

    Raises:
        UnknownObjectError: ``name`` is not a built-in object.
    """
    _check_name(name)
    boxes = _BOXES_MM.get(name)
    if boxes is None:
        return None
    out: list[Box] = []
    for box in boxes:
        arr = np.asarray(box, dtype=np.float64) * 1e-3  # (3, 2): rows x, y, z
        out.append((arr[:, 0].copy(), arr[:, 1].copy()))
    return out


def load_builtin(name: str) -> trimesh.Trimesh:
    """A fresh watertight mesh of a built-in object, in metres, in its object frame.

    Frames: ``stairs``, ``two-posts`` and ``box`` use the millimetre coordinates of
    ``objects.md`` times 1e-3 (so their minimum corner is the origin); ``mug`` and
    ``cylinder`` have their axis on z through the origin and their base at z = 0 (the
    mug's handle is on the +x side).

    Args:
        name: One of :data:`BUILTIN_OBJECTS`.

    Returns:
        A new :class:`trimesh.Trimesh` (the caller may modify it).

    Raises:
        UnknownObjectError: ``name`` is not a built-in object.
    """
    _check_name(name)
    return _build_cached(name).copy()


@functools.lru_cache(maxsize=len(BUILTIN_OBJECTS))
def _build_cached(name: str) -> trimesh.Trimesh:
    # Never handed out directly: load_builtin returns copies.
    if name in _BOXES_MM:
        mesh = _box_union(name)
    elif name == "mug":
        mesh = _mug()
    else:
        mesh = _cylinder()
    mesh.metadata["name"] = name
    return mesh


def _box_union(name: str) -> trimesh.Trimesh:
    boxes = builtin_boxes(name)
    assert boxes is not None
    parts = [trimesh.creation.box(bounds=np.stack([lo, hi])) for lo, hi in boxes]
    mesh = parts[0] if len(parts) == 1 else trimesh.boolean.union(parts, engine="manifold")
    # The boolean engine works in float32: snap coordinates within 1 um of a box bound of
    # their axis back onto it exactly (the engine may also leave a few extra vertices inside
    # faces; those are kept as they are).
    vertices = np.array(mesh.vertices, dtype=np.float64)
    for axis in range(3):
        levels = np.unique(np.concatenate([[lo[axis], hi[axis]] for lo, hi in boxes]))
        dist = np.abs(vertices[:, axis, None] - levels[None, :])
        nearest = dist.argmin(axis=1)
        close = dist[np.arange(len(vertices)), nearest] < 1e-6
        vertices[close, axis] = levels[nearest[close]]
    mesh = trimesh.Trimesh(vertices=vertices, faces=mesh.faces, process=False)
    return _finish(mesh)


def _cylinder() -> trimesh.Trimesh:
    radius_m, height_m = 0.020, 0.060
    mesh = trimesh.creation.cylinder(radius=radius_m, height=height_m, sections=_SECTIONS)
    mesh.apply_translation([0.0, 0.0, height_m / 2])
    return _finish(mesh)


def _mug() -> trimesh.Trimesh:
    mm = 1e-3
    r_out = _MUG_OUTER_RADIUS_MM * mm
    height = _MUG_HEIGHT_MM * mm
    body = trimesh.creation.cylinder(radius=r_out, height=height, sections=_SECTIONS)
    body.apply_translation([0.0, 0.0, height / 2])
    cavity_h = height - _MUG_BOTTOM_MM * mm + 0.010  # pokes out of the top
    cavity = trimesh.creation.cylinder(
        radius=r_out - _MUG_WALL_MM * mm, height=cavity_h, sections=_SECTIONS
    )
    cavity.apply_translation([0.0, 0.0, _MUG_BOTTOM_MM * mm + cavity_h / 2])
    # Handle: the D-shaped loop (outer slab minus hole), rooted in the middle of the wall
    # (clear of the cavity).
    width = _MUG_HANDLE_WIDTH_MM * mm
    outer_x = _MUG_HANDLE_OUTER_X_MM * mm
    bottom, top = _MUG_HANDLE_BOTTOM_MM * mm, _MUG_HANDLE_TOP_MM * mm
    arm = _MUG_HANDLE_ARM_MM * mm
    outer = _rounded_slab(
        r_out - 0.5 * _MUG_WALL_MM * mm, outer_x, bottom, top, _MUG_HANDLE_CORNER_MM * mm, width
    )
    hole = _rounded_slab(
        0.0,
        outer_x - _MUG_HANDLE_BAR_MM * mm,
        bottom + arm,
        top - arm,
        _MUG_HOLE_CORNER_MM * mm,
        width + 0.002,  # pokes out of both side faces
    )
    ring = trimesh.boolean.difference([outer, hole], engine="manifold")
    solid = trimesh.boolean.union([body, ring], engine="manifold")
    mug = trimesh.boolean.difference([solid, cavity], engine="manifold")
    return _finish(mug)


def _rounded_slab(
    x0: float, x1: float, z0: float, z1: float, radius: float, width: float
) -> trimesh.Trimesh:
    """Prism across y (``|y| <= width / 2``) over the xz rectangle ``[x0, x1] x [z0, z1]``.

    Its two corners at ``x1`` are rounded with ``radius``; its faces at ``y = +-width / 2``
    are planar. Metres.
    """
    angles = np.linspace(0.0, 2.0 * math.pi, _SECTIONS, endpoint=False)
    ys = (-0.5 * width, 0.5 * width)
    pts = [
        (x1 - radius + radius * math.cos(a), y, zc + radius * math.sin(a))
        for zc in (z0 + radius, z1 - radius)
        for y in ys
        for a in angles
    ]
    pts += [(x0, y, z) for z in (z0, z1) for y in ys]
    hull: trimesh.Trimesh = trimesh.Trimesh(np.asarray(pts, dtype=np.float64)).convex_hull
    return hull


def _finish(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(
        vertices=np.asarray(mesh.vertices, dtype=np.float64),
        faces=np.asarray(mesh.faces, dtype=np.int64),
        process=True,
    )
    mesh.merge_vertices()
    trimesh.repair.fix_normals(mesh)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    return mesh
