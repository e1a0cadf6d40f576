"""DMG generation, in-hand search and dual-arm regrasp planning (Cruciani et al.)."""

from __future__ import annotations

from planners.errors import (
    DmgError,
    GraphFileError,
    InvalidParameterError,
    MeshError,
    PlanningError,
    UnknownObjectError,
)
from planners.graph import DexterousManipulationGraph
from planners.params import DmgParams

__all__ = [
    "DexterousManipulationGraph",
    "DmgError",
    "DmgParams",
    "GraphFileError",
    "InvalidParameterError",
    "MeshError",
    "PlanningError",
    "UnknownObjectError",
]
