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
    and everything else (world). The first ``efc_force`` row of a contact is its normal
    force (elliptic cones); contacts without constraint rows contribute nothing.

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
        self._roles: list[int] = self.role.tolist()

    def forces(self, data: mujoco.MjData) -> FloatArray:
        """(7,) normal force on the object per role, N (index by the role constants).

        The returned array is reused by the next call; copy it to keep it.
        """
        self.out[:] = self._sums(data)
        return self.out

    def holding_forces(self, data: mujoco.MjData) -> tuple[float, float, float]:
        """Normal forces on the object of the principal and secondary tips and the pusher, N.

        The same values as ``forces(data)[[HOLD_TIP_PRINCIPAL, HOLD_TIP_SECONDARY, PUSHER]]``
        without filling the (7,) array (the per-step path of the push env).
        """
        f = self._sums(data)
        return f[HOLD_TIP_PRINCIPAL], f[HOLD_TIP_SECONDARY], f[PUSHER]

    def _sums(self, data: mujoco.MjData) -> list[float]:
        # A plain loop: there are a handful of contacts, fewer than the numpy calls a
        # vectorized gather needs; sums in contact order, as np.bincount does.
        out = [0.0] * N_ROLES
        if data.ncon == 0:
            return out
        con = data.contact
        efc = data.efc_force
        role = self._roles
        for (g1, g2), adr in zip(con.geom.tolist(), con.efc_address.tolist(), strict=True):
            r1, r2 = role[g1], role[g2]
            if r1 == OBJECT:
                other = r2
            elif r2 == OBJECT:
                other = r1
            else:
                continue
            if adr >= 0:
                out[other] += efc.item(adr)
        out[NONE] = out[OBJECT] = 0.0
        return out
