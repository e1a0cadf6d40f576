"""Approach of a push point and leaving it, round the object's bounding sphere."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.arm_control import ArmTracker
from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.motion_types import MotionParams, MotionResult
from dmg_gym.robot.push_points import fingertip_push_pose

FloatArray = npt.NDArray[np.float64]


class PushApproach:
    """Push approach and departure of :class:`~dmg_gym.robot.motions.DualArmController` (mixin)."""

    data: mujoco.MjData
    params: MotionParams
    tracker: ArmTracker
    move_to: Callable[..., MotionResult]
    retreat: Callable[[Side, npt.ArrayLike, float], MotionResult]

    def approach_push(
        self,
        pusher: Side,
        point: npt.ArrayLike,
        direction: npt.ArrayLike,
        closing_hint: npt.ArrayLike,
        *,
        standoff: float = 0.03,
        preload: float = 0.0005,
        avoid: tuple[npt.ArrayLike, float] | None = None,
    ) -> MotionResult:
        """Bring the closed fingers' end faces of ``pusher`` onto a push point, tip first.

        The gripper closes (width 0), moves to ``standoff`` before the point with its
        approach axis along ``direction``, then goes in at ``approach_speed`` to touch
        the point and press ``preload`` metres into it. With ``avoid``, the free-space part
        keeps ``params.clearance`` from that sphere: it ends on the approach line outside
        the sphere and goes round the sphere (:func:`detour`) on the way there.

        Args:
            pusher: Pushing arm.
            point: (3,) push point, world frame, m.
            direction: (3,) push direction (inward surface normal), world frame.
            closing_hint: (3,) preferred closing axis of the pusher, world frame.
            standoff: Distance of the pre-contact pose, m.
            preload: Travel into the surface, m.
            avoid: ``(centre (3,), radius)`` of a sphere (world, m) enclosing the object.
        """
        pos, mat = fingertip_push_pose(point, direction, closing_hint, preload)
        self.tracker.grippers[pusher].close(self.data, self.params.hold_force)
        pre = pos - mat[:, 2] * standoff
        legs: list[MotionResult] = []
        if avoid is not None:
            c, r = np.asarray(avoid[0], dtype=np.float64), float(avoid[1]) + self.params.clearance
            # back along the approach axis to the sphere: |pre - c - s z| = r
            d, z = pre - c, mat[:, 2]
            dz = float(d @ z)
            s = dz + float(np.sqrt(max(dz * dz - float(d @ d) + r * r, 0.0)))
            far = pre - z * max(s, 0.0)
            for via in detour(self.tracker.pos_des[pusher], far, c, r):
                legs.append(self.move_to(pusher, via, mat))
        legs.append(self.move_to(pusher, pre, mat))
        legs.append(self.move_to(pusher, pos, speed=self.params.approach_speed))
        return MotionResult(
            True,
            sum(leg.duration for leg in legs),
            max_tracking_error=max(leg.max_tracking_error for leg in legs),
        )

    def leave_push(self, pusher: Side, distance: float = 0.03) -> MotionResult:
        """Back ``pusher`` off the object along its own approach axis by ``distance`` m.

        After an arc push the pusher has turned with the object, so backing off along its
        current axis (not the initial push direction) leaves the contact without dragging.
        """
        return self.retreat(pusher, -self.tracker.tcp_pose(pusher)[1][:, 2], distance)


def segment_clearance(start: npt.ArrayLike, goal: npt.ArrayLike, points: npt.ArrayLike) -> float:
    """Smallest distance of the segment from ``start`` to ``goal`` to any of ``points``, m.

    Args:
        start: (3,) start point, m.
        goal: (3,) end point, m.
        points: (N, 3) points (e.g. the object's surface samples, world), m.

    Returns:
        The distance; ``inf`` for no points.
    """
    a, b = (np.asarray(v, dtype=np.float64) for v in (start, goal))
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not len(p):
        return float("inf")
    d = b - a
    s = np.clip((p - a) @ d / max(float(d @ d), 1e-12), 0.0, 1.0)
    return float(np.linalg.norm(a + s[:, None] * d - p, axis=1).min())


def detour(
    start: npt.ArrayLike,
    goal: npt.ArrayLike,
    centre: npt.ArrayLike,
    radius: float,
    depth: int = 4,
) -> list[FloatArray]:
    """Waypoints from ``start`` to ``goal`` (the last one) keeping out of a sphere.

    If the straight segment passes closer than ``radius`` to ``centre``, a via point is put
    on the far side of the segment's closest point, ``radius * sqrt(2)`` from the centre,
    and each leg is treated the same way (at most ``depth`` levels, so ends at or just
    outside the sphere get their legs split again). Ends inside the sphere are the
    caller's business.

    Args:
        start: (3,) start point, m.
        goal: (3,) end point, m.
        centre: (3,) sphere centre, m.
        radius: Sphere radius, m.
        depth: Levels of splitting.

    Returns:
        The points to move through, ``goal`` last.
    """
    a, b, c = (np.asarray(v, dtype=np.float64) for v in (start, goal, centre))
    d = b - a
    s = float(np.clip((c - a) @ d / max(float(d @ d), 1e-12), 0.0, 1.0))
    away = a + s * d - c
    if float(np.linalg.norm(away)) >= radius - 1e-9 or depth <= 0:
        return [b]
    if float(np.linalg.norm(away)) < 1e-6:  # through the centre: go over the top
        away = np.array([0.0, 0.0, 1.0]) - d * (d[2] / max(float(d @ d), 1e-12))
        if float(np.linalg.norm(away)) < 1e-6:  # a vertical segment: go round sideways
            away = np.array([1.0, 0.0, 0.0])
    via = c + away / np.linalg.norm(away) * radius * np.sqrt(2.0)
    return [*detour(a, via, c, radius, depth - 1), *detour(via, b, c, radius, depth - 1)]
