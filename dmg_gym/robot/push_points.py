"""Push points of the in-hand primitives (paper Fig. 10) and the pusher's fingertip pose."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import trimesh

from planners.dmg.raycast import make_intersector
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]

#: Distance from the TCP to the end faces of the closed fingers along the gripper z
#: (approach) axis, m: the finger boxes end 6 mm beyond the fingertip centres.
FINGER_END_OFFSET = 0.006


@dataclass(frozen=True)
class PushPoint:
    """A point of the object's surface to push, object frame.

    Attributes:
        point: (3,) surface point, m.
        normal: (3,) outward unit surface normal there (push along ``-normal``).
    """

    point: FloatArray
    normal: FloatArray


def _unit(v: npt.ArrayLike, what: str) -> FloatArray:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    n = float(np.linalg.norm(a))
    if a.shape != (3,) or n < 1e-12:
        raise InvalidParameterError(f"{what} must be a non-zero 3-vector, got {v!r}")
    return a / n


def _exit_point(mesh: trimesh.Trimesh, origin: FloatArray, direction: FloatArray) -> PushPoint:
    """Farthest crossing of the ray ``origin + s direction`` (s > 0) with the surface."""
    hits, _, tri = make_intersector(mesh).intersects_location(
        origin[None, :], direction[None, :], multiple_hits=True
    )
    if len(hits) == 0:
        raise InvalidParameterError(
            "the push line does not hit the object's surface; start it inside the object "
            "(grasp centre in the object frame) and check the direction"
        )
    k = int(np.argmax((hits - origin) @ direction))
    return PushPoint(np.asarray(hits[k], np.float64), np.asarray(mesh.face_normals[tri[k]]))


def translation_push_point(
    mesh: trimesh.Trimesh, centre_in_object: npt.ArrayLike, t_in_object: npt.ArrayLike
) -> PushPoint:
    """Push point of a translation ``t`` of the grasp (Fig. 10a).

    The line from the grasp centre along the translation direction leaves the object at the
    push point; pushing there along ``-t`` slides the contacts by ``t`` on the object.

    Args:
        mesh: Object surface, object frame, m.
        centre_in_object: (3,) grasp centre (midpoint of the two contacts), object frame, m.
        t_in_object: (3,) desired contact translation, object frame (only its direction).

    Returns:
        The :class:`PushPoint` (the last crossing along the line).
    """
    c = np.asarray(centre_in_object, dtype=np.float64)
    return _exit_point(mesh, c, _unit(t_in_object, "translation"))


def rotation_push_point(
    mesh: trimesh.Trimesh,
    centre_in_object: npt.ArrayLike,
    axis_in_object: npt.ArrayLike,
    finger_in_object: npt.ArrayLike,
    angle: float,
    d_p: float,
) -> PushPoint:
    """Push point of a rotation of the object about the grasp axis (Fig. 10b).

    The line orthogonal to the finger direction (in the grasp plane), moved into the object
    by ``d_p`` along the finger direction, crosses the surface on two sides; the side is
    chosen so that a push along the inward normal there turns the object by the sign of
    ``angle`` about ``axis_in_object``.

    Args:
        mesh: Object surface, object frame, m.
        centre_in_object: (3,) grasp centre (the fixed contact), object frame, m.
        axis_in_object: (3,) grasp axis, object frame (the rotation axis).
        finger_in_object: (3,) finger (approach) direction, object frame.
        angle: Desired object rotation about ``axis_in_object``, rad (only its sign).
        d_p: Offset of the line along the finger direction, m (the lever of the push).

    Returns:
        The :class:`PushPoint`.
    """
    if angle == 0.0:
        raise InvalidParameterError("rotation angle must be non-zero to choose a push side")
    c = np.asarray(centre_in_object, dtype=np.float64)
    axis = _unit(axis_in_object, "grasp axis")
    finger = _unit(finger_in_object, "finger direction")
    finger = _unit(finger - axis * float(finger @ axis), "finger direction (orthogonal part)")
    line = np.cross(axis, finger)
    origin = c + d_p * finger
    for direction in (line, -line):
        try:
            pp = _exit_point(mesh, origin, direction)
        except InvalidParameterError:  # the line misses the object on this side
            continue
        torque = float(np.cross(pp.point - c, -pp.normal) @ axis)
        if torque * angle > 0.0:
            return pp
    raise InvalidParameterError(
        "no push point turns the object that way on this line; change d_p or the grasp"
    )


def fingertip_push_pose(
    point: npt.ArrayLike,
    direction: npt.ArrayLike,
    closing_hint: npt.ArrayLike,
    preload: float = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """TCP pose of a pusher whose closed fingers' end faces touch ``point``, fingertip first.

    The pusher's approach axis (TCP z) is the push direction, so the fingers lead and the
    gripper base stays ``FINGER_END_OFFSET`` + 23.5 mm behind the contact.

    Args:
        point: (3,) push point, world frame, m.
        direction: (3,) push direction, world frame.
        closing_hint: (3,) preferred closing axis (TCP x), world frame; made orthogonal.
        preload: Extra travel into the surface, m.

    Returns:
        ``(pos (3,), mat (3, 3))``: TCP position and rotation, world frame.
    """
    u = _unit(direction, "push direction")
    x = np.asarray(closing_hint, dtype=np.float64) - u * float(np.asarray(closing_hint) @ u)
    x = _unit(x, "closing hint (orthogonal to the push)")
    mat = np.column_stack([x, np.cross(u, x), u])
    pos = np.asarray(point, dtype=np.float64) - u * (FINGER_END_OFFSET - preload)
    return pos, mat
