"""Simulation of the YuMi scene with an object: object bodies, convex pieces, scene building."""

from __future__ import annotations

from dmg_gym.sim.convex import DecompositionParams, convex_pieces
from dmg_gym.sim.object_body import OBJECT_BODY, ObjectPhysics, add_object, object_geometry
from dmg_gym.sim.scene import build_scene, scene_spec

__all__ = [
    "OBJECT_BODY",
    "DecompositionParams",
    "ObjectPhysics",
    "add_object",
    "build_scene",
    "convex_pieces",
    "object_geometry",
    "scene_spec",
]
