"""Differential inverse kinematics of one arm: damped least squares on a site Jacobian."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import mujoco
import numpy as np
import numpy.typing as npt

from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class IKParams:
    """Tuning of the damped-least-squares IK.

    Attributes:
        damping: DLS damping lambda (dimensionless, in the units of the stacked Jacobian
            rows: metres and radians); larger is smoother near singularities, slower.
        nullspace_gain: Gain (1/s) of the secondary task pulling the joints toward home.
        limit_margin: Joints are kept this far inside their limits, radians.
        speed_scale: Fraction of each joint's maximum speed the IK may use, in (0, 1].
        rot_weight: Weight of the orientation rows relative to the position rows (m/rad).
    """

    damping: float = 0.02
    nullspace_gain: float = 0.5
    limit_margin: float = 0.02
    speed_scale: float = 1.0
    rot_weight: float = 0.2

    def __post_init__(self) -> None:
        if self.damping < 0.0 or self.nullspace_gain < 0.0 or self.limit_margin < 0.0:
            raise InvalidParameterError(
                "IKParams: damping, nullspace_gain and limit_margin must be >= 0"
            )
        if not 0.0 < self.speed_scale <= 1.0:
            raise InvalidParameterError("IKParams: speed_scale must be in (0, 1]")
        if self.rot_weight <= 0.0:
            raise InvalidParameterError("IKParams: rot_weight must be positive")


def dls(jac: npt.ArrayLike, rhs: npt.ArrayLike, damping: float) -> FloatArray:
    """Damped least-squares solution ``J^T (J J^T + lambda^2 I)^-1 rhs``.

    Args:
        jac: (m, n) Jacobian.
        rhs: (m,) task-space vector.
        damping: lambda >= 0.

    Returns:
        (n,) joint-space vector.
    """
    j = np.asarray(jac, dtype=np.float64)
    r = np.asarray(rhs, dtype=np.float64)
    a = j @ j.T + (damping**2) * np.eye(j.shape[0])
    return j.T @ np.linalg.solve(a, r)


def orientation_error(mat: npt.ArrayLike, target_mat: npt.ArrayLike) -> FloatArray:
    """Rotation vector (world frame, rad) turning ``mat`` into ``target_mat``.

    Args:
        mat: (3, 3) current rotation (frame to world).
        target_mat: (3, 3) target rotation (frame to world).

    Returns:
        (3,) axis * angle with ``target = exp([e]) mat``.
    """
    r = np.asarray(target_mat, dtype=np.float64) @ np.asarray(mat, dtype=np.float64).T
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, r.reshape(-1))
    err = np.empty(3)
    mujoco.mju_quat2Vel(err, quat, 1.0)
    return err


def joint_velocity(
    jac: npt.ArrayLike,
    twist: npt.ArrayLike,
    q: npt.ArrayLike,
    *,
    q_home: npt.ArrayLike,
    lower: npt.ArrayLike,
    upper: npt.ArrayLike,
    max_speed: npt.ArrayLike,
    dt: float,
    params: IKParams = IKParams(),
) -> FloatArray:
    """Joint velocities realising a site twist, within joint limits and speed limits.

    DLS on the (6, n) site Jacobian (orientation rows weighted by ``params.rot_weight``),
    plus a nullspace motion toward ``q_home``; then the whole vector is scaled down so no
    joint exceeds its speed limit, and each joint is clipped so that one step of ``dt`` keeps
    it ``limit_margin`` inside its range.

    Args:
        jac: (6, n) Jacobian of the site, rows (linear; angular), world frame.
        twist: (6,) desired site twist (v m/s, w rad/s), world frame.
        q: (n,) current joint angles, rad.
        q_home: (n,) preferred joint angles for the nullspace task, rad.
        lower: (n,) lower limits, rad.
        upper: (n,) upper limits, rad.
        max_speed: (n,) joint speed limits, rad/s.
        dt: Control period, s (> 0).
        params: Tuning.

    Returns:
        (n,) joint velocities, rad/s.
    """
    if dt <= 0.0:
        raise InvalidParameterError(f"dt must be positive, got {dt}")
    j = np.array(jac, dtype=np.float64)
    x = np.array(twist, dtype=np.float64)
    j[3:] *= params.rot_weight
    x[3:] *= params.rot_weight
    qv = np.asarray(q, dtype=np.float64)
    qdot = dls(j, x, params.damping)
    if params.nullspace_gain > 0.0:
        pinv = j.T @ np.linalg.inv(j @ j.T + (params.damping**2) * np.eye(6))
        null = np.eye(j.shape[1]) - pinv @ j
        qdot = qdot + null @ (params.nullspace_gain * (np.asarray(q_home) - qv))
    vmax = params.speed_scale * np.asarray(max_speed, dtype=np.float64)
    qdot = _speed_limited(qdot, vmax)
    lo = np.minimum((np.asarray(lower) + params.limit_margin - qv) / dt, 0.0)
    hi = np.maximum((np.asarray(upper) - params.limit_margin - qv) / dt, 0.0)
    # a joint clipped at its limit is locked there and the twist re-solved with the others
    # (the arm is redundant), else the TCP leaves its path by what the locked joint lacks
    free = np.ones(j.shape[1], dtype=bool)
    for _ in range(3):
        clipped = free & ((qdot < lo - 1e-12) | (qdot > hi + 1e-12))
        if not clipped.any():
            break
        qdot = np.clip(qdot, lo, hi)
        free &= ~clipped
        if free.sum() < 6:
            break
        rest = x - j[:, ~free] @ qdot[~free]
        qdot[free] = dls(j[:, free], rest, params.damping)
        qdot = _speed_limited(qdot, vmax)
    return np.clip(qdot, lo, hi)


def _speed_limited(qdot: FloatArray, vmax: FloatArray) -> FloatArray:
    """``qdot`` scaled down as a whole so that no joint exceeds its speed ``vmax``."""
    ratio = float(np.max(np.abs(qdot) / vmax))
    return qdot / ratio if ratio > 1.0 else qdot


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`ArmIK.solve`.

    Attributes:
        q: (n,) joint angles reached, rad.
        converged: Whether both errors fell under the tolerances.
        pos_error: Final site position error, m.
        rot_error: Final site orientation error, rad.
        iterations: Iterations used.
    """

    q: FloatArray
    converged: bool
    pos_error: float
    rot_error: float
    iterations: int


