"""Extended Cooperative Task Space (ECTS): absolute/relative twists <-> the two arms' twists.

The paper (section "Execution", "Dual Arm Coordination") maps the two end-effector twists
``x = (x1, x2)`` to the absolute and relative task twists ``x_E = (x_a, x_r)`` by::

    x_E = [[alpha I6, (1 - alpha) I6],
           [  -I6,          I6     ]] x

so ``x_a = alpha x1 + (1 - alpha) x2`` and ``x_r = x2 - x1``. Its inverse, in closed form, is
``x1 = x_a - (1 - alpha) x_r`` and ``x2 = x_a + alpha x_r``: with ``alpha = 1`` only arm 2
(the pushing arm) carries the relative motion, with ``alpha = 0`` only arm 1 (the holding
arm), with ``alpha = 0.5`` both share it evenly.

A twist is ``(v, w)``: linear velocity of the arm's control point (m/s) then angular velocity
(rad/s), both in the robot base (world) frame. The map is the paper's first-order one: the
twists are each referenced at their own arm's control point.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]


def _check_alpha(alpha: float) -> float:
    a = float(alpha)
    if not (0.0 <= a <= 1.0) or not np.isfinite(a):
        raise InvalidParameterError(
            f"ECTS coordination alpha must be in [0, 1], got {alpha!r}; use 1 to move only "
            "the pushing arm, 0 to move only the holding arm"
        )
    return a


def _check_twist(name: str, twist: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(twist, dtype=np.float64)
    if arr.shape[-1:] != (6,):
        raise InvalidParameterError(
            f"{name} must be a twist (v, w) of shape (..., 6), got shape {arr.shape}"
        )
    return arr


def ects_matrix(alpha: float) -> FloatArray:
    """The paper's (12, 12) ECTS matrix mapping ``(x1, x2)`` to ``(x_a, x_r)``.

    Args:
        alpha: Coordination share in [0, 1].

    Returns:
        (12, 12) float64 matrix ``[[alpha I, (1 - alpha) I], [-I, I]]``.
    """
    a = _check_alpha(alpha)
    eye = np.eye(6)
    return np.block([[a * eye, (1.0 - a) * eye], [-eye, eye]])


def ects_combine(
    x1: npt.ArrayLike, x2: npt.ArrayLike, alpha: float
) -> tuple[FloatArray, FloatArray]:
    """Absolute and relative twists of two end-effector twists.

    Args:
        x1: (..., 6) twist of arm 1 (the holding arm), base frame, (m/s, rad/s).
        x2: (..., 6) twist of arm 2 (the pushing arm), same conventions.
        alpha: Coordination share in [0, 1].

    Returns:
        ``(x_a, x_r)``, each (..., 6): ``alpha x1 + (1 - alpha) x2`` and ``x2 - x1``.
    """
    a = _check_alpha(alpha)
    t1 = _check_twist("x1", x1)
    t2 = _check_twist("x2", x2)
    return a * t1 + (1.0 - a) * t2, t2 - t1


def ects_split(
    x_abs: npt.ArrayLike, x_rel: npt.ArrayLike, alpha: float
) -> tuple[FloatArray, FloatArray]:
    """The two end-effector twists realising an absolute and a relative twist.

    Closed-form inverse of :func:`ects_matrix` (its determinant is 1 for every alpha).

    Args:
        x_abs: (..., 6) absolute twist ``x_a``, base frame, (m/s, rad/s).
        x_rel: (..., 6) relative twist ``x_r`` of arm 2 with respect to arm 1, base frame.
        alpha: Coordination share in [0, 1]; 1 moves only arm 2, 0 only arm 1.

    Returns:
        ``(x1, x2)``, each (..., 6): ``x_a - (1 - alpha) x_r`` and ``x_a + alpha x_r``.
    """
    a = _check_alpha(alpha)
    xa = _check_twist("x_abs", x_abs)
    xr = _check_twist("x_rel", x_rel)
    return xa - (1.0 - a) * xr, xa + a * xr


def shift_twist(
    twist: npt.ArrayLike, from_point: npt.ArrayLike, to_point: npt.ArrayLike
) -> FloatArray:
    """The same rigid-body twist referenced at another point of the body.

    Args:
        twist: (6,) twist ``(v, w)`` whose ``v`` is the velocity of ``from_point``.
        from_point: (3,) point of the body, world frame, metres.
        to_point: (3,) another point of the body, world frame, metres.

    Returns:
        (6,) twist ``(v + w x (to_point - from_point), w)``.
    """
    t = _check_twist("twist", twist)
    r = np.asarray(to_point, dtype=np.float64) - np.asarray(from_point, dtype=np.float64)
    return np.concatenate([t[:3] + np.cross(t[3:], r), t[3:]])
