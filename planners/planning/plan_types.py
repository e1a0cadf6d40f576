"""Plan values: waypoints, in-hand sequences, grasps and the JSON-serialisable Plan."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.errors import PlanningError
from planners.planning.primitives import Primitive, primitive_from_dict

#: Plan kinds.
KINDS = ("in-hand", "regrasp", "infeasible")
#: Regrasp sequence names (paper Algorithm 7) and grasp names, in execution order.
SEQUENCE_NAMES = ("S0", "S2", "S1")
GRASP_NAMES = ("release_first", "grasp_second", "release_second", "grasp_first")


def _vec(v: Any) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,):
        raise PlanningError(f"expected 3 coordinates, got {v!r}")
    return (float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True)
class GraspConfig:
    """One gripper's grasp in a plan (the two fingers' configurations of the paper).

    Attributes:
        contact_m: Principal fingertip contact in the object frame, metres.
        secondary_contact_m: Secondary fingertip contact, metres.
        angle_deg: Finger angle in the principal node's component frame, degrees.
        node: Principal DMG node.
        secondary_node: Secondary DMG node.
        finger_direction: Unit finger direction (fingertip to gripper base), object frame.
    """

    contact_m: tuple[float, float, float]
    secondary_contact_m: tuple[float, float, float]
    angle_deg: float
    node: int
    secondary_node: int
    finger_direction: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "contact_m", _vec(self.contact_m))
        object.__setattr__(self, "secondary_contact_m", _vec(self.secondary_contact_m))
        object.__setattr__(self, "finger_direction", _vec(self.finger_direction))
        if not math.isfinite(self.angle_deg):
            raise PlanningError("angle_deg must be finite")

    @property
    def contact_in_object(self) -> npt.NDArray[np.float64]:
        """(3,) principal contact, metres."""
        return np.asarray(self.contact_m)

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "contact_m": list(self.contact_m),
            "secondary_contact_m": list(self.secondary_contact_m),
            "angle_deg": self.angle_deg,
            "node": self.node,
            "secondary_node": self.secondary_node,
            "finger_direction": list(self.finger_direction),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GraspConfig:
        """Inverse of :meth:`to_dict`."""
        return cls(
            contact_m=d["contact_m"],
            secondary_contact_m=d["secondary_contact_m"],
            angle_deg=float(d["angle_deg"]),
            node=int(d["node"]),
            secondary_node=int(d["secondary_node"]),
            finger_direction=d["finger_direction"],
        )


#: A waypoint has the same fields as a grasp: where both fingertips are, at which angle.
Waypoint = GraspConfig


@dataclass(frozen=True)
class InHandSequence:
    """An in-hand motion: the visited configurations and the simplified primitives.

    Attributes:
        path: Waypoints, first = start, last = goal; consecutive waypoints differ by one
            unsimplified primitive (a rotation at one node, or a slide to a DMG neighbour).
        primitives: The simplified primitive sequence (rotations, translations).
    """

    path: tuple[Waypoint, ...] = ()
    primitives: tuple[Primitive, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "path": [w.to_dict() for w in self.path],
            "primitives": [p.to_dict() for p in self.primitives],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> InHandSequence:
        """Inverse of :meth:`to_dict`."""
        return cls(
            tuple(Waypoint.from_dict(w) for w in d.get("path", [])),
            tuple(primitive_from_dict(p) for p in d.get("primitives", [])),
        )


@dataclass(frozen=True)
class Plan:
    """The result of a planning query.

    Attributes:
        kind: ``"in-hand"``, ``"regrasp"`` or ``"infeasible"``.
        reason: Why the plan is infeasible (or a short note), human readable.
        planning_time_s: Wall time of the query, seconds.
        angle_strategy: The angle strategy used.
        in_hand: For ``in-hand``: the in-hand sequence (path and primitives).
        sequences: For ``regrasp``: ``S0`` (first gripper to its release), ``S2`` (second
            gripper from its grasp to its release), ``S1`` (first gripper from its regrasp
            to the goal); each possibly empty.
        grasps: For ``regrasp``: ``release_first``, ``grasp_second``, ``release_second``,
            ``grasp_first``.
    """

    kind: str
    reason: str = ""
    planning_time_s: float = 0.0
    angle_strategy: str = "fewest-rotations"
    in_hand: InHandSequence = field(default_factory=InHandSequence)
    sequences: dict[str, InHandSequence] = field(default_factory=dict)
    grasps: dict[str, GraspConfig] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise PlanningError(f"plan kind must be one of {KINDS}, got {self.kind!r}")
        if self.kind == "regrasp" and (
            set(self.sequences) != set(SEQUENCE_NAMES) or set(self.grasps) != set(GRASP_NAMES)
        ):
            raise PlanningError("a regrasp plan needs sequences S0, S2, S1 and all four grasps")

    @property
    def path(self) -> tuple[Waypoint, ...]:
        """Waypoints of an in-hand plan."""
        return self.in_hand.path

    @property
    def primitives(self) -> tuple[Primitive, ...]:
        """Primitives of an in-hand plan."""
        return self.in_hand.primitives

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (metres, degrees)."""
        d: dict[str, Any] = {
            "kind": self.kind,
            "reason": self.reason,
            "planning_time_s": self.planning_time_s,
            "angle_strategy": self.angle_strategy,
        }
        if self.kind == "in-hand":
            d.update(self.in_hand.to_dict())
        if self.kind == "regrasp":
            d["sequences"] = {k: self.sequences[k].to_dict() for k in SEQUENCE_NAMES}
            d["grasps"] = {k: self.grasps[k].to_dict() for k in GRASP_NAMES}
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Plan:
        """Inverse of :meth:`to_dict`."""
        kind = d.get("kind")
        if kind not in KINDS:
            raise PlanningError(f"not a plan: kind {kind!r} is not one of {KINDS}")
        return cls(
            kind=str(kind),
            reason=str(d.get("reason", "")),
            planning_time_s=float(d.get("planning_time_s", 0.0)),
            angle_strategy=str(d.get("angle_strategy", "fewest-rotations")),
            in_hand=InHandSequence.from_dict(d) if kind == "in-hand" else InHandSequence(),
            sequences={k: InHandSequence.from_dict(v) for k, v in d.get("sequences", {}).items()},
            grasps={k: GraspConfig.from_dict(v) for k, v in d.get("grasps", {}).items()},
        )
