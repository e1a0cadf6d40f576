"""Load an object (built-in name or mesh file) as a cleaned trimesh in metres."""

from __future__ import annotations

import hashlib
import os
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import trimesh

from planners.dmg.params import MAX_OBJECT_SIZE_M
from planners.errors import InvalidParameterError, MeshError, UnknownObjectError
from planners.mesh.objects import BUILTIN_OBJECTS, is_builtin, load_builtin
from planners.mesh.procedural import OWN_PREFIX, is_own, own_object, own_objects
from planners.mesh.simplify import simplify_to_face_count

#: Length of one unit of each accepted ``units`` value, in metres.
UNITS_M: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}
#: Mesh files with more faces are simplified (vertex clustering) to at most this many faces.
MAX_FACES: int = 200_000
#: Mesh files with more faces than this are refused before loading (memory).
MAX_FACES_TO_LOAD: int = 12_000_000
#: Mesh files larger than this are refused before loading (memory), bytes.
MAX_FILE_BYTES: int = 1_500_000_000
#: Objects whose largest bounding-box extent is below this are refused, metres.
MIN_OBJECT_SIZE_M: float = 0.005
#: Separate bodies with less than this fraction of the surface area are dropped as debris.
DEBRIS_AREA_FRACTION: float = 0.01

MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb", ".gltf", ".dae", ".3mf")


class MeshRepairWarning(UserWarning):
    """A mesh was changed while loading (simplified, debris dropped, holes closed...)."""


#: What :func:`load_object` accepts as an object.
ObjectSpec = str | os.PathLike[str] | trimesh.Trimesh


def load_object(spec: ObjectSpec, units: str = "m") -> tuple[trimesh.Trimesh, str]:
    """Resolve a built-in object name, a mesh file path or a mesh to a clean mesh in metres.

    Cleaning merges duplicate vertices, removes zero-area and duplicate faces and unused
    vertices, drops small separate fragments (under 1% of the surface area, with a
    :class:`MeshRepairWarning`), keeps every larger body (a warning says how many; they
    are treated as one rigid object), makes the winding consistent and turns each body's
    normals outward. Meshes over :data:`MAX_FACES` faces are simplified by vertex
    clustering (with a warning). An open (non-watertight) mesh, a scan, is closed: each
    hole is filled by a fan of triangles from the centre of its boundary, with a warning
    that says how many holes and faces (:func:`close_holes`); a mesh whose holes cannot be
    closed that way is refused. Every mesh returned is watertight.

    Args:
        spec: A name in :data:`~planners.mesh.objects.BUILTIN_OBJECTS`, an own object
            ``own:<name>`` (:func:`planners.mesh.procedural.own_objects`), the path of a
            mesh file that trimesh reads (STL, OBJ, PLY, OFF, GLB, ...) or a
            :class:`trimesh.Trimesh` (not modified; cleaned like a file's mesh).
        units: Length unit of the file's or mesh's coordinates: ``"m"``, ``"cm"`` or
            ``"mm"``. Built-in and own objects are defined in metres and ignore it.

    Returns:
        ``(mesh, name)``: the mesh in metres and the object name (built-in name, the own
        object's spec ``own:<name>``, the file stem, or for a mesh its
        ``metadata["name"]``, its file's stem or ``mesh-<first 8 hex digits of its content
        hash>``).

    Raises:
        InvalidParameterError: ``units`` is not one of m, cm, mm.
        UnknownObjectError: ``spec`` is neither a built-in name nor an existing file.
        MeshError: the file or mesh is not a usable mesh (the message says why and what to
            do).
    """
    if units not in UNITS_M:
        raise InvalidParameterError(f"unknown units {units!r}; use one of m, cm, mm")
    if isinstance(spec, trimesh.Trimesh):
        name = mesh_name(spec)
        vertices = np.asarray(spec.vertices, dtype=np.float64) * UNITS_M[units]
        return clean_mesh(vertices, spec.faces, source=name, units=units), name
    if not isinstance(spec, str | os.PathLike):
        raise UnknownObjectError(
            f"an object is a built-in name, a mesh file path or a trimesh.Trimesh, not a "
            f"{type(spec).__name__}; pass one of those"
        )
    spec = os.fspath(spec)
    if is_builtin(spec):
        return load_builtin(spec), spec
    if is_own(spec):
        return own_object(spec), spec
    path = Path(spec)
    if not path.exists():
        if path.suffix.lower() in MESH_SUFFIXES or os.sep in spec or "/" in spec:
            raise MeshError(f"mesh file {spec!r} does not exist; check the path")
        raise UnknownObjectError(
            f"{spec!r} is neither a built-in object ({', '.join(BUILTIN_OBJECTS)}), an own "
            f"object ({OWN_PREFIX}<name>, e.g. {OWN_PREFIX}{own_objects()[0]}) nor an existing "
            "mesh file; check the name or path"
        )
    return load_mesh_file(path, units), path.stem


