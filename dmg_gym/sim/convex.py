"""Deterministic convex decomposition of a mesh (CoACD, fixed seed), cached on disk."""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import trimesh

from planners.atomic import atomic_path
from planners.errors import InvalidParameterError, MeshError

#: Environment variable overriding the cache folder.
CACHE_ENV = "DMG_GYM_CACHE_DIR"
#: Bump when the stored format or the decomposition recipe changes.
_FORMAT = 1

Hull = tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]


@dataclass(frozen=True)
class DecompositionParams:
    """CoACD settings (see its documentation).

    Attributes:
        threshold: Concavity threshold, relative to the mesh size (0.01 .. 1).
        max_hulls: Upper bound on the number of pieces (MuJoCo geoms).
        seed: CoACD's random seed; fixed so the pieces are reproducible.
    """

    threshold: float = 0.05
    max_hulls: int = 32
    seed: int = 0

    def __post_init__(self) -> None:
        if not 0.01 <= self.threshold <= 1.0:
            raise InvalidParameterError(f"threshold must be in [0.01, 1], got {self.threshold}")
        if self.max_hulls < 1:
            raise InvalidParameterError(f"max_hulls must be >= 1, got {self.max_hulls}")


def cache_dir() -> Path:
    """Folder of cached decompositions: ``$DMG_GYM_CACHE_DIR`` or the user cache dir."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env) / "convex"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "dmg-gym" / "convex"


def mesh_digest(mesh: trimesh.Trimesh, params: DecompositionParams) -> str:
    """SHA-256 hex digest of the mesh arrays and the decomposition settings."""
    h = hashlib.sha256()
    h.update(f"v{_FORMAT} {params.threshold!r} {params.max_hulls} {params.seed}".encode())
    h.update(np.ascontiguousarray(mesh.vertices, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype="<i8").tobytes())
    return h.hexdigest()


def convex_pieces(
    mesh: trimesh.Trimesh,
    params: DecompositionParams = DecompositionParams(),
    *,
    use_cache: bool = True,
) -> list[Hull]:
    """Convex pieces covering a mesh, in the mesh's frame and units.

    A convex mesh is returned as its own hull without running CoACD. Results are cached
    under :func:`cache_dir` by :func:`mesh_digest` (written atomically).

    Args:
        mesh: The object's mesh (metres, object frame).
        params: CoACD settings.
        use_cache: Read and write the on-disk cache.

    Returns:
        List of ``(vertices (k, 3) float64, faces (m, 3) int64)`` convex hulls.

    Raises:
        MeshError: The mesh is empty.
    """
    if len(mesh.faces) == 0:
        raise MeshError("cannot decompose an empty mesh; pass a mesh with faces")
    if mesh.is_convex:
        hull = mesh.convex_hull
        return [(np.asarray(hull.vertices, np.float64), np.asarray(hull.faces, np.int64))]
    path = cache_dir() / f"{mesh_digest(mesh, params)}.npz"
    if use_cache and path.is_file():
        try:
            return _read(path)
        except (OSError, ValueError, KeyError):
            pass  # a corrupt cache entry is recomputed and overwritten
    pieces = _run_coacd(mesh, params)
    if use_cache:
        _write_atomic(path, pieces)
    return pieces


def _run_coacd(mesh: trimesh.Trimesh, params: DecompositionParams) -> list[Hull]:
    import coacd  # heavy import, only when a decomposition is computed

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int32)),
        threshold=params.threshold,
        max_convex_hull=params.max_hulls,
        seed=params.seed,
    )
    out: list[Hull] = []
    for verts, faces in parts:
        hull = trimesh.Trimesh(np.asarray(verts, np.float64), np.asarray(faces)).convex_hull
        out.append((np.asarray(hull.vertices, np.float64), np.asarray(hull.faces, np.int64)))
    # order-independent of CoACD's internal ordering: sort by piece centroid
    out.sort(key=lambda h: tuple(np.round(h[0].mean(axis=0), 9)))
    return out


def _read(path: Path) -> list[Hull]:
    with np.load(path) as z:
        n = int(z["count"])
        return [(z[f"v{i}"].astype(np.float64), z[f"f{i}"].astype(np.int64)) for i in range(n)]


def _write_atomic(path: Path, pieces: list[Hull]) -> None:
    arrays: dict[str, npt.NDArray[np.generic]] = {"count": np.array(len(pieces))}
    for i, (v, f) in enumerate(pieces):
        arrays[f"v{i}"] = v
        arrays[f"f{i}"] = f
    with atomic_path(path, suffix=".tmp") as tmp, tmp.open("wb") as fh:
        np.savez(fh, **arrays)  # type: ignore[arg-type]
