"""The project's own object set: procedural shapes the built-in objects do not cover.

Eleven families of three objects each, named ``<family>-<i>`` (``l-extrusion-1``, ...):
boxes with through holes, boxes with notches, L, T and U extrusions, cylinders, capsules,
rings (flat annuli and a torus), cups (narrow ones and one with a handle), random convex
polyhedra (a random hull cut by two parallel planes) and random unions of boxes. Every
object is built from a :class:`numpy.random.Generator` seeded by the set's seed and the
object's index, so a name and a seed always give the same mesh (bit for bit on one
platform). Every object is one watertight body, 40-150 mm in its largest extent, and
holdable by the YuMi gripper by the rule of :func:`planners.mesh.holdable.hold_check`
(the one ``gym.make`` refuses objects by); a draw that breaks one of these is drawn again
from the same generator.

Load them anywhere an object name is accepted as ``own:<name>`` (``own:l-extrusion-1``):
:func:`planners.mesh.io.load_object`, ``gym.make(..., object="own:ring-2")``, the CLI.
Frames: metres, the bounding box centred on the z axis with its base at ``z = 0``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import trimesh

from planners.errors import MeshError, UnknownObjectError

#: Prefix of the own objects' names where an object spec is expected.
OWN_PREFIX = "own:"
#: Seed of the set (:func:`own_object` default).
DEFAULT_SEED = 0
#: Largest bounding-box extent of every object, m.
EXTENT_RANGE_M = (0.040, 0.150)
#: Objects per family.
PER_FAMILY = 3
#: Draws per object before giving up (a draw that is not valid is drawn again).
MAX_DRAWS = 50
#: Segments around each circle.
SECTIONS = 48

FloatArray = npt.NDArray[np.float64]
MM = 1e-3


def _box(size_mm: npt.ArrayLike, centre_mm: npt.ArrayLike = (0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    size = np.asarray(size_mm, dtype=np.float64) * MM
    mesh = trimesh.creation.box(extents=size)
    mesh.apply_translation(np.asarray(centre_mm, dtype=np.float64) * MM)
    return mesh


def _cyl(
    radius_mm: float, height_mm: float, centre_mm: npt.ArrayLike = (0.0, 0.0, 0.0)
) -> trimesh.Trimesh:
    mesh = trimesh.creation.cylinder(
        radius=radius_mm * MM, height=height_mm * MM, sections=SECTIONS
    )
    mesh.apply_translation(np.asarray(centre_mm, dtype=np.float64) * MM)
    return mesh


def _union(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return parts[0] if len(parts) == 1 else trimesh.boolean.union(parts, engine="manifold")


def _minus(body: trimesh.Trimesh, cuts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return trimesh.boolean.difference([body, *cuts], engine="manifold")


# ------------------------------------------------------------------ families
# The builders draw dimensions in millimetres (the ``*_mm`` arguments of _box and _cyl).
def _holed_box(rng: np.random.Generator) -> trimesh.Trimesh:
    """A plate 12-40 mm thick with 1-3 round or square through holes."""
    a, b, t = rng.uniform(60, 140), rng.uniform(40, 90), rng.uniform(12, 40)
    cuts = []
    for _ in range(int(rng.integers(1, 4))):
        r = rng.uniform(6, min(a, b) / 5)
        x = rng.uniform(-a / 2 + r + 6, a / 2 - r - 6)
        y = rng.uniform(-b / 2 + r + 6, b / 2 - r - 6)
        if rng.random() < 0.5:
            cuts.append(_cyl(r, t + 10, (x, y, 0)))
        else:
            cuts.append(_box((2 * r, 2 * r, t + 10), (x, y, 0)))
    return _minus(_box((a, b, t)), cuts)


def _notched_box(rng: np.random.Generator) -> trimesh.Trimesh:
    """A block 15-40 mm thick with 1-3 rectangular notches cut into its edges."""
    a, b, t = rng.uniform(50, 140), rng.uniform(30, 90), rng.uniform(15, 40)
    cuts = []
    for _ in range(int(rng.integers(1, 4))):
        w, depth = rng.uniform(8, a / 3), rng.uniform(5, b / 3)
        x = rng.uniform(-a / 2 + w / 2, a / 2 - w / 2)
        side = rng.choice([-1.0, 1.0])
        notch_t = t * rng.uniform(0.4, 1.0) + 2.0  # through or part way down
        z = t / 2 - notch_t / 2 + 1.0
        cuts.append(_box((w, 2 * depth, notch_t), (x, side * b / 2, z)))
    return _minus(_box((a, b, t)), cuts)


def _l_extrusion(rng: np.random.Generator) -> trimesh.Trimesh:
    """An L profile (two arms 10-35 mm wide) extruded 15-40 mm."""
    la, lb = rng.uniform(45, 140), rng.uniform(35, 110)
    wa, wb, d = rng.uniform(10, 35), rng.uniform(10, 35), rng.uniform(15, 40)
    return _union([_box((la, wa, d), (la / 2, wa / 2, 0)), _box((wb, lb, d), (wb / 2, lb / 2, 0))])


def _t_extrusion(rng: np.random.Generator) -> trimesh.Trimesh:
    """A T profile (bar and stem 10-35 mm wide) extruded 15-40 mm."""
    bar, stem = rng.uniform(45, 140), rng.uniform(30, 100)
    wb, ws, d = rng.uniform(10, 35), rng.uniform(10, 35), rng.uniform(15, 40)
    return _union(
        [_box((bar, wb, d), (0, stem + wb / 2, 0)), _box((ws, stem + 1, d), (0, stem / 2, 0))]
    )


def _u_extrusion(rng: np.random.Generator) -> trimesh.Trimesh:
    """A U profile (base and two legs 10-30 mm wide) extruded 15-40 mm."""
    width, leg = rng.uniform(50, 140), rng.uniform(35, 110)
    wb, wl, d = rng.uniform(10, 30), rng.uniform(10, 30), rng.uniform(15, 40)
    parts = [_box((width, wb, d), (0, wb / 2, 0))]
    for side in (-1.0, 1.0):
        parts.append(_box((wl, leg, d), (side * (width - wl) / 2, leg / 2, 0)))
    return _union(parts)


def _cylinder(rng: np.random.Generator) -> trimesh.Trimesh:
    """A cylinder 20-44 mm across, 40-150 mm long."""
    return _cyl(rng.uniform(10, 22), rng.uniform(40, 150))


def _capsule(rng: np.random.Generator) -> trimesh.Trimesh:
    """A capsule 20-44 mm across, 40-150 mm long."""
    r = rng.uniform(10, 22)
    length = rng.uniform(max(40.0, 2 * r + 10), 150)
    return trimesh.creation.capsule(
        height=(length - 2 * r) * MM, radius=r * MM, count=[SECTIONS, SECTIONS // 2]
    )


def _ring(rng: np.random.Generator, torus: bool = False) -> trimesh.Trimesh:
    """A flat ring (annulus 8-40 mm high, wall 8-25 mm) or a torus (tube 12-40 mm across)."""
    if torus:
        tube = rng.uniform(6, 20)
        major = rng.uniform(max(20.0 - tube, tube + 6), 75 - tube)
        return trimesh.creation.torus(
            major_radius=major * MM,
            minor_radius=tube * MM,
            major_sections=SECTIONS,
            minor_sections=SECTIONS // 2,
        )
    outer, wall, h = rng.uniform(22, 70), rng.uniform(8, 25), rng.uniform(8, 40)
    wall = min(wall, outer - 6)
    return _minus(_cyl(outer, h), [_cyl(outer - wall, h + 10)])


def _cup(rng: np.random.Generator, handle: bool = False) -> trimesh.Trimesh:
    """A cup: narrow (held across it, 32-44 mm) or wide with a rectangular handle loop."""
    wall, bottom = rng.uniform(3, 6), rng.uniform(4, 8)
    height = rng.uniform(45, 110)
    radius = rng.uniform(28, 45) if handle else rng.uniform(16, 22)
    body = _cyl(radius, height, (0, 0, height / 2))
    cavity = _cyl(radius - wall, height, (0, 0, bottom + height / 2))
    if not handle:
        return _minus(body, [cavity])
    thick, reach = rng.uniform(8, 16), rng.uniform(18, 30)  # across the grip; out of the wall
    span = rng.uniform(0.45, 0.75) * height
    z0 = rng.uniform(bottom, height - span - 2)
    bar = rng.uniform(7, 10)
    # the loop starts inside the wall, so that the cup's body closes its hole there
    x0, x1, z = radius - wall / 2, radius + reach, z0 + span / 2
    outer = _box((x1 - x0, thick, span), ((x0 + x1) / 2, 0, z))
    hole = _box((x1 - bar - x0, thick + 4, span - 2 * bar), ((x0 + x1 - bar) / 2, 0, z))
    return _minus(_union([body, _minus(outer, [hole])]), [cavity])


def _convex(rng: np.random.Generator) -> trimesh.Trimesh:
    """The hull of 10-30 random points in an ellipsoid, cut by two parallel planes."""
    radii = np.array([rng.uniform(25, 70), rng.uniform(20, 60), rng.uniform(20, 50)])
    n = int(rng.integers(10, 31))
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    points = direction * radii * rng.uniform(0.7, 1.0, size=(n, 1))
    hull = trimesh.Trimesh(points * MM).convex_hull
    thickness = rng.uniform(15, 40)
    centre = rng.uniform(-0.2, 0.2) * radii[2]
    slab = _box((400, 400, thickness), (0, 0, centre))
    cut = trimesh.boolean.intersection([hull, slab], engine="manifold")
    quaternion = rng.normal(size=4)
    cut.apply_transform(
        trimesh.transformations.quaternion_matrix(quaternion / np.linalg.norm(quaternion))
    )
    return cut


def _box_union(rng: np.random.Generator) -> trimesh.Trimesh:
    """3-5 boxes, each 10-40 mm thick along one axis, each overlapping an earlier one."""
    boxes: list[tuple[FloatArray, FloatArray]] = []
    for i in range(int(rng.integers(3, 6))):
        size = rng.uniform(20, 70, size=3)
        size[rng.integers(3)] = rng.uniform(10, 40)
        if i == 0:
            centre = np.zeros(3)
        else:
            base_c, base_s = boxes[int(rng.integers(len(boxes)))]
            axis, sign = int(rng.integers(3)), rng.choice([-1.0, 1.0])
            centre = base_c + rng.uniform(-0.4, 0.4, size=3) * base_s
            # overlap the earlier box by 3-8 mm along the chosen axis
            centre[axis] = base_c[axis] + sign * (
                base_s[axis] / 2 + size[axis] / 2 - rng.uniform(3, 8)
            )
        boxes.append((centre, size))
    return _union([_box(s, c) for c, s in boxes])


#: Family name -> builder; the order fixes each object's index (and so its generator).
FAMILIES: dict[str, Callable[[np.random.Generator, int], trimesh.Trimesh]] = {
    "holed-box": lambda rng, i: _holed_box(rng),
    "notched-box": lambda rng, i: _notched_box(rng),
    "l-extrusion": lambda rng, i: _l_extrusion(rng),
    "t-extrusion": lambda rng, i: _t_extrusion(rng),
    "u-extrusion": lambda rng, i: _u_extrusion(rng),
    "cylinder": lambda rng, i: _cylinder(rng),
    "capsule": lambda rng, i: _capsule(rng),
    "ring": lambda rng, i: _ring(rng, torus=i == PER_FAMILY),
    "cup": lambda rng, i: _cup(rng, handle=i == PER_FAMILY),
    "convex": lambda rng, i: _convex(rng),
    "box-union": lambda rng, i: _box_union(rng),
}


def own_objects() -> tuple[str, ...]:
    """Names of the own objects (without the ``own:`` prefix), in a stable order."""
    return tuple(f"{family}-{i}" for family in FAMILIES for i in range(1, PER_FAMILY + 1))


def is_own(spec: str) -> bool:
    """Whether ``spec`` names an own object (``own:<name>``; the name may be unknown)."""
    return spec.startswith(OWN_PREFIX)


def _split(name: str) -> tuple[str, int, int]:
    """``(family, i, index in own_objects())`` of a name, or UnknownObjectError."""
    names = own_objects()
    if name not in names:
        raise UnknownObjectError(
            f"unknown own object {name!r}; use one of {', '.join(names)} "
            f"(as {OWN_PREFIX}<name>, e.g. {OWN_PREFIX}{names[0]})"
        )
    family, _, i = name.rpartition("-")
    return family, int(i), names.index(name)


def _valid(mesh: trimesh.Trimesh) -> bool:
    """One watertight outward body, extent in range, holdable by the gym.make rule."""
    from planners.mesh.holdable import hold_check  # planning depends on mesh, not back

    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
        return False
    if len(mesh.split(only_watertight=False)) != 1:
        return False
    lo, hi = EXTENT_RANGE_M
    return bool(lo <= float(mesh.extents.max()) <= hi) and hold_check(mesh).holdable


def _finish(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Clean float64 copy, outward normals, bounding box centred on z with its base at 0."""
    out = trimesh.Trimesh(
        vertices=np.asarray(mesh.vertices, dtype=np.float64),
        faces=np.asarray(mesh.faces, dtype=np.int64),
        process=True,
    )
    out.merge_vertices()
    trimesh.repair.fix_normals(out)
    lo, hi = out.bounds
    out.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    return out


