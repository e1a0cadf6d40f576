"""The paper's procedure for an in-hand primitive: find push point, approach, push, leave."""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt
import trimesh

from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motions import DualArmController, MotionResult
from dmg_gym.robot.push_points import PushPoint, rotation_push_point, translation_push_point

FloatArray = npt.NDArray[np.float64]


def _frames(ctl: DualArmController, holder: Side) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Object position, object rotation (world) and holder TCP rotation in the object."""
    pos, mat = ctl.object_pose()
    tcp_mat = ctl.tracker.tcp_pose(holder)[1]
    return pos, mat, mat.T @ tcp_mat


def bounding_sphere(ctl: DualArmController, mesh: trimesh.Trimesh) -> tuple[FloatArray, float]:
    """Centre (world) and radius of a sphere about the object's bounding box, m."""
    pos, mat = ctl.object_pose()
    lo, hi = np.asarray(mesh.bounds, dtype=np.float64)
    return pos + mat @ (0.5 * (lo + hi)), 0.5 * float(np.linalg.norm(hi - lo))


def _approach_face(
    ctl: DualArmController,
    pusher: Side,
    mesh: trimesh.Trimesh,
    pp: PushPoint,
    tcp_in_obj: FloatArray,
    standoff: float,
) -> MotionResult:
    """Pusher tip first onto ``pp`` along its inward normal, round the object's sphere."""
    pos, mat = ctl.object_pose()
    return ctl.approach_push(
        pusher,
        pos + mat @ pp.point,
        -(mat @ pp.normal),
        mat @ tcp_in_obj[:, 0],
        standoff=standoff,
        avoid=bounding_sphere(ctl, mesh),
    )


def execute_translation(
    ctl: DualArmController,
    holder: Side,
    mesh: trimesh.Trimesh,
    t_in_tcp: npt.ArrayLike,
    *,
    alpha: float = 1.0,
    feedback: bool = True,
    standoff: float = 0.03,
) -> MotionResult:
    """Translate the holder's grasp by ``t_in_tcp`` with the other gripper's fingertips.

    Push point (Fig. 10a) from the grasp centre along ``t``; the pusher comes in tip first
    along the pushed face's inward normal (its end faces flush with the face, which also
    holds the object against turning in the grasp), pushes along ``-R_g t``
    (:meth:`DualArmController.translate_in_grasp`) and backs off.

    Args:
        ctl: Controller; ``holder`` grips the object.
        holder: Holding arm.
        mesh: The object's surface, object frame, m.
        t_in_tcp: (3,) contact translation in the holder's TCP frame, m.
        alpha: ECTS share of the push.
        feedback: Close the loop on the measured contact.
        standoff: Pre-contact distance of the pusher, m.

    Returns:
        The push's result, with the duration of the whole procedure.
    """
    pusher: Side = "left" if holder == "right" else "right"
    t = np.asarray(t_in_tcp, dtype=np.float64)
    tcp_in_obj = _frames(ctl, holder)[2]
    start = (ctl.principal_contact_in_object(holder), ctl.object_in_gripper(holder)[1])
    pp = translation_push_point(mesh, ctl.tcp_in_object(holder), tcp_in_obj @ t)
    a = _approach_face(ctl, pusher, mesh, pp, tcp_in_obj, standoff)
    res = ctl.translate_in_grasp(
        holder, t, alpha=alpha, feedback=feedback, reference=start if feedback else None
    )
    b = ctl.leave_push(pusher, standoff)
    return dataclasses.replace(res, duration=a.duration + res.duration + b.duration)


def execute_rotation(
    ctl: DualArmController,
    holder: Side,
    mesh: trimesh.Trimesh,
    angle: float,
    d_p: float,
    *,
    alpha: float = 1.0,
    feedback: bool = True,
    standoff: float = 0.03,
) -> MotionResult:
    """Turn the object by ``angle`` about the holder's grasp axis with an arc push.

    Push point (Fig. 10b) on the line orthogonal to the finger, ``d_p`` into the object;
    the pusher comes in tip first along the inward normal, pushes on the arc about the
    fixed contact (:meth:`DualArmController.push_rotation`) and backs off along its own
    (turned) approach axis.

    Args:
        ctl: Controller; ``holder`` grips the object.
        holder: Holding arm.
        mesh: The object's surface, object frame, m.
        angle: Object rotation about the holder's +x axis, rad.
        d_p: Lever of the push along the finger direction, m.
        alpha: ECTS share of the push.
        feedback: Close the loop on the measured rotation.
        standoff: Pre-contact distance of the pusher, m.

    Returns:
        The push's result (``contact_displacement`` = drift of the fixed contact, m), with
        ``contact_shift_in_tcp`` measured after the pusher left and the duration of the
        whole procedure.
    """
    pusher: Side = "left" if holder == "right" else "right"
    tcp_in_obj = _frames(ctl, holder)[2]
    c0 = ctl.tcp_in_object(holder)
    r0 = ctl.object_in_gripper(holder)[1]
    pp = rotation_push_point(mesh, c0, tcp_in_obj[:, 0], tcp_in_obj[:, 2], angle, d_p)
    a = _approach_face(ctl, pusher, mesh, pp, tcp_in_obj, standoff)
    res = ctl.push_rotation(holder, angle, alpha=alpha, feedback=feedback, reference=r0)
    b = ctl.leave_push(pusher, standoff)
    shift = ctl.contact_shift_in_tcp(holder, c0, r0)
    return dataclasses.replace(
        res,
        duration=a.duration + res.duration + b.duration,
        contact_shift_in_tcp=(float(shift[0]), float(shift[1]), float(shift[2])),
    )
