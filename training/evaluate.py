"""Evaluate a learned push policy and the scripted push on the same seeded goals."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dmg_gym.policies.deps import require
from dmg_gym.policies.load import load_run
from planners.errors import InvalidParameterError
from training.config import RunConfig, eval_env_kwargs

__all__ = [
    "Episode",
    "HoldAtGoal",
    "evaluate_policy",
    "evaluate_push",
    "load_run",
    "run_episode",
    "run_policies",
    "summarize",
]


@dataclass(frozen=True)
class Episode:
    """Outcome of one evaluation episode (final step of the episode).

    Attributes:
        success: ``info["is_success"]`` at the last step.
        pos_error_m: Contact displacement error at the last step, m.
        rot_error_rad: Finger angle error at the last step, rad.
        steps: Episode length (env steps).
        first_success_step: First step (1-based) with ``is_success``, or 0 if never.
        dropped: The object was dropped (termination).
        unstable: The simulation diverged (truncation).
    """

    success: bool
    pos_error_m: float
    rot_error_rad: float
    steps: int
    first_success_step: int
    dropped: bool
    unstable: bool


class HoldAtGoal:
    """A policy that stops pushing and grips hard once the goal is within tolerance.

    The scripted push's own stopping rule (``ScriptedPushPolicy.settle_fraction``) put
    around a learned policy: when the observed goal errors are within ``fraction`` of the
    success tolerances, the action is zero twist with the largest grip force; otherwise
    the wrapped policy acts. Uses the observation only.

    Args:
        policy: SB3-style policy (``predict``).
        pos_tol_m: Position tolerance of the env, m.
        rot_tol_rad: Rotation tolerance of the env, rad.
        fraction: Fraction of the tolerances at which the push stops.
    """

    def __init__(
        self, policy: Any, pos_tol_m: float, rot_tol_rad: float, fraction: float = 0.4
    ) -> None:
        self.policy = policy
        self.pos_tol, self.rot_tol = pos_tol_m * fraction, rot_tol_rad * fraction

    def predict(
        self,
        observation: dict[str, Any],
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Any, Any]:
        """``(action, state)`` of one (unbatched) observation, as SB3's ``predict``."""
        e = np.asarray(observation["desired_goal"]) - np.asarray(observation["achieved_goal"])
        rot = abs(float(np.angle(np.exp(1j * e[3]))))
        if float(np.linalg.norm(e[:3])) <= self.pos_tol and rot <= self.rot_tol:
            a = np.zeros(7, dtype=np.float32)
            a[6] = 1.0
            return a, state
        return self.policy.predict(observation, state, episode_start, deterministic)


def run_episode(policy: Any, env: Any, seed: int) -> Episode:
    """Roll out ``policy`` (SB3-style ``predict``, deterministic) for one episode from ``seed``."""
    obs, _ = env.reset(seed=seed)
    steps, first = 0, 0
    while True:
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, term, trunc, info = env.step(action)
        steps += 1
        if info["is_success"] and not first:
            first = steps
        if term or trunc:
            break
    return Episode(
        bool(info["is_success"]),
        float(info["pos_error_m"]),
        float(info["rot_error_rad"]),
        steps,
        first,
        bool(info["dropped"]),
        bool(info["sim_unstable"]),
    )


def summarize(episodes: list[Episode]) -> dict[str, Any]:
    """Success rate, final errors (mm, deg), steps, drops and divergences of ``episodes``."""
    pos = np.array([e.pos_error_m for e in episodes]) * 1000.0
    rot = np.degrees([e.rot_error_rad for e in episodes])
    wins = [e.first_success_step for e in episodes if e.first_success_step]
    return {
        "episodes": len(episodes),
        "success_rate": float(np.mean([e.success for e in episodes])),
        "ever_success_rate": float(np.mean([e.first_success_step > 0 for e in episodes])),
        "mean_final_error_mm": float(pos.mean()),
        "median_final_error_mm": float(np.median(pos)),
        "mean_final_error_deg": float(np.mean(rot)),
        "mean_steps": float(np.mean([e.steps for e in episodes])),
        "mean_steps_to_success": float(np.mean(wins)) if wins else None,
        "drops": int(sum(e.dropped for e in episodes)),
        "sim_unstable": int(sum(e.unstable for e in episodes)),
    }


