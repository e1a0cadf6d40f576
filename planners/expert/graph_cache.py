"""On-disk DMG cache of the expert: ``<cache>/dmg-gym/graphs/<digest>-<params-hash>.npz``."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from pathlib import Path

import trimesh

from planners.dmg.build import build_dmg, mesh_digest
from planners.dmg.graph import DexterousManipulationGraph
from planners.dmg.graph_io import load_graph, save_graph
from planners.dmg.params import DmgParams
from planners.errors import GraphFileError


def graphs_dir() -> Path:
    """Folder of cached graphs: ``$XDG_CACHE_HOME/dmg-gym/graphs`` (or ``~/.cache/...``)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "dmg-gym" / "graphs"


def params_hash(params: DmgParams) -> str:
    """First 16 hex digits of the SHA-256 of the parameters' sorted JSON (SI units)."""
    blob = json.dumps(params.to_dict(), sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def graph_cache_path(mesh: trimesh.Trimesh, params: DmgParams) -> Path:
    """Cache file of the DMG of ``mesh`` built with ``params``."""
    return graphs_dir() / f"{mesh_digest(mesh)}-{params_hash(params)}.npz"


def load_or_build_graph(
    mesh: trimesh.Trimesh,
    params: DmgParams,
    name: str,
    prebuilt: DexterousManipulationGraph | None = None,
) -> tuple[DexterousManipulationGraph, Path]:
    """The DMG of ``mesh``: read from the cache, else ``prebuilt`` or a fresh build, saved.

    Args:
        mesh: Object mesh, metres (the one the graph is built from).
        params: DMG parameters (part of the cache key with the mesh digest).
        name: Object name stored in a freshly built graph.
        prebuilt: A graph already built from ``mesh`` and ``params`` (e.g. the env's); used
            instead of building when the cache has no entry. Ignored if its digest or
            parameters differ.

    Returns:
        ``(graph, cache path)``. The file is written atomically (``save_graph``); a stale or
        corrupt entry is rebuilt, and a read-only cache only costs the rebuild.
    """
    path = graph_cache_path(mesh, params)
    if path.is_file():
        with contextlib.suppress(GraphFileError):
            return load_graph(path), path
    digest = mesh_digest(mesh)
    if prebuilt is not None and prebuilt.object_digest == digest and prebuilt.params == params:
        graph = prebuilt
    else:
        graph = build_dmg(mesh, params, name)
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        save_graph(graph, path)
    return graph, path
