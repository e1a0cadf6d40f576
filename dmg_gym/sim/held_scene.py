"""The in-hand layout: the right gripper holds the object from the side, the left one pushes.

Layout (world frame, metres): the holding (right) TCP at ``HOLD_TCP_POS`` with its approach
axis horizontal toward the left arm (+y), its closing axis along +x and so its y axis down.
The grasp plane (holder y-z) is the vertical plane x = 0.40; the object sticks out of the
fingers upward and toward the left arm, while the holder's 80 x 50 mm gripper base stays
on the -y side, behind the contacts. The left gripper reaches every push point of the
downward translation (from above, fingertips first), of the translation toward the palm
(from +y) and of the arc pushes, and grasps the object from above for a handover, without
meeting the holder's base.
"""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.model import HOME_KEYFRAME, arm_names
from dmg_gym.robot.motions import DualArmController, MotionParams
from dmg_gym.sim.grasp_setup import place_in_grasp
from dmg_gym.sim.object_body import ObjectPhysics
from dmg_gym.sim.scene import build_scene
from planners.errors import InvalidParameterError

#: Holding TCP position, world, m.
HOLD_TCP_POS = np.array([0.40, -0.04, 0.15])
#: Holding TCP rotation (columns x closing axis, y, z approach), world.
HOLD_TCP_MAT = np.column_stack([(1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)])

#: Per holding side, the turn (sign of a half turn about the TCP approach axis) that
#: flips the holder's wrist within the joint-7 limits from the layout pose.
FLIP_TURN_SIGN = {"right": -1.0, "left": 1.0}


def hold_tcp_pose(
    side: str = "right", flipped: bool = False
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Holding TCP pose of the layout, world frame: ``(pos (3,) m, mat (3, 3))``.

    ``side="left"`` mirrors the layout through the plane y = 0 (the left arm holds, its
    approach axis toward the right arm). ``flipped`` turns the holder half a turn about its
    approach axis (closing axis reversed, TCP y up): the object's part above the contacts
    and the sense of a top-face push about the grasp axis swap, so the pusher, which works
    from above and from its own side only, reaches the other direction.
    """
    if side not in ("left", "right"):
        raise InvalidParameterError(f"side must be 'left' or 'right', got {side!r}")
    pos, mat = HOLD_TCP_POS.copy(), HOLD_TCP_MAT.copy()
    if side == "left":
        mirror = np.diag([1.0, -1.0, 1.0])
        pos = mirror @ pos
        mat = mirror @ mat @ np.diag([-1.0, 1.0, 1.0])
    if flipped:
        mat = mat @ np.diag([-1.0, -1.0, 1.0])
    return pos, mat


#: Grasps per built-in object for this layout: (contact a, contact b, approach) in the
#: object frame, m; the object's part beyond the fingertips points up / toward +y.
SIDE_GRASPS: dict[str, tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]] = {
    # 40 mm across, contact 15 mm above the bottom and 10 mm deep: the top is 45 mm up
    "box": ((0.015, 0.0, 0.01), (0.015, 0.04, 0.01), (0.0, 0.0, 1.0)),
    # 40 mm diameter across, axis vertical, contact 15 mm above the bottom
    "cylinder": ((-0.02, 0.0, 0.015), (0.02, 0.0, 0.015), (0.0, 1.0, 0.0)),
}


def held_object(
    obj: str,
    grasp: tuple[npt.ArrayLike, npt.ArrayLike, npt.ArrayLike] | None = None,
    *,
    mass: float = 0.1,
    params: MotionParams | None = None,
) -> DualArmController:
    """A scene with ``obj`` gripped by the right gripper in the layout above.

    The right arm is set (IK, teleported) to ``HOLD_TCP_POS``/``HOLD_TCP_MAT``, the object
    placed between its fingers at ``grasp`` and gripped with ``hold_force`` (0.3 s);
    the left arm stays at the ``home`` keyframe.

    Args:
        obj: Built-in object name.
        grasp: (contact a, contact b, approach) in the object frame, m; default
            ``SIDE_GRASPS[obj]``.
        mass: Object mass, kg.
        params: Motion parameters of the controller.

    Returns:
        The :class:`DualArmController` of the new scene.

    Raises:
        InvalidParameterError: No default grasp for ``obj``, or the grasp did not hold.
    """
    if grasp is None:
        if obj not in SIDE_GRASPS:
            raise InvalidParameterError(
                f"no default side grasp for {obj!r}; pass grasp=(a, b, approach) "
                f"(defaults exist for {sorted(SIDE_GRASPS)})"
            )
        grasp = SIDE_GRASPS[obj]
    model = build_scene(obj, ObjectPhysics(mass=mass))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(HOME_KEYFRAME).id)
    ctl = DualArmController(model, data, params=params)
    res = ctl.tracker.ik["right"].solve(data, HOLD_TCP_POS, HOLD_TCP_MAT)
    ctl.tracker.teleport("right", res.q)
    names = arm_names("right")
    place_in_grasp(model, data, names.tcp_site, names.finger_joints, *grasp)
    ctl.tracker.sync()
    if not ctl.grasp("right").success:
        raise InvalidParameterError(f"the grasp {grasp!r} of {obj!r} does not hold")
    return ctl