def mesh_content_digest(mesh: trimesh.Trimesh) -> str:
    """SHA-256 (hex) of a mesh's vertices (float64) and faces (int64), as given.

    Unlike :func:`planners.dmg.build.mesh_digest` it accepts any mesh (empty, NaN...): it
    keys caches of meshes not cleaned yet.
    """
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, dtype="<f8").tobytes())
    h.update(b"|")
    h.update(np.ascontiguousarray(mesh.faces, dtype="<i8").tobytes())
    return h.hexdigest()


def mesh_name(mesh: trimesh.Trimesh) -> str:
    """Name of a mesh passed as an object: ``metadata["name"]``, the file stem, or a hash."""
    meta = mesh.metadata if isinstance(mesh.metadata, dict) else {}
    name = meta.get("name")
    if isinstance(name, str) and name.strip():
        return name.strip()
    file_name = meta.get("file_name")
    if isinstance(file_name, str) and Path(file_name).stem:
        return Path(file_name).stem
    return f"mesh-{mesh_content_digest(mesh)[:8]}"


def load_mesh_file(path: str | os.PathLike[str], units: str = "m") -> trimesh.Trimesh:
    """Load and clean one mesh file (see :func:`load_object`), in metres.

    Raises:
        MeshError: missing, unreadable, empty, NaN, degenerate, too large or too small.
    """
    path = Path(path)
    scale = UNITS_M.get(units)
    if scale is None:
        raise InvalidParameterError(f"unknown units {units!r}; use one of m, cm, mm")
    if not path.is_file():
        raise MeshError(f"mesh file {str(path)!r} does not exist or is not a file; check the path")
    size = path.stat().st_size
    if size == 0:
        raise MeshError(f"mesh file {str(path)!r} is empty (0 bytes); export the mesh again")
    if path.suffix.lower() == ".npz":
        raise MeshError(
            f"{str(path)!r} is a graph file, not a mesh; pass a mesh file or a built-in name"
        )
    if size > MAX_FILE_BYTES:
        raise MeshError(
            f"mesh file {str(path)!r} is {size / 1e9:.1f} GB, over the "
            f"{MAX_FILE_BYTES / 1e9:.1f} GB limit; decimate it first (e.g. MeshLab, Blender)"
        )
    declared = declared_face_count(path)
    if declared is not None and declared > MAX_FACES_TO_LOAD:
        raise MeshError(
            f"mesh file {str(path)!r} has {declared:,} faces, over the "
            f"{MAX_FACES_TO_LOAD:,} that can be loaded; decimate it first (e.g. MeshLab, Blender)"
        )
    if declared is not None and path.suffix.lower() == ".stl":
        # Binary STL: read the triangle soup directly (much less memory than trimesh).
        soup = _read_binary_stl(path, declared)
        faces = np.arange(len(soup), dtype=np.int64).reshape(-1, 3)
        soup *= scale
        return clean_mesh(soup, faces, source=str(path), units=units)
    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise MeshError(
            f"cannot read {str(path)!r} as a mesh ({type(exc).__name__}: {exc}); "
            "use an STL, OBJ, PLY, OFF or GLB file"
        ) from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(
            f"{str(path)!r} holds no triangle mesh (got {type(loaded).__name__}); "
            "export a surface mesh (STL, OBJ, PLY, OFF or GLB)"
        )
    vertices = np.asarray(loaded.vertices, dtype=np.float64)
    faces = np.asarray(loaded.faces, dtype=np.int64)
    del loaded
    return clean_mesh(vertices * scale, faces, source=str(path), units=units)