def generate(name: str, rng: np.random.Generator) -> trimesh.Trimesh:
    """Build own object ``name`` from ``rng`` (not cached; see :func:`own_object`).

    A draw whose largest extent is out of :data:`EXTENT_RANGE_M` is scaled into it (to a
    size drawn from ``rng``); the draws go on until the mesh is valid (one watertight body,
    holdable), at most :data:`MAX_DRAWS` times.

    Args:
        name: One of :func:`own_objects` (without the prefix).
        rng: The generator; the same state gives the same mesh.

    Returns:
        A new watertight mesh in metres.

    Raises:
        UnknownObjectError: ``name`` is not an own object.
        MeshError: no valid draw in :data:`MAX_DRAWS` (a bug in a family's ranges).
    """
    family, i, _ = _split(name)
    lo, hi = EXTENT_RANGE_M
    for _ in range(MAX_DRAWS):
        mesh = _finish(FAMILIES[family](rng, i))
        extent = float(mesh.extents.max())
        if not lo <= extent <= hi:  # a chain of boxes or a hull out of range: rescale it
            target = hi * rng.uniform(0.6, 1.0) if extent > hi else lo * rng.uniform(1.0, 1.5)
            mesh.apply_scale(target / extent)
        if _valid(mesh):
            mesh.metadata["name"] = OWN_PREFIX + name
            return mesh
    raise MeshError(
        f"own object {name!r}: no valid draw in {MAX_DRAWS}; widen the family's ranges in "
        "planners/mesh/procedural.py"
    )


