"""Parallel-gripper grasps: contacts + finger direction, finger angles and gripper poses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.dmg.graph import DexterousManipulationGraph
from planners.errors import InvalidParameterError, PlanningError

#: Finger directions shorter than this after projection onto a tangent plane are degenerate.
_DEGENERATE = 1e-9


def _unit(v: npt.ArrayLike, what: str) -> npt.NDArray[np.float64]:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise PlanningError(f"{what} must be 3 finite numbers, got {v!r}")
    n = float(np.linalg.norm(a))
    if n < _DEGENERATE:
        raise PlanningError(f"{what} must be a non-zero vector, got {v!r}")
    return a / n


@dataclass(frozen=True, eq=False)
class Grasp:
    """A parallel-gripper grasp on the object, in SI units and the object frame.

    Both fingers share one orientation (symmetry of a parallel gripper), so a grasp is the
    two fingertip contacts and one finger direction.

    Attributes:
        contact_in_object: (3,) float64, principal fingertip contact, metres.
        secondary_contact_in_object: (3,) float64, secondary fingertip contact, metres.
        finger_direction_in_object: (3,) float64, unit vector along the fingers from the
            fingertip toward the gripper base (the paper's finger orientation ``q_f``).
    """

    contact_in_object: npt.NDArray[np.float64]
    secondary_contact_in_object: npt.NDArray[np.float64]
    finger_direction_in_object: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("contact_in_object", "secondary_contact_in_object"):
            a = np.asarray(getattr(self, name), dtype=np.float64).reshape(-1)
            if a.shape != (3,) or not np.all(np.isfinite(a)):
                raise PlanningError(f"{name} must be 3 finite numbers (metres), got {a!r}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        d = _unit(self.finger_direction_in_object, "finger_direction_in_object")
        d.setflags(write=False)
        object.__setattr__(self, "finger_direction_in_object", d)

    @property
    def opening_m(self) -> float:
        """Distance between the two fingertip contacts, metres."""
        return float(np.linalg.norm(self.secondary_contact_in_object - self.contact_in_object))

    def pose_in_object(self) -> npt.NDArray[np.float64]:
        """The gripper pose ``T_object_gripper`` (4x4) of this grasp, see :func:`gripper_pose`."""
        return gripper_pose(
            self.contact_in_object,
            self.secondary_contact_in_object,
            self.finger_direction_in_object,
        )


def tangent_axes(
    graph: DexterousManipulationGraph, nodes: npt.ArrayLike
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """In-plane finger axes ``(u, v)`` of nodes, (B, 3) each: angle ``phi`` is ``cos u + sin v``.

    The DMG builder's convention (:func:`planners.dmg.finger.tangent_basis`): the component
    frame's y axis projected onto the node's tangent plane, and ``v = n x u``. Every bin of
    ``node_angles`` was checked for collisions along these directions, so every conversion
    between angles and directions in the planner goes through this basis.
    """
    from planners.dmg.finger import tangent_basis

    idx = np.asarray(nodes, dtype=np.int64).reshape(-1)
    normals = graph.area_normals_in_object[graph.node_area[idx]]
    frames = graph.component_frames[graph.node_component[idx]]
    u, v = tangent_basis(normals, frames)
    return np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)


def finger_directions(
    graph: DexterousManipulationGraph, node: int, bins: npt.ArrayLike | None = None
) -> npt.NDArray[np.float64]:
    """World finger directions of angle bins at a node.

    ``d(phi) = cos(phi) u + sin(phi) v`` with the node's tangent axes (:func:`tangent_axes`:
    the component frame's y and z axes carried onto the node's tangent plane, as the DMG
    builder does); it points from the fingertip toward the gripper base.

    Args:
        graph: The DMG.
        node: Node index.
        bins: (B,) angle bins, or None for all ``K`` bins.

    Returns:
        (B, 3) float64 unit directions in the object frame.
    """
    k = graph.params.n_angles
    b = np.arange(k) if bins is None else np.asarray(bins, dtype=np.int64).reshape(-1)
    phi = b * graph.params.angle_res_rad
    u, v = tangent_axes(graph, [node])
    return np.asarray(np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v, dtype=np.float64)


def direction_to_angle(
    graph: DexterousManipulationGraph, node: int, direction: npt.ArrayLike
) -> float:
    """Angle (radians, [0, 2 pi)) of a finger direction at ``node`` (its component's angles).

    The direction is read in the node's tangent axes ``(u, v)``: ``atan2(d . v, d . u)``
    (the inverse of :func:`finger_directions`).

    Raises:
        PlanningError: If the direction is (nearly) along the node's normal.
    """
    d = _unit(direction, "finger direction")
    u, v = tangent_axes(graph, [node])
    y, z = float(d @ u[0]), float(d @ v[0])
    if np.hypot(y, z) < 1e-6:
        raise PlanningError(
            "the finger direction is along the surface normal, so it has no angle in the "
            "contact's tangent plane; give a direction tangent to the surface"
        )
    return float(np.mod(np.arctan2(z, y), 2.0 * np.pi))


def gripper_pose(
    contact_in_object: npt.ArrayLike,
    secondary_contact_in_object: npt.ArrayLike,
    finger_direction_in_object: npt.ArrayLike,
) -> npt.NDArray[np.float64]:
    """Gripper pose ``T_object_gripper`` (4x4, metres) of a grasp.

    Convention of the gripper frame: origin midway between the fingertip contacts (the TCP),
    ``x`` = closing axis from the principal toward the secondary fingertip, ``z`` = approach
    direction from the gripper base toward the fingertips (so the finger direction is
    ``-z``), ``y = z x x``. The finger direction is orthogonalised against ``x``.
    """
    p1 = np.asarray(contact_in_object, dtype=np.float64)
    p2 = np.asarray(secondary_contact_in_object, dtype=np.float64)
    x = _unit(p2 - p1, "closing axis (secondary - principal contact)")
    z = -np.asarray(finger_direction_in_object, dtype=np.float64)
    z = z - (z @ x) * x
    z = _unit(z, "approach axis (finger direction orthogonal to the closing axis)")
    y = np.cross(z, x)
    t = np.eye(4)
    t[:3, 0], t[:3, 1], t[:3, 2], t[:3, 3] = x, y, z, 0.5 * (p1 + p2)
    return t


def pose_from_position_quaternion(
    position: npt.ArrayLike, quaternion_wxyz: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """4x4 pose from a position (metres) and a unit quaternion ``(w, x, y, z)``."""
    q = np.asarray(quaternion_wxyz, dtype=np.float64).reshape(-1)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
        raise PlanningError(f"quaternion must be 4 finite numbers (w, x, y, z), got {q!r}")
    w, x, y, z = q / np.linalg.norm(q)
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    t = np.eye(4)
    t[:3, :3] = r
    t[:3, 3] = np.asarray(position, dtype=np.float64).reshape(3)
    return t


def rotation_from_columns(x_axis: npt.ArrayLike, y_axis: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """(3, 3) rotation whose columns are ``x_axis``, ``y_axis`` and their cross product.

    The envs' observations carry an orientation as its first two columns (e.g. indices 3..8
    of YumiInHand-v0's ``observation``: ``R_TCP_object``); the third is ``x × y``. The
    columns are taken as they are (not re-orthonormalised).

    Args:
        x_axis: (3,) first column.
        y_axis: (3,) second column.

    Raises:
        InvalidParameterError: If a column does not have 3 finite values.
    """
    cols = []
    for name, v in (("x_axis", x_axis), ("y_axis", y_axis)):
        a = np.asarray(v, dtype=np.float64)
        if a.size != 3 or not np.isfinite(a).all():
            raise InvalidParameterError(
                f"{name} must be 3 finite values (a rotation column), got {v!r}"
            )
        cols.append(a.reshape(3))
    x, y = cols
    return np.stack([x, y, np.cross(x, y)], axis=1)
