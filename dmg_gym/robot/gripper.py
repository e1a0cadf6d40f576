"""Smart-gripper commands: opening width (m) and grip force (N) of one YuMi gripper."""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.kinematics import MAX_GRIP_FORCE, Side
from dmg_gym.robot.model import arm_names
from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]

#: Maximum opening of the gripper (both fingers at 25 mm), metres.
MAX_OPENING = 0.05


class Gripper:
    """Width and force commands of one gripper (``{side}/gripper`` servo on the opening).

    The actuator is a position servo on the opening tendon (``ctrl`` = width, m) whose force
    is clamped to ``model.actuator_forcerange``. Closing on an object with a commanded width
    below its size therefore presses each finger with exactly the force limit: the grip
    force is set by writing that limit (:meth:`set_force`). This mutates the model, so call
    :meth:`reset` (or :meth:`set_force` with the default) when the episode restarts.

    Attributes:
        side: ``"left"`` or ``"right"``.
    """

    def __init__(self, model: mujoco.MjModel, side: Side) -> None:
        """Look up the gripper of ``side`` in ``model``."""
        names = arm_names(side)
        self.side = side
        self.model = model
        self.actuator_id = model.actuator(names.gripper_actuator).id
        self.tendon_id = model.tendon(names.opening_tendon).id
        self.tip_geom_ids = tuple(model.geom(n).id for n in names.fingertip_geoms)
        self.default_force = float(model.actuator_forcerange[self.actuator_id, 1])

    def width(self, data: mujoco.MjData) -> float:
        """Current opening (gap between the fingertips), metres."""
        return float(data.ten_length[self.tendon_id])

    def force_limit(self) -> float:
        """Current grip force limit, N."""
        return float(self.model.actuator_forcerange[self.actuator_id, 1])

    def actuator_force(self, data: mujoco.MjData) -> float:
        """Actuator force on the opening tendon, N (negative = squeezing)."""
        return float(data.actuator_force[self.actuator_id])

    def set_force(self, force: float) -> None:
        """Set the grip force (force limit of the servo), N, in (0, 20]."""
        if not 0.0 < force <= MAX_GRIP_FORCE:
            raise InvalidParameterError(
                f"grip force must be in (0, {MAX_GRIP_FORCE}] N, got {force}"
            )
        self.model.actuator_forcerange[self.actuator_id] = (-force, force)

    def reset(self) -> None:
        """Restore the model's grip force limit found at construction."""
        self.model.actuator_forcerange[self.actuator_id] = (
            -self.default_force,
            self.default_force,
        )

    def command_width(self, data: mujoco.MjData, width: float) -> None:
        """Servo the opening to ``width`` metres (clipped to 0 .. 0.05)."""
        data.ctrl[self.actuator_id] = float(np.clip(width, 0.0, MAX_OPENING))

    def close(self, data: mujoco.MjData, force: float) -> None:
        """Close to grip with ``force`` N per finger (target width 0, force-limited)."""
        self.set_force(force)
        data.ctrl[self.actuator_id] = 0.0

    def open(self, data: mujoco.MjData, width: float = MAX_OPENING) -> None:
        """Open to ``width`` metres at the full force limit."""
        self.set_force(self.default_force)
        self.command_width(data, width)

    def contact_forces(self, data: mujoco.MjData, body_id: int) -> tuple[float, float]:
        """Normal force of each fingertip on body ``body_id``, N (0 without contact).

        Returns:
            ``(force_r, force_l)`` in the order of the fingertip geoms.
        """
        out = [0.0, 0.0]
        wrench = np.zeros(6)
        for i in range(data.ncon):
            c = data.contact[i]
            for k, tip in enumerate(self.tip_geom_ids):
                other = c.geom2 if c.geom1 == tip else c.geom1 if c.geom2 == tip else -1
                if other >= 0 and self.model.geom_bodyid[other] == body_id:
                    mujoco.mj_contactForce(self.model, data, i, wrench)
                    out[k] += float(wrench[0])
        return out[0], out[1]


def fingertip_contacts_in_object(
    tip_centres: npt.ArrayLike,
    radius: float,
    closing_axis: npt.ArrayLike,
    object_pos: npt.ArrayLike,
    object_mat: npt.ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Where the two fingertip spheres touch the object, in the object frame (m).

    The one rule by which the grasp is measured (YumiInHand-v0's ``achieved_goal`` and the
    slide's feedback): the principal tip touches at its centre ``+ r x_H``, the secondary
    at ``- r x_H``, with ``x_H`` the TCP's closing axis (from the principal finger towards
    the secondary one).

    Args:
        tip_centres: (2, 3) principal and secondary sphere centres, world frame, m.
        radius: Fingertip sphere radius, m.
        closing_axis: (3,) unit ``x_H`` of the TCP, world frame.
        object_pos: (3,) object origin, world frame, m.
        object_mat: (3, 3) or (9,) object rotation, world frame.

    Returns:
        ``(principal, secondary)``, each (3,) in the object frame, m.
    """
    tips = np.asarray(tip_centres, dtype=np.float64).reshape(2, 3)
    x = radius * np.asarray(closing_axis, dtype=np.float64)
    mat = np.asarray(object_mat, dtype=np.float64).reshape(3, 3)
    pos = np.asarray(object_pos, dtype=np.float64)
    return mat.T @ (tips[0] + x - pos), mat.T @ (tips[1] - x - pos)