def object_rng(name: str, seed: int = DEFAULT_SEED) -> np.random.Generator:
    """The generator of own object ``name`` in the set of ``seed``: seeded by (seed, index)."""
    _, _, index = _split(name)
    return np.random.default_rng([seed, index])


def own_object(name: str, seed: int = DEFAULT_SEED) -> trimesh.Trimesh:
    """A fresh copy of own object ``name`` (with or without the ``own:`` prefix).

    Args:
        name: One of :func:`own_objects`, optionally prefixed by :data:`OWN_PREFIX`.
        seed: Seed of the set; each object's generator is seeded by ``(seed, index)``.

    Returns:
        A new watertight mesh in metres (the caller may modify it).

    Raises:
        UnknownObjectError: ``name`` is not an own object.
    """
    bare = name[len(OWN_PREFIX) :] if is_own(name) else name
    return _cached(bare, int(seed)).copy()


@functools.lru_cache(maxsize=64)
def _cached(name: str, seed: int) -> trimesh.Trimesh:
    # Never handed out directly: own_object returns copies.
    return generate(name, object_rng(name, seed))


def describe_own(name: str, seed: int = DEFAULT_SEED) -> str:
    """One line about an own object: its family and size in mm."""
    mesh = own_object(name, seed)
    x, y, z = (float(v) * 1e3 for v in mesh.extents)
    bare = name[len(OWN_PREFIX) :] if is_own(name) else name
    return f"{bare}: {bare.rpartition('-')[0]}, {x:.0f} x {y:.0f} x {z:.0f} mm"