def _make_policy(name: str, model: Any, cfg: RunConfig, env: Any, scripted: Any) -> Any:
    """Policy ``name`` (``learned`` / ``scripted`` / ``learned_hold``) of ``model`` on ``env``."""
    if name == "scripted":
        return scripted
    learned = model
    if cfg.residual_scale:
        from dmg_gym.policies.residual import ResidualPolicy

        learned = ResidualPolicy(model, scripted, cfg.residual_scale)
    if name == "learned":
        return learned
    u = env.unwrapped
    return HoldAtGoal(learned, float(u.metric.pos_tol_m), float(u.metric.rot_tol_rad))


def run_policies(
    model: Any, cfg: RunConfig, seeds: list[int], randomize: bool, names: tuple[str, ...]
) -> dict[str, dict[str, Any]]:
    """Summaries (:func:`summarize`) of the policies ``names`` on the reset ``seeds``.

    The env is the run's (``cfg.env_id``, :func:`training.config.eval_env_kwargs`);
    ``names`` are ``"learned"`` (``model``, as scripted + residual for a residual run),
    ``"scripted"`` and ``"learned_hold"`` (the learned one in :class:`HoldAtGoal`).
    """
    gym = require("gymnasium")
    import dmg_gym  # noqa: F401  (registers the ids)
    from dmg_gym.envs.push.scripted import ScriptedPushPolicy

    env = gym.make(cfg.env_id, **eval_env_kwargs(cfg, randomize))
    try:
        scripted = ScriptedPushPolicy(env)
        return {
            name: summarize(
                [run_episode(_make_policy(name, model, cfg, env, scripted), env, s) for s in seeds]
            )
            for name in names
        }
    finally:
        env.close()


def evaluate_policy(
    policy: Any, cfg: RunConfig, seed: int, episodes: int, randomize: bool
) -> dict[str, Any]:
    """Summary of one policy on goals ``seed .. seed + episodes - 1`` of the run's env.

    ``policy``: an SB3 model of the run, or ``"scripted"`` for the scripted push
    (used by :class:`training.callbacks.HeldOutEval` for checkpoint selection).
    """
    seeds = list(range(seed, seed + episodes))
    name = "scripted" if isinstance(policy, str) and policy == "scripted" else "learned"
    return run_policies(None if name == "scripted" else policy, cfg, seeds, randomize, (name,))[
        name
    ]


def evaluate_push(
    model_path: Path, episodes: int, seed: int, randomize: bool = False, hold: bool = False
) -> dict[str, Any]:
    """Learned policy vs :class:`ScriptedPushPolicy` on the same reset seeds.

    Episode ``i`` of both policies starts from ``env.reset(seed=seed + i)`` of the env the
    model was trained on (id and kwargs from its run config) at nominal physics, or with
    the run's ``eval_randomization`` kwargs (friction, mass, camera pose noise) with
    ``randomize`` (see :func:`training.config.eval_env_kwargs`).

    A residual run (``residual_scale``) is evaluated as scripted action plus residual
    (:class:`training.residual.ResidualPolicy`). With ``hold``, the learned policy wrapped
    in :class:`HoldAtGoal` is evaluated too (``"learned_hold"``).

    Returns:
        ``{"learned": summary, "scripted": summary, "env_id", "env_kwargs", "seeds"}``
        (summaries from :func:`summarize`).
    """
    if episodes < 1:
        raise InvalidParameterError(f"--episodes must be >= 1, got {episodes}")
    if seed < 0:
        raise InvalidParameterError(f"--seed must be >= 0, got {seed}")
    model, cfg = load_run(model_path)
    kwargs = eval_env_kwargs(cfg, randomize)
    seeds = list(range(seed, seed + episodes))
    names = ("learned", "scripted", "learned_hold") if hold else ("learned", "scripted")
    out: dict[str, Any] = dict(run_policies(model, cfg, seeds, randomize, names))
    out.update(
        env_id=cfg.env_id,
        env_kwargs={k: list(v) if isinstance(v, tuple) else v for k, v in kwargs.items()},
        randomize=randomize,
        seeds=[seeds[0], seeds[-1]],
        algo=cfg.algo,
        residual_scale=cfg.residual_scale,
        trained_timesteps=cfg.timesteps if cfg.trained_timesteps is None else cfg.trained_timesteps,
    )
    return out