def clean_mesh(
    vertices: np.ndarray,
    faces: np.ndarray,
    source: str = "mesh",
    units: str = "m",
) -> trimesh.Trimesh:
    """Validate and clean raw mesh arrays already scaled to metres.

    Args:
        vertices: (V, 3) float, metres.
        faces: (F, 3) int indices.
        source: Name of the mesh for messages.
        units: The units the caller read the file in, for hints in messages.

    Returns:
        The cleaned mesh (see :func:`load_object`).

    Raises:
        MeshError: empty, NaN/inf vertices, bad indices, only zero-area faces, wrong size.
    """
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64)
    if len(faces) == 0 or len(vertices) == 0 or faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshError(
            f"{source} has no triangle faces ({len(vertices)} vertices); "
            "export a surface mesh, not a point cloud or an empty file"
        )
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(f"{source} has face indices outside its vertex list; re-export it")
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.reshape(-1)] = True
    if not np.isfinite(vertices[used]).all():
        raise MeshError(
            f"{source} has NaN or infinite vertex coordinates; repair or re-export the mesh"
        )
    if len(faces) > MAX_FACES:
        before = len(faces)
        vertices, faces, cell_m = simplify_to_face_count(vertices, faces, MAX_FACES)
        warnings.warn(
            f"{source} has {before:,} faces; simplified to {len(faces):,} faces by vertex "
            f"clustering on a {cell_m * 1e3:.2f} mm grid (limit {MAX_FACES:,})",
            MeshRepairWarning,
            stacklevel=2,
        )
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=True, validate=False)
    mesh.update_faces(mesh.nondegenerate_faces(height=1e-12))
    if len(mesh.faces) == 0:
        raise MeshError(
            f"{source} has only zero-area (degenerate) faces; it has no surface to grasp"
        )
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    _check_size(mesh, source, units)
    mesh = _drop_debris(mesh, source)
    trimesh.repair.fix_winding(mesh)
    _orient_outward(mesh)
    if not mesh.is_watertight:
        mesh = close_holes(mesh, source)
        _orient_outward(mesh)  # exact now that every body is closed
    return mesh


def close_holes(mesh: trimesh.Trimesh, source: str = "mesh") -> trimesh.Trimesh:
    """Close every hole of an open mesh, with a :class:`MeshRepairWarning` that says how.

    The boundary (edges of one face) is split into closed loops; a loop of three vertices
    becomes one triangle, a longer one a fan of triangles from a new vertex at the mean of
    its vertices. The new faces run against the boundary's edges, so the winding stays
    consistent. A planar convex hole (a missing box face, an open bottom cut flat) is
    closed exactly; a curved or ragged one by a surface spanning it, which the warning
    asks to check.

    Args:
        mesh: A mesh with consistent winding (see :func:`clean_mesh`), metres.
        source: Name of the mesh for messages.

    Returns:
        A new watertight mesh (the input is returned unchanged if it is watertight).

    Raises:
        MeshError: edges shared by more than two faces, or holes this cannot close.
    """
    if mesh.is_watertight:
        return mesh
    faces = np.asarray(mesh.faces, dtype=np.int64)
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, inverse, counts = np.unique(
        np.sort(directed, axis=1), axis=0, return_inverse=True, return_counts=True
    )
    if (counts > 2).any():
        raise MeshError(
            f"{source} is open and has {int((counts > 2).sum())} edges shared by more than "
            "two faces (non-manifold), so its holes cannot be closed; repair it in a mesh "
            "editor (e.g. MeshLab: Cleaning and Repairing > Repair non Manifold Edges, then "
            "Remeshing > Close Holes)"
        )
    boundary = directed[counts[inverse.reshape(-1)] == 1]
    loops = _boundary_loops(boundary)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    new_vertices: list[npt.NDArray[np.float64]] = []
    new_faces: list[list[int]] = []
    widest = 0.0
    for loop in loops:
        pts = vertices[loop]
        widest = max(widest, float(np.ptp(pts, axis=0).max()))
        if len(loop) == 3:  # the edges a->b run b->a in the new face
            new_faces.append([loop[2], loop[1], loop[0]])
            continue
        centre = len(vertices) + len(new_vertices)
        new_vertices.append(pts.mean(axis=0))
        nxt = np.roll(loop, -1)
        new_faces.extend([int(b), int(a), centre] for a, b in zip(loop, nxt, strict=True))
    closed = trimesh.Trimesh(
        vertices=np.vstack([vertices, *new_vertices]) if new_vertices else vertices,
        faces=np.vstack([faces, np.asarray(new_faces, dtype=np.int64)]),
        process=False,
    )
    if not (closed.is_watertight and closed.is_winding_consistent):
        raise MeshError(
            f"{source} is open and {len(loops)} hole(s) in it cannot be closed by filling "
            "each from its centre; close it in a mesh editor (e.g. MeshLab: Remeshing > "
            "Close Holes) and load it again"
        )
    warnings.warn(
        f"{source} is open (not watertight): closed {len(loops)} hole(s) "
        f"({len(boundary)} boundary edges, the widest {widest * 1e3:.3g} mm across) with "
        f"{len(new_faces)} new faces fanned from each hole's centre; check the result or "
        "close the scan in a mesh editor",
        MeshRepairWarning,
        stacklevel=3,
    )
    return closed


