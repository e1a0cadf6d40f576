"""Gripper volumes (finger and base boxes) and an exact OBB/OBB separating-axis test."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.grasp import Grasp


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


def gripper_boxes(grasp: Grasp, geom: GripperGeometry) -> list[Obb]:
    """The three boxes (two fingers, base) of a gripper holding ``grasp``, object frame.

    The fingers lie just outside the contacts along the closing axis and extend from the
    fingertips along the finger direction; the base sits behind them.
    """
    t = grasp.pose_in_object()
    r = t[:3, :3]
    x, d = r[:, 0], -r[:, 2]
    ft = 0.5 * geom.finger_thickness_m
    half_f = np.array([ft, 0.5 * geom.finger_width_m, 0.5 * geom.finger_length_m])
    p1, p2 = grasp.contact_in_object, grasp.secondary_contact_in_object
    boxes = [
        Obb(p1 - ft * x + 0.5 * geom.finger_length_m * d, r, half_f),
        Obb(p2 + ft * x + 0.5 * geom.finger_length_m * d, r, half_f),
    ]
    base_c = t[:3, 3] + (geom.finger_length_m + 0.5 * geom.base_depth_m) * d
    half_b = 0.5 * np.array([geom.base_closing_m, geom.base_width_m, geom.base_depth_m])
    boxes.append(Obb(base_c, r, half_b))
    return boxes


def obb_overlap(a: Obb, b: Obb, margin_m: float = 0.0) -> bool:
    """Exact separating-axis test of two oriented boxes (15 axes), grown by ``margin_m``."""
    axes = [a.axes[:, i] for i in range(3)] + [b.axes[:, i] for i in range(3)]
    for i, j in itertools.product(range(3), range(3)):
        c = np.cross(a.axes[:, i], b.axes[:, j])
        if np.linalg.norm(c) > 1e-9:
            axes.append(c / np.linalg.norm(c))
    delta = b.center - a.center
    for ax in axes:
        ra = float(np.sum(a.half * np.abs(a.axes.T @ ax)))
        rb = float(np.sum(b.half * np.abs(b.axes.T @ ax)))
        if abs(float(delta @ ax)) > ra + rb + margin_m:
            return False
    return True


def grippers_collide(
    a: Grasp, b: Grasp, geom: GripperGeometry | None = None, margin_m: float = 0.0
) -> bool:
    """Whether two grippers holding grasps ``a`` and ``b`` overlap (any box pair)."""
    geom = geom or GripperGeometry()
    boxes_a, boxes_b = gripper_boxes(a, geom), gripper_boxes(b, geom)
    return any(obb_overlap(p, q, margin_m) for p in boxes_a for q in boxes_b)
