"""Vectorized contact sensing: normal forces between the object and gripper parts."""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.kinematics import Side
from dmg_gym.robot.model import arm_names

FloatArray = npt.NDArray[np.float64]

#: Roles of geoms in :class:`ContactSensor` (index into its force vector).
NONE, OBJECT, HOLD_TIP_PRINCIPAL, HOLD_TIP_SECONDARY, HOLD_OTHER, PUSHER, WORLD = range(7)
N_ROLES = 7


def gripper_geoms(model: mujoco.MjModel, side: Side) -> npt.NDArray[np.int64]:
    """Ids of every geom on the gripper of ``side`` (base and both fingers)."""
    names = arm_names(side)
    bodies = {model.body(names.gripper_body).id, *(model.body(b).id for b in names.finger_bodies)}
    return np.flatnonzero(np.isin(model.geom_bodyid, list(bodies))).astype(np.int64)


class ContactSensor:
    """Sum of contact normal forces (N) between the object and each geom role.

    Roles: the holding gripper's principal (``finger_r``) and secondary (``finger_l``)
    fingertips, the rest of the holding gripper, any geom of the other gripper (the pusher),
    and everything else (world). One call loops over no Python contacts: it gathers the
    contact geoms and ``efc_force`` rows with numpy (elliptic cones: the first row of a
    contact is its normal force).

    Args:
        model: The scene.
        object_geoms: Collision geoms of the object.
        holding_side: Side of the holding gripper; the other is the pusher.
    """

    def __init__(
        self, model: mujoco.MjModel, object_geoms: npt.NDArray[np.int64], holding_side: Side
    ) -> None:
        self.role = np.full(model.ngeom, WORLD, dtype=np.int64)
        pusher: Side = "left" if holding_side == "right" else "right"
        self.role[gripper_geoms(model, pusher)] = PUSHER
        self.role[gripper_geoms(model, holding_side)] = HOLD_OTHER
        tips = arm_names(holding_side).fingertip_geoms
        self.role[model.geom(tips[0]).id] = HOLD_TIP_PRINCIPAL
        self.role[model.geom(tips[1]).id] = HOLD_TIP_SECONDARY
        self.role[object_geoms] = OBJECT
        self.out = np.zeros(N_ROLES)

    def forces(self, data: mujoco.MjData) -> FloatArray:
        """(7,) normal force on the object per role, N (index by the role constants).

        The returned array is reused by the next call; copy it to keep it.
        """
        self.out[:] = 0.0
        n = data.ncon
        if n == 0:
            return self.out
        con = data.contact
        r = self.role[con.geom[:n]]
        adr = con.efc_address[:n]
        f = np.where(adr >= 0, data.efc_force[np.maximum(adr, 0)], 0.0)
        a, b = r[:, 0], r[:, 1]
        other = np.where(a == OBJECT, b, np.where(b == OBJECT, a, NONE))
        self.out += np.bincount(other, weights=f, minlength=N_ROLES)
        self.out[NONE] = self.out[OBJECT] = 0.0
        return self.out