def _boundary_loops(edges: npt.NDArray[np.int64]) -> list[npt.NDArray[np.int64]]:
    """Split directed boundary edges into closed vertex loops (each edge used once).

    A vertex where two holes touch has two outgoing edges; either continues a loop, and
    every loop still closes (each boundary vertex has as many edges in as out).

    Raises:
        MeshError: an edge has no continuation (the winding is not consistent there).
    """
    outgoing: dict[int, list[int]] = {}
    for i, a in enumerate(edges[:, 0].tolist()):
        outgoing.setdefault(a, []).append(i)
    used = np.zeros(len(edges), dtype=bool)
    loops: list[npt.NDArray[np.int64]] = []
    for first in range(len(edges)):
        if used[first]:
            continue
        start = int(edges[first, 0])
        loop = [start]
        edge = first
        while True:
            used[edge] = True
            head = int(edges[edge, 1])
            if head == start:
                break
            loop.append(head)
            free = [e for e in outgoing.get(head, []) if not used[e]]
            if not free:
                raise MeshError(
                    "a hole's boundary does not close (inconsistent winding); repair the "
                    "mesh in a mesh editor (e.g. MeshLab: Remeshing > Close Holes)"
                )
            edge = free[0]
        loops.append(np.asarray(loop, dtype=np.int64))
    return loops


def _check_size(mesh: trimesh.Trimesh, source: str, units: str) -> None:
    extents = mesh.extents
    diagonal = float(np.linalg.norm(extents))
    if diagonal > MAX_OBJECT_SIZE_M:
        hint = {
            "m": "did you mean --units mm? (object_units='mm' in gym.make)",
            "cm": "did you mean --units mm? (object_units='mm' in gym.make)",
        }.get(units, "scale the mesh down")
        raise MeshError(
            f"{source} is {diagonal:.3g} m across in units {units!r}, over the "
            f"{MAX_OBJECT_SIZE_M:g} m limit of a graspable object; {hint}"
        )
    if float(extents.max()) < MIN_OBJECT_SIZE_M:
        hint = {
            "mm": "did you mean --units m? (object_units='m' in gym.make)",
            "cm": "did you mean --units m? (object_units='m' in gym.make)",
        }.get(units, "check the units (--units cm or mm make it smaller, not larger)")
        raise MeshError(
            f"{source} is only {float(extents.max()) * 1e3:.3g} mm long in units {units!r}, "
            f"under the {MIN_OBJECT_SIZE_M * 1e3:g} mm minimum; {hint}"
        )


def _body_labels(mesh: trimesh.Trimesh) -> np.ndarray:
    """(F,) int body label of each face (faces connected through shared edges)."""
    labels = trimesh.graph.connected_component_labels(
        mesh.face_adjacency, node_count=len(mesh.faces)
    )
    return np.asarray(labels, dtype=np.int64)


