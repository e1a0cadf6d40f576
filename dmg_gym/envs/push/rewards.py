"""Goal distances, success and rewards of YumiPush-v0, vectorized over batches of goals.

Goal vector (4,), float64, in the holding gripper's frame ``H`` at reset: the in-hand
displacement ``(dx, dy, dz)`` of the principal fingertip contact on the object (metres; the
fingertip slides by ``t`` on the object when the object moves by ``-t`` in the hand), then
the change of the finger angle on the object about the grasp axis ``x_H`` (radians, in
(-pi, pi]; the finger turns by ``+gamma`` when the object turns by ``-gamma`` in the hand).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]

#: Length of the goal vectors.
GOAL_DIM = 4


@dataclass(frozen=True)
class GoalMetric:
    """How goal vectors are compared.

    Attributes:
        pos_tol_m: Success tolerance on the contact displacement error norm, m.
        rot_tol_rad: Success tolerance on the finger angle error, rad.
        rot_scale_m: Metres of dense-reward distance per radian of angle error.
        sparse: ``True`` for the sparse reward (-1 until success, then 0), else the dense
            reward ``-(pos_error + rot_scale_m * rot_error)`` in metres.
    """

    pos_tol_m: float = 0.003
    rot_tol_rad: float = float(np.radians(3.0))
    rot_scale_m: float = 0.05
    sparse: bool = False

    def __post_init__(self) -> None:
        for name in ("pos_tol_m", "rot_tol_rad", "rot_scale_m"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v > 0.0):
                raise InvalidParameterError(f"{name} must be a positive finite number, got {v}")

    def errors(
        self, achieved: npt.ArrayLike, desired: npt.ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Position error (m) and wrapped angle error (rad) of goal batches.

        Args:
            achieved: (..., 4) achieved goals.
            desired: (..., 4) desired goals (broadcast against ``achieved``).

        Returns:
            ``(pos_error, rot_error)``, each of the batch shape ``(...)``.
        """
        a = np.asarray(achieved, dtype=np.float64)
        d = np.asarray(desired, dtype=np.float64)
        pos = np.linalg.norm(a[..., :3] - d[..., :3], axis=-1)
        rot = np.abs(np.angle(np.exp(1j * (a[..., 3] - d[..., 3]))))
        return pos, rot

    def errors_one(self, achieved: FloatArray, desired: FloatArray) -> tuple[float, float]:
        """:meth:`errors` of one (4,) goal pair as Python floats (no array temporaries).

        Same arithmetic as :meth:`errors` up to rounding (sum of squares left to right, the
        angle of ``exp(i delta)`` as ``atan2(sin, cos)``); used for the per-step info.
        """
        dx, dy, dz, da = (achieved - desired).tolist()
        pos = math.sqrt(dx * dx + dy * dy + dz * dz)
        return pos, abs(math.atan2(math.sin(da), math.cos(da)))

    def success(self, achieved: npt.ArrayLike, desired: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """(...) bool: both errors within tolerance."""
        pos, rot = self.errors(achieved, desired)
        return np.asarray((pos < self.pos_tol_m) & (rot < self.rot_tol_rad))

    def reward(self, achieved: npt.ArrayLike, desired: npt.ArrayLike) -> FloatArray:
        """(...) float64 rewards (dense or sparse, see the class)."""
        pos, rot = self.errors(achieved, desired)
        if self.sparse:
            ok = (pos < self.pos_tol_m) & (rot < self.rot_tol_rad)
            return np.asarray(ok.astype(np.float64) - 1.0)
        return np.asarray(-(pos + self.rot_scale_m * rot))
