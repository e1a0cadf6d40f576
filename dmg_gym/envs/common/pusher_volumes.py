"""Box volumes of the pushing and the holding gripper, and their overlap test."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dmg_gym.robot.push_points import FINGER_END_OFFSET
from planners.planning.gripper_model import sat_overlap

FloatArray = npt.NDArray[np.float64]
Pose = tuple[FloatArray, FloatArray]


#: A gripper's base box in its TCP frame, m (assets/yumi/yumi.xml: 80 mm along the closing
#: axis, 50 mm across it, from 23.5 mm to 99.5 mm behind the TCP): centre / half sizes.
BASE_CENTRE = np.array([0.0, 0.0, -0.0615])
BASE_HALF = np.array([0.040, 0.025, 0.038])
#: Pusher volume in its TCP frame, m: the closed fingers (end faces 6 mm beyond the TCP)
#: and the base box behind them (finger 6 x 20 x 40 mm). Rows: centres / half sizes.
_PUSHER_CENTRES = np.array([[0.0, 0.0, -0.014], BASE_CENTRE])
_PUSHER_HALF = np.array([[0.010, 0.010, 0.020], BASE_HALF])
#: Points of the pusher's closed fingers in its TCP frame, m: 12 mm across both fingers,
#: 19 mm wide, from 1.5 mm short of their end faces 38.5 mm back (finger 6 x 20 x 40 mm,
#: assets/yumi/yumi.xml); the end faces themselves touch the push point.
PUSHER_FINGER_POINTS = np.stack(
    np.meshgrid(
        np.linspace(-0.006, 0.006, 3),
        np.linspace(-0.0095, 0.0095, 5),
        np.linspace(FINGER_END_OFFSET - 0.0015, FINGER_END_OFFSET - 0.04, 6),
        indexing="ij",
    ),
    axis=-1,
).reshape(-1, 3)
#: Sides of an arc pusher's closed fingers are kept this far from the object, m.
ARC_PUSHER_SIDE_MARGIN_M = 0.0015
#: :data:`PUSHER_FINGER_POINTS` plus a shell :data:`ARC_PUSHER_SIDE_MARGIN_M` outside the
#: fingers' sides, for arc pushes: it keeps their push points out of notches whose walls
#: touch the finger sides, where the wedged fingers turn the object with them and, leaving,
#: drag it back and out of the grasp. Slides keep the bare points, so that a slide may push
#: a handle between such walls (see docs/tuning.md#arc-pusher-side-margin).
ARC_PUSHER_FINGER_POINTS = np.concatenate(
    [
        PUSHER_FINGER_POINTS,
        np.stack(
            np.meshgrid(
                np.array([-1.0, 0.0, 1.0]) * (0.006 + ARC_PUSHER_SIDE_MARGIN_M),
                np.linspace(-1.0, 1.0, 5) * (0.0095 + ARC_PUSHER_SIDE_MARGIN_M),
                np.linspace(FINGER_END_OFFSET - 0.0015, FINGER_END_OFFSET - 0.04, 6),
                indexing="ij",
            ),
            axis=-1,
        ).reshape(-1, 3),
    ]
)
#: Margin kept between the pusher and the holding gripper, m.
GRIPPER_MARGIN_M = 0.003
#: Largest step between the poses tested along a turn, rad.
TURN_STEP_RAD = float(np.radians(5.0))


def base_clear_over_turn(
    points_in_object: FloatArray,
    pose_in_object: FloatArray,
    object_angle: float,
    margin_m: float = GRIPPER_MARGIN_M,
) -> bool:
    """Whether the object stays outside the holding gripper's base box while it turns.

    The object turns by ``object_angle`` about the holder's TCP ``x`` axis (the arc push
    of a rotation); every :data:`TURN_STEP_RAD` of the turn, no surface point may come
    within ``margin_m`` of the base box (:data:`BASE_CENTRE`, :data:`BASE_HALF`). The
    DMG's gripper model checks the fingers' 40 mm and a base beyond them, but the real
    base starts 23.5 mm behind the TCP and is 50 mm wide: a grasp near an edge can turn
    the object's corner into it, which pushes the object
    out of the grasp.

    Args:
        points_in_object: (P, 3) object surface points
            (:attr:`~dmg_gym.envs.common.object_cache.EnvObject.surface_points`), m.
        pose_in_object: (4, 4) holder ``T_O_G``.
        object_angle: Object rotation about the TCP ``+x`` axis, rad.
        margin_m: Clearance kept, m.
    """
    v = (points_in_object - pose_in_object[:3, 3]) @ pose_in_object[:3, :3]
    lo = BASE_CENTRE - BASE_HALF - margin_m
    hi = BASE_CENTRE + BASE_HALF + margin_m
    v = v[(v[:, 0] > lo[0]) & (v[:, 0] < hi[0])]
    n = max(1, int(np.ceil(abs(object_angle) / TURN_STEP_RAD)))
    for a in np.linspace(0.0, object_angle, n + 1)[1:]:
        c, s = np.cos(a), np.sin(a)
        y = c * v[:, 1] - s * v[:, 2]
        z = s * v[:, 1] + c * v[:, 2]
        if bool(((y > lo[1]) & (y < hi[1]) & (z > lo[2]) & (z < hi[2])).any()):
            return False
    return True


def _holder_boxes(opening_m: float) -> tuple[FloatArray, FloatArray]:
    """Centres and half sizes (TCP frame, m) of the holding gripper's fingers and base."""
    x = 0.5 * opening_m + 0.007
    centres = np.array([[x, 0.0, -0.014], [-x, 0.0, -0.014], BASE_CENTRE])
    half = np.array([[0.003, 0.010, 0.020], [0.003, 0.010, 0.020], BASE_HALF])
    return centres, half