def _drop_debris(mesh: trimesh.Trimesh, source: str) -> trimesh.Trimesh:
    labels = _body_labels(mesh)
    n_bodies = int(labels.max()) + 1
    if n_bodies == 1:
        return mesh
    area = np.bincount(labels, weights=mesh.area_faces, minlength=n_bodies)
    keep_body = area >= DEBRIS_AREA_FRACTION * area.sum()
    dropped = int((~keep_body).sum())
    kept = int(keep_body.sum())
    if dropped:
        mesh.update_faces(keep_body[labels])
        mesh.remove_unreferenced_vertices()
        warnings.warn(
            f"{source}: dropped {dropped} small separate fragment(s) with "
            f"{area[~keep_body].sum() / area.sum():.2%} of the surface area",
            MeshRepairWarning,
            stacklevel=3,
        )
    if kept > 1:
        warnings.warn(
            f"{source} has {kept} separate bodies; all are kept and treated as one rigid object",
            MeshRepairWarning,
            stacklevel=3,
        )
    return mesh


def _orient_outward(mesh: trimesh.Trimesh) -> None:
    """Flip every body whose signed volume about its own centroid is negative."""
    labels = _body_labels(mesh)
    n_bodies = int(labels.max()) + 1
    tri = mesh.triangles
    centroid = np.zeros((n_bodies, 3))
    area = mesh.area_faces
    for axis in range(3):
        centroid[:, axis] = np.bincount(
            labels, weights=area * tri[:, :, axis].mean(axis=1), minlength=n_bodies
        )
    centroid /= np.maximum(np.bincount(labels, weights=area, minlength=n_bodies), 1e-300)[:, None]
    rel = tri - centroid[labels][:, None, :]
    signed = np.einsum("ij,ij->i", rel[:, 0], np.cross(rel[:, 1], rel[:, 2]))
    flip_body = np.bincount(labels, weights=signed, minlength=n_bodies) < 0
    flip = flip_body[labels]
    if flip.any():
        faces = mesh.faces.copy()
        faces[flip] = faces[flip][:, ::-1]
        mesh.faces = faces


def _read_binary_stl(path: Path, count: int) -> np.ndarray:
    """(3 * count, 3) float64 corner coordinates of a binary STL's triangles."""
    record = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attr", "<u2")])
    with path.open("rb") as handle:
        handle.seek(84)
        data = np.fromfile(handle, dtype=record, count=count)
    if len(data) != count:
        raise MeshError(f"binary STL {str(path)!r} is truncated; export it again")
    return data["corners"].reshape(-1, 3).astype(np.float64)


def declared_face_count(path: Path) -> int | None:
    """Face count from the header of a binary STL, PLY or OFF file without loading it.

    Returns:
        The declared number of faces, or ``None`` if the format does not say cheaply.
    """
    suffix = path.suffix.lower()
    try:
        with path.open("rb") as handle:
            head = handle.read(4096)
    except OSError:
        return None
    if suffix == ".stl" and len(head) >= 84:
        count = int(np.frombuffer(head[80:84], dtype="<u4")[0])
        if 84 + 50 * count == path.stat().st_size:
            return count
        return None
    text = head.decode("latin-1")
    if suffix == ".ply":
        match = re.search(r"^element\s+face\s+(\d+)", text, re.MULTILINE)
        return int(match.group(1)) if match else None
    if suffix == ".off":
        lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
        if lines and lines[0].strip().startswith("OFF"):
            rest = lines[0].strip()[3:].split() or (lines[1].split() if len(lines) > 1 else [])
            if len(rest) >= 2 and rest[1].isdigit():
                return int(rest[1])
    return None


def mesh_report(mesh: trimesh.Trimesh) -> dict[str, Any]:
    """Plain-JSON summary of a mesh in the CLI's units (mm).

    Returns:
        ``vertices``, ``faces``, ``bodies``, ``watertight``, ``extents_mm``,
        ``area_mm2`` and ``volume_mm3`` (``None`` unless watertight).
    """
    watertight = bool(mesh.is_watertight)
    return {
        "vertices": len(mesh.vertices),
        "faces": len(mesh.faces),
        "bodies": int(_body_labels(mesh).max()) + 1 if len(mesh.faces) else 0,
        "watertight": watertight,
        "extents_mm": [round(float(x) * 1e3, 3) for x in mesh.extents],
        "area_mm2": float(mesh.area) * 1e6,
        "volume_mm3": float(mesh.volume) * 1e9 if watertight else None,
    }
