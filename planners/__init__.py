"""DMG generation, in-hand search and dual-arm regrasp planning (Cruciani et al.).

The layers, lowest first: :mod:`planners.dmg` builds the graph from a mesh,
:mod:`planners.mesh` loads and cleans meshes, :mod:`planners.planning` searches it
(in-hand paths, angle sequences, primitives, regrasps), :mod:`planners.viz` draws graphs
and plans, and :mod:`planners.expert` is the DMG expert policy of ``YumiInHand-v0``.

The names below are the library's public API; they load on first use, so that importing
``planners.errors`` does not compile the DMG kernels::

    from planners import DmgParams, build_dmg, load_object, plan
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from planners.errors import (
    DmgError,
    GraphFileError,
    InvalidParameterError,
    MeshError,
    PlanningError,
    UnknownObjectError,
)

if TYPE_CHECKING:
    from planners.dmg.build import build_dmg
    from planners.dmg.graph import DexterousManipulationGraph
    from planners.dmg.graph_io import load_graph, save_graph
    from planners.dmg.params import DmgParams
    from planners.mesh.io import load_object
    from planners.planning.context import PlannerContext
    from planners.planning.plan import plan
    from planners.planning.plan_types import GraspConfig, Plan

#: Public name -> the module that defines it.
_LAZY = {
    "DexterousManipulationGraph": "planners.dmg.graph",
    "DmgParams": "planners.dmg.params",
    "build_dmg": "planners.dmg.build",
    "load_graph": "planners.dmg.graph_io",
    "save_graph": "planners.dmg.graph_io",
    "load_object": "planners.mesh.io",
    "PlannerContext": "planners.planning.context",
    "plan": "planners.planning.plan",
    "GraspConfig": "planners.planning.plan_types",
    "Plan": "planners.planning.plan_types",
}

__all__ = [
    "DexterousManipulationGraph",
    "DmgError",
    "DmgParams",
    "GraphFileError",
    "GraspConfig",
    "InvalidParameterError",
    "MeshError",
    "Plan",
    "PlannerContext",
    "PlanningError",
    "UnknownObjectError",
    "build_dmg",
    "load_graph",
    "load_object",
    "plan",
    "save_graph",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'planners' has no attribute {name!r}")
