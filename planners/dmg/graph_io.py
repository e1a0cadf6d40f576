"""Saving and loading DMGs as versioned .npz files (no pickles, atomic writes)."""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from planners.atomic import atomic_path
from planners.dmg.graph import DexterousManipulationGraph
from planners.dmg.params import DmgParams
from planners.errors import GraphFileError, InvalidParameterError

#: Format name and version stored in every graph file.
FORMAT_NAME = "dmg-gym-graph"
FORMAT_VERSION = 1

_ARRAYS: dict[str, tuple[str, int]] = {  # name -> (dtype, ndim)
    "area_contacts_in_object": ("float64", 2),
    "area_normals_in_object": ("float64", 2),
    "area_diameters_m": ("float64", 1),
    "node_area": ("int64", 1),
    "node_angles": ("bool", 2),
    "node_component": ("int64", 1),
    "indptr": ("int64", 1),
    "indices": ("int64", 1),
    "component_frames": ("float64", 3),
}
_REBUILD = "rebuild it with `dmg-gym build`"


def save_graph(graph: DexterousManipulationGraph, path: str | os.PathLike[str]) -> Path:
    """Write a graph to ``path`` (.npz) atomically: temp file in the same folder, then rename.

    Args:
        graph: The graph.
        path: Destination; ``.npz`` is used as given (numpy does not append it here).

    Returns:
        The path written.
    """
    path = Path(path)
    meta = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "object_name": graph.object_name,
        "object_digest": graph.object_digest,
        "params": graph.params.to_dict(),
        "timings_s": graph.timings_s,
    }
    arrays: dict[str, Any] = {name: getattr(graph, name) for name in _ARRAYS}
    arrays["format"] = np.array([FORMAT_NAME])
    arrays["version"] = np.array([FORMAT_VERSION], dtype=np.int64)
    arrays["metadata_json"] = np.array([json.dumps(meta, sort_keys=True)])
    with atomic_path(path, suffix=".tmp") as tmp, tmp.open("wb") as f:
        np.savez_compressed(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    return path


def load_graph(path: str | os.PathLike[str]) -> DexterousManipulationGraph:
    """Read a graph written by :func:`save_graph` (never unpickles anything).

    Raises:
        GraphFileError: the file is missing, not a zip/npz, truncated or corrupt, not a
            dmg-gym graph, of another format version, or its arrays are inconsistent.
    """
    path = Path(path)

    def fail(what: str) -> GraphFileError:
        return GraphFileError(f"graph file {path}: {what}; {_REBUILD}")

    if not path.is_file():
        raise GraphFileError(f"graph file {path} does not exist; {_REBUILD}")
    if not zipfile.is_zipfile(path):
        raise fail("not a .npz (zip) file")
    try:
        with np.load(path, allow_pickle=False) as data:
            names = set(data.files)
            if "format" not in names or "metadata_json" not in names:
                raise fail("not a dmg-gym graph (no format field)")
            fmt = str(data["format"][0])
            if fmt != FORMAT_NAME:
                raise fail(f"format {fmt!r} is not {FORMAT_NAME!r}")
            version = int(data["version"][0]) if "version" in names else -1
            if version != FORMAT_VERSION:
                raise fail(f"format version {version} is not supported (expected {FORMAT_VERSION})")
            meta = json.loads(str(data["metadata_json"][0]))
            arrays = {}
            for name, (dtype, ndim) in _ARRAYS.items():
                if name not in names:
                    raise fail(f"array {name!r} is missing")
                arr = data[name]
                if arr.dtype != np.dtype(dtype) or arr.ndim != ndim:
                    raise fail(f"array {name!r} has dtype {arr.dtype} and {arr.ndim} dims")
                arrays[name] = np.ascontiguousarray(arr)
    except GraphFileError:
        raise
    except (ValueError, OSError, KeyError, IndexError, EOFError, zipfile.BadZipFile) as exc:
        raise fail(f"corrupt or truncated ({type(exc).__name__}: {exc})") from exc
    try:
        params = DmgParams(**meta["params"])
        graph = DexterousManipulationGraph(
            params=params,
            object_name=str(meta["object_name"]),
            object_digest=str(meta["object_digest"]),
            timings_s={str(k): float(v) for k, v in meta.get("timings_s", {}).items()},
            **arrays,
        )
    except (KeyError, TypeError, InvalidParameterError) as exc:
        raise fail(f"invalid metadata ({exc})") from exc
    _check_consistent(graph, fail)
    return graph


def _check_consistent(graph: DexterousManipulationGraph, fail: Any) -> None:
    n = graph.n_nodes
    a = graph.n_areas
    if graph.area_normals_in_object.shape != (a, 3) or graph.area_diameters_m.shape != (a,):
        raise fail("area arrays disagree in length")
    if graph.node_angles.shape != (n, graph.params.n_angles) or graph.node_component.shape != (n,):
        raise fail("node arrays disagree in length")
    if (
        graph.indptr.shape != (n + 1,)
        or graph.indptr[0] != 0
        or graph.indptr[-1] != len(graph.indices)
    ):
        raise fail("edge index pointers are inconsistent")
    if n and (graph.node_area.min() < 0 or graph.node_area.max() >= a):
        raise fail("a node refers to a missing area")
    if len(graph.indices) and (graph.indices.min() < 0 or graph.indices.max() >= n):
        raise fail("an edge refers to a missing node")
    c = graph.n_components
    if graph.component_frames.shape[1:] != (3, 3) or (
        n and (graph.node_component.min() < 0 or graph.node_component.max() >= c)
    ):
        raise fail("component arrays are inconsistent")
