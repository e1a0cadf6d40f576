"""Geometry of in-hand pushes: push points (paper Fig. 10), goal checks, finger clearance.

Frames: ``G`` is the holding gripper's TCP frame of a grasp (planners convention: ``x`` the
closing axis from the principal to the secondary fingertip, ``z`` the approach direction from
the gripper base to the fingertips, origin between the fingertips); ``O`` the object frame.
The grasp plane is the ``yz`` plane of ``G``. Lengths in metres.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dmg_gym.envs.common.object_cache import EnvObject

# The gripper's limits live with its model, where the mesh-level holdability test of
# planners.mesh.holdable reads them too.
from planners.planning.gripper_model import BASE_FACE_BEHIND_TCP_M as BASE_FACE_BEHIND_TCP_M
from planners.planning.gripper_model import MAX_GRASP_OPENING_M as MAX_GRASP_OPENING_M

FloatArray = npt.NDArray[np.float64]


def last_exit(
    obj: EnvObject, origin_in_object: FloatArray, direction_in_object: FloatArray
) -> tuple[FloatArray, FloatArray] | None:
    """Farthest point where a ray leaves the object, and the outward normal there.

    Args:
        obj: The env object.
        origin_in_object: (3,) ray origin, object frame, m.
        direction_in_object: (3,) unit direction, object frame.

    Returns:
        ``(point (3,), normal (3,))`` in the object frame, or ``None`` if the ray never exits.
    """
    hits = obj.ctx.rays.cast(origin_in_object[None], direction_in_object[None])
    idx = np.flatnonzero(hits.exits)
    if idx.size == 0:
        return None
    i = int(idx[-1])
    return np.array(hits.point[i]), np.array(hits.face_normal[i])


def translation_push_point(
    obj: EnvObject, pose_in_object: FloatArray, t_in_grasp: FloatArray
) -> tuple[FloatArray, FloatArray] | None:
    """Push point of a translation (Fig. 10a): the line from the grasp centre along ``t``.

    The pusher pushes the object along ``-t`` so that the fingertips slide by ``+t`` on it.

    Returns:
        ``(point, outward normal)`` in the object frame, or ``None``.
    """
    d = pose_in_object[:3, :3] @ (t_in_grasp / np.linalg.norm(t_in_grasp))
    return last_exit(obj, pose_in_object[:3, 3], d)


def rotation_push_point(
    obj: EnvObject, pose_in_object: FloatArray, gamma_rad: float, offset_m: float
) -> tuple[FloatArray, FloatArray] | None:
    """Push point of a rotation: on the face toward the pusher (``+z_G``), off the grasp line.

    The line parallel to the approach axis ``z_G``, moved by ``sign(gamma) offset_m`` along
    ``y_G`` (the variant of Fig. 10b used here: the pusher stays on its own side of the
    object), meets the surface at the push point; pushing there along ``-z_G`` turns the
    object by ``-gamma`` about ``x_G`` (the finger turns by ``+gamma`` on the object).

    Returns:
        ``(point, outward normal)`` in the object frame, or ``None``.
    """
    r = pose_in_object[:3, :3]
    origin = pose_in_object[:3, 3] + r[:, 1] * (np.sign(gamma_rad) * offset_m)
    return last_exit(obj, origin, r[:, 2])


def rear_clear_after(
    obj: EnvObject,
    pose_in_object: FloatArray,
    t_in_grasp: FloatArray,
    gamma_rad: float,
    clearance_m: float,
) -> bool:
    """Whether the object stays ``clearance_m`` in front of the base after the in-hand motion.

    The object moves by ``-t`` in ``G`` and turns by ``-gamma`` about the principal contact's
    ``x_G`` axis (approximated by the TCP axis).
    """
    v = (obj.hull_vertices - pose_in_object[:3, 3]) @ pose_in_object[:3, :3]
    c, s = np.cos(-gamma_rad), np.sin(-gamma_rad)
    z = s * v[:, 1] + c * v[:, 2]
    return bool((z - t_in_grasp[2]).min() >= -clearance_m)


def contact_stays_on_face(
    obj: EnvObject,
    pose_in_object: FloatArray,
    t_in_grasp: FloatArray,
    opening_m: float,
    margin_m: float = 0.004,
    width_tol_m: float = 0.001,
    max_normal_angle_rad: float | None = None,
    keep_overhang: bool = False,
) -> bool:
    """Whether the grasp translated by ``t`` still closes on the same faces, ``margin_m`` inside.

    Closing rays along ``x_G`` through the moved TCP and four points ``margin_m`` around it
    in the grasp plane must meet the object with the original opening ``opening_m`` (within
    ``width_tol_m``: a step or an edge changes it by much more). With
    ``max_normal_angle_rad``, the surface normals at the first and last hit of each ray must
    also stay within that angle of the closing axis (a curved face, e.g. a cylinder's, may
    then narrow a little under a slide that is not along its straight lines, as long as the
    grasp stays nearly antipodal).

    With ``keep_overhang``, a margin point whose ray does not close so at the grasp *before*
    the slide (the fingertips already overhang an edge there: a mug held at its handle's
    outer bar, 1-2 mm from the edge) is not required to after it; the centre always is.
    A slide then never loses a margin point that holds now, and a zero slide from a grasp
    that closes at its centre is accepted. Without it, no slide at all is accepted from such
    a grasp (367 of the mug's 498 candidates).
    """
    r, o = pose_in_object[:3, :3], pose_in_object[:3, 3]
    offsets = np.array([[0, 0], [margin_m, 0], [-margin_m, 0], [0, margin_m], [0, -margin_m]])
    min_cos = None if max_normal_angle_rad is None else float(np.cos(max_normal_angle_rad))

    # one ray cast for the grasp after the slide and (with keep_overhang) before it
    ts = [np.asarray(t_in_grasp, dtype=np.float64)] + ([np.zeros(3)] if keep_overhang else [])
    pts = np.concatenate(
        [
            o
            + r @ np.array([0.0, t[1], t[2]])
            + offsets[:, :1] * r[:, 1]
            + offsets[:, 1:] * r[:, 2]
            for t in ts
        ]
    )
    reach = 0.2
    hits = obj.ctx.rays.cast(pts - reach * r[:, 0], np.repeat(r[:, :1].T, len(pts), axis=0))
    closes = np.zeros(len(pts), dtype=bool)  # per point (centre first, after then before)
    for i in range(len(pts)):
        sel = np.flatnonzero(hits.ray == i)
        ok = sel.size >= 2
        if ok:
            width = float(hits.distance[sel[-1]] - hits.distance[sel[0]])
            ok = abs(width - opening_m) <= width_tol_m
        if ok and min_cos is not None:
            n_in, n_out = hits.face_normal[sel[0]], hits.face_normal[sel[-1]]
            ok = float(-n_in @ r[:, 0]) >= min_cos and float(n_out @ r[:, 0]) >= min_cos
        closes[i] = ok
    after = closes[: len(offsets)]
    if not keep_overhang:
        return bool(after.all())
    before = closes[len(offsets) :]
    return bool(after[0] and np.all(after[1:] | ~before[1:]))


def flat_patch(
    obj: EnvObject,
    point_in_object: FloatArray,
    normal_in_object: FloatArray,
    half_size_m: float = 0.005,
    max_angle_rad: float = float(np.radians(10.0)),
    depth_tol_m: float = 0.0015,
) -> bool:
    """Whether the surface around a push point is flat enough for a flat pusher face.

    Rays along ``-normal`` through four points ``half_size_m`` around the point (in the
    tangent plane) must first meet the surface within ``depth_tol_m`` of the point's plane,
    on faces whose normals are within ``max_angle_rad`` of ``normal``. A flat fingertip
    face on a curved or edged patch touches at one point, and the push slides off it.
    """
    n = normal_in_object / np.linalg.norm(normal_in_object)
    a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    lift = 0.02
    offsets = half_size_m * np.array([a, -a, b, -b])
    origins = point_in_object + lift * n + offsets
    hits = obj.ctx.rays.cast(origins, np.repeat(-n[None], len(origins), axis=0))
    cos_max = float(np.cos(max_angle_rad))
    for i in range(len(origins)):
        sel = np.flatnonzero(hits.ray == i)
        if sel.size == 0:
            return False
        k = int(sel[np.argmin(hits.distance[sel])])
        if abs(float(hits.distance[k]) - lift) > depth_tol_m:
            return False
        if float(hits.face_normal[k] @ n) < cos_max:
            return False
    return True


def fingers_clear(
    obj: EnvObject,
    pose_in_object: FloatArray,
    width_m: float = 0.05,
    approach_m: float = 0.05,
) -> bool:
    """Whether an open gripper can come in along its approach axis to a grasp pose.

    Points of the two fingers (fingertip inner face to the back of the 6 x 20 x 40 mm
    finger box, grown by 1.5 mm; assets/yumi/yumi.xml) opened to ``width_m``, at the
    grasp and at four steps up to ``approach_m`` back along ``-z_G``, and of the base box
    at the grasp, must all lie outside the object (the open fingers would otherwise push
    it on the way in).

    Args:
        obj: The env object.
        pose_in_object: (4, 4) gripper pose ``T_O_G``.
        width_m: Opening during the approach, m.
        approach_m: Length of the approach, m.
    """
    half = 0.5 * width_m
    # fingertip inner face to finger back, grown by 1.5 mm (approach and tracking error)
    xs = np.linspace(half - 0.0015, half + 0.0115, 4)
    ys = np.linspace(-0.0115, 0.0115, 5)
    zs = np.linspace(-0.0355, 0.0055, 9)
    box = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    fingers = np.concatenate([box, box * np.array([-1.0, 1.0, 1.0])])
    shifts = np.linspace(0.0, 1.0, 5)[:, None, None] * np.array([0.0, 0.0, -approach_m])
    pts = (fingers[None] + shifts).reshape(-1, 3)
    bx = np.stack(
        np.meshgrid(
            np.linspace(-0.039, 0.039, 5),
            np.linspace(-0.024, 0.024, 3),
            np.linspace(-0.0245, -0.05, 2),
            indexing="ij",
        ),
        axis=-1,
    ).reshape(-1, 3)
    pts = np.concatenate([pts, bx])
    world = pts @ pose_in_object[:3, :3].T + pose_in_object[:3, 3]
    return not bool(np.any(obj.mesh.contains(world)))