def holder_finger_points(opening_m: float, margin_m: float = 0.0005) -> FloatArray:
    """(360, 3) points of the holding gripper's two finger boxes in its TCP frame, m.

    The 6 x 20 x 40 mm boxes (assets/yumi/yumi.xml) at the grasp ``opening_m``: from 4 mm
    to 10 mm outside the fingertips' contacts along the closing axis, 34 mm behind to 6 mm
    beyond the TCP along the approach; shrunk by ``margin_m`` on the faces that may touch.
    """
    centres, half = _holder_boxes(opening_m)
    boxes = []
    for c, h in zip(centres[:2], half[:2] - margin_m, strict=True):
        axes = [np.linspace(c[k] - h[k], c[k] + h[k], n) for k, n in enumerate((4, 5, 9))]
        boxes.append(np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3))
    return np.concatenate(boxes)


def pusher_hits_holder(pusher: Pose, holder: Pose, opening_m: float) -> bool:
    """Whether the pusher's volume at a TCP pose meets the holding gripper's (world poses)."""
    hc, hh = _holder_boxes(opening_m)
    return bool(
        sat_overlap(
            pusher[1],
            pusher[0] + _PUSHER_CENTRES @ pusher[1].T,
            _PUSHER_HALF,
            holder[1],
            holder[0] + hc @ holder[1].T,
            hh,
            GRIPPER_MARGIN_M,
        ).any()
    )


def gripper_bases_meet(a: Pose, b: Pose) -> bool:
    """Whether two grippers' base boxes come within :data:`GRIPPER_MARGIN_M` (world TCP poses).

    Used for the two grippers of a handover: a taker whose base runs into the holder's
    stops short of its grasp and closes on nothing. Fingers near the other gripper are
    allowed (both pairs close on the same object, and their boxes are a coarse envelope).
    """
    c, h = _holder_boxes(0.0)
    return bool(
        sat_overlap(
            a[1],
            a[0] + c[-1:] @ a[1].T,
            h[-1:],
            b[1],
            b[0] + c[-1:] @ b[1].T,
            h[-1:],
            GRIPPER_MARGIN_M,
        ).any()
    )


def gripper_volumes_meet(a: Pose, opening_a_m: float, b: Pose, opening_b_m: float) -> bool:
    """Whether two grippers' finger and base boxes come within :data:`GRIPPER_MARGIN_M`.

    ``a``, ``b``: TCP poses (world), each gripper's fingers at its opening (m). Used for a
    drag, where both grippers hold the object side by side and must not touch.
    """
    ca, ha = _holder_boxes(opening_a_m)
    cb, hb = _holder_boxes(opening_b_m)
    return bool(
        sat_overlap(
            a[1], a[0] + ca @ a[1].T, ha, b[1], b[0] + cb @ b[1].T, hb, GRIPPER_MARGIN_M
        ).any()
    )


def fingers_meet_base(fingers: Pose, opening_m: float, base: Pose, retreat_m: float = 0.0) -> bool:
    """Whether closed fingers come within :data:`GRIPPER_MARGIN_M` of another gripper's base.

    ``fingers``: TCP pose (world) of the gripper whose fingers are closed to ``opening_m``;
    ``base``: TCP pose of the other gripper, whose base box is also tested backed off along
    its approach axis by up to ``retreat_m`` (its retreat). A handover's taker whose finger
    touches the holder's base is dragged off its grasp when the holder backs off, and the
    object falls (see docs/tuning.md#fingers-meet-base).
    """
    c, h = _holder_boxes(opening_m)
    back = -base[1][:, 2]
    return any(
        bool(
            sat_overlap(
                fingers[1],
                fingers[0] + c[:2] @ fingers[1].T,
                h[:2],
                base[1],
                base[0] + f * retreat_m * back + c[-1:] @ base[1].T,
                h[-1:],
                GRIPPER_MARGIN_M,
            ).any()
        )
        for f in np.linspace(0.0, 1.0, 5)
    )


def axis_rotation(axis: FloatArray, angle: float) -> FloatArray:
    """(3, 3) rotation by ``angle`` rad about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)
