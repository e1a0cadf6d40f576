"""Differential inverse kinematics of one arm: damped least squares on a site Jacobian."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from operator import truediv

import mujoco
import numpy as np
import numpy.typing as npt

from planners.errors import InvalidParameterError

FloatArray = npt.NDArray[np.float64]

try:  # the clip ufunc np.clip calls, without np.clip's Python wrappers; same values
    from numpy._core import umath as _umath

    _clip = getattr(_umath, "clip", np.clip)
except ImportError:  # pragma: no cover - numpy < 2
    _clip = np.clip


def clip_into(a: FloatArray, lo: FloatArray, hi: FloatArray, out: FloatArray) -> FloatArray:
    """``np.clip(a, lo, hi, out=out)`` by the ufunc itself (np.clip's wrapper is slow)."""
    return _clip(a, lo, hi, out=out)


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


#: Stall test of :meth:`ArmIK.solve`: iterations over which the pose error must fall by
#: :data:`STALL_DROP` (a fraction); orientation errors weigh :data:`STALL_ROT_WEIGHT_M`
#: metres per radian; the test starts after :data:`STALL_MIN_ITERS` iterations (solves that
#: sit on a plateau for 40 iterations and then converge take up to about 70 in all).
STALL_ITERS = 40
STALL_MIN_ITERS = 100
STALL_DROP = 0.05
STALL_ROT_WEIGHT_M = 0.1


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
        # velocity_into()'s buffers: J rows (linear; angular) as mj_jacSite fills them, the
        # arm's columns as a view, and the weighted 6 x n and n x n working matrices
        n = len(ids)
        self._jac6 = np.zeros((6, model.nv))
        self._jac6_p, self._jac6_r = self._jac6[:3], self._jac6[3:]
        self._qpos_ix = as_index(self.qpos_adr)
        dof_ix = as_index(self.dof_adr)
        self._jac_cols = self._jac6[:, dof_ix] if isinstance(dof_ix, slice) else None
        self._jtj, self._rhs, self._q_next = np.zeros((n, n)), np.zeros(n), np.zeros(n)
        self._tuned: IKParams | None = None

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
        """(n,) joint velocities (rad/s) giving the site the world-frame ``twist``.

        The values of :func:`joint_velocity` on :meth:`jacobian` with this arm's limits,
        home and :attr:`params` (computed by :meth:`velocity_into`).
        """
        out = np.empty(len(self.lower))
        return self.velocity_into(data, np.asarray(twist, dtype=np.float64), dt, out)

    def velocity_into(
        self,
        data: mujoco.MjData,
        twist: FloatArray,
        dt: float,
        out: FloatArray,
        nullspace: bool = True,
    ) -> FloatArray:
        """:meth:`velocity` written into ``out``, on preallocated buffers.

        One ``mj_jacSite`` and one n x n Cholesky solve (MuJoCo's ``mju_`` routines): with
        the damped ``J^+ = (J^T J + l^2 I)^-1 J^T``, :func:`joint_velocity`'s
        ``J^+ x + (I - J^+ J) z`` is ``(J^T J + l^2 I)^-1 (J^T x + l^2 z)``, the normal
        equations of ``J`` stacked on ``l I`` for the right-hand side ``x`` stacked on
        ``l z``. A joint that would leave its range within ``dt`` is locked at its limit
        and the twist re-solved with the others, as :func:`joint_velocity` does; without
        damping (a singular ``J^T J``) :func:`joint_velocity` itself runs.

        Args:
            data: State with positions propagated (as for :meth:`jacobian`).
            twist: (6,) float64 site twist (v m/s, w rad/s), world frame.
            dt: Control period, s (> 0).
            out: (n,) float64 array the joint velocities (rad/s) are written to.
            nullspace: Pull toward :attr:`q_home` (``params.nullspace_gain``); ``False``
                solves as with ``nullspace_gain = 0``.

        Returns:
            ``out``.
        """
        if self.params is not self._tuned:
            self._tune(self.params)
        if not dt > 0.0:
            raise InvalidParameterError(f"dt must be positive, got {dt}")
        mujoco.mj_jacSite(self.model, data, self._jac6_p, self._jac6_r, self.site_id)
        q = data.qpos[self._qpos_ix]
        a, rhs = self._jtj, self._rhs
        cols = self._jac6[:, self.dof_adr] if self._jac_cols is None else self._jac_cols
        np.multiply(cols, self._w_col, out=self._jw)  # rows 0-5 of J_aug
        np.multiply(twist, self._w_row, out=self._xw)  # entries 0-5 of x_aug
        if nullspace and self._l2k > 0.0:  # entries 6..: l z = l k (q_home - q)
            mujoco.mju_sub(self._xw_null, self.q_home, q)
            mujoco.mju_scl(self._xw_null, self._xw_null, self._lk)
        else:
            self._xw_null.fill(0.0)
        mujoco.mju_sqrMatTD(a, self._jaug, None)  # J^T J + l^2 I
        mujoco.mju_mulMatTVec(rhs, self._jaug, self._xaug)  # J^T x + l^2 z
        if self._l2 <= 0.0 or mujoco.mju_cholFactor(a, 0.0) < len(rhs):
            return self._velocity_general(q, twist, dt, out, nullspace)
        mujoco.mju_cholSolve(out, a, rhs)
        ratio = max(map(truediv, map(abs, out.tolist()), self._vmax_list))
        if ratio > 1.0:  # scaled down as a whole to the joint speed limits
            np.divide(out, ratio, out=out)
        # within the joints' range after dt: joint_velocity would clip nothing
        q_next = self._q_next
        mujoco.mju_addScl(q_next, q, out, dt)
        tol = 1e-12 * dt
        lows, highs = self._lower_m_list, self._upper_m_list
        for lo, hi, qi, qn in zip(lows, highs, q.tolist(), q_next.tolist(), strict=True):
            if qn < min(lo, qi) - tol or qn > max(hi, qi) + tol:
                return self._lock_and_resolve(q, dt, out)
        return out

    def _lock_and_resolve(self, q: FloatArray, dt: float, out: FloatArray) -> FloatArray:
        """:func:`joint_velocity`'s joint-limit step on the speed-limited solution ``out``.

        A joint clipped at its limit is locked there and the (weighted) twist re-solved
        with the others, on the weighted Jacobian and twist :meth:`velocity_into` left in
        its buffers (as :func:`joint_velocity` does, without the nullspace term).
        """
        lo = np.minimum((self._lower_m - q) / dt, 0.0)
        hi = np.maximum((self._upper_m - q) / dt, 0.0)
        jw, xw = self._jw, self._xw
        free = np.ones(len(out), dtype=bool)
        for _ in range(3):
            clipped = free & ((out < lo - 1e-12) | (out > hi + 1e-12))
            if not clipped.any():
                break
            np.clip(out, lo, hi, out=out)
            free &= ~clipped
            if free.sum() < 6:
                break
            rest = xw - jw[:, ~free] @ out[~free]
            out[free] = dls(jw[:, free], rest, self.params.damping)
            ratio = float(np.max(np.abs(out) / self._vmax))
            if ratio > 1.0:
                np.divide(out, ratio, out=out)
        return np.clip(out, lo, hi, out=out)

    def _tune(self, p: IKParams) -> None:
        """The constants of :meth:`velocity_into` for the tuning ``p``."""
        n = len(self.lower)
        w = np.array([1.0, 1.0, 1.0, p.rot_weight, p.rot_weight, p.rot_weight])
        self._w_row, self._w_col = w, w[:, None].copy()
        lam = p.damping
        self._l2 = lam * lam
        self._l2k = self._l2 * p.nullspace_gain
        self._lk = lam * p.nullspace_gain
        self._jaug = np.zeros((6 + n, n))  # J (weighted rows) stacked on l I
        self._jaug[6:] = lam * np.eye(n)
        self._jw = self._jaug[:6]
        self._xaug = np.zeros(6 + n)
        self._xw, self._xw_null = self._xaug[:6], self._xaug[6:]
        self._vmax = p.speed_scale * self.max_speed
        self._vmax_list = self._vmax.tolist()
        self._lower_m, self._upper_m = self.lower + p.limit_margin, self.upper - p.limit_margin
        self._lower_m_list, self._upper_m_list = self._lower_m.tolist(), self._upper_m.tolist()
        self._no_null = replace(p, nullspace_gain=0.0)
        self._tuned = p

    def _velocity_general(
        self, q: FloatArray, twist: FloatArray, dt: float, out: FloatArray, nullspace: bool
    ) -> FloatArray:
        """:func:`joint_velocity` on the Jacobian :meth:`velocity_into` just computed."""
        out[:] = joint_velocity(
            self._jac6[:, self.dof_adr],
            twist,
            q,
            q_home=self.q_home,
            lower=self.lower,
            upper=self.upper,
            max_speed=self.max_speed,
            dt=dt,
            params=self.params if nullspace else self._no_null,
        )
        return out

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
        stall_iters: int | None = STALL_ITERS,
    ) -> IKResult:
        """Iterate the differential IK to a target pose, on a scratch copy of ``data``.

        ``data`` itself is not modified. Each iteration asks for the twist ``gain`` times the
        pose error per unit time and integrates one unit step (speed and joint limits hold).
        After :data:`STALL_MIN_ITERS` iterations it stops early when the pose error
        (position in m plus :data:`STALL_ROT_WEIGHT_M` per rad) has not fallen by
        :data:`STALL_DROP` over the last ``stall_iters`` iterations: the arm is stuck at
        its limits or the target is out of reach.

        Args:
            data: State to start from (other joints stay as they are).
            target_pos: (3,) site position target, world frame, m.
            target_mat: (3, 3) site rotation target, world frame.
            pos_tol: Position tolerance, m.
            rot_tol: Orientation tolerance, rad.
            max_iter: Iteration budget.
            gain: Fraction of the error corrected per iteration, in (0, 1].
            stall_iters: Window of the stall test; ``None``: iterate up to ``max_iter``.

        Returns:
            The :class:`IKResult` (``q`` is the best iterate).
        """
        scratch = self._scratch
        scratch.qpos[:] = data.qpos
        tp = np.asarray(target_pos, dtype=np.float64).reshape(3)
        tm = np.ascontiguousarray(np.asarray(target_mat, dtype=np.float64).reshape(3, 3))
        dt = 0.05  # one pseudo-time step per iteration; speeds cap the step to ~0.15 rad
        pos_err = rot_err = np.inf
        it = 0
        twist, qdot = np.zeros(6), np.zeros(len(self.lower))
        e_pos, e_rot = twist[:3], twist[3:]
        rel, quat = np.zeros((3, 3)), np.zeros(4)
        xpos, xmat = scratch.site_xpos[self.site_id], scratch.site_xmat[self.site_id]
        xmat33 = xmat.reshape(3, 3)
        q = scratch.qpos[self._qpos_ix]  # a view for an arm's consecutive joints
        if stall_iters is not None and (isinstance(stall_iters, bool) or stall_iters < 1):
            raise InvalidParameterError(
                f"stall_iters must be an int >= 1 (e.g. {STALL_ITERS}) or None, got {stall_iters!r}"
            )
        window = stall_iters or 0
        history = [math.inf] * window  # the pose errors of the last ``window`` iterations
        for it in range(max_iter + 1):
            mujoco.mj_kinematics(self.model, scratch)
            mujoco.mj_comPos(self.model, scratch)
            np.subtract(tp, xpos, out=e_pos)
            mujoco.mju_mulMatMatT(rel, tm, xmat33)  # orientation_error(mat, tm)
            mujoco.mju_mat2Quat(quat, rel.reshape(-1))
            mujoco.mju_quat2Vel(e_rot, quat, 1.0)
            pos_err, rot_err = mujoco.mju_norm3(e_pos), mujoco.mju_norm3(e_rot)
            if (pos_err < pos_tol and rot_err < rot_tol) or it == max_iter:
                break
            if window:
                err = pos_err + STALL_ROT_WEIGHT_M * rot_err
                if it >= STALL_MIN_ITERS and err > (1.0 - STALL_DROP) * history[it % window]:
                    break  # no real progress over the window: stuck
                history[it % window] = err
            twist *= gain / dt
            # the nullspace pull toward home would bias the converged pose: solve without it
            self.velocity_into(scratch, twist, dt, qdot, nullspace=False)
            if isinstance(self._qpos_ix, slice):
                mujoco.mju_addToScl(q, qdot, dt)
            else:
                scratch.qpos[self.qpos_adr] += qdot * dt
        q = np.array(scratch.qpos[self.qpos_adr])
        return IKResult(q, pos_err < pos_tol and rot_err < rot_tol, pos_err, rot_err, it)


def as_index(ids: npt.NDArray[np.int64]) -> slice | npt.NDArray[np.int64]:
    """A slice for consecutive ids (indexing gives a view, no gather), else the ids."""
    if len(ids) and (np.diff(ids) == 1).all():
        return slice(int(ids[0]), int(ids[-1]) + 1)
    return ids


def _lookup(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        raise InvalidParameterError(
            f"no {kind.name.removeprefix('mjOBJ_').lower()} named {name!r} in the model; "
            "check the side prefix (left/ or right/)"
        )
    return int(idx)
