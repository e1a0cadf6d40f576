"""Per-env-step differential IK of one arm: a TCP twist to joint-servo targets, no allocations."""

from __future__ import annotations

from operator import mul

import mujoco
import numpy as np
import numpy.typing as npt

from dmg_gym.robot.kinematics import Side, arm_joints
from dmg_gym.robot.model import arm_names

FloatArray = npt.NDArray[np.float64]


try:  # the clip ufunc np.clip calls, without np.clip's Python wrappers; same values
    from numpy._core import umath as _umath

    _clip = getattr(_umath, "clip", np.clip)
except ImportError:  # pragma: no cover - numpy < 2
    _clip = np.clip


class ArmTwistController:
    """Joint targets of one arm's position servos that realise a commanded TCP twist.

    One call of :meth:`apply` per env step: the TCP Jacobian is computed once (``mj_jacSite``
    into preallocated buffers), the joint velocity comes from one damped-least-squares solve
    with a nullspace pull toward the reset configuration, it is scaled to the joint speed
    limits, and the servo targets integrate it over the env step. The targets never lead the
    measured joints by more than ``max_lead`` (anti-windup while pushing against contacts).

    State: the joint targets :attr:`q_cmd` (rad) and the nullspace target; both are set by
    :meth:`reset` from the current joints, so a reset restores everything.

    Args:
        model: Compiled scene.
        side: ``"left"`` or ``"right"``.
        damping: DLS damping (m, rad).
        rot_weight: Weight of the angular rows against the linear ones, m/rad.
        nullspace_gain: Gain of the pull toward the reset configuration, 1/s.
        max_lead: Largest target-minus-measured joint gap, rad.
        limit_margin: Targets are kept this far inside the joint ranges, rad.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        side: Side,
        *,
        damping: float = 0.02,
        rot_weight: float = 0.2,
        nullspace_gain: float = 0.5,
        max_lead: float = 0.05,
        limit_margin: float = 0.02,
    ) -> None:
        names = arm_names(side)
        self.model = model
        self.side = side
        self.site_id = int(model.site(names.tcp_site).id)
        jids = [int(model.joint(j).id) for j in names.joints]
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in jids], dtype=np.int64)
        self.dof_adr = np.array([model.jnt_dofadr[j] for j in jids], dtype=np.int64)
        self.act_ids = np.array([model.actuator(a).id for a in names.actuators], dtype=np.int64)
        rng = model.jnt_range[jids]
        self.lower = rng[:, 0] + limit_margin
        self.upper = rng[:, 1] - limit_margin
        self.inv_speed = 1.0 / np.array([j.max_speed for j in arm_joints(side)])
        self.weights = np.array([1.0, 1.0, 1.0, rot_weight, rot_weight, rot_weight])
        self.damp_eye = (damping**2) * np.eye(len(jids))
        self.nullspace_gain = nullspace_gain
        self._l2k = damping**2 * nullspace_gain  # l^2 k of the nullspace term, 1/s
        self.max_lead = max_lead
        self._jac = np.zeros((6, model.nv))
        self.q_cmd = np.zeros(7)
        self.q_home = np.zeros(7)
        self._l2k_home = np.zeros(7)
        self._jacp, self._jacr = self._jac[:3], self._jac[3:]  # views mj_jacSite fills
        self._w_col = self.weights[:, None].copy()
        self._qpos_ix = _as_index(self.qpos_adr)
        self._dof_ix = _as_index(self.dof_adr)
        self._act_ix = _as_index(self.act_ids)
        self._inv_speed_list: list[float] = self.inv_speed.tolist()
        self._lead = np.zeros((2, 7))
        n = len(jids)
        self._jac_w, self._jtj = np.zeros((6, n)), np.zeros((n, n))
        self._twist_w, self._rhs, self._qdot = np.zeros(6), np.zeros(n), np.zeros(n)
        self._lead_offsets = np.array([[-max_lead], [max_lead]])

    def reset(self, data: mujoco.MjData) -> None:
        """Take the current joints as servo targets and nullspace target; writes ``ctrl``."""
        self.q_cmd[:] = data.qpos[self.qpos_adr]
        self.q_home[:] = self.q_cmd
        self._l2k_home = self._l2k * self.q_home
        data.ctrl[self.act_ids] = self.q_cmd

    def apply(self, data: mujoco.MjData, twist: FloatArray, dt: float) -> None:
        """Integrate the joint targets for a TCP twist held during ``dt`` and write ``ctrl``.

        Args:
            data: State whose kinematics are current (after ``mj_step``/``mj_forward``).
            twist: (6,) TCP twist (v m/s, w rad/s), world frame.
            dt: Env step duration, s.
        """
        mujoco.mj_jacSite(self.model, data, self._jacp, self._jacr, self.site_id)
        jac, jtj, rhs, qdot = self._jac_w, self._jtj, self._rhs, self._qdot
        np.multiply(self._jac[:, self._dof_ix], self._w_col, out=jac)  # weighted J (6, 7)
        np.multiply(twist, self.weights, out=self._twist_w)
        q = data.qpos[self._qpos_ix]
        # qdot = J^+ x + (I - J^+ J) z with the damped J^+ = (J^T J + l^2 I)^-1 J^T, which is
        # (J^T J + l^2 I)^-1 (J^T x + l^2 z) for z = k (q_home - q): one 7x7 Cholesky solve
        # (MuJoCo's mju_ routines on preallocated buffers: fewer, cheaper calls than numpy's)
        mujoco.mju_sqrMatTD(jtj, jac, None)
        np.add(jtj, self.damp_eye, out=jtj)
        mujoco.mju_mulMatTVec(rhs, jac, self._twist_w)
        np.add(rhs, self._l2k_home, out=rhs)
        np.subtract(rhs, self._l2k * q, out=rhs)
        mujoco.mju_cholFactor(jtj, 0.0)
        mujoco.mju_cholSolve(qdot, jtj, rhs)
        ratio = max(map(mul, map(abs, qdot.tolist()), self._inv_speed_list))
        qdot *= dt / ratio if ratio > 1.0 else dt  # scaled to the joint speed limits
        q_new = self.q_cmd
        q_new += qdot
        # clip to q -/+ max_lead, then to the joint range (the ufunc: np.clip's wrapper is slow)
        lead = self._lead
        np.add(q, self._lead_offsets, out=lead)  # rows q - max_lead, q + max_lead
        _clip(q_new, lead[0], lead[1], out=q_new)
        _clip(q_new, self.lower, self.upper, out=q_new)
        data.ctrl[self._act_ix] = q_new

    def hold(self, data: mujoco.MjData) -> None:
        """Keep the current targets (zero twist, no IK needed); writes ``ctrl``."""
        data.ctrl[self._act_ix] = self.q_cmd


def _as_index(ids: npt.NDArray[np.int64]) -> slice | npt.NDArray[np.int64]:
    """A slice for consecutive ids (a view, no gather), else the ids themselves."""
    if len(ids) and (np.diff(ids) == 1).all():
        return slice(int(ids[0]), int(ids[-1]) + 1)
    return ids
