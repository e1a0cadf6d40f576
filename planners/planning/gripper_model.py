"""Gripper volumes (finger and base boxes) and an exact OBB/OBB separating-axis test."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.errors import PlanningError
from planners.mesh.gripper_limits import (
    BASE_FACE_BEHIND_TCP_M as BASE_FACE_BEHIND_TCP_M,
)
from planners.mesh.gripper_limits import MAX_GRASP_OPENING_M as MAX_GRASP_OPENING_M
from planners.mesh.gripper_limits import MIN_GRASP_OPENING_M as MIN_GRASP_OPENING_M
from planners.planning.grasp import Grasp

#: Deepest the object may reach behind the TCP, m: 3 mm before the base face (the env's
#: grasp candidates, its slides and the expert's in-hand search keep to it).
REAR_CLEARANCE_M = BASE_FACE_BEHIND_TCP_M - 0.003


@dataclass(frozen=True)
class GripperGeometry:
    """Simple volumes of a parallel gripper, metres.

    Attributes:
        finger_length_m: Finger length along the finger direction (the DMG's ``l_f``).
        finger_thickness_m: Finger size along the closing axis (2 x the DMG finger radius).
        finger_width_m: Finger size across the closing axis.
        base_closing_m: Gripper base size along the closing axis.
        base_width_m: Gripper base size across the closing axis.
        base_depth_m: Gripper base size along the finger direction, behind the fingers.
    """

    finger_length_m: float = 0.040
    finger_thickness_m: float = 0.006
    finger_width_m: float = 0.020
    base_closing_m: float = 0.060
    base_width_m: float = 0.050
    base_depth_m: float = 0.080


@dataclass(frozen=True)
class Obb:
    """An oriented box: centre (3,), rotation (3, 3) with the box axes as columns, half sizes."""

    center: npt.NDArray[np.float64]
    axes: npt.NDArray[np.float64]
    half: npt.NDArray[np.float64]


@dataclass(frozen=True)
class GripperBoxes:
    """The three boxes (principal finger, secondary finger, base) of ``N`` grippers.

    All boxes of one gripper share its orientation (the gripper frame), so a batch is the
    rotations, the box centres and the (shared) half sizes.

    Attributes:
        axes: (N, 3, 3) float64, gripper rotations ``R_object_gripper`` (axes as columns).
        centers: (N, 3, 3) float64, ``centers[i, j]`` is the centre of box ``j`` of gripper
            ``i`` in the object frame, metres (j: principal finger, secondary finger, base).
        half: (3, 3) float64, half sizes of box ``j`` along the gripper axes, metres.
    """

    axes: npt.NDArray[np.float64]
    centers: npt.NDArray[np.float64]
    half: npt.NDArray[np.float64]


def _unit_rows(v: npt.NDArray[np.float64], what: str) -> npt.NDArray[np.float64]:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(norm < 1e-9):
        raise PlanningError(f"{what} is degenerate (zero length) for some grasp")
    return np.asarray(v / norm, dtype=np.float64)


def gripper_boxes_batch(
    contacts_in_object: npt.ArrayLike,
    secondary_contacts_in_object: npt.ArrayLike,
    finger_directions_in_object: npt.ArrayLike,
    geom: GripperGeometry,
) -> GripperBoxes:
    """Boxes of ``N`` grippers, vectorised.

    Same frame as :func:`planners.planning.grasp.gripper_pose`.

    Args:
        contacts_in_object: (N, 3) principal contacts, metres.
        secondary_contacts_in_object: (N, 3) secondary contacts, metres.
        finger_directions_in_object: (N, 3) finger directions (fingertip toward base).
        geom: Gripper volumes.

    Raises:
        PlanningError: Coincident contacts or a finger direction along the closing axis.
    """
    p1 = np.asarray(contacts_in_object, dtype=np.float64).reshape(-1, 3)
    p2 = np.asarray(secondary_contacts_in_object, dtype=np.float64).reshape(-1, 3)
    fd = np.asarray(finger_directions_in_object, dtype=np.float64).reshape(-1, 3)
    fd = _unit_rows(fd, "finger direction")
    x = _unit_rows(p2 - p1, "closing axis (secondary - principal contact)")
    z = -fd
    z = z - np.einsum("ij,ij->i", z, x)[:, None] * x
    z = _unit_rows(z, "approach axis (finger direction orthogonal to the closing axis)")
    y = np.cross(z, x)
    axes = np.stack([x, y, z], axis=2)
    d = -z
    ft = 0.5 * geom.finger_thickness_m
    lf = geom.finger_length_m
    centers = np.stack(
        [
            p1 - ft * x + 0.5 * lf * d,
            p2 + ft * x + 0.5 * lf * d,
            0.5 * (p1 + p2) + (lf + 0.5 * geom.base_depth_m) * d,
        ],
        axis=1,
    )
    half_f = [ft, 0.5 * geom.finger_width_m, 0.5 * lf]
    half_b = [0.5 * geom.base_closing_m, 0.5 * geom.base_width_m, 0.5 * geom.base_depth_m]
    return GripperBoxes(axes, centers, np.array([half_f, half_f, half_b], dtype=np.float64))


def gripper_boxes(grasp: Grasp, geom: GripperGeometry) -> list[Obb]:
    """The three boxes (two fingers, base) of a gripper holding ``grasp``, object frame.

    The fingers lie just outside the contacts along the closing axis and extend from the
    fingertips along the finger direction; the base sits behind them.
    """
    b = grasp_boxes(grasp, geom)
    return [Obb(b.centers[0, j], b.axes[0], b.half[j]) for j in range(3)]


def sat_overlap(
    axes_a: npt.NDArray[np.float64],
    centers_a: npt.NDArray[np.float64],
    half_a: npt.NDArray[np.float64],
    axes_b: npt.NDArray[np.float64],
    centers_b: npt.NDArray[np.float64],
    half_b: npt.NDArray[np.float64],
    margin_m: float = 0.0,
) -> npt.NDArray[np.bool_]:
    """Exact separating-axis test (15 axes) of box sets sharing a rotation per set, batched.

    Set ``a`` of item ``i`` is ``J`` boxes with rotation ``axes_a[i]``, centres
    ``centers_a[i]`` and half sizes ``half_a``; likewise set ``b`` with ``L`` boxes. Leading
    dimensions broadcast.

    Args:
        axes_a: (..., 3, 3) rotations (box axes as columns).
        centers_a: (..., J, 3) box centres.
        half_a: (J, 3) half sizes.
        axes_b: (..., 3, 3).
        centers_b: (..., L, 3).
        half_b: (L, 3).
        margin_m: The boxes are grown by this (separation must exceed it), metres.

    Returns:
        (..., J, L) bool, True where box ``j`` of ``a`` and box ``l`` of ``b`` overlap.
    """
    ea = np.swapaxes(axes_a, -1, -2)  # (..., 3, 3) rows = axes
    eb = np.swapaxes(axes_b, -1, -2)
    ea_b, eb_b = np.broadcast_arrays(ea, eb)
    cr = np.cross(ea_b[..., :, None, :], eb_b[..., None, :, :])  # (..., 3, 3, 3)
    cr = cr.reshape((*cr.shape[:-3], 9, 3))
    norm = np.linalg.norm(cr, axis=-1, keepdims=True)
    usable = norm[..., 0] > 1e-9  # parallel edges give no axis
    cr = cr / np.where(norm > 1e-9, norm, 1.0)
    ax = np.concatenate([ea_b, eb_b, cr], axis=-2)  # (..., 15, 3)
    ok_axis = np.concatenate([np.ones((*usable.shape[:-1], 6), dtype=bool), usable], axis=-1)
    pa = np.abs(np.einsum("...kj,...ij->...ki", ax, ea_b))  # (..., 15, 3) axis in a's frame
    pb = np.abs(np.einsum("...kj,...ij->...ki", ax, eb_b))
    ra = np.einsum("...ki,ji->...jk", pa, half_a)  # (..., J, 15)
    rb = np.einsum("...ki,li->...lk", pb, half_b)  # (..., L, 15)
    delta = centers_b[..., None, :, :] - centers_a[..., :, None, :]  # (..., J, L, 3)
    dist = np.abs(np.einsum("...jlc,...kc->...jlk", delta, ax))  # (..., J, L, 15)
    sep = dist > ra[..., :, None, :] + rb[..., None, :, :] + margin_m
    sep &= ok_axis[..., None, None, :]
    return np.asarray(~sep.any(axis=-1), dtype=bool)


def obb_overlap(a: Obb, b: Obb, margin_m: float = 0.0) -> bool:
    """Exact separating-axis test of two oriented boxes (15 axes), grown by ``margin_m``."""
    hit = sat_overlap(
        np.asarray(a.axes, dtype=np.float64),
        np.asarray(a.center, dtype=np.float64)[None],
        np.asarray(a.half, dtype=np.float64)[None],
        np.asarray(b.axes, dtype=np.float64),
        np.asarray(b.center, dtype=np.float64)[None],
        np.asarray(b.half, dtype=np.float64)[None],
        margin_m,
    )
    return bool(hit[0, 0])


def boxes_collide(a: GripperBoxes, b: GripperBoxes, margin_m: float = 0.0) -> npt.NDArray[np.bool_]:
    """(N,) bool: whether gripper ``i`` of ``a`` overlaps gripper ``i`` of ``b`` (broadcast).

    Either batch may hold a single gripper, which is then tested against every gripper of
    the other.
    """
    hit = sat_overlap(a.axes, a.centers, a.half, b.axes, b.centers, b.half, margin_m)
    return np.asarray(hit.any(axis=(-1, -2)), dtype=bool)


def grasp_boxes(grasp: Grasp, geom: GripperGeometry) -> GripperBoxes:
    """The boxes of one gripper holding ``grasp`` as a batch of one."""
    return gripper_boxes_batch(
        grasp.contact_in_object[None],
        grasp.secondary_contact_in_object[None],
        grasp.finger_direction_in_object[None],
        geom,
    )


def grippers_collide(
    a: Grasp, b: Grasp, geom: GripperGeometry | None = None, margin_m: float = 0.0
) -> bool:
    """Whether two grippers holding grasps ``a`` and ``b`` overlap (any box pair)."""
    geom = geom or GripperGeometry()
    return bool(boxes_collide(grasp_boxes(a, geom), grasp_boxes(b, geom), margin_m)[0])
