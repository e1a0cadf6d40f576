"""The paper's scripted push controller (section VII, eqs. 12-13) as a policy for YumiPush-v0."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class ScriptedPushPolicy:
    """P-controlled pushes: a straight push for translations, an arc for rotations.

    Translation (eq. 12): the pusher moves along ``-e`` (``e`` = desired minus achieved
    contact displacement, in the holding frame ``H``) at speed ``gain * |e|``, kept between
    ``min_speed`` and the env's limit, with no angular velocity. Rotation (eq. 13): the
    object is turned about the grasp axis ``x_H`` through the principal contact at
    ``beta_dot = -gain_rot * e_gamma``; the pusher TCP follows the arc
    ``v = beta_dot x_H x r`` with ``w = beta_dot x_H`` so its contact with the object does not
    change, and advances along its approach axis while it feels less than
    ``contact_force_n``. Each motion also corrects the other error (the visual feedback of
    the paper): translations turn back unwanted rotation, rotations push back contact drift.
    The grip is relaxed to ``push_grip_n`` during the push and tightened to
    the env's maximum once both errors are within ``settle_fraction`` of the tolerances.

    The policy is stateless; ``predict`` follows the stable-baselines3 signature and accepts
    single or batched (leading axis) observations.

    Args:
        env: A ``YumiPush-v0`` env (wrapped or not).
        gain: Translation gain, 1/s.
        gain_rot: Rotation gain, 1/s.
        min_speed: Smallest push speed, m/s.
        min_rate: Smallest rotation rate, rad/s.
        approach_speed: Approach speed toward the object without contact, m/s.
        contact_force_n: Pusher force kept on the object during rotations, N.
        force_gain: Approach speed per newton of missing pusher force, m/s/N.
        push_grip_n: Holding grip force during translations, N.
        rotate_grip_n: Holding grip force during rotations, N.
        settle_fraction: Fraction of the success tolerances at which the push stops.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        gain: float = 3.0,
        gain_rot: float = 3.0,
        min_speed: float = 0.004,
        min_rate: float = 0.1,
        approach_speed: float = 0.01,
        contact_force_n: float = 1.0,
        force_gain: float = 0.02,
        push_grip_n: float = 4.0,
        rotate_grip_n: float = 4.0,
        settle_fraction: float = 0.4,
    ) -> None:
        u = env.unwrapped
        self._limits(
            float(u.speed_scale[0]),  # type: ignore[attr-defined]
            float(u.speed_scale[3]),  # type: ignore[attr-defined]
            float(u.force_lo),  # type: ignore[attr-defined]
            float(u.force_span),  # type: ignore[attr-defined]
            float(u.metric.pos_tol_m) * settle_fraction,  # type: ignore[attr-defined]
            float(u.metric.rot_tol_rad) * settle_fraction,  # type: ignore[attr-defined]
        )
        self._gains(
            gain,
            gain_rot,
            min_speed,
            min_rate,
            approach_speed,
            contact_force_n,
            force_gain,
            push_grip_n,
            rotate_grip_n,
        )

    @classmethod
    def from_limits(
        cls,
        max_linear_speed: float,
        max_angular_speed: float,
        grip_force_range: tuple[float, float],
        pos_tol_m: float,
        rot_tol_rad: float,
        settle_fraction: float = 0.4,
    ) -> ScriptedPushPolicy:
        """The policy (default gains) for the action scales and tolerances of a YumiPush env.

        For running it outside a ``YumiPush-v0`` env (e.g. on the rebuilt observation of
        :class:`dmg_gym.policies.learned_push.LearnedPushPrimitive`); the arguments are the env's
        ``max_linear_speed`` (m/s), ``max_angular_speed`` (rad/s), ``grip_force_range`` (N)
        and success tolerances (m, rad).
        """
        self = cls.__new__(cls)
        lo, hi = float(grip_force_range[0]), float(grip_force_range[1])
        self._limits(
            float(max_linear_speed),
            float(max_angular_speed),
            lo,
            hi - lo,
            float(pos_tol_m) * settle_fraction,
            float(rot_tol_rad) * settle_fraction,
        )
        self._gains(3.0, 3.0, 0.004, 0.1, 0.01, 1.0, 0.02, 4.0, 4.0)
        return self

    def _limits(
        self, v_max: float, w_max: float, f_lo: float, f_span: float, pos: float, rot: float
    ) -> None:
        self.v_max, self.w_max = v_max, w_max
        self.f_lo, self.f_span = f_lo, f_span
        self.pos_tol, self.rot_tol = pos, rot

    def _gains(
        self,
        gain: float,
        gain_rot: float,
        min_speed: float,
        min_rate: float,
        approach_speed: float,
        contact_force_n: float,
        force_gain: float,
        push_grip_n: float,
        rotate_grip_n: float,
    ) -> None:
        self.gain, self.gain_rot = gain, gain_rot
        self.min_speed, self.min_rate = min_speed, min_rate
        self.approach_speed, self.contact_force_n = approach_speed, contact_force_n
        self.force_gain = force_gain
        self.push_grip_n, self.rotate_grip_n = push_grip_n, rotate_grip_n

    def _grip(self, force: float) -> float:
        return float(np.clip(2.0 * (force - self.f_lo) / self.f_span - 1.0, -1.0, 1.0))

    def action(self, obs: dict[str, FloatArray]) -> npt.NDArray[np.float32]:
        """(7,) float32 action of one observation."""
        o, ach, des = obs["observation"], obs["achieved_goal"], obs["desired_goal"]
        a = np.zeros(7)
        e = des - ach
        e[0] = 0.0
        e[3] = np.angle(np.exp(1j * e[3]))
        rotation = abs(des[3]) > 1e-9
        dist = float(np.linalg.norm(e[1:3]))
        pos_done, rot_done = dist <= self.pos_tol, abs(e[3]) <= self.rot_tol
        if pos_done and rot_done:
            a[6] = 1.0  # tighten at the end, stop
            return a.astype(np.float32)
        # eq. 13: turn about the grasp axis through the contact (a correction on translations)
        rate = -self.gain_rot * e[3]
        if rotation and not rot_done:
            rate = float(np.sign(rate) * np.clip(abs(rate), self.min_rate, self.w_max))
        w = np.array([rate, 0.0, 0.0])
        r = o[9:12].copy()
        r[0] = 0.0
        v = np.cross(w, r)
        # eq. 12: push along -e (the main motion of translations, a correction on rotations)
        speed = self.gain * dist
        if not rotation and not pos_done:
            speed = float(np.clip(speed, self.min_speed, self.v_max))
        if dist > 0.0:
            v[1:3] -= speed * e[1:3] / dist
        if rotation:  # keep the pusher pressed on the object
            push_in = np.clip(
                self.force_gain * (self.contact_force_n - o[22]), 0.0, self.approach_speed
            )
            v += push_in * np.cross(o[12:15], o[15:18])
        a[6] = self._grip(self.rotate_grip_n if rotation else self.push_grip_n)
        a[:3] = v / self.v_max
        a[3:6] = w / self.w_max
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    def predict(
        self,
        observation: dict[str, FloatArray],
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], Any]:
        """Actions for one or a batch of observations: ``(action, state)`` as in SB3."""
        o = np.asarray(observation["observation"])
        if o.ndim == 1:
            return self.action(observation), state
        batch = [
            self.action({k: np.asarray(v)[i] for k, v in observation.items()})
            for i in range(o.shape[0])
        ]
        return np.stack(batch), state