class ArmIK:
    """Handles of one arm in a compiled model: its joints, its site, its limits.

    The class keeps indices only; every method takes the ``MjData`` to read, so one
    instance serves any number of data copies. Joint order is the order of ``joints``.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        site: str,
        joints: Sequence[str],
        max_speed: npt.ArrayLike,
        q_home: npt.ArrayLike | None = None,
        params: IKParams = IKParams(),
    ) -> None:
        """Look up the site and joints.

        Args:
            model: Compiled model.
            site: Name of the controlled site (e.g. ``right/tcp``).
            joints: Names of the arm's hinge joints, n entries.
            max_speed: (n,) joint speed limits, rad/s.
            q_home: (n,) nullspace target, rad; defaults to the middle of the ranges.
            params: Tuning.
        """
        self.model = model
        self.site_id = _lookup(model, mujoco.mjtObj.mjOBJ_SITE, site)
        ids = [_lookup(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in joints]
        self.qpos_adr = np.array([model.jnt_qposadr[i] for i in ids], dtype=np.int64)
        self.dof_adr = np.array([model.jnt_dofadr[i] for i in ids], dtype=np.int64)
        self.lower = np.array([model.jnt_range[i, 0] for i in ids], dtype=np.float64)
        self.upper = np.array([model.jnt_range[i, 1] for i in ids], dtype=np.float64)
        self.max_speed = np.asarray(max_speed, dtype=np.float64).copy()
        if self.max_speed.shape != (len(ids),) or np.any(self.max_speed <= 0.0):
            raise InvalidParameterError(
                f"max_speed must be {len(ids)} positive joint speeds (rad/s)"
            )
        mid = 0.5 * (self.lower + self.upper)
        self.q_home = mid if q_home is None else np.asarray(q_home, dtype=np.float64).copy()
        self.params = params
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self._scratch = mujoco.MjData(model)  # solve()'s working state, reused

    def q(self, data: mujoco.MjData) -> FloatArray:
        """(n,) current joint angles, rad."""
        return np.array(data.qpos[self.qpos_adr])

    def site_pose(self, data: mujoco.MjData) -> tuple[FloatArray, FloatArray]:
        """Site position (3,) m and rotation (3, 3), world frame (needs kinematics done)."""
        return (
            np.array(data.site_xpos[self.site_id]),
            np.array(data.site_xmat[self.site_id]).reshape(3, 3),
        )

    def jacobian(self, data: mujoco.MjData) -> FloatArray:
        """(6, n) site Jacobian (linear rows, then angular), world frame.

        ``data`` must have positions propagated (``mj_kinematics`` and ``mj_comPos``, or a
        full ``mj_forward``/``mj_step``).
        """
        mujoco.mj_jacSite(self.model, data, self._jacp, self._jacr, self.site_id)
        return np.vstack([self._jacp[:, self.dof_adr], self._jacr[:, self.dof_adr]])

    def velocity(self, data: mujoco.MjData, twist: npt.ArrayLike, dt: float) -> FloatArray:
        """(n,) joint velocities (rad/s) giving the site the world-frame ``twist``."""
        return joint_velocity(
            self.jacobian(data),
            twist,
            self.q(data),
            q_home=self.q_home,
            lower=self.lower,
            upper=self.upper,
            max_speed=self.max_speed,
            dt=dt,
            params=self.params,
        )

    def solve(
        self,
        data: mujoco.MjData,
        target_pos: npt.ArrayLike,
        target_mat: npt.ArrayLike,
        *,
        pos_tol: float = 1e-4,
        rot_tol: float = 1e-3,
        max_iter: int = 300,
        gain: float = 0.5,
    ) -> IKResult:
        """Iterate the differential IK to a target pose, on a scratch copy of ``data``.

        ``data`` itself is not modified. Each iteration asks for the twist ``gain`` times the
        pose error per unit time and integrates one unit step (speed and joint limits hold).

        Args:
            data: State to start from (other joints stay as they are).
            target_pos: (3,) site position target, world frame, m.
            target_mat: (3, 3) site rotation target, world frame.
            pos_tol: Position tolerance, m.
            rot_tol: Orientation tolerance, rad.
            max_iter: Iteration budget.
            gain: Fraction of the error corrected per iteration, in (0, 1].

        Returns:
            The :class:`IKResult` (``q`` is the best iterate).
        """
        scratch = self._scratch
        scratch.qpos[:] = data.qpos
        tp = np.asarray(target_pos, dtype=np.float64)
        tm = np.asarray(target_mat, dtype=np.float64).reshape(3, 3)
        dt = 0.05  # one pseudo-time step per iteration; speeds cap the step to ~0.15 rad
        # the nullspace pull toward home would bias the converged pose: solve without it
        params = replace(self.params, nullspace_gain=0.0)
        pos_err = rot_err = np.inf
        it = 0
        for it in range(max_iter + 1):
            mujoco.mj_kinematics(self.model, scratch)
            mujoco.mj_comPos(self.model, scratch)
            pos, mat = self.site_pose(scratch)
            e_pos = tp - pos
            e_rot = orientation_error(mat, tm)
            pos_err, rot_err = float(np.linalg.norm(e_pos)), float(np.linalg.norm(e_rot))
            if (pos_err < pos_tol and rot_err < rot_tol) or it == max_iter:
                break
            twist = gain * np.concatenate([e_pos, e_rot]) / dt
            qdot = joint_velocity(
                self.jacobian(scratch),
                twist,
                self.q(scratch),
                q_home=self.q_home,
                lower=self.lower,
                upper=self.upper,
                max_speed=self.max_speed,
                dt=dt,
                params=params,
            )
            scratch.qpos[self.qpos_adr] += qdot * dt
        q = np.array(scratch.qpos[self.qpos_adr])
        return IKResult(q, pos_err < pos_tol and rot_err < rot_tol, pos_err, rot_err, it)


def _lookup(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        raise InvalidParameterError(
            f"no {kind.name.removeprefix('mjOBJ_').lower()} named {name!r} in the model; "
            "check the side prefix (left/ or right/)"
        )
    return int(idx)
